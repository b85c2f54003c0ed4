"""The thesis' comparison of its four approaches (4.6-4.10), regenerated from the project's planner.

`FIGURES` lists every case of Figs. 4.9-4.33 with its own limits and
parameters and the thesis' reported settling time and percentage over the
time-optimal (Reflexxes) solution. `reproduce(folder)` runs each one, writes a
four-panel PNG per figure (the time-optimal lock-to-first trajectory overlaid)
and `report.md` with the table and the notes on every row whose percentage
differs from the thesis' by more than a factor of two, written from the same
run (`reproduction_notes`). The time-optimal sample count every percentage is
taken against is the LP discrete optimum's (planner.references), which shares
no code with lock to first, so lock to first's own row can show it is not optimal.

Thesis settling times are "the controller is inactive after t" minus the step
time 0.01 s. Percentages not printed in the thesis are derived from its
times against its time-optimal 4.8 / 32.8 / 42.4 ms and marked "(from times)".
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field

from planner.approaches import run_approach
from planner.approaches.closed_loop import BOUND_EXTRA, BOUND_FACTOR, ApproachResult
from planner.approaches.reproduction_notes import explain
from planner.errors import PlannerInputError
from planner.model import AxisModel, Limits, State
from planner.plan import plan
from planner.plots import four_panels
from planner.references.discrete_optimum import discrete_optimum
from planner.references.ruckig_reference import ruckig_profile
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
    Figure("4.33", 1.0, LARGE, "lock-to-first", thesis_text="feasible (no time printed)"),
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

INTRODUCTION = (
    "The three closed-loop approaches re-derive the intersection at every sample from the state the "
    "previous sample produced, so their approximations feed back (thesis 4.9 and 5: 'closed-loop "
    "dynamics which can become very complicated to analyse'). Their settling times therefore depend "
    "on details the thesis does not print (its Maple syncTau, its exact velocity-limit handling); the "
    "column 'one-sided sync' reruns each with the thesis' synchronisation (u_sync of Eq. 2.73 only, "
    "`planner.approaches.limited_steps`) to show how much one such detail moves them.")


def lock_to_first_text(rows: list["Row"]) -> str:
    """What the lock-to-first rows of this run show against the LP optimum."""
    own = [row for row in rows if row.figure.approach == "lock-to-first"]
    if not own:
        return ""
    off = [row.figure.figure for row in own if row.percent != 0.0]
    if off:
        return f"Lock to first is not at the LP optimum on Figs. {', '.join(off)}."
    return ("Lock to first has no feedback and needs exactly the LP optimum's sample count on every one of its "
            f"{len(own)} rows, as in the thesis.")


@dataclass(frozen=True)
class Row:
    """One figure's run; one_sided: the same closed-loop approach with the thesis' one-sided sync.

    reference_samples: the LP discrete optimum's sample count for the case (the time-optimal).
    ruckig_ms: ruckig's continuous time-optimal duration for the case (lock-to-first rows only).
    """

    figure: Figure
    reference_samples: int
    result: ApproachResult
    one_sided: ApproachResult | None = None
    ruckig_ms: float | None = None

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

    def ratio_to_thesis(self, result: ApproachResult) -> float | None:
        """result's excess over the optimum / the thesis' (its settling time / the thesis' without a
        thesis percentage); None when not reached or nothing to compare with."""
        f = self.figure
        if result.settled_samples is None or f.thesis_ms is None or f.thesis_percent == 0.0:
            return None
        if f.thesis_percent is None:
            return result.settled_samples * result.trajectory.h * 1e3 / f.thesis_ms
        return self.percent_of(result) / f.thesis_percent

    @property
    def disagrees(self) -> bool:
        """Not reached where the thesis settled, or the excess over the optimum off by more than AGREEMENT_FACTOR.

        Without a thesis percentage the settling times are compared; lock to
        first (thesis: 0 %, or feasible without a time) must be exactly optimal.
        """
        if not self.result.reached:
            return True
        if self.figure.approach == "lock-to-first":
            return self.percent != 0.0
        ratio = self.ratio_to_thesis(self.result)
        return ratio is not None and not self.within_agreement(ratio)

    @staticmethod
    def within_agreement(ratio: float) -> bool:
        """A ratio to the thesis' figure that counts as agreeing (within AGREEMENT_FACTOR either way)."""
        return 1.0 / AGREEMENT_FACTOR <= ratio <= AGREEMENT_FACTOR


def select_figures(ids: list[str]) -> list[Figure]:
    """The FIGURES named by ids ("4.12", "4.9/4.27" or either half of it), in the order of FIGURES."""
    known = {part: figure.figure for figure in FIGURES for part in [figure.figure, *figure.figure.split("/")]}
    for name in ids:
        if name not in known:
            raise PlannerInputError("figures", name, f"must be among {', '.join(f.figure for f in FIGURES)}")
    chosen = {known[name] for name in ids}
    return [figure for figure in FIGURES if figure.figure in chosen]


def _limits_dict(limits: Limits) -> dict:
    return {n: getattr(limits, n) for n in ("u_max", "u_min", "tau_max", "tau_min", "w_max", "w_min")}


def run_figure(figure: Figure, max_samples: int | None = None) -> Row:
    """The figure's approach (and its one-sided twin) within max_samples (default: closed_loop.default_bound)."""
    start, finish = State(0.0), State(figure.step_rad)
    k, c = THESIS_AXIS.k_and_c(0.0)
    optimum = discrete_optimum((0.0, 0.0, 0.0), (figure.step_rad, 0.0, 0.0), _limits_dict(figure.limits), k, c, H)
    result = run_approach(figure.approach, start, finish, figure.limits, THESIS_AXIS, max_samples=max_samples,
                          **figure.parameters)
    one_sided, ruckig_ms = None, None
    if figure.approach == "lock-to-first":
        profile = ruckig_profile((0.0, 0.0, 0.0), (figure.step_rad, 0.0, 0.0), _limits_dict(figure.limits), k, c, H)
        ruckig_ms = profile.duration_s * 1e3
    else:
        one_sided = run_approach(figure.approach, start, finish, figure.limits, THESIS_AXIS, one_sided_sync=True,
                                 max_samples=max_samples, **figure.parameters)
    return Row(figure, optimum.samples, result, one_sided, ruckig_ms)


def plot_name(figure: Figure) -> str:
    return f"fig-{figure.figure.replace('/', '-')}-{figure.approach}-{figure.step_rad:g}rad.png"


def plot_row(folder: str, row: Row) -> str:
    """The row's four panels with the time-optimal trajectory overlaid; returns the file name."""
    f = row.figure
    start, finish = State(0.0), State(f.step_rad)
    reference = plan(start, finish, f.limits, THESIS_AXIS)
    if f.approach == "lock-to-first":
        k, c = THESIS_AXIS.k_and_c(0.0)
        overlay = ruckig_profile((0.0, 0.0, 0.0), (f.step_rad, 0.0, 0.0), _limits_dict(f.limits), k, c, H)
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


def bound_text(max_samples: int | None) -> str:
    if max_samples is None:
        return f"{BOUND_FACTOR} x the optimum + {BOUND_EXTRA} samples"
    return f"{max_samples} samples"


def ruckig_line(rows: list[Row]) -> str:
    """ruckig's continuous durations on the lock-to-first cases (the thesis' time-optimal reference was Reflexxes)."""
    measured = [f"{row.ruckig_ms:.2f} ms on {row.figure.figure}" for row in rows if row.ruckig_ms is not None]
    if not measured:
        return ""
    return ("ruckig (the open successor of the thesis' Reflexxes), continuous time, measured in this run: "
            + ", ".join(measured) + ".")


def report_markdown(rows: list[Row], plots: list[str], max_samples: int | None = None) -> str:
    lines = [
        "# Reproduction of thesis 4.6-4.10: the four patching approaches",
        "",
        "Axis: I = 0.1 kg m^2, G = 33, tau_ext = 0, h = 0.4 ms, rest to rest from 0 (thesis 3.2). "
        "Limits symmetric, in Nm/s, Nm, rad/s. Settling time: the first sample from which the state stays "
        "at the finish (|theta - theta_f| <= 1e-9 rad, omega and tau within 1e-7 of their limit ranges); "
        "% over the time-optimal: against the LP discrete optimum's sample count (planner.references), "
        "computed independently of lock to first. Feasible: every sample, every control and omega between samples within "
        "the limits (the closed-loop approaches simulate through the limited forward model). "
        f"'not reached': not at the finish within the sample bound ({bound_text(max_samples)}).",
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
    lines += ["", ruckig_line(rows),
              "", "## Where the project's figure differs from the thesis' by more than a factor of two", "",
              " ".join(filter(None, [INTRODUCTION, lock_to_first_text(rows)])), ""]
    flagged = [row for row in rows if row.disagrees]
    if not flagged:
        lines.append("None.")
    for approach in dict.fromkeys(row.figure.approach for row in flagged):
        figures = ", ".join(row.figure.figure for row in flagged if row.figure.approach == approach)
        own = [row for row in rows if row.figure.approach == approach]
        lines += [f"- **{approach}** (Figs. {figures}): {explain(approach, own)}", ""]
    lines += ["## Plots", ""] + [f"- [{name}]({name})" for name in plots] + [""]
    return "\n".join(lines)


def reproduce(folder: str, figures: list[Figure] = FIGURES, max_samples: int | None = None) -> list[Row]:
    """Run every figure, write its PNG and report.md into folder; returns the rows.

    max_samples: the closed-loop approaches' sample bound (default: closed_loop.default_bound of each case).
    """
    os.makedirs(folder, exist_ok=True)
    rows = [run_figure(figure, max_samples) for figure in figures]
    plots = [plot_row(folder, row) for row in rows]
    text = report_markdown(rows, plots, max_samples)
    write_whole(os.path.join(folder, "report.md"), lambda f: f.write(text))
    return rows
