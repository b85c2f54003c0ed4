"""`axisrig drives scan|get NODE NAME|set NODE NAME VALUE`: the drives on the bus and their parameters.

Every rig command takes `--config FILE` (default: the IRB 340 rig on a virtual
bus) and `--sim` (start the simulated drives of sim_bus in-process first).
"""
from __future__ import annotations

import contextlib
import dataclasses
import functools
import logging
import sys

from drives.config import Timeouts, default_config, load_config
from drives.errors import DrivesError, ParameterNameError
from drives.parameters import ParameterTable
from drives.rig import Rig
from drives.scan import scan_bound_s, scan_nodes


def register(subparsers) -> None:
    parser = subparsers.add_parser("drives", help="scan the bus, read and write drive parameters by name")
    commands = parser.add_subparsers(dest="drives_command", required=True, parser_class=type(parser))
    scan = commands.add_parser("scan", help="list the nodes that answer")
    add_rig_arguments(scan)
    scan.set_defaults(run=run_scan)
    get = commands.add_parser("get", help="read a parameter (NAME 'list' lists them all)")
    get.add_argument("node", type=int, help="node id")
    get.add_argument("name", help="parameter name as in the EDS (any case), a record (all its sub-objects), "
                                  "record.sub, or 0xIIII[:S]")
    add_rig_arguments(get)
    get.set_defaults(run=run_get)
    put = commands.add_parser("set", help="write a parameter, checked against its range first")
    put.add_argument("node", type=int, help="node id")
    put.add_argument("name", help="parameter name")
    put.add_argument("value", help="value in the parameter's unit (see `get`)")
    add_rig_arguments(put)
    put.set_defaults(run=run_set)


def add_rig_arguments(parser) -> None:
    parser.add_argument("--config", help="rig configuration YAML (default: the IRB 340 rig on a virtual bus)")
    parser.add_argument("--sim", action="store_true", help="start the simulated drives (sim_bus) in-process")


def rig_config(args):
    """The rig file's configuration, else the IRB 340's; with --sim and no file, that of the realistic
    simulated IRB 340, whose in-position window its encoder noise sets (sim_bus.config)."""
    if args.config:
        return load_config(args.config)
    if getattr(args, "sim", False):
        from sim_bus.config import REALISTIC_WINDOW_INCREMENTS
        return dataclasses.replace(default_config(), in_position_window_increments=REALISTIC_WINDOW_INCREMENTS)
    return default_config()


# --sim: the drives are threads of this process and answer when the host's scheduler lets them (seconds,
# on a loaded machine), not within a drive's firmware time, so every wait on them is at least this long.
IN_PROCESS_SIM_TIMEOUTS = Timeouts(sdo_s=5.0, state_change_s=5.0, monitor_s=10.0)


def with_in_process_timeouts(config):
    """config with each timeout raised to IN_PROCESS_SIM_TIMEOUTS' where it is shorter."""
    floor = IN_PROCESS_SIM_TIMEOUTS
    t = config.timeouts
    return dataclasses.replace(config, timeouts=Timeouts(max(t.sdo_s, floor.sdo_s),
                                                         max(t.state_change_s, floor.state_change_s),
                                                         max(t.monitor_s, floor.monitor_s)))


@contextlib.contextmanager
def open_rig(args, config, realtime: bool = False, start: bool = True, channel: str | None = None):
    """The rig of `config`, behind the simulated drives of its axes and sim: section if --sim (lockstep
    unless `realtime`; the waits on them at least IN_PROCESS_SIM_TIMEOUTS). `channel`: with --sim the
    virtual channel they meet on, whatever bus the rig file names (an experiment or a session on a real
    rig's file); without it --sim needs the file's bus to be the virtual one."""
    # canopen logs an SDO timeout before drives raises it as NodeNotResponding: one line is enough
    logging.getLogger("canopen").setLevel(logging.CRITICAL)
    with contextlib.ExitStack() as stack:
        if args.sim:
            from sim_bus import SimRig

            if channel is not None:
                config = dataclasses.replace(config, bus=dataclasses.replace(config.bus, interface="virtual",
                                                                             channel=channel))
            elif config.bus.interface != "virtual":
                from drives.errors import ConfigError
                raise ConfigError("config.bus.interface", config.bus.interface, "--sim needs the virtual bus")
            stack.enter_context(SimRig(channel=config.bus.channel, node_ids=config.node_ids, config=args.config,
                                       lockstep=not realtime))
            config = with_in_process_timeouts(config)
        yield stack.enter_context(Rig.open(config, realtime=realtime or not args.sim, start=start))


def bus_errors(run):
    """A drive or bus failure is one line on stderr and exit code 1 (a user's mistake is exit 2, in cli.py)."""
    @functools.wraps(run)
    def wrapped(args):
        try:
            return run(args)
        except DrivesError as error:
            print(f"axisrig: {error}", file=sys.stderr)
            return 1
    return wrapped


@bus_errors
def run_scan(args) -> int:
    config = rig_config(args)
    with open_rig(args, config, start=False) as rig:
        found = scan_nodes(rig.network, config.node_ids, scan_bound_s(rig.config.timeouts.sdo_s, config.bus.bitrate))
        print("node  name        device type  product     revision    device")
        for node in found:
            drive = rig.drives.get(node)
            if drive is None:
                print(f"{node:4d}  (not in the config)")
                continue
            print(f"{node:4d}  {config.axis(node).name:10s}  0x{drive.read_at(0x1000):08X}   "
                  f"0x{drive.read_at(0x1018, 2):08X}  0x{drive.read_at(0x1018, 3):08X}  {drive.read_at(0x1008)}")
        missing = [n for n in config.node_ids if n not in found]
        for node in missing:
            print(f"axisrig: node {node} ({config.axis(node).name}) of the config did not answer", file=sys.stderr)
        return 1 if missing else 0


def _named(args, config):
    """The node's parameter table and what NAME names, checked before the bus is touched: nothing for
    `list`, a record's sub-objects for the record's name (`ICTRL_MODEL`), else the one object."""
    config.axis(args.node)
    table = ParameterTable(config.eds, args.node)
    if args.name == "list":
        return table, []
    return table, table.record(args.name) or [table.find(args.name)]


@bus_errors
def run_get(args) -> int:
    config = rig_config(args)
    table, parameters = _named(args, config)
    if not parameters:
        for name in table.names():
            p = table.find(name)
            low, high = p.range()
            access = "rw" if p.writable else "ro"
            limits = f"[{low:g}, {high:g}]" if p.is_number else ""
            print(f"{name:55s} {p.address:10s} {access}  {limits:26s} {p.unit}")
        return 0
    with open_rig(args, config, start=False) as rig:
        drive = rig.drive(args.node)
        for parameter in parameters:
            print(f"{parameter.name} = {parameter.format(drive.read(parameter))}")
    return 0


@bus_errors
def run_set(args) -> int:
    config = rig_config(args)
    table, parameters = _named(args, config)
    if args.name == "list":
        raise ParameterNameError("parameter", "list", "is not a parameter to set")
    if table.record(args.name):
        raise ParameterNameError("parameter", args.name, "is a record: set one of its sub-objects ("
                                 + ", ".join(p.name for p in parameters) + ")")
    parameter, = parameters
    value = parameter.check(args.value)
    with open_rig(args, config, start=False) as rig:
        drive = rig.drive(args.node)
        drive.write(parameter, value)
        print(f"{parameter.name} = {parameter.format(drive.read(parameter))}")
    return 0
