"""`axisrig plan`: one time-optimal trajectory (or a batch of them) from the command line."""
from __future__ import annotations

import json
import time

import numpy as np

from axisrig.batch import check_keys, run_batch
from axisrig.errors import UserError
from planner import AxisModel, Limits, PlannerInputError, State, plan
from planner.approaches import APPROACHES, THESIS_SAMPLE_AHEAD_H, THESIS_TIME_CONSTANTS_H, run_approach
from planner.approaches.control_signal import THESIS_TEST_VALUES
from planner.model_file import load_model

# The thesis' first cases (4.6): u 100 Nm/s, tau 0.5 Nm, omega 2 rad/s, I 0.1 kg m^2, G 33, h 0.4 ms.
DEFAULT_LIMITS = {"u_max": 100.0, "tau_max": 0.5, "w_max": 2.0}
DEFAULT_AXIS = {"inertia": 0.1, "gear": 33.0, "tau_ext": 0.0, "h": 4e-4}


def register(subparsers) -> None:
    parser = subparsers.add_parser("plan", help="plan a time-optimal trajectory (lock to first)")
    where = parser.add_mutually_exclusive_group()
    where.add_argument("--to", metavar="THETA | x,y,z[,phi]",
                       help="rest to rest from 0 to THETA (rad); with --robot the plate's target (m, rad)")
    where.add_argument("--batch", metavar="FILE", help="JSON Lines of cases; one JSON result per line")
    where.add_argument("--waypoints", metavar="FILE", help="with --robot: a path of Cartesian points (planner/waypoints.py)")
    parser.add_argument("--robot", nargs="?", const="", metavar="FILE",
                        help="plan the whole robot in Cartesian space (default robot file: examples/flexpicker.yaml)")
    parser.add_argument("--from", dest="from_pose", metavar="x,y,z[,phi]", help="with --robot: the plate's start (m, rad)")
    parser.add_argument("--sync", choices=("time", "line"),
                        help="with --robot: time-synchronised (default) or a straight line in joint space")
    parser.add_argument("--start", metavar="THETA,OMEGA,TAU", help="start state (rad, rad/s, Nm)")
    parser.add_argument("--finish", metavar="THETA,OMEGA,TAU", help="finish state (rad, rad/s, Nm)")
    for name, unit in (("u", "Nm/s"), ("tau", "Nm"), ("w", "rad/s")):
        parser.add_argument(f"--{name}-max", type=float, help=f"upper limit ({unit}); default {DEFAULT_LIMITS[name + '_max']}")
        parser.add_argument(f"--{name}-min", type=float, help=f"lower limit ({unit}); default -max")
    parser.add_argument("--inertia", type=float, help="arm inertia (kg m^2); default 0.1")
    parser.add_argument("--gear", type=float, help="gear ratio; default 33")
    parser.add_argument("--tau-ext", type=float, help="external torque at the motor (Nm); default 0")
    parser.add_argument("--h", type=float, help="sample time (s); default 0.0004")
    parser.add_argument("--model", metavar="FILE", help="axis-model YAML (inertia, gear, tau_ext, h, limits)")
    parser.add_argument("--approach", choices=APPROACHES, default="lock-to-first",
                        help="lock-to-first (thesis 3.7) or a closed-loop approach of thesis 3.4-3.6")
    parser.add_argument("--t-sample-ahead", type=float, metavar="SAMPLES",
                        help=f"temporal-interpolation: t_sample_ahead in samples h; default {THESIS_SAMPLE_AHEAD_H}")
    parser.add_argument("--time-constants", metavar="L1,L2,L3",
                        help="state-feedback: the three pole time constants in samples h; default "
                             + ",".join(f"{c:g}" for c in THESIS_TIME_CONSTANTS_H))
    parser.add_argument("--test-values", type=int, metavar="N",
                        help=f"control-signal-1/-2: test values from u_min to u_max; default {THESIS_TEST_VALUES}")
    parser.add_argument("--max-samples", type=int, metavar="N",
                        help="closed-loop approaches: the sample bound; default 10 x lock to first's + 50")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--csv", metavar="FILE", help="write the samples (t, theta, omega, tau, u)")
    parser.add_argument("--plot", metavar="FILE.png", help="draw u, tau, omega, theta with ruckig overlaid")
    parser.set_defaults(run=run)


def run(args) -> int:
    if args.from_pose and args.robot is None:
        # without --robot, --to is one axis' angle: "--from" is likely meant as that axis' start
        raise UserError(f"--from = {args.from_pose}: is the plate's start and needs --robot; "
                        "one axis starts at --start THETA,OMEGA,TAU")
    if args.robot is not None or args.waypoints:
        return _run_robot(args)
    model, limits = _model_and_limits(args)
    if args.batch:
        if args.approach != "lock-to-first":
            raise UserError(f"--batch plans with lock-to-first only, not {args.approach}")
        return _run_batch(args, model, limits)
    start, finish = _states(args, model)
    _warm_up()
    if args.approach != "lock-to-first":
        return _run_closed_loop(args, start, finish, limits, model)
    began = time.perf_counter()
    trajectory = plan(start, finish, limits, model)
    plan_time = time.perf_counter() - began
    result = summary(args.approach, trajectory, finish, limits, plan_time)
    if args.csv:
        trajectory.write_csv(args.csv)
    if args.plot:
        _plot(args.plot, trajectory, start, finish, limits, model)
    if args.json:
        print(json.dumps(result))
    else:
        print(f"{result['samples']} samples, {result['duration_s'] * 1e3:.1f} ms, "
              f"feasible: {result['feasible']}, patch at sample {trajectory.patch_index}, "
              f"planned in {plan_time * 1e3:.3f} ms")
    return 0


def summary(approach: str, trajectory, finish: State, limits: Limits, plan_time_s: float) -> dict:
    """The JSON fields of `axisrig plan --json`."""
    final = trajectory.final_state
    return {
        "approach": approach,
        "samples": trajectory.samples,
        "duration_s": trajectory.duration_s,
        "feasible": trajectory.check(limits).feasible(),
        "max_abs": {"u": float(np.max(np.abs(trajectory.u))), "tau": float(np.max(np.abs(trajectory.tau))),
                    "omega": float(np.max(np.abs(trajectory.omega)))},
        "final_state": final.tolist(),
        "finish_error": (final - finish.as_array()).tolist(),
        "patch_index": trajectory.patch_index,
        "plan_time_s": plan_time_s,
    }


def _run_closed_loop(args, start: State, finish: State, limits: Limits, model: AxisModel) -> int:
    """One closed-loop approach: the lock-to-first fields plus settled_s and reached."""
    began = time.perf_counter()
    result = run_approach(args.approach, start, finish, limits, model, **approach_parameters(args, model.h))
    fields = approach_summary(result, finish, limits, time.perf_counter() - began)
    if args.csv:
        result.trajectory.write_csv(args.csv)
    if args.plot:
        from planner.plots import four_panels

        reference = plan(start, finish, limits, model)
        four_panels(args.plot, result.trajectory, f"{args.approach}: {start.theta:g} -> {finish.theta:g} rad",
                    reference, "time-optimal (lock to first)", args.approach)
    if args.json:
        print(json.dumps(fields))
    else:
        settled = "not reached" if not result.reached else f"settled after {fields['settled_s'] * 1e3:.1f} ms"
        print(f"{args.approach}: {settled} ({fields['samples']} samples), feasible: {fields['feasible']}")
    return 0


def approach_parameters(args, h: float) -> dict:
    """The approach options of the command line (in samples h) as run_approach's arguments (in s)."""
    parameters = {}
    if args.t_sample_ahead is not None:
        parameters["t_sample_ahead_s"] = args.t_sample_ahead * h
    if args.time_constants is not None:
        parts = args.time_constants.split(",")
        try:
            parameters["time_constants_s"] = [float(part) * h for part in parts]
        except ValueError:
            raise PlannerInputError("--time-constants", args.time_constants,
                                    "must be three numbers L1,L2,L3 (samples h)") from None
    if args.test_values is not None:
        parameters["test_values"] = args.test_values
    if args.max_samples is not None:
        parameters["max_samples"] = args.max_samples
    return parameters


def approach_summary(result, finish: State, limits: Limits, plan_time_s: float) -> dict:
    """`summary` of the approach's trajectory, plus settled_s (None when not reached), reached, parameters."""
    fields = summary(result.approach, result.trajectory, finish, limits, plan_time_s)
    fields.update(settled_s=result.settled_s, reached=result.reached, parameters=result.parameters)
    return fields


def _model_and_limits(args) -> tuple[AxisModel, Limits]:
    values = dict(DEFAULT_AXIS)
    file_limits = {}
    if args.model:
        model, file_limits = load_model(args.model)
        values.update(inertia=model.inertia, gear=model.gear, tau_ext=model.tau_ext, h=model.h)
    for name in DEFAULT_AXIS:
        if getattr(args, name) is not None:
            values[name] = getattr(args, name)
    given = dict(file_limits)
    for name in ("u_max", "u_min", "tau_max", "tau_min", "w_max", "w_min"):
        if getattr(args, name) is not None:
            given[name] = getattr(args, name)
    return AxisModel(**values), limits_from(given)


def limits_from(given: dict) -> Limits:
    """Limits from the given fields; a missing max takes the default, a missing min is -max."""
    values = {}
    for name in ("u", "tau", "w"):
        high = given.get(f"{name}_max", DEFAULT_LIMITS[f"{name}_max"])
        values[f"{name}_max"] = high
        values[f"{name}_min"] = given.get(f"{name}_min", -high)
    return Limits(**values)


def _states(args, model: AxisModel) -> tuple[State, State]:
    if args.to is not None:
        if args.start or args.finish:
            raise UserError("--to plans rest to rest from 0; give either --to or --start and --finish")
        return rest_state(0.0, model), rest_state(require_number("--to", args.to), model)
    if not (args.start and args.finish):
        raise UserError("give --to THETA, or --start THETA,OMEGA,TAU and --finish THETA,OMEGA,TAU, or --batch FILE")
    return parse_state("--start", args.start), parse_state("--finish", args.finish)


def require_number(field: str, text) -> float:
    try:
        return float(text)
    except ValueError:
        raise PlannerInputError(field, text, "must be a number (rad); a Cartesian x,y,z needs --robot") from None


def _run_robot(args) -> int:
    """--robot: the synchronised move (or waypoint path) of all four axes, one call into planner.waypoints."""
    from planner.cartesian import ROBOT_LIMITS
    from planner.waypoints import plan_request, write_csv

    given = {name: getattr(args, name) for name in ("u_max", "u_min", "tau_max", "tau_min", "w_max", "w_min")
             if getattr(args, name) is not None}
    limits = limits_from({**ROBOT_LIMITS, **given})
    _warm_up()
    path = plan_request(args.robot, args.from_pose, args.to, args.waypoints, [limits] * 4,
                        args.h if args.h is not None else DEFAULT_AXIS["h"], args.sync)
    result = path.summary()
    if args.csv:
        write_csv(args.csv, path.columns())
    if args.json:
        print(json.dumps(result, default=float))
    else:
        print(f"{result['samples']} samples, {result['duration_s'] * 1e3:.1f} ms, feasible: {result['feasible']}, "
              f"synchronized: {result['synchronized']}, path deviation {result['path_deviation_mm']:.2f} mm, "
              f"planned in {result['plan_time_s'] * 1e3:.1f} ms")
    return 0


def rest_state(theta: float, model: AxisModel) -> State:
    """At rest at theta: no velocity, the torque that holds tau_ext."""
    _, tau_ext = model.k_and_c(theta)
    return State(theta, 0.0, 0.0 - tau_ext)   # 0 - 0 is 0, where -0 would show as "tau=-0.0"


def parse_state(field: str, text) -> State:
    """THETA,OMEGA,TAU as text or a list of three numbers."""
    parts = text.split(",") if isinstance(text, str) else text
    try:
        numbers = [float(part) for part in parts]
    except (TypeError, ValueError):
        numbers = []
    if len(numbers) != 3:
        raise PlannerInputError(field, text, "must be three numbers THETA,OMEGA,TAU (rad, rad/s, Nm)")
    return State(*numbers)


def _run_batch(args, model: AxisModel, limits: Limits) -> int:
    return run_batch(args.batch, lambda case: plan_case(case, args.approach, model, limits), warm_up=_warm_up)


def plan_case(case: dict, approach: str, model: AxisModel, limits: Limits) -> dict:
    """One --batch case planned: the `summary` fields (axisrig.batch puts errors in place)."""
    limit_names = ("u_max", "u_min", "tau_max", "tau_min", "w_max", "w_min")
    check_keys(case, {"id", "start", "finish", "inertia", "gear", "tau_ext", "h", "limits"}, "plan --batch")
    check_keys(case.get("limits") or {}, set(limit_names), "plan --batch limits")
    given_limits = {**{name: getattr(limits, name) for name in limit_names}, **(case.get("limits") or {})}
    case_model = AxisModel(
        inertia=case.get("inertia", model.inertia), gear=case.get("gear", model.gear),
        tau_ext=case.get("tau_ext", model.tau_ext), h=case.get("h", model.h))
    case_limits = Limits(**{name: given_limits[name] for name in given_limits})
    start = parse_state("start", case["start"]) if "start" in case else rest_state(0.0, case_model)
    if "finish" not in case:
        raise PlannerInputError("finish", None, "is required")
    finish = parse_state("finish", case["finish"])
    began = time.perf_counter()
    trajectory = plan(start, finish, case_limits, case_model)
    return summary(approach, trajectory, finish, case_limits, time.perf_counter() - began)


def _warm_up() -> None:
    """Load the compiled planner before timing it (plan_time_s excludes start-up)."""
    plan(State(0.0), State(1e-4), Limits.symmetric(100.0, 0.5, 2.0), AxisModel())


def _plot(path: str, trajectory, start: State, finish: State, limits: Limits, model: AxisModel) -> None:
    from planner.plots import four_panels
    from planner.references.ruckig_reference import ruckig_profile

    reference = None
    if not model.varying:
        k, c = model.k_and_c(start.theta)
        reference = ruckig_profile((start.theta, start.omega, start.tau), (finish.theta, finish.omega, finish.tau),
                                   {name: getattr(limits, name) for name in ("u_max", "u_min", "tau_max", "tau_min", "w_max", "w_min")},
                                   k, c, model.h)
    title = f"lock to first: {start.theta:g} -> {finish.theta:g} rad, {trajectory.samples} samples"
    four_panels(path, trajectory, title, reference)
