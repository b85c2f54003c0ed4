"""The thesis' comparison of its four approaches (4.6-4.10), regenerated from the project's planner.

`FIGURES` lists every case of Figs. 4.9-4.33 with its own limits and
parameters and the thesis' reported settling time and percentage over the
time-optimal (Reflexxes) solution. `reproduce(folder)` runs each one, writes a
four-panel PNG per figure (the time-optimal lock-to-first trajectory overlaid)
and `report.md` with the table and the notes on every row whose percentage
differs from the thesis' by more than a factor of two.

Thesis settling times are "the controller is inactive after t" minus the step
time 0.01 s. Percentages not printed in the thesis are derived from its
times against its time-optimal 4.8 / 32.8 / 42.4 ms and marked "(from times)".
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field

from planner.approaches import run_approach
from planner.approaches.closed_loop import ApproachResult
from planner.model import AxisModel, Limits, State
from planner.plan import plan
from planner.plots import four_panels
from planner.trajectory import write_whole

H = 4e-4
THESIS_AXIS = AxisModel(inertia=0.1, gear=33.0, tau_ext=0.0, h=H)
SMALL = Limits.symmetric(u_max=100.0, tau_max=0.5, w_max=2.0)
SMALL_STIFF = Limits.symmetric(u_max=100.0, tau_max=1.0, w_max=2.0)   # Figs. 4.12-4.14: tau_max 1 Nm
LARGE = Limits.symmetric(u_max=2000.0, tau_max=10.0, w_max=30.0)
# The project's figure and the thesis' count as agreeing within this factor.
AGREEMENT_FACTOR = 2.0


@dataclass(frozen=True)
class Figure:
    """One thesis figure: its case, approach, parameters and reported result.

    thesis_ms: reported settling time (None: not reported); thesis_percent:
    reported % over the time-optimal (None: none to compare); derived: the
    percentage comes from the thesis' times, not its text.
    """

    figure: str
    step_rad: float
    limits: Limits
    approach: str
    parameters: dict = field(default_factory=dict)
    thesis_ms: float | None = None
    thesis_percent: float | None = None
    derived: bool = False
    thesis_text: str = ""

    @property
    def limits_text(self) -> str:
        lim = self.limits
        return f"u {lim.u_max:g}, tau {lim.tau_max:g}, w {lim.w_max:g}"

    @property
    def parameters_text(self) -> str:
        if "t_sample_ahead_s" in self.parameters:
            return f"t_sample_ahead = {self.parameters['t_sample_ahead_s'] / H:g}h"
        if "time_constants_s" in self.parameters:
            return "lambda = [" + ", ".join(f"{c / H:.3g}h" for c in self.parameters["time_constants_s"]) + "]"
        if self.approach.startswith("control-signal"):
            return "21 test values"
        return ""


def _ahead(samples: float) -> dict:
    return {"t_sample_ahead_s": samples * H}


def _poles(*samples: float) -> dict:
    return {"time_constants_s": [s * H for s in samples]}


FIGURES = [
    Figure("4.9/4.27", 0.0001, SMALL, "lock-to-first", thesis_ms=4.8, thesis_percent=0.0),
    Figure("4.10/4.29", 0.03, SMALL, "lock-to-first", thesis_ms=32.8, thesis_percent=0.0),
    Figure("4.11/4.31", 0.05, SMALL, "lock-to-first", thesis_ms=42.4, thesis_percent=0.0),
    Figure("4.33", 1.0, LARGE, "lock-to-first", thesis_text="feasible (no time printed; ruckig 47.42 ms)"),
    Figure("4.12", 0.0001, SMALL_STIFF, "temporal-interpolation", _ahead(0.0), 30.8, 541.7, True),
    Figure("4.13", 0.0001, SMALL_STIFF, "temporal-interpolation", _ahead(2.0), 11.2, 133.3, True),
    Figure("4.14", 0.0001, SMALL_STIFF, "temporal-interpolation", _ahead(1.9), 5.2, 8.3),
    Figure("4.15", 0.03, SMALL, "temporal-interpolation", _ahead(1.9), 38.8, 18.3),
    Figure("4.16", 0.05, SMALL, "temporal-interpolation", _ahead(1.9), 64.4, 51.9, thesis_text="> +50 %"),
    Figure("4.17", 0.0001, SMALL, "state-feedback", _poles(3.0, 1.5, 1.0), 10.0, 108.0),
    Figure("4.18", 0.0001, SMALL, "state-feedback", _poles(10.0, 5.0, 10.0 / 3.0), 6.8, 42.0),
    Figure("4.19", 0.00002, SMALL, "state-feedback", _poles(3.0, 1.5, 1.0), 5.6),
    Figure("4.20", 0.00002, SMALL, "state-feedback", _poles(10.0, 5.0, 10.0 / 3.0), 6.0),
    Figure("4.21", 0.0001, SMALL, "control-signal-1", thesis_ms=7.6, thesis_percent=58.0),
    Figure("4.22", 0.03, SMALL, "control-signal-1", thesis_ms=36.8, thesis_percent=12.0),
    Figure("4.23", 0.05, SMALL, "control-signal-1", thesis_ms=52.8, thesis_percent=24.0),
    Figure("4.24", 0.0001, SMALL, "control-signal-2", thesis_ms=5.6, thesis_percent=17.0),
    Figure("4.25", 0.03, SMALL, "control-signal-2", thesis_ms=35.6, thesis_percent=8.5),
    Figure("4.26", 0.05, SMALL, "control-signal-2", thesis_ms=45.6, thesis_percent=7.5),
]

# What we found where the project's figure and the thesis' disagree, per approach (report.md).
# Measured on the figures' cases with this code; the numbers are in the report's table.
WHY = {
    "temporal-interpolation": (
        "With t_sample_ahead = 0 the loop jumps between the u limits for the first ~12 ms (as in the "
        "thesis' Fig. 4.12) and then creeps: the deadbeat's reference is the intersection re-derived from "
        "the current state, just ahead of it, so each sample removes only part of the remaining gap; at "
        "the bound (170 samples) 2.3e-4 of the step is left, and the 1e-9 rad tolerance is met after "
        "246 samples (98.4 ms; thesis 30.8 ms). With 1.9h and 2h the reference sampled ahead along the "
        "interpolated braking path overshoots (1.3 % and 20 % of the 0.0001 rad step) and the end rings "
        "until the reference settles. The thesis says itself (4.7) that a fixed t_sample_ahead only "
        "compensates in some cases and that the error accumulates, so the figures depend on "
        "approximations it does not print: with its one-sided torque synchronisation (column beside) "
        "4.14 and 4.15 come closer (+66.7 %, +93.9 %) but are still more than twice its figures; its "
        "forward model also let the velocity pass its limit by a few percent, ours never does."),
    "state-feedback": (
        "The state the feedback compares against is the braking path's state with the current velocity "
        "and torque (3.3, 3.5), so x_back - x has a position component only: the feedback is a position "
        "gain L1 (4.1e6 Nm/s/rad for [3h, 1.5h, h], 2.1e5 for [10h, 5h, 10h/3]) on top of the braking "
        "path's own u. We use u = u_back + L (x_back - x), the sign that gives the error dynamics A - B L "
        "the placed poles (Eq. 3.9 as printed has the other). With the slow poles the first request from "
        "rest is L1 x 1e-4 rad = 21 Nm/s, and the loop settles into a creep in which the braking path's "
        "braking u_back balances the position term: 47 % of the 0.0001 rad step is left at the bound of "
        "170 samples (1.1 % after 1000); 0.00002 rad is reached after 660 samples. With the fast poles "
        "it saturates at u_max, overshoots by 12 % of the step (as the thesis' Fig. 4.17 does) and the "
        "deadbeat check finishes after 17 samples, sooner than the thesis' 25. The thesis' 17 samples "
        "with the slow poles need a push near u_max from rest, which this error cannot produce; the "
        "thesis does not print how its x_back, u_back and t_sync differ; reading x_back as the "
        "unsynchronised backward state instead (velocity and torque errors included) was worse while "
        "building this (163 samples with the fast poles, the slow ones not reached)."),
    "control-signal-1": (
        "Ours settles on all three cases, as the thesis' did, sooner on 0.0001 and 0.05 rad and later on "
        "0.03 rad; how long the end rings depends on the matching's approximations. The end phase is "
        "where the thesis' rules for 'no crossing' misfire: decelerating at the torque limit, every v "
        "below it is clipped alike (parallel pairs) and every test state lies past the braking angle, so "
        "the rules keep the leftmost v (no torque rise) even where the gaps shrink with v: the torque "
        "rises a sample or more late and the axis turns back at the finish. With the thesis' one-sided "
        "synchronisation type 1 does not settle on 0.0001 and 0.03 rad and needs 950 samples on 0.05 rad "
        "(column beside). (While building this, replacing the 'no crossing' rules by 'the v whose test "
        "state lies nearest the braking path' gave 17 / 116 / 132 samples for type 1 and 13 / 96 / 120 "
        "for type 2; that is not the thesis' rule, so it is not what runs.)"),
    "control-signal-2": (
        "The test (v, then 0) holds the torque for a sample the braking path would ramp, so on the torque "
        "ramps the chosen v is gentler than the optimum's -100 Nm/s (plot of 4.25): the axis falls "
        "behind the braking path, meets the -0.5 Nm limit late and the end-phase misfire described for "
        "type 1 adds the rest (+51.2 % on 0.03 rad against +8.5 %). On 0.0001 rad ours is better than the "
        "thesis' (+8.3 % against +17 %; the factor-of-two rule flags it from below). With the thesis' "
        "one-sided synchronisation (column beside) the figures are the nearest to the thesis'."),
}
INTRODUCTION = (
    "The three closed-loop approaches re-derive the intersection at every sample from the state the "
    "previous sample produced, so their approximations feed back (thesis 4.9 and 5: 'closed-loop "
    "dynamics which can become very complicated to analyse'). Their settling times therefore depend "
    "on details the thesis does not print (its Maple syncTau, its exact velocity-limit handling); the "
    "column 'one-sided sync' reruns each with the thesis' synchronisation (u_sync of Eq. 2.73 only, "
    "`planner.approaches.limited_steps`) to show how much one such detail moves them. Lock to first has no "
    "feedback and equals the time-optimal reference exactly, as in the thesis.")


@dataclass(frozen=True)
class Row:
    """One figure's run; one_sided: the same closed-loop approach with the thesis' one-sided sync."""

    figure: Figure
    reference_samples: int
    result: ApproachResult
    one_sided: ApproachResult | None = None

    @property
    def settled_ms(self) -> float | None:
        return None if self.result.settled_s is None else self.result.settled_s * 1e3

    def percent_of(self, result: ApproachResult) -> float | None:
        """% of result's settling time over the time-optimal (None when not reached)."""
        if result.settled_samples is None:
            return None
        return 100.0 * (result.settled_samples - self.reference_samples) / self.reference_samples

    @property
    def percent(self) -> float | None:
        return self.percent_of(self.result)

    @property
    def feasible(self) -> bool:
        return self.result.trajectory.check(self.figure.limits).feasible()

    @property
    def disagrees(self) -> bool:
        """Not reached where the thesis settled, or the excess over the optimum off by more than AGREEMENT_FACTOR.

        Without a thesis percentage the settling times are compared; lock to
        first (thesis: 0 %) must be exactly optimal.
        """
        f = self.figure
        if not self.result.reached:
            return True
        if f.thesis_ms is None:
            return False
        if f.thesis_percent == 0.0:
            return self.percent != 0.0
        if f.thesis_percent is None:
            ratio = self.settled_ms / f.thesis_ms
        else:
            ratio = self.percent / f.thesis_percent
        return not (1.0 / AGREEMENT_FACTOR <= ratio <= AGREEMENT_FACTOR)


def run_figure(figure: Figure) -> Row:
    start, finish = State(0.0), State(figure.step_rad)
    reference = plan(start, finish, figure.limits, THESIS_AXIS)
    result = run_approach(figure.approach, start, finish, figure.limits, THESIS_AXIS, **figure.parameters)
    one_sided = None
    if figure.approach != "lock-to-first":
        one_sided = run_approach(figure.approach, start, finish, figure.limits, THESIS_AXIS, one_sided_sync=True,
                                 **figure.parameters)
    return Row(figure, reference.samples, result, one_sided)


def plot_name(figure: Figure) -> str:
    return f"fig-{figure.figure.replace('/', '-')}-{figure.approach}-{figure.step_rad:g}rad.png"


def plot_row(folder: str, row: Row) -> str:
    """The row's four panels with the time-optimal trajectory overlaid; returns the file name."""
    f = row.figure
    start, finish = State(0.0), State(f.step_rad)
    reference = plan(start, finish, f.limits, THESIS_AXIS)
    if f.approach == "lock-to-first":
        from planner.references.ruckig_reference import ruckig_profile

        k, c = THESIS_AXIS.k_and_c(0.0)
        overlay = ruckig_profile((0.0, 0.0, 0.0), (f.step_rad, 0.0, 0.0),
                                 {n: getattr(f.limits, n) for n in ("u_max", "u_min", "tau_max", "tau_min",
                                                                     "w_max", "w_min")}, k, c, H)
        label = "ruckig (Reflexxes' successor)"
    else:
        overlay, label = reference, "time-optimal (lock to first)"
    settled = "not reached" if row.settled_ms is None else f"settled {row.settled_ms:.1f} ms"
    title = (f"Fig. {f.figure}: {f.approach} {f.parameters_text}, 0 -> {f.step_rad:g} rad, "
             f"{f.limits_text}; {settled}")
    name = plot_name(f)
    four_panels(os.path.join(folder, name), row.result.trajectory, title, overlay, label, f.approach)
    return name


def _number(value: float | None, digits: str = ".1f", unit: str = "") -> str:
    return "not reached" if value is None else f"{value:{digits}}{unit}"


def thesis_figure_text(f: Figure) -> str:
    if f.thesis_text and f.thesis_ms is None:
        return f.thesis_text
    text = f"{f.thesis_ms:.1f} ms"
    if f.thesis_percent is not None:
        shown = f.thesis_text or f"{f.thesis_percent:+.1f} %"
        text += f", {shown}" + (" (from times)" if f.derived else "")
    return text


def _one_sided_text(row: Row) -> str:
    if row.one_sided is None:
        return ""
    if row.one_sided.settled_s is None:
        return "not reached"
    feasible = row.one_sided.trajectory.check(row.figure.limits).feasible()
    return (f"{row.one_sided.settled_s * 1e3:.1f} ms, {row.percent_of(row.one_sided):+.1f} %"
            + ("" if feasible else ", INFEASIBLE"))


def report_markdown(rows: list[Row], plots: list[str]) -> str:
    lines = [
        "# Reproduction of thesis 4.6-4.10: the four patching approaches",
        "",
        "Axis: I = 0.1 kg m^2, G = 33, tau_ext = 0, h = 0.4 ms, rest to rest from 0 (thesis 3.2). "
        "Limits symmetric, in Nm/s, Nm, rad/s. Settling time: the first sample from which the state stays "
        "at the finish (|theta - theta_f| <= 1e-9 rad, omega and tau within 1e-7 of their limit ranges); "
        "% over the time-optimal: against lock to first's sample count, which equals the time-optimal LP "
        "optimum on these cases. Feasible: every sample, every control and omega between samples within "
        "the limits (the closed-loop approaches simulate through the limited forward model). "
        "'not reached': not at the finish within the sample bound (10 x the optimum + 50 samples).",
        "",
        "| figure | case | approach | parameters | settling (ms) | % over time-optimal | feasible "
        "| one-sided sync (thesis 7.1) | thesis | agrees |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for row in rows:
        f = row.figure
        agrees = "no, see below" if row.disagrees else "yes"
        lines.append(
            f"| {f.figure} | 0 -> {f.step_rad:g} rad ({f.limits_text}) | {f.approach} | {f.parameters_text} | "
            f"{_number(row.settled_ms)} | {_number(row.percent, '+.1f', ' %')} | "
            f"{'yes' if row.feasible else 'NO'} | {_one_sided_text(row)} | {thesis_figure_text(f)} | {agrees} |")
    lines += ["", "## Where the project's figure differs from the thesis' by more than a factor of two", "",
              INTRODUCTION, ""]
    flagged = [row for row in rows if row.disagrees]
    if not flagged:
        lines.append("None.")
    for approach in dict.fromkeys(row.figure.approach for row in flagged):
        figures = ", ".join(row.figure.figure for row in flagged if row.figure.approach == approach)
        lines += [f"- **{approach}** (Figs. {figures}): {WHY.get(approach, 'not explained')}", ""]
    lines += ["## Plots", ""] + [f"- [{name}]({name})" for name in plots] + [""]
    return "\n".join(lines)


def reproduce(folder: str, figures: list[Figure] = FIGURES) -> list[Row]:
    """Run every figure, write its PNG and report.md into folder; returns the rows."""
    os.makedirs(folder, exist_ok=True)
    rows = [run_figure(figure) for figure in figures]
    plots = [plot_row(folder, row) for row in rows]
    text = report_markdown(rows, plots)
    write_whole(os.path.join(folder, "report.md"), lambda f: f.write(text))
    return rows
