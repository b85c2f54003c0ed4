"""The notes of report.md on the figures that differ from the thesis', written from the run's measurements.

Every number in a note is taken from the rows the report's table is made of
(settling samples, percentages, the state at the bound, overshoots, the
controls' extremes, the state feedback's gain), so a note cannot disagree
with the table beside it: run with another sample bound and the notes follow.
What a note says without a number is the mechanism we found behind it, and
each such claim is stated only where the measurement shows it (a sentence on
an overshoot only where there is one, "sooner" or "later" from the times).

`explain(approach, rows)` takes every row of one approach (`reproduction.Row`)
and returns the note on its flagged rows (`row.disagrees`).
"""
from __future__ import annotations

import math

import numpy as np

from planner.approaches.state_feedback import pole_placement_gain

# |u| within this fraction of the u limit counts as at the limit.
AT_LIMIT_FRACTION = 1e-9


def _join(parts: list[str]) -> str:
    return parts[0] if len(parts) == 1 else ", ".join(parts[:-1]) + " and " + parts[-1]


def _figures(rows) -> str:
    """"Fig. 4.12" or "Figs. 4.12 and 4.13"."""
    return ("Fig. " if len(rows) == 1 else "Figs. ") + _join([row.figure.figure for row in rows])


def _they(items: list[str], singular: str, plural: str) -> str:
    return f"{_join(items)} {singular if len(items) == 1 else plural}"


def _step(row) -> float:
    return row.figure.step_rad


def overshoot_percent(row) -> float:
    """How far past the finish the run went, in % of the step (0 when it never passed it)."""
    theta = row.result.trajectory.theta
    return max(0.0, 100.0 * (float(np.max(theta)) - _step(row)) / _step(row))


def left_at_bound(row) -> float:
    """The fraction of the step still to go at the run's last sample."""
    return abs(float(row.result.trajectory.theta[-1]) - _step(row)) / _step(row)


def last_sample_at_u_limit_ms(row) -> float | None:
    """End (ms) of the last sample whose control is at u_max or u_min (None: never at a limit)."""
    trajectory, limits = row.result.trajectory, row.figure.limits
    u = trajectory.u[:-1]
    at = (u >= limits.u_max * (1.0 - AT_LIMIT_FRACTION)) | (u <= limits.u_min * (1.0 - AT_LIMIT_FRACTION))
    indices = np.flatnonzero(at)
    return None if len(indices) == 0 else (indices[-1] + 1) * trajectory.h * 1e3


def outcome(result, row) -> str:
    """"settles after N samples (t ms, +p %)" or where the run is at the bound, for one of the row's runs."""
    if result.reached:
        ms = result.settled_samples * result.trajectory.h * 1e3
        return f"settles after {result.settled_samples} samples ({ms:.1f} ms, {row.percent_of(result):+.1f} %)"
    if result is row.result:
        return (f"is not at the finish at the bound of {result.trajectory.samples} samples "
                f"({left_at_bound(row):.2g} of the step left)")
    return f"is not at the finish within {result.trajectory.samples} samples"


def thesis_result(row) -> str:
    f = row.figure
    if f.thesis_ms is None:
        return f"the thesis' {f.thesis_text or 'figure'}"
    if f.thesis_percent is not None:
        return f"the thesis' {f.thesis_ms:.1f} ms, {f.thesis_percent:+.1f} %"
    return f"the thesis' {f.thesis_ms:.1f} ms"


def comparison(row) -> str:
    """One flagged figure: ours against the thesis', and on which side of the factor of two."""
    text = f"Fig. {row.figure.figure} ({_step(row):g} rad) {outcome(row.result, row)}, against {thesis_result(row)}"
    ratio = row.ratio_to_thesis(row.result)
    if ratio is not None:
        text += "; more than" if ratio > 1.0 else "; less than"
        text += " twice the thesis'" if ratio > 1.0 else " half the thesis'"
    return text


def one_sided_sentence(rows) -> str:
    """Where the thesis' one-sided torque synchronisation (the column beside) brings each flagged run."""
    closer, agreeing, farther, unreached = [], [], [], []
    for row in rows:
        if row.one_sided is None:
            continue
        ratio, ours = row.ratio_to_thesis(row.one_sided), row.ratio_to_thesis(row.result)
        if ratio is None:
            unreached.append(row.figure.figure)
            continue
        quoted = f"{row.figure.figure} ({row.percent_of(row.one_sided):+.1f} %)"
        if row.within_agreement(ratio):
            agreeing.append(quoted)
        elif ours is None or abs(math.log(ratio)) < abs(math.log(ours)):
            closer.append(quoted)
        else:
            farther.append(quoted)
    parts = []
    if agreeing:
        parts.append(_they(agreeing, "comes", "come") + " within a factor of two of the thesis")
    if closer:
        parts.append(_they(closer, "comes closer but still differs", "come closer but still differ")
                     + " by more than a factor of two")
    if farther:
        parts.append(_they(farther, "moves", "move") + " no closer")
    if unreached:
        parts.append(_they(unreached, "does", "do") + " not settle within the bound")
    if not parts:
        return ""
    return "With the thesis' one-sided synchronisation (column beside) " + "; ".join(parts) + "."


def _temporal_interpolation(flagged, rows) -> list[str]:
    notes = []
    for row in flagged:
        ahead = row.figure.parameters["t_sample_ahead_s"]
        if ahead == 0.0:
            chatter = last_sample_at_u_limit_ms(row)
            if chatter is not None:
                notes.append(f"With t_sample_ahead = 0 (Fig. {row.figure.figure}) the loop jumps between the u limits "
                             f"until {chatter:.1f} ms and then creeps: the deadbeat's reference is the intersection "
                             "re-derived from the current state, just ahead of it, so each sample removes only part "
                             "of the remaining gap.")
    overshooting = [row for row in flagged if row.figure.parameters["t_sample_ahead_s"] > 0.0
                    and overshoot_percent(row) > 0.0]
    if overshooting:
        amounts = _join([f"{overshoot_percent(row):.2g} % of the {_step(row):g} rad step "
                         f"({row.figure.parameters_text}, Fig. {row.figure.figure})" for row in overshooting])
        notes.append(f"Sampled ahead along the interpolated braking path, the reference overshoots by {amounts}, "
                     "and the end rings until the reference settles.")
    notes.append("The thesis says itself (4.7) that a fixed t_sample_ahead only compensates in some cases and that "
                 "the error accumulates, so the figures depend on approximations it does not print.")
    infeasible = [row for row in rows if not row.feasible]
    notes.append("Its forward model also let the velocity pass its limit by a few percent; "
                 + ("ours stays within every limit on every figure (column feasible)." if not infeasible else
                    f"ours breaks a limit on {_figures(infeasible)} (column feasible)."))
    return notes


def _position_gain(row) -> float:
    """L1 (Nm/s per rad) of the state feedback's gain for the row's time constants."""
    trajectory = row.result.trajectory
    poles = [math.exp(-trajectory.h / constant) for constant in row.figure.parameters["time_constants_s"]]
    return float(pole_placement_gain(float(trajectory.k[0]), trajectory.h, poles)[0])


def _state_feedback(flagged, rows) -> list[str]:
    gains = {row.figure.parameters_text: _position_gain(row) for row in rows}
    gain_text = _join([f"{gain:.2g} Nm/s/rad for {text.split(' = ')[1]}" for text, gain in gains.items()])
    notes = [
        "The state the feedback compares against is the braking path's state with the current velocity and torque "
        "(3.3, 3.5), so x_back - x has a position component only: the feedback is a position gain L1 "
        f"({gain_text}) on top of the braking path's own u. We use u = u_back + L (x_back - x), the sign that gives "
        "the error dynamics A - B L the placed poles (Eq. 3.9 as printed has the other)."]
    for row in flagged:
        request = _position_gain(row) * _step(row)
        u_max = row.figure.limits.u_max
        trajectory = row.result.trajectory
        if request < u_max:
            thesis_samples = None if row.figure.thesis_ms is None else round(row.figure.thesis_ms * 1e-3 / trajectory.h)
            text = (f"With {row.figure.parameters_text} on {_step(row):g} rad (Fig. {row.figure.figure}) the first "
                    f"request from rest is L1 x {_step(row):g} rad = {request:.3g} Nm/s of the {u_max:g} allowed "
                    f"(the largest u of the run is {float(np.max(trajectory.u)):.3g} Nm/s), and the loop creeps, the "
                    f"braking path's braking u_back against the position term: it {outcome(row.result, row)}.")
            if thesis_samples is not None:
                text += (f" The thesis' {thesis_samples} samples need a push near u_max from rest, which this "
                         "error cannot produce.")
            notes.append(text)
        else:
            settled = row.result.settled_samples
            thesis_samples = round(row.figure.thesis_ms * 1e-3 / trajectory.h)
            text = f"With {row.figure.parameters_text} on {_step(row):g} rad (Fig. {row.figure.figure}) it saturates at u_max"
            if overshoot_percent(row) > 0.0:
                text += f", overshoots by {overshoot_percent(row):.2g} % of the step"
            text += f" and {outcome(row.result, row)}"
            if settled is not None:
                text += f", {'sooner' if settled < thesis_samples else 'later'} than the thesis' {thesis_samples}"
            notes.append(text + ".")
    notes.append("The thesis does not print how its x_back, u_back and t_sync differ.")
    return notes


def _control_signal_1(flagged, rows) -> list[str]:
    reached = [row for row in rows if row.result.reached]
    sooner = [row for row in reached if row.figure.thesis_ms is not None and row.settled_ms < row.figure.thesis_ms]
    later = [row for row in reached if row.figure.thesis_ms is not None and row.settled_ms > row.figure.thesis_ms]
    text = f"Ours settles on {len(reached)} of the {len(rows)} cases"
    sides = []
    if sooner:
        sides.append(f"sooner than the thesis on {_join([f'{_step(r):g}' for r in sooner])} rad")
    if later:
        sides.append(f"later on {_join([f'{_step(r):g}' for r in later])} rad")
    notes = [text + (": " + " and ".join(sides) if sides else "") + "; how long the end rings depends on the "
             "matching's approximations.",
             "The end phase is where the thesis' rules for 'no crossing' misfire: decelerating at the torque limit, "
             "every v below it is clipped alike (parallel pairs) and every test state lies past the braking angle, "
             "so the rules keep the leftmost v (no torque rise) even where the gaps shrink with v, and the torque "
             "rises a sample or more late."]
    return notes


def _control_signal_2(flagged, rows) -> list[str]:
    notes = []
    slower = [row for row in flagged if (row.ratio_to_thesis(row.result) or math.inf) > 1.0]
    faster = [row for row in flagged if row not in slower]
    if slower:
        worst = max(slower, key=lambda row: row.ratio_to_thesis(row.result) or math.inf)
        gentlest = float(np.min(worst.result.trajectory.u))
        lim = worst.figure.limits
        notes.append(
            "The test (v, then 0) holds the torque for a sample the braking path would ramp, so on the torque ramps "
            f"the chosen v is gentler than the optimum's {lim.u_min:g} Nm/s (Fig. {worst.figure.figure}: the most "
            f"negative u of the run is {gentlest:.3g} Nm/s): the axis falls behind the braking path, meets the "
            f"{lim.tau_min:g} Nm limit late and the end-phase misfire described for type 1 adds the rest.")
    if faster:
        notes.append(f"On {_figures(faster)} ours is faster than the thesis' and the factor-of-two rule flags "
                     "it from below.")
    return notes


EXPLANATIONS = {
    "temporal-interpolation": _temporal_interpolation,
    "state-feedback": _state_feedback,
    "control-signal-1": _control_signal_1,
    "control-signal-2": _control_signal_2,
}


def explain(approach: str, rows) -> str:
    """The note on the flagged rows among `rows` (all of one approach): measured comparisons, then the why."""
    flagged = [row for row in rows if row.disagrees]
    if not flagged:
        return ""
    parts = [comparison(row) + "." for row in flagged]
    parts += EXPLANATIONS[approach](flagged, rows) if approach in EXPLANATIONS else ["Not explained."]
    sentence = one_sided_sentence(flagged)
    if sentence:
        parts.append(sentence)
    return " ".join(parts)
