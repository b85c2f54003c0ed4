"""`axisrig stream --sim --robot` and `axisrig bench feedforward`: the whole robot's move on the coupled simulated robot.

The synchronised move (`planner.waypoints.plan_request`) is planned within the
drives' limits drawn in until every feedforward to be sent keeps them
(`drives.robot_stream.planned_with_feedforward`), and the four axes stream it in
one stream (one SYNC-aligned start) to a simulated robot standing at its start.
Where the rig file gives an axis a model file, its identified friction map and
current-loop lead go on top of the torque of every kind but none (drives.stream),
and the plan is drawn in until that sum keeps the limits too. Without --config
the robot streams on its own drives (DEFAULT_RIG), for the stream as for the bench.
The bench streams the one plan with each feedforward in turn and holds the
rigid-body one to issue 11's must-show 3: its peak plate error at most half the
per-axis constant-inertia one's and a tenth of the one without feedforward, no
underrun, bus load at most 80 %, the rigid-body run on target. A run that a
drive stopped is measured up to the stop (drives/robot_stream.py): its peak is a
lower bound, so a ratio against it is an upper bound and still decides.
"""
from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from drives.config import DRIVE_CYCLE_S
from drives.errors import TrajectoryError
from drives.stream import StreamOptions, StreamResult
from planner.trajectory import write_whole

DEFAULT_RIG = Path(__file__).resolve().parent.parent / "examples" / "flexpicker-rig.yaml"
DEFAULT_CYCLE = Path(__file__).resolve().parent.parent / "examples" / "adept-cycle.yaml"
BENCH_KINDS = ("rigid", "axis", "constant", "none")
MAX_PEAK_VS_CONSTANT = 0.5     # issue 11 must-show 3
MAX_PEAK_VS_NONE = 0.1
MAX_BUS_LOAD_PERCENT = 80.0
# what the vendors quote for the 25/305/25 mm cycle at 0.1 kg (IRB 360, Omron Quattro; DESIGN.md)
VENDOR_CYCLE_S = 0.30


@dataclass
class RobotRun:
    """One feedforward's stream of the planned move and the plate's following error."""

    kind: str
    path: object          # planner.waypoints.PathPlan
    result: StreamResult
    plate: object         # drives.robot_stream.PlateError, None without a trace

    def summary(self) -> dict:
        axes = [self.result.axes[n] for n in sorted(self.result.axes)]
        return {**self.result.summary(),
                "plate_following_error_mm": None if self.plate is None else self.plate.summary(),
                "feedforward": self.kind,
                "plan": {k: v for k, v in self.path.summary().items() if k != "legs"},
                "peak_torque_nm": [float(np.max(np.abs(a.trace.get("torque_actual_nm", [np.nan])))) for a in axes]}

    def line(self) -> str:
        plate = self.plate
        error = ("no trace" if plate is None else
                 f"plate following error peak {plate.peak_mm:.3f} mm, rms {plate.rms_mm:.3f} mm"
                 + ("" if plate.complete else f" (up to the stop at {plate.until_s:.4f} s: a lower bound)"))
        friction = sum("friction map" in line for line in self.result.models.values())
        return (f"{self.path.samples} samples ({self.path.samples * DRIVE_CYCLE_S * 1e3:.1f} ms), feedforward "
                f"{self.kind} (friction map of {friction} of {len(self.result.models)} axes' model files): "
                f"{error}, underruns {self.result.underruns}, bus load {self.result.bus_load:.1f} %, "
                f"{'on target' if self.result.summary()['on_target'] else 'NOT on target'}")


def stream_robot(config, robot_file: str | None, request: tuple, kinds, out_folder, settle_s: float,
                 log=None) -> tuple[list[RobotRun], Path]:
    """Plan request = (from, to, waypoints file) once, then stream it with each feedforward kind.

    out_folder() makes the recordings' folder once the plan stands (bad input leaves none; a context, as
    axisrig.out_folder's: a stream refused leaves none either); with several kinds each streams into its own
    subfolder. Returns the runs and the folder.
    """
    import robot as rb
    from drives.rig import Rig
    from drives.feedforward import axis_feedforward
    from drives.robot_stream import planned_with_feedforward, plate_following_error_mm, sim_section, torque_model
    from planner.waypoints import plan_request
    from sim_bus import SimRig

    from axisrig.drives_cmd import with_in_process_timeouts

    robot_file = robot_file or str(rb.EXAMPLE_ROBOT)
    nodes = list(config.node_ids)
    if len(nodes) != 4:
        raise TrajectoryError("config.axes", nodes, "--robot streams four axes: arms 1-3, then the rotational axis")
    robot = rb.load_robot(robot_file)
    inertias = [config.axis(n).inertia for n in nodes]
    # the rig file's model files: their friction map and current-loop lead go on top of every torque sent
    extras = [axis_feedforward(config.axis(n)) for n in nodes]
    path, sent = planned_with_feedforward(
        lambda drawn_in: plan_request(robot_file, *request, drawn_in, DRIVE_CYCLE_S, None),
        kinds, robot, [config.axis(n).planner_limits for n in nodes], inertias, DRIVE_CYCLE_S, extras)
    runs = []
    with out_folder() as out:
        for kind in kinds:
            trajectories = sent[kind]
            sim = sim_section(robot_file, [t.theta[0] for t in trajectories], nodes)
            options = StreamOptions(feedforward=kind != "none", settle_s=settle_s, realtime_host=False,
                                    record_dir=out / kind if len(kinds) > 1 else out, **({"log": log} if log else {}))
            with SimRig(channel=config.bus.channel, node_ids=config.node_ids, config=sim, lockstep=True):
                with Rig.open(with_in_process_timeouts(config), realtime=False) as rig:
                    result = rig.stream(dict(zip(nodes, trajectories)), options)
                    result.models = {n: torque_model(kind, robot_file, inertias[i], extras[i],
                                                     rig.drive(n).current_loop_delay_s()) for i, n in enumerate(nodes)}
            runs.append(RobotRun(kind, path, result, plate_following_error_mm(robot, [result.axes[n] for n in nodes])))
    return runs, out


def run_stream(args, out_folder) -> int:
    """`axisrig stream --sim --robot`: one feedforward (--ff); exit 1 when a drive stopped it or it ended off target.

    The rig file is --config's; without one the robot streams on its own drives (DEFAULT_RIG), as
    `bench feedforward` does, not on the rig defaults: their limits (tau 0.5 Nm, u 100 Nm/s, w 2 rad/s) are the
    thesis' single-axis test rig's, at which the arms' unfed Coulomb friction (0.06 Nm) is an eighth of the torque.
    """
    from drives.config import load_config

    config = load_config(args.config or DEFAULT_RIG)
    if not args.sim:
        raise TrajectoryError("--robot", args.robot, "streams to the coupled simulated robot: add --sim")
    (run,), out = stream_robot(config, args.robot or None,
                               (args.from_pose, args.to[0] if args.to else None, args.waypoints), (args.ff,),
                               out_folder, args.settle)
    summary = run.summary()
    write_whole(str(out / "result.json"), lambda f: f.write(json.dumps(summary, indent=1, default=float) + "\n"))
    print(json.dumps(summary, default=float) if args.json else f"{run.line()}; recordings in {out}")
    return 1 if run.result.stopped_by else 0


def comparison(runs: list[RobotRun]) -> dict:
    """The bench's verdict on the runs (must-show 3), with the cycle time beside the vendors' figure."""
    by_kind = {run.kind: run for run in runs}
    rigid = by_kind["rigid"]
    path = rigid.path
    checks = {}
    for other, bound in (("constant", MAX_PEAK_VS_CONSTANT), ("none", MAX_PEAK_VS_NONE)):
        ratio = rigid.plate.peak_mm / by_kind[other].plate.peak_mm
        checks[f"peak_rigid_vs_{other}"] = {"ratio": ratio, "max": bound, "pass": bool(ratio <= bound),
                                            "upper_bound": not by_kind[other].plate.complete}
    checks["rigid_on_target"] = {"pass": bool(rigid.plate.complete and rigid.result.stopped_by is None)}
    checks["underruns"] = {"value": max(run.result.underruns for run in runs), "max": 0,
                           "pass": all(run.result.underruns == 0 for run in runs)}
    checks["bus_load_percent"] = {"value": max(run.result.bus_load for run in runs), "max": MAX_BUS_LOAD_PERCENT,
                                  "pass": all(run.result.bus_load <= MAX_BUS_LOAD_PERCENT for run in runs)}
    dwell_s = [n * path.h for n in path.dwell_samples if n]
    # where the gripper acts: the plate's error as the cycle arrives at a dwell and half-way through it (its end
    # is no measure: the torque feedforward, sent ahead by the current loop's delay, starts the next leg early)
    dwells = [{"point": i, "arrive_mm": float(rigid.plate.error_mm[max(start - 1, 0)]),
               "mid_mm": float(rigid.plate.error_mm[start + n // 2 - 1])} for i, (start, n) in enumerate(_dwells(path)) if n]
    return {
        "runs": {run.kind: {**run.plate.summary(), "stopped_by": run.result.stopped_by,
                            "underruns": run.result.underruns, "bus_load_percent": run.result.bus_load,
                            "on_target": run.result.summary()["on_target"],
                            "peak_torque_nm": run.summary()["peak_torque_nm"]} for run in runs},
        "checks": checks, "pass": all(c["pass"] for c in checks.values()),
        "cycle": {"duration_s": path.samples * path.h, "dwell_s": dwell_s,
                  "motion_s": path.samples * path.h - sum(dwell_s), "vendor_s": VENDOR_CYCLE_S,
                  "rigid_plate_error_at_dwells": dwells,
                  "corners": "every waypoint a stop at rest (vendors round the corners into an arch)",
                  "excluded": "settling into the in-position window after the last setpoint; the host's start-up"},
    }


def _dwells(path) -> list[tuple[int, int]]:
    """(first sample, samples) of the dwell at each point of a waypoint path (PathPlan.trajectories' order)."""
    starts, sample = [], 0
    for leg, dwell in zip(path.legs, path.dwell_samples):
        starts.append((sample, dwell))
        sample += dwell + leg.move.samples
    return starts + [(sample, path.dwell_samples[-1])]


def format_comparison(report: dict) -> str:
    lines = [f"{'feedforward':<12}{'peak mm':>10}{'rms mm':>9}{'until s':>9}  {'underruns':>9}{'bus load':>10}  stopped by"]
    for kind, run in report["runs"].items():
        lines.append(f"{kind:<12}{run['peak']:>10.3f}{run['rms']:>9.3f}{run['until_s']:>9.4f}"
                     f"{'' if run['complete'] else '*':1} {run['underruns']:>9}{run['bus_load_percent']:>9.1f}%  "
                     f"{run['stopped_by'] or '-'}")
    lines.append("* a drive stopped the run: its error up to the stop, a lower bound (the ratio against it an upper one)")
    for name, check in report["checks"].items():
        value = check.get("ratio", check.get("value"))
        shown = "" if value is None else (f" {value:.1%}" if "ratio" in check else f" {value:g}")
        bound = "" if "max" not in check else (f" <= {check['max']:.0%}" if "ratio" in check else f" <= {check['max']:g}")
        lines.append(f"{name}{':' if shown else ''}{shown}{bound}: {'PASS' if check['pass'] else 'FAIL'}")
    c = report["cycle"]
    lines.append(f"cycle {c['duration_s'] * 1e3:.1f} ms planned: motion {c['motion_s'] * 1e3:.1f} ms + dwells "
                 f"{' + '.join(f'{d * 1e3:.1f}' for d in c['dwell_s'])} ms; vendors ~{c['vendor_s'] * 1e3:.0f} ms "
                 f"(0.1 kg, two 35 ms dwells); {c['corners']}; not included: {c['excluded']}")
    for d in c["rigid_plate_error_at_dwells"]:
        lines.append(f"dwell at point {d['point']}: rigid plate error {d['arrive_mm']:.3f} mm on arrival, "
                     f"{d['mid_mm']:.3f} mm half-way through")
    return "\n".join(lines)


def run_bench(args) -> int:
    """`axisrig bench feedforward`: exit 0 when every check passes, 1 otherwise."""
    from drives.config import load_config
    from axisrig.out_folder import out_folder

    config = load_config(args.config or DEFAULT_RIG)
    runs, out = stream_robot(config, args.robot, (None, None, args.waypoints or str(DEFAULT_CYCLE)), BENCH_KINDS,
                             lambda: out_folder("--out", args.out or Path("out") / time.strftime(
                                 "bench-feedforward-%Y%m%d-%H%M%S", time.gmtime())),
                             args.settle, log=lambda line: None)
    report = comparison(runs)
    write_whole(str(out / "result.json"), lambda f: f.write(json.dumps(report, indent=1, default=float) + "\n"))
    print(format_comparison(report))
    if args.json:
        print(json.dumps(report, default=float))
    return 0 if report["pass"] else 1
