"""`axisrig demo`: the main job as far as it exists, against the simulated rig.

1. The thesis cases (4.6, 4.10): lock to first beside ruckig and the deadbeat follower; plots.
2. Varying dynamics (thesis 1, 5): an axis with gravity and an inertia that falls 3x along the
   move, planned by lock to first and by today's practice (ruckig with worst-case limits).
3. A planned trajectory streamed with feedforward torque to the simulated rig.
"""
from __future__ import annotations

import os
import time

from axisrig.plan_cmd import rest_state
from planner import AxisModel, Limits, State, plan
from planner.deadbeat import follow_deadbeat, resimulated_check
from planner.model_file import load_model
from planner.plots import four_panels
from planner.references.random_cases import thesis_cases
from planner.references.ruckig_reference import ruckig_profile, ruckig_worst_case

EXAMPLE_MODEL = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "examples", "gravity_axis.yaml")


def register(subparsers) -> None:
    parser = subparsers.add_parser("demo", help="plan the thesis cases, a varying axis, and stream to the simulated rig")
    parser.add_argument("--out", default="out", help="folder for the plots (default out/)")
    parser.add_argument("--model", default=EXAMPLE_MODEL, help="varying-dynamics axis model (default examples/gravity_axis.yaml)")
    parser.add_argument("--no-stream", action="store_true", help="skip streaming to the simulated rig")
    parser.set_defaults(run=run)


def run(args) -> int:
    os.makedirs(args.out, exist_ok=True)
    thesis_table(args.out)
    varying_dynamics(args.model, args.out)
    if args.no_stream:
        return 0
    from axisrig.cli import main

    print("\nStreaming 0 -> 0.05 rad to axis 1 of the simulated rig (lockstep), with feedforward:")
    return main(["stream", "--sim", "--axis", "1", "--to", "0.05", "--plot", os.path.join(args.out, "stream.png"),
                 "--out", os.path.join(args.out, "stream")])


def thesis_table(out: str) -> None:
    print("Thesis cases (I = 0.1 kg m^2, G = 33, h = 0.4 ms, rest to rest), lock to first against ruckig:")
    print(f"{'case':>10} {'samples':>8} {'ms':>7} {'ruckig ms':>10} {'ruckig grid':>12} {'deadbeat ms':>12} "
          f"{'feasible':>9} {'plan ms':>8}")
    for case in thesis_cases():
        limits = Limits(**case.limits)
        model = AxisModel(inertia=case.inertia, gear=case.gear, tau_ext=case.tau_ext, h=case.h)
        start, finish = State(*case.start), State(*case.finish)
        plan(start, finish, limits, model)  # the first call loads the compiled planner
        began = time.perf_counter()
        trajectory = plan(start, finish, limits, model)
        plan_ms = (time.perf_counter() - began) * 1e3
        reference = ruckig_profile(case.start, case.finish, case.limits, case.k, case.tau_ext, case.h)
        follower = follow_deadbeat(trajectory, model, limits)
        print(f"{case.finish[0]:>10g} {trajectory.samples:>8d} {trajectory.duration_s * 1e3:>7.1f} "
              f"{reference.duration_s * 1e3:>10.2f} {reference.samples:>12d} {follower.reached_sample * case.h * 1e3:>12.1f} "
              f"{str(trajectory.check(limits).feasible() and follower.limits.feasible()):>9} {plan_ms:>8.3f}")
        four_panels(os.path.join(out, f"thesis-{case.finish[0]:g}rad.png"), trajectory,
                    f"lock to first 0 -> {case.finish[0]:g} rad: {trajectory.samples} samples", reference)
    print(f"plots: {out}/thesis-*.png")


def varying_dynamics(model_file: str, out: str) -> None:
    model, file_limits = load_model(model_file)
    limits = Limits(file_limits["u_max"], -file_limits["u_max"], file_limits["tau_max"], -file_limits["tau_max"],
                    file_limits["w_max"], -file_limits["w_max"])
    print(f"\nVarying dynamics ({os.path.basename(model_file)}: inertia and gravity change along the move):")
    print(f"{'move rad':>12} {'lock to first ms':>17} {'ruckig worst case ms':>21} {'saving':>7} {'feasible (true model)':>22}")
    for begin, end in ((0.0, 1.0), (1.0, 0.0)):
        start, finish = rest_state(begin, model), rest_state(end, model)
        trajectory = plan(start, finish, limits, model)
        _, check = resimulated_check(trajectory, model, limits)
        worst = ruckig_worst_case((start.theta, start.omega, start.tau), (finish.theta, finish.omega, finish.tau),
                                  {name: getattr(limits, name) for name in ("u_max", "u_min", "tau_max", "tau_min", "w_max", "w_min")},
                                  model.gear, model.inertia, model.tau_ext, model.h)
        saving = 1.0 - trajectory.duration_s / worst.duration_s
        print(f"{begin:>5g} -> {end:<4g} {trajectory.duration_s * 1e3:>17.1f} {worst.duration_s * 1e3:>21.1f} "
              f"{saving * 100:>6.1f}% {str(check.feasible()):>22}")
        four_panels(os.path.join(out, f"varying-{begin:g}-{end:g}rad.png"), trajectory,
                    f"lock to first, varying dynamics {begin:g} -> {end:g} rad: {trajectory.samples} samples")
