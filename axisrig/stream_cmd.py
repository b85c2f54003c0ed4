"""`axisrig stream`: plan and stream in one (`--axis N --to THETA`), or stream a trajectory file.

Prints the bus load first, a progress bar on long streams, then the result
(`--json`: cycles, missed_cycles, late_cycles (null in lockstep), underruns, max/rms following
error, bus_load, duration_s, stopped_by, and more). Recordings go to `--out`.
`--retarget-at S` changes the target S seconds into the move, while it streams
(drives/retarget.py): the host replans from the planned state at the sample where
the setpoints already sent end (plus the torque lead's samples), and the result
gets "retarget" (from_sample, replan_ms, ...).
Exit code 1 when the stream was stopped (a fault, SIGINT) or its retarget refused, 2 for bad input.
"""
from __future__ import annotations

import json
import math
import sys
import time
from pathlib import Path

from axisrig.arg_types import seconds
from axisrig.errors import UserError
from axisrig.out_folder import out_folder
from drives.errors import TrajectoryError
from planner.trajectory import write_whole
from drives.stream import FULL_TRACE, MIN_BUFFER_SETPOINTS, StreamOptions
from drives.trajectory_file import join, read_trajectory_csv

from axisrig.drives_cmd import add_rig_arguments, bus_errors, open_rig, rig_config

PROGRESS_MIN_S = 1.0   # streams shorter than this get no bar
# Options of the --axis stream that --robot does not take (it streams the planned move as the rig file says).
AXIS_STREAM_OPTIONS = ("axis", "trajectory", "repeat_for", "no_feedforward", "realtime", "plot", "buffer", "no_trace",
                       "normal_priority", "retarget_at", "stop_sending_after")
REPEAT_FOR_MAX_S = 3600.0   # the stream is planned whole and held before it starts: 9e6 samples an axis


def register(subparsers) -> None:
    parser = subparsers.add_parser("stream", help="stream a planned or given trajectory to the drives")
    parser.add_argument("--axis", type=int, action="append", help="node id (repeat for several axes with --to)")
    parser.add_argument("--to", type=_angle_or_text, action="append",
                        help="target arm angle (rad), one per --axis; with --robot the plate's x,y,z[,phi] (m, rad)")
    parser.add_argument("--robot", nargs="?", const="", metavar="FILE",
                        help="--sim: plan the whole robot (--from/--to or --waypoints) and stream its four axes "
                             "on the coupled simulated robot (default robot file: examples/flexpicker.yaml)")
    parser.add_argument("--from", dest="from_pose", metavar="x,y,z[,phi]", help="with --robot: the plate's start")
    parser.add_argument("--waypoints", metavar="FILE", help="with --robot: a path of Cartesian points")
    parser.add_argument("--ff", choices=("rigid", "axis", "constant", "none"), default="rigid",
                        help="with --robot: the torque feedforward (drives/robot_stream.py); default rigid")
    parser.add_argument("--trajectory", help="CSV (columns theta_rad, tau_Nm; t_s at 0.4 ms) for --axis (default the first)")
    parser.add_argument("--repeat-for", type=seconds, metavar="S",
                        help="go to the target and back again until S seconds of motion")
    parser.add_argument("--no-feedforward", action="store_true", help="send no torque feedforward (position only)")
    parser.add_argument("--realtime", action="store_true", help="SYNC on the wall clock (always so on a real bus)")
    parser.add_argument("--json", action="store_true", help="print the result as one JSON object")
    parser.add_argument("--plot", help="PNG of commanded against actual position and torque")
    parser.add_argument("--out", help="directory for the recordings (default out/stream-<UTC time>)")
    parser.add_argument("--buffer", type=int, help="setpoints to keep in the drives' buffers (default from the config)")
    parser.add_argument("--settle", type=seconds, default=0.1, help="seconds recorded after the last setpoint")
    parser.add_argument("--no-trace", action="store_true",
                        help="upload no drive trace after the move (long streams: the reports every 40 ms only)")
    parser.add_argument("--normal-priority", action="store_true",
                        help="real time without SCHED_FIFO, locked memory and the paused garbage collector")
    parser.add_argument("--retarget-at", type=float, metavar="S",
                        help="change the target S seconds into the move, while it streams: give --to twice per axis, "
                             "the target and then the new one; the new plan starts where the setpoints sent by S end")
    parser.add_argument("--stop-sending-after", type=seconds, metavar="S",
                        help="fault drill: stop sending setpoints after S seconds (SYNC goes on)")
    add_rig_arguments(parser)
    parser.set_defaults(run=run)


def _angle_or_text(text: str):
    """A --to value: an angle (rad) as a number, or the text of a Cartesian point for --robot."""
    try:
        return float(text)
    except ValueError:
        return text


def _targets(args, config) -> dict[int, float | str]:
    """{node: target angle} or {node: csv path}, checked against the config before the bus is touched."""
    axes = args.axis or [config.node_ids[0]]
    if args.repeat_for is not None and args.repeat_for > REPEAT_FOR_MAX_S:
        raise TrajectoryError("--repeat-for", args.repeat_for, f"must be at most {REPEAT_FOR_MAX_S:g} s (the stream "
                              "is planned whole before it starts)")
    if len(set(axes)) != len(axes):
        raise TrajectoryError("--axis", axes, "each axis once (one --to each)")
    if args.buffer is not None and args.buffer < MIN_BUFFER_SETPOINTS:
        raise TrajectoryError("--buffer", args.buffer, f"must be >= {MIN_BUFFER_SETPOINTS} setpoints (two frames)")
    if args.trajectory:
        if args.to:
            raise TrajectoryError("--to", args.to, "give --to or --trajectory, not both")
        if len(axes) != 1:
            raise TrajectoryError("--axis", axes, "one axis per --trajectory file")
        return {axes[0]: args.trajectory}
    if not args.to or len(args.to) != len(axes):
        raise TrajectoryError("--to", args.to, f"give one target angle per axis {axes}")
    for theta in args.to:
        if isinstance(theta, str):
            raise TrajectoryError("--to", theta, "must be an angle (rad); a Cartesian x,y,z needs --robot")
    for node, theta in zip(axes, args.to):
        _check_position(config, node, theta)
    return dict(zip(axes, args.to))


def _check_position(config, node: int, theta: float) -> None:
    limits = config.axis(node).limits
    if not limits.position_min <= theta <= limits.position_max:
        raise TrajectoryError(f"--to (node {node})", theta, f"outside the position limits "
                              f"[{limits.position_min:g}, {limits.position_max:g}] rad of the axis")


def _new_targets(args, config) -> dict[int, float]:
    """{node: new target} of --retarget-at (each axis' second --to, taken out of args.to); {} without it."""
    if args.retarget_at is None:
        return {}
    axes = args.axis or [config.node_ids[0]]
    if args.trajectory or args.repeat_for:
        raise TrajectoryError("--retarget-at", args.retarget_at,
                              "retargets a planned move: give --to, not --trajectory or --repeat-for")
    if not 0.0 <= args.retarget_at < float("inf"):
        raise TrajectoryError("--retarget-at", args.retarget_at, "must be a time >= 0 s into the move")
    if not args.to or len(args.to) != 2 * len(axes):
        raise TrajectoryError("--to", args.to, f"with --retarget-at give two target angles per axis {axes}: "
                              "the target, then the new one")
    args.to, new = args.to[:len(axes)], args.to[len(axes):]
    for node, theta in zip(axes, new):
        _check_position(config, node, theta)
    return dict(zip(axes, new))


def _trajectories(rig, targets, repeat_for_s):
    """Plan each axis from where it stands to its target (and back, while repeating)."""
    from planner import State, plan

    plans = {}
    for node, target in targets.items():
        axis = rig.config.axis(node)
        if isinstance(target, str):
            plans[node] = read_trajectory_csv(target)
            continue
        here = float(rig.scalings[node].to_rad(rig.drive(node).read_at(0x6064)))
        there = plan(State(here), State(target), axis.planner_limits, axis.model)
        moves = [there]
        if repeat_for_s:
            back = plan(State(target), State(here), axis.planner_limits, axis.model)
            if back.duration_s + there.duration_s == 0.0:   # repeating stillness never adds up to S
                raise TrajectoryError(f"--to (node {node})", target, "is where the axis stands: nothing to repeat")
            # there, then (back, there) until S seconds of motion
            pairs = math.ceil(max(0.0, repeat_for_s - there.duration_s) / (back.duration_s + there.duration_s))
            moves += [back, there] * pairs
        plans[node] = join(moves) if len(moves) > 1 else there
    return plans


class _ProgressBar:
    """A bar on stderr, redrawn in place."""

    def __init__(self, width: int = 40):
        self.width = width

    def __call__(self, fraction: float) -> None:
        done = int(round(fraction * self.width))
        sys.stderr.write(f"\r[{'#' * done}{'.' * (self.width - done)}] {100 * fraction:5.1f} %")
        sys.stderr.flush()

    def close(self) -> None:
        sys.stderr.write("\n")


@bus_errors
def run(args) -> int:
    if args.from_pose and args.robot is None:
        # without --robot, --to is an axis' angle: as plan says it
        raise UserError(f"--from = {args.from_pose}: is the plate's start and needs --robot")
    if args.plot and Path(args.plot).is_dir():   # found after the move otherwise
        raise UserError(f"--plot = {args.plot}: is a folder; give the PNG file's name")
    if args.robot is not None or args.waypoints:
        given = [name for name in AXIS_STREAM_OPTIONS if getattr(args, name) not in (None, False)]
        if given:   # refused, not ignored
            flag = "--" + given[0].replace("_", "-")
            raise UserError(f"{flag} = {getattr(args, given[0])}: is an option of the --axis stream; --robot streams "
                            "the planned move with the rig file's settings (--config, --ff, --settle, --out, --json)")
        return _run_robot(args)
    config = rig_config(args)
    new_targets = _new_targets(args, config)
    targets = _targets(args, config)
    for node, target in targets.items():
        if isinstance(target, str):   # the whole file is checked before anything is sent
            from drives.setpoints import check_trajectory
            check_trajectory(config.axis(node).name, read_trajectory_csv(target), config.axis(node))
    with _out(args) as out, open_rig(args, config, realtime=args.realtime) as rig:
        from drives.retarget import NewTarget, Retargets

        trajectories = _trajectories(rig, targets, args.repeat_for)
        retargets = Retargets(NewTarget(node, theta, args.retarget_at) for node, theta in new_targets.items())
        duration_s = max(t.duration_s for t in trajectories.values())
        bar = _ProgressBar() if duration_s >= PROGRESS_MIN_S and sys.stderr.isatty() else None
        options = StreamOptions(feedforward=not args.no_feedforward, buffer_target_setpoints=args.buffer,
                                settle_s=args.settle, record_dir=out, stop_sending_after_s=args.stop_sending_after,
                                on_progress=bar, trace_signals=None if args.no_trace else FULL_TRACE,
                                realtime_host=not args.normal_priority, retarget=retargets if new_targets else None)
        try:
            result = rig.stream(trajectories, options)
        finally:
            if bar is not None:
                bar.close()
    summary = result.summary()
    write_whole(str(out / "result.json"), lambda f: f.write(json.dumps(summary, indent=1) + "\n"))
    if args.plot:
        from drives.plot import plot_stream
        plot_stream(result, args.plot)
    if args.json:
        print(json.dumps(summary))
    else:
        for done in retargets.done:
            print(done.describe())
        _print_summary(result, out)
    if result.stopped_by:
        print(f"axisrig: stream stopped by {result.stopped_by}; recordings in {out}", file=sys.stderr)
        return 1
    if any(done.refused for done in retargets.done):   # the reason went to stderr as it happened
        print(f"axisrig: the retarget was refused, the stream kept its first target; recordings in {out}",
              file=sys.stderr)
        return 1
    return 0


def _run_robot(args) -> int:
    """--robot: plan the synchronised move within the drives' limits, stream all four axes on the coupled sim."""
    from axisrig.stream_robot import run_stream

    return run_stream(args, lambda: _out(args))


def _out(args):
    """The recordings' folder (a context, axisrig.out_folder): --out, else out/stream-<UTC time>."""
    return out_folder("--out", args.out or Path("out") / time.strftime("stream-%Y%m%d-%H%M%S", time.gmtime()))


def _print_summary(result, out: Path) -> None:
    s = result.summary()
    timing = ("SYNC in lockstep (missed and late not counted)" if s["missed_cycles"] is None
              else f"missed {s['missed_cycles']}, late {s['late_cycles']}")
    print(f"{s['cycles']} cycles ({s['duration_s']:.3f} s), {timing}, "
          f"underruns {s['underruns']}, lost setpoints {s['lost_setpoints']}, healed {s['healed_setpoints']}")
    print(f"following error: max {s['max_following_error_rad'] * 1e3:.4f} mrad, rms {s['rms_following_error_rad'] * 1e3:.4f} mrad")
    print(f"final position error (increments): {s['final_position_error_increments']}, "
          f"{'on target' if s['on_target'] else 'NOT on target'}; "
          f"stopped: {s['stopped_by'] or 'no, the move ended'}")
    for node, line in s.get("model", {}).items():
        print(f"model, axis {node}: {line}")
    if result.jitter is not None:
        j = s["jitter_ms"]
        b = s["buffer"]
        print(f"host cycle jitter over {j['syncs']} SYNCs: median {j['median']:.3f} ms, p99 {j['p99']:.3f} ms, max {j['max']:.3f} ms")
        print(f"margin: lowest buffer level {s['lowest_buffer_level']} of {b['target_setpoints']} setpoints "
              f"({s['lowest_buffer_level'] * 0.4:.1f} ms); longest gap between top-ups {b['max_topup_gap_ms']:.1f} ms")
        h = s["host"]
        print(f"host: {h['scheduler']}, memory {'locked' if h['memory_locked'] else 'not locked'}, "
              + ("gc paused" if h["gc_paused"] else f"gc ran {h['gc_collections']}x, longest {h['gc_max_pause_ms']:.1f} ms"))
    print(f"recordings in {out}")
