"""`axisrig bench sync`: synchronised Cartesian moves of the FlexPicker against ruckig with worst-case limits.

Moves: seeded random pairs of plate positions in the workspace cylinder
(within INSIDE of its radius and height, at least MIN_MOVE_M apart) and tool
angles, rest to rest, both ends reachable and the plate's path inside the
workspace (pairs that fail are drawn again and counted): --moves of them
compared.

Ours: `cartesian.plan_cartesian`, time-synchronised, varying dynamics
I_i(q), tau_ext,i(q) from the robot; its plan_time_s (IK, the robot's
parameters along the line, the least count of the axis with the largest
lower bound and of any other axis the common count needs, the fixed counts
and the correction onto the true model; not the checks after it, nor the
axes' samples_alone: those are searched after the plan, outside its
timing, for the check below (`synchronised.samples_alone`).

ruckig: the practice today, one four-DoF time-synchronised trajectory
(`ruckig.Synchronization.Time`, `DurationDiscretization.Discrete`, so its
duration is a whole number of h) with each axis' worst-case constant limits
over the move, as `ruckig_reference.ruckig_worst_case` takes them for one
axis: the smallest k = G / I_i along the joint-space line (WORST_CASE_POINTS
points), the external torque that shrinks each acceleration limit, jerk
k_min min(u_max, -u_min). Timed: `Ruckig(4, h).calculate` alone, input built
beforehand.

Reported per move: samples (ours, ruckig), whether ours is synchronised, on
target (plate within 1e-6 m), feasible under the true model, its count equals
the largest samples_alone (where no count was blocked; samples_alone searched
after the timed plan); and overall the
share of moves where ours is no longer than ruckig, the most samples ours is
longer, the mean saving, and the median planning times.

Planning time, and what it would take to get under one 0.4 ms cycle.
Only the axis with the largest lower bound has its least count searched
(`synchronised`, module docstring: the other axes' trajectories of exactly
that count show that theirs is not larger; on seed 11's moves 198 of 200
needed that one search, 2 a second). Where a move goes, process time per
move (min of 3), seed 11's first 100 moves, the shared 2-core machine at
load 2.5, ruckig 0.0025 ms there: median 4.9 ms, of it the two varying axes
planned for exactly the common count 1.9-2.0 ms (about 0.9 ms each: their
eight push paths of N + 16 samples, both sides, about 70 %, never computed
before for an axis that is not searched; the patch scan about 20 %, the
correction onto the finish the rest); the searched axis' least count 0.6 ms
(its first intersection 0.4, its count 0.2; on 31 % of the moves that count
first breaks a limit and is planned again from refined patches, 0.7 ms
more); the rotational axis (constant dynamics) 0.1 ms; the correction onto
the true model 0.46 ms (four or five robot evaluations of every sample, 0.6
us each, and the least-norm solves, one compiled call; 0.74 ms before the
robot's mass matrix filled scratch arrays); Python and small compiled calls
1.3 ms (each axis' model validated per margin, k_and_c, the count bounds,
IK, the trajectories). About one move in six is planned a second time with
one axis' limits drawn in further (the others' plans kept). 4 ms is asked.
Since, interleaved in one process against those functions on seeds 11 and
3 (200 moves each; N, controls, plate and checks bit for bit), x0.88 on the
whole move (process time median 6.76 -> 5.96 ms and 7.81 -> 6.90 ms at load
2-3, ruckig 0.022 ms): a fixed count's search sized at N + 1 samples, not
N + 16 (unused on its eight paths; about 0.45 ms of compiled time), k_and_c
and the probe check of validation in plain comparisons, the ends' k_and_c
kept per tabled model, one IK call for both ends, the true-model checks and
a constant axis' count in one compiled call each. What stays of the Python,
about 0.8 ms of the plan at load 1-2 (time outside compiled calls, the
robot's wrappers included): the four axes' validation 0.3 ms (move range, 257
probes of I and tau_ext, both ends' recoverability: per margin too, since
a margin draws the torque limits in and tau_ext must keep within them), the
four count bounds 0.1 ms (a ruckig call each), the varying axes' Python
between their compiled calls 0.3 ms, IK 0.1 ms.
Ways down, with what each would save: cheaper push-path steps of a varying
axis (0.5 us a step; the paths are about 1.3 ms of a move); the searched
axis' refined retry avoided (0.7 ms on the 31 % of moves where it runs, none
on the median); one compiled call per move instead of the Python around it
(-0.8 ms); a correction whose Jacobian holds the joints' coupling, two robot
evaluations instead of five (-0.25 ms, only with analytic derivatives:
finite differences cost four evaluations, and each axis' own table slope
alone converged slower, seven rounds against five, since the coupling
through the other joints dominates). Under 0.4 ms, a tenth of today's
median, all of those would not do: the patch scans and corrections of four
axes at one count still cost about 1 ms, so a move must cost less than one
axis' patch search today, i.e. a closed form per axis instead of a discrete
search (ruckig's, 0.0025 ms, on constant worst-case limits: the 4.4 % it
gives away), or the four axes on both cores, which halves at best.
"""
from __future__ import annotations

import time
from dataclasses import asdict, dataclass

import numpy as np
import ruckig

import robot as rb
from planner.cartesian import PLATE_TOLERANCE, ROBOT_LIMITS, Pose, plan_cartesian
from planner.synchronised import samples_alone
from planner.model import Limits

DEFAULT_MOVES = 200
DEFAULT_SEED = 11
INSIDE = 0.9
MIN_MOVE_M = 0.01
PHI_RANGE_RAD = 1.0
WORST_CASE_POINTS = 33
H = 4e-4


@dataclass
class SyncResult:
    """One move: ours against ruckig's worst-case time-synchronised trajectory (samples of H)."""

    start: list
    finish: list
    samples: int
    samples_alone: list
    blocked: list
    ruckig_samples: int
    synchronized: bool
    plate_error_m: float
    feasible: bool
    path_deviation_mm: float
    plan_time_s: float
    ruckig_time_s: float


def random_moves(robot: rb.Robot, n: int, seed: int = DEFAULT_SEED):
    """n (Pose, Pose) pairs, reachable at both ends (module docstring); and how many draws were refused."""
    draws = drawn_moves(robot, seed)
    moves = [next(draws) for _ in range(n)]
    return [(a, b) for a, b, _ in moves], (moves[-1][2] if moves else 0)


def drawn_moves(robot: rb.Robot, seed: int = DEFAULT_SEED):
    """(start, finish, draws refused so far) of every reachable pair in turn (module docstring), without end:
    the first n are `random_moves`' n, so a benchmark that refuses some can draw on."""
    rng = np.random.default_rng(seed)
    w = robot.workspace
    refused = 0

    def draw():
        radius = INSIDE * w.radius_m * np.sqrt(rng.random())
        angle = rng.uniform(0.0, 2.0 * np.pi)
        middle, half = (w.y_top_m + w.y_bottom_m) / 2.0, INSIDE * (w.y_top_m - w.y_bottom_m) / 2.0
        xyz = (radius * np.cos(angle), middle + rng.uniform(-half, half), radius * np.sin(angle))
        return Pose(tuple(float(v) for v in xyz), float(rng.uniform(-PHI_RANGE_RAD, PHI_RANGE_RAD)))

    while True:
        a, b = draw(), draw()
        if (np.linalg.norm(np.subtract(a.xyz, b.xyz)) < MIN_MOVE_M or rb.check_reachable(robot, a.xyz) is not None
                or rb.check_reachable(robot, b.xyz) is not None):
            refused += 1
            continue
        yield a, b, refused


def worst_case_input(robot: rb.Robot, start: Pose, finish: Pose, limits: Limits) -> ruckig.InputParameter:
    """ruckig's four-DoF input with each axis' worst-case constant limits along the joint-space line."""
    q0, qf = rb.ik(robot, start.xyz, phi=start.phi), rb.ik(robot, finish.xyz, phi=finish.phi)
    line = q0 + np.outer(np.linspace(0.0, 1.0, WORST_CASE_POINTS), qf - q0)
    k = np.asarray(robot.gear_array, float) / rb.axis_inertia(robot, line)
    c = rb.axis_tau_ext(robot, line)
    k_min, c_min, c_max = k.min(axis=0), c.min(axis=0), c.max(axis=0)
    inp = ruckig.InputParameter(4)
    inp.current_position, inp.target_position = list(q0), list(qf)
    inp.current_velocity = inp.current_acceleration = inp.target_velocity = inp.target_acceleration = [0.0] * 4
    inp.max_velocity, inp.min_velocity = [limits.w_max] * 4, [limits.w_min] * 4
    inp.max_acceleration = list(k_min * (limits.tau_max + c_min))
    inp.min_acceleration = list(k_min * (limits.tau_min + c_max))
    inp.max_jerk = list(k_min * min(limits.u_max, -limits.u_min))
    inp.synchronization = ruckig.Synchronization.Time
    inp.duration_discretization = ruckig.DurationDiscretization.Discrete
    return inp


def ruckig_samples(inp: ruckig.InputParameter, h: float = H) -> tuple[int, float]:
    """(samples, calculate time s) of ruckig's synchronised Discrete trajectory."""
    trajectory = ruckig.Trajectory(4)
    planner = ruckig.Ruckig(4, h)
    began = time.perf_counter()
    result = planner.calculate(inp, trajectory)
    elapsed = time.perf_counter() - began
    if result != ruckig.Result.Working:
        raise RuntimeError(f"ruckig could not plan: {result}")
    return int(round(trajectory.duration / h)), elapsed


def compare(robot: rb.Robot, start: Pose, finish: Pose, limits: Limits) -> SyncResult:
    """One move planned by both (module docstring)."""
    ours = plan_cartesian(robot, start, finish, [limits] * 4, H, "time")      # timed inside: plan_time_s
    samples, ruckig_time = ruckig_samples(worst_case_input(robot, start, finish, limits))
    return SyncResult(list(start.xyz) + [start.phi], list(finish.xyz) + [finish.phi], ours.move.samples,
                      samples_alone(ours.move), ours.move.blocked, samples, ours.synchronized,
                      ours.plate_error_m, ours.feasible, ours.path_deviation_mm, ours.plan_time_s, ruckig_time)


def run_sync_benchmark(n_moves: int = DEFAULT_MOVES, seed: int = DEFAULT_SEED, robot_file=None,
                       limits: Limits | None = None, progress=None) -> dict:
    """Every move compared; the summary of module docstring and the per-move results."""
    robot = rb.load_robot(robot_file)
    limits = limits or Limits.symmetric(ROBOT_LIMITS["u_max"], ROBOT_LIMITS["tau_max"], ROBOT_LIMITS["w_max"])
    draws = drawn_moves(robot, seed)
    start, finish, refused = next(draws)
    try:
        compare(robot, start, finish, limits)        # warm-up: the compiled planner loaded
    except rb.UnreachablePoint:
        pass
    results, path_refused = [], 0
    while len(results) < n_moves:      # a move whose plate path leaves the workspace is replaced by the next
        start, finish, refused = next(draws)
        try:
            results.append(compare(robot, start, finish, limits))
        except rb.UnreachablePoint:
            path_refused += 1      # the plate's path leaves the workspace
            continue
        if progress and len(results) % 50 == 0:
            progress(f"{len(results)} of {n_moves} moves")
    return summary(results, refused, path_refused, limits)


def summary(results: list[SyncResult], refused: int, path_refused: int, limits: Limits) -> dict:
    ours = np.array([r.samples for r in results])
    theirs = np.array([r.ruckig_samples for r in results])
    unblocked = [r for r in results if not r.blocked]
    return {
        "moves": len(results), "draws_refused": refused, "paths_leaving_workspace": path_refused,
        "limits": asdict(limits),
        "synchronized_all": all(r.synchronized for r in results),
        "on_target_all": all(r.plate_error_m <= PLATE_TOLERANCE for r in results),
        "largest_plate_error_m": max(r.plate_error_m for r in results),
        "feasible_all": all(r.feasible for r in results),
        "no_longer_than_ruckig_share": float(np.mean(ours <= theirs)),
        "most_samples_longer": int(np.max(ours - theirs)),
        "mean_saving_share": float(np.mean((theirs - ours) / theirs)),
        "mean_samples": float(ours.mean()), "mean_ruckig_samples": float(theirs.mean()),
        "count_is_largest_alone_all": all(r.samples == max(r.samples_alone) for r in unblocked),
        "moves_with_blocked_counts": len(results) - len(unblocked),
        "median_plan_time_s": float(np.median([r.plan_time_s for r in results])),
        "p99_plan_time_s": float(np.percentile([r.plan_time_s for r in results], 99)),
        "median_ruckig_time_s": float(np.median([r.ruckig_time_s for r in results])),
        "results": [asdict(r) for r in results],
    }


def format_report(report: dict) -> str:
    """The table of `axisrig bench sync`."""
    def ms(seconds):
        return f"{seconds * 1e3:.3f} ms"

    rows = [
        ("moves (rest to rest, four axes, varying dynamics)", f"{report['moves']}"),
        ("duration, mean samples: ours / ruckig worst-case", f"{report['mean_samples']:.1f} / {report['mean_ruckig_samples']:.1f}"),
        ("ours no longer than ruckig", f"{100 * report['no_longer_than_ruckig_share']:.1f} %"),
        ("ours longer by at most", f"{report['most_samples_longer']} samples"),
        ("mean saving", f"{100 * report['mean_saving_share']:.1f} %"),
        ("every axis ends at the same sample", str(report["synchronized_all"])),
        ("plate within 1e-6 m of target", f"{report['on_target_all']} (largest {report['largest_plate_error_m']:.2e} m)"),
        ("feasible under the true model", str(report["feasible_all"])),
        ("N = largest samples_alone (no count blocked)", str(report["count_is_largest_alone_all"])),
        ("planning time (samples_alone not timed), median: ours / ruckig", f"{ms(report['median_plan_time_s'])} / {ms(report['median_ruckig_time_s'])}"),
        ("planning time, p99: ours", ms(report["p99_plan_time_s"])),
    ]
    width = max(len(name) for name, _ in rows)
    return "\n".join(f"{name:<{width}}  {value}" for name, value in rows)
