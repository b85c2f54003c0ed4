"""The planner benchmark behind `axisrig bench plan`: lock to first against ruckig and the discrete optimum.

One run measures, on the thesis cases, on seeded random cases and on seeded
cases that start and finish in motion, the kind a replan meets
(`planner.references.random_cases`, `random_cases` and `moving_cases`):

- planning time per case: the median (and the best, shown for the thesis
  cases) of `repeats` calls timed with time.perf_counter, after a warm-up
  that loads the numba-compiled planner (and ruckig); for ruckig only
  `ruckig.Ruckig(1, h).calculate(inp, traj)` with
  `DurationDiscretization.Discrete`, its input built beforehand;
- durations in samples of h (ruckig: its Discrete duration / h);
- the discrete optimum's sample count (`discrete_optimum`, the LP reference;
  a few hundred ms per case, so it can be left out; only for cases lock to first
  plans in at most LP_MAX_SAMPLES, since the LP's time grows fast with N);
- lock to first's largest relative limit violation (`check_limits`, omega
  exactly between samples too).

Per group (thesis, random, moving) and planner it reports the median, p99
and slowest of those per-case times, and for lock to first PASS/FAIL against
the speed targets (median, p99 and slowest; issue 13, Must show 1).
The scaling rows plan the same thesis-style rest-to-rest move and one about
10x longer and give time / samples, to show the cost grows at most linearly.
"""
from __future__ import annotations

import os
import time
from dataclasses import asdict, dataclass

import numpy as np
import ruckig

from planner import AxisModel, Limits, State, plan
from planner.references.discrete_optimum import check_limits, discrete_optimum
from planner.references.random_cases import DEFAULT_SEED, Case, moving_cases, random_cases, thesis_cases
from planner.references.reference_inputs import as_state
from planner.references.ruckig_reference import ruckig_input

TARGET_MEDIAN_S = 1e-4  # lock to first, every group: median <= 0.1 ms
TARGET_P99_S = 4e-4  # p99 <= 0.4 ms (one control cycle)
TARGET_SLOWEST_S = 1e-3  # and the slowest case <= 1 ms
LP_MAX_SAMPLES = 600  # the LP reference is run on cases lock to first plans in at most this many samples
DEFAULT_CASES = 1000
DEFAULT_REPEATS = 5
# Rest-to-rest moves from 0 (rad) whose sample counts differ about 10x: thesis limits
# (u 100 Nm/s, tau 0.5 Nm, w 2 rad/s: 106 vs ~1040 samples) and the large ones (2000, 10, 30: 119 vs ~1120).
SCALING_MOVES = (((100.0, 0.5, 2.0), (0.05, 0.8)), ((2000.0, 10.0, 30.0), (1.0, 13.0)))
PLANNERS = ("lock-to-first", "ruckig")
SLOWEST_SHOWN = 3  # cases named under the table, for whoever optimises the planner


@dataclass
class CaseResult:
    """One case measured: samples (N) and time (s, median and best of the repeats) of each planner.

    optimum_samples: the LP's count (None when skipped or not found);
    violation: lock to first's largest relative limit violation;
    error: why a planner or the LP failed on this case (its numbers are then None).
    """

    id: str
    group: str
    samples: int | None = None
    plan_time_s: float | None = None
    plan_best_s: float | None = None
    violation: float | None = None
    ruckig_samples: int | None = None
    ruckig_time_s: float | None = None
    ruckig_best_s: float | None = None
    optimum_samples: int | None = None
    error: str | None = None

    def add_error(self, message: str) -> None:
        self.error = message if self.error is None else f"{self.error}; {message}"


def timed(call, repeats: int):
    """call() repeated; its last result, the median and the best wall time of one call (s)."""
    times = []
    for _ in range(repeats):
        began = time.perf_counter()
        result = call()
        times.append(time.perf_counter() - began)
    return result, float(np.median(times)), min(times)


def planner_inputs(case: Case) -> tuple[State, State, Limits, AxisModel]:
    return (State(*case.start), State(*case.finish), Limits(**case.limits),
            AxisModel(inertia=case.inertia, gear=case.gear, tau_ext=case.tau_ext, h=case.h))


def time_lock_to_first(case: Case, result: CaseResult, repeats: int) -> None:
    inputs = planner_inputs(case)
    try:
        trajectory, result.plan_time_s, result.plan_best_s = timed(lambda: plan(*inputs), repeats)
    except Exception as error:  # a failing case is counted, not the end of the run
        result.add_error(f"lock-to-first: {type(error).__name__}: {error}")
        return
    result.samples = trajectory.samples
    result.violation = check_limits(trajectory, trajectory.u, case.limits, case.k, case.tau_ext, case.h)


def time_ruckig(case: Case, result: CaseResult, repeats: int) -> None:
    inp = ruckig_input(as_state(case.start), as_state(case.finish), case.limit_values, case.k, case.tau_ext,
                       discrete=True)
    trajectory = ruckig.Trajectory(1)
    outcome, time_s, best_s = timed(lambda: ruckig.Ruckig(1, case.h).calculate(inp, trajectory), repeats)
    if outcome != ruckig.Result.Working:
        result.add_error(f"ruckig: {outcome}")
        return
    result.ruckig_samples = int(round(trajectory.duration / case.h))
    result.ruckig_time_s, result.ruckig_best_s = time_s, best_s


def warm_up() -> None:
    """Load the compiled planner and ruckig before anything is timed."""
    for case in thesis_cases():
        plan(*planner_inputs(case))
        time_ruckig(case, CaseResult(case.id, "warm-up"), 1)


def find_optimum(case: Case, result: CaseResult) -> None:
    """The LP's sample count into result; a case the LP cannot settle is counted, not the end of the run."""
    try:
        optimum = discrete_optimum(case.start, case.finish, case.limits, case.k, case.tau_ext, case.h)
    except Exception as error:
        result.add_error(f"LP: {type(error).__name__}: {error}")
        return
    if optimum is None:
        result.add_error("LP: no feasible sample count found")
        return
    result.optimum_samples = optimum.samples


def _percentiles_s(times: list[float]) -> tuple[float | None, float | None]:
    if not times:
        return None, None
    return float(np.median(times)), float(np.percentile(times, 99))


def summary_row(group: str, planner: str, results: list[CaseResult]) -> dict:
    """Median and p99 time (s), samples, comparison with the LP, violation and target for one group and planner."""
    ours = planner == "lock-to-first"
    samples_of = (lambda r: r.samples) if ours else (lambda r: r.ruckig_samples)
    time_of = (lambda r: r.plan_time_s) if ours else (lambda r: r.ruckig_time_s)
    done = [r for r in results if samples_of(r) is not None]
    samples = [samples_of(r) for r in done]
    times = [time_of(r) for r in done]
    median, p99 = _percentiles_s(times)
    compared = [r for r in done if r.optimum_samples is not None]
    row = {
        "group": group, "planner": planner, "cases": len(results), "failed": len(results) - len(done),
        "median_time_s": median, "p99_time_s": p99, "slowest_time_s": max(times, default=None),
        "samples_median": float(np.median(samples)) if samples else None,
        "samples_max": max(samples, default=None), "samples_total": int(sum(samples)),
        "compared_with_lp": len(compared),
        "longer_than_lp": sum(samples_of(r) > r.optimum_samples for r in compared) if compared else None,
        "shorter_than_lp": sum(samples_of(r) < r.optimum_samples for r in compared) if compared else None,
        "max_violation": max((r.violation for r in done), default=None) if ours else None,
        "target": None,
    }
    if ours and median is not None:
        met = median <= TARGET_MEDIAN_S and p99 <= TARGET_P99_S and row["slowest_time_s"] <= TARGET_SLOWEST_S
        row["target"] = "PASS" if met else "FAIL"
    return row


def scaling_rows(repeats: int) -> list[dict]:
    """Planning time against samples for each pair of SCALING_MOVES (the longer one ~10x the samples).

    The best of the repeats: a ratio of two times should show the planner's
    cost, not when another process took the core.
    """
    rows = []
    for (u, tau, w), moves in SCALING_MOVES:
        first = None
        for move in moves:
            limits = Limits.symmetric(u, tau, w)
            trajectory, _, best_s = timed(lambda: plan(State(0.0), State(move), limits, AxisModel()), repeats)
            row = {"limits": {"u_max": u, "tau_max": tau, "w_max": w}, "move_rad": move,
                   "samples": trajectory.samples, "best_time_s": best_s, "time_per_sample_s": best_s / trajectory.samples,
                   "samples_ratio": None, "time_ratio": None}
            if first is None:
                first = row
            else:
                row["samples_ratio"] = row["samples"] / first["samples"]
                row["time_ratio"] = row["best_time_s"] / first["best_time_s"]
            rows.append(row)
    return rows


# Varying-dynamics group: the example axis' two moves and this many seeded random varying models.
VARYING_RANDOM_CASES = 30
VARYING_TARGET_MEDIAN_S = 1e-3   # issue 13 item 2: median <= 1 ms
# A varying plan re-run through the continuous dynamics may pass a limit it touches by this much
# (relative): the planner's Runge-Kutta step is within ~1e-7 of them (tests/test_planner_varying.py).
CONTINUOUS_TOLERANCE = 1e-5
CONTINUOUS_END = np.array([1e-6, 1e-4, 1e-4])   # rad, rad/s, Nm: issue 13 must-show 2
EXAMPLE_AXIS = os.path.join(os.path.dirname(__file__), "..", "..", "examples", "gravity_axis.yaml")


def varying_cases(n_cases: int, seed: int) -> list[tuple[str, State, State, Limits, AxisModel]]:
    """(id, start, finish, limits, model): examples/gravity_axis.yaml's 0 -> 1 and 1 -> 0 rad, then random
    axes (random_cases' ranges) whose inertia changes up to 3x either way along the move (a table) under a
    gravity load of up to half the torque limit; rest to rest under gravity."""
    from planner.model_file import gravity_torque, load_model, table_function

    model, _ = load_model(EXAMPLE_AXIS)
    example = Limits.symmetric(2000.0, 10.0, 30.0)
    cases = [(f"example {a:g}->{b:g}", rest(model, a), rest(model, b), example, model) for a, b in ((0.0, 1.0), (1.0, 0.0))]
    rng = np.random.default_rng(seed)
    for number, case in enumerate(random_cases(n_cases, seed)):
        limits = Limits(**case.limits)
        begin = float(rng.uniform(-1.0, 1.0))
        end = begin + float(np.clip(case.finish[0] - case.start[0], -0.5, 0.5))
        inertia = table_function("inertia", sorted((begin, end)) if begin != end else (begin, begin + 1.0),
                                 [case.inertia, case.inertia * 3.0 ** rng.uniform(-1.0, 1.0)])
        weight = rng.uniform(0.0, 0.5) * min(limits.tau_max, -limits.tau_min) * case.gear
        axis = AxisModel(inertia=inertia, gear=case.gear, tau_ext=gravity_torque(weight / 9.81, 1.0, case.gear), h=case.h)
        cases.append((f"varying-{number}", rest(axis, begin), rest(axis, end), limits, axis))
    return cases


def rest(model: AxisModel, theta: float) -> State:
    """At rest at theta: the torque that holds tau_ext."""
    return State(theta, 0.0, -model.k_and_c(theta)[1])


def varying_summary(n_cases: int, seed: int, repeats: int) -> dict:
    """Planning time of the varying group and its feasibility under the continuous dynamics.

    Feasible: the planned controls re-run through the model's own functions
    (`deadbeat.resimulated_check`, scipy per sample) keep every limit within
    CONTINUOUS_TOLERANCE and end within CONTINUOUS_END of the finish.
    """
    from planner.deadbeat import resimulate, resimulated_check

    times, samples, infeasible, failures = [], [], [], []
    for case_id, start, finish, limits, model in varying_cases(n_cases, seed):
        try:
            trajectory, time_s, _ = timed(lambda: plan(start, finish, limits, model), repeats)
        except Exception as error:  # counted, not the end of the run
            failures.append(f"{case_id}: {type(error).__name__}: {error}")
            continue
        times.append(time_s)
        samples.append(trajectory.samples)
        _, check = resimulated_check(trajectory, model, limits)
        end = resimulate(trajectory, model)[-1] - finish.as_array()
        if not check.feasible(CONTINUOUS_TOLERANCE) or np.any(np.abs(end) > CONTINUOUS_END):
            infeasible.append(case_id)
    median, p99 = _percentiles_s(times)
    return {"cases": n_cases + 2, "failed": len(failures), "median_time_s": median, "p99_time_s": p99,
            "slowest_time_s": max(times, default=None), "samples_median": float(np.median(samples)) if samples else None,
            "infeasible_continuous": infeasible, "failures": failures,
            "target": None if median is None else
            ("PASS" if median <= VARYING_TARGET_MEDIAN_S and not infeasible and not failures else "FAIL")}


def run_benchmark(n_cases: int = DEFAULT_CASES, seed: int = DEFAULT_SEED, repeats: int = DEFAULT_REPEATS,
                  with_lp: bool = True, progress=lambda message: None) -> dict:
    """The whole benchmark as one dict (see `format_report`); progress(message) reports long phases."""
    cases = [("thesis", case) for case in thesis_cases()]
    cases += [("random", case) for case in random_cases(n_cases, seed)]
    cases += [("moving", case) for case in moving_cases(n_cases, seed)]
    warm_up()
    progress(f"timing {len(cases)} cases, {repeats} repeats each")
    results = []
    for group, case in cases:
        result = CaseResult(case.id, group)
        time_lock_to_first(case, result, repeats)
        time_ruckig(case, result, repeats)
        results.append(result)
    load = os.getloadavg()[0]  # 1-minute load average right after the timing (this run counts 1)
    if with_lp:
        # After the timing, so the LP's memory traffic does not disturb it.
        began = time.perf_counter()
        for number, ((_, case), result) in enumerate(zip(cases, results), start=1):
            if result.samples is not None and result.samples <= LP_MAX_SAMPLES:
                find_optimum(case, result)
            if number % 50 == 0 or number == len(cases):
                progress(f"discrete optimum (LP): {number}/{len(cases)} cases, {time.perf_counter() - began:.0f} s")
    progress("scaling")
    groups = {name: [r for r in results if r.group == name] for name in ("thesis", "random", "moving")}
    return {
        "settings": {"thesis_cases": len(groups["thesis"]), "random_cases": n_cases, "moving_cases": n_cases,
                     "seed": seed, "repeats": repeats, "lp": with_lp,
                     "cores": os.cpu_count(), "load_average_1min": load},
        "targets": {"median_time_s": TARGET_MEDIAN_S, "p99_time_s": TARGET_P99_S,
                    "slowest_time_s": TARGET_SLOWEST_S, "lp_max_samples": LP_MAX_SAMPLES},
        "thesis_cases": [asdict(r) for r in groups["thesis"]],
        "summary": [summary_row(group, planner, members) for group, members in groups.items() for planner in PLANNERS],
        "scaling": scaling_rows(repeats),
        "varying": varying_summary(min(n_cases, VARYING_RANDOM_CASES), seed, repeats),
        "failures": [asdict(r) for r in results if r.error],
        "slowest": [asdict(r) for r in sorted((r for r in results if r.plan_time_s is not None),
                                              key=lambda r: r.plan_time_s, reverse=True)[:SLOWEST_SHOWN]],
    }


def _ms(seconds) -> str:
    return "-" if seconds is None else f"{seconds * 1e3:.4f}"


def _text(value) -> str:
    if value is None:
        return "-"
    if isinstance(value, float):
        return f"{value:.3g}"
    return str(value)


def columns(header: list[str], rows: list[list[str]]) -> str:
    """Plain left-aligned text columns, two spaces apart."""
    widths = [max(len(line[i]) for line in [header] + rows) for i in range(len(header))]
    return "\n".join("  ".join(cell.ljust(width) for cell, width in zip(line, widths)).rstrip()
                     for line in [header] + rows)


def format_report(report: dict) -> str:
    """The benchmark dict as the plain-text tables `axisrig bench plan` prints."""
    s, t = report["settings"], report["targets"]
    lp = "with the discrete optimum (LP)" if s["lp"] else "without the LP (--no-lp)"
    parts = [
        f"axisrig bench plan: {s['thesis_cases']} thesis cases + {s['random_cases']} random cases + "
        f"{s['moving_cases']} moving-state cases (seed {s['seed']}), median of {s['repeats']} timed calls per case, "
        f"{lp} (on cases of at most {t['lp_max_samples']} samples)",
        f"machine: {s['cores']} cores, 1-min load average {s['load_average_1min']:.2f} after the timing (this run counts 1; more inflates the times)",
        f"target (lock to first, every group): median <= {_ms(t['median_time_s'])} ms, "
        f"p99 <= {_ms(t['p99_time_s'])} ms, slowest <= {_ms(t['slowest_time_s'])} ms",
        "",
        columns(["thesis case", "samples", "ruckig", "LP", "lock-to-first ms", "best", "ruckig ms", "best",
                 "violation"],
                [[r["id"], _text(r["samples"]), _text(r["ruckig_samples"]), _text(r["optimum_samples"]),
                  _ms(r["plan_time_s"]), _ms(r["plan_best_s"]), _ms(r["ruckig_time_s"]), _ms(r["ruckig_best_s"]),
                  _text(r["violation"])]
                 for r in report["thesis_cases"]]),
        "",
        columns(["group", "planner", "cases", "failed", "median ms", "p99 ms", "slowest ms", "samples median", "max",
                 "total", "vs LP", "longer", "shorter", "max violation", "target"],
                [[r["group"], r["planner"], str(r["cases"]), str(r["failed"]), _ms(r["median_time_s"]),
                  _ms(r["p99_time_s"]), _ms(r["slowest_time_s"]), _text(r["samples_median"]), _text(r["samples_max"]), str(r["samples_total"]),
                  str(r["compared_with_lp"]), _text(r["longer_than_lp"]), _text(r["shorter_than_lp"]),
                  _text(r["max_violation"]), _text(r["target"])] for r in report["summary"]]),
        "",
        "scaling (lock to first, rest to rest from 0, best of the repeats; x = against the shorter move; "
        "time x / samples x <= 1 is linear or better)",
        columns(["u_max", "tau_max", "w_max", "move rad", "samples", "ms", "us/sample", "samples x", "time x",
                 "time x / samples x"],
                [[f"{r['limits']['u_max']:g}", f"{r['limits']['tau_max']:g}", f"{r['limits']['w_max']:g}",
                  f"{r['move_rad']:g}", str(r["samples"]), _ms(r["best_time_s"]), f"{r['time_per_sample_s'] * 1e6:.2f}",
                  _text(r["samples_ratio"]), _text(r["time_ratio"]),
                  "-" if r["time_ratio"] is None else f"{r['time_ratio'] / r['samples_ratio']:.2f}"]
                 for r in report["scaling"]]),
    ]
    v = report["varying"]
    parts += ["", f"varying dynamics (examples/gravity_axis.yaml's two moves + {v['cases'] - 2} seeded random varying "
                  f"models), lock to first: median {_ms(v['median_time_s'])} ms, p99 {_ms(v['p99_time_s'])} ms, "
                  f"slowest {_ms(v['slowest_time_s'])} ms, samples median {_text(v['samples_median'])}, "
                  f"failed {v['failed']}, infeasible under the continuous dynamics {len(v['infeasible_continuous'])}, "
                  f"target median <= {_ms(VARYING_TARGET_MEDIAN_S)} ms and all feasible: {_text(v['target'])}"]
    parts.append("slowest lock to first: " + ", ".join(
        f"{r['id']} {_ms(r['plan_time_s'])} ms ({r['samples']} samples)" for r in report["slowest"]))
    for failure in report["failures"][:5]:
        parts.append(f"failed: {failure['id']}: {failure['error']}")
    if len(report["failures"]) > 5:
        parts.append(f"... and {len(report['failures']) - 5} more failed cases (see --json)")
    return "\n".join(parts)
