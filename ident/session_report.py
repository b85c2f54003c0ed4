"""The Markdown report of a rig session (DIR/report.md), written whole, also after an interruption."""
from __future__ import annotations

from pathlib import Path

from ident.model_file import write_whole

FIGURES = [("ls_crosscorrelation.png", "LS: residual/input cross-correlation (Fig. 4.5)"),
           ("iv_crosscorrelation.png", "IV: residual/input cross-correlation (Fig. 4.7)"),
           ("ls_autocorrelation.png", "LS: residual autocorrelation (Fig. 4.4)"),
           ("iv_autocorrelation.png", "IV: residual autocorrelation (Fig. 4.6)"),
           ("iv_step_responses.png", "IV models against the measured torque (Fig. 4.8)"),
           ("friction_map.png", "Friction map (Fig. 4.1), both ways")]


def _g(value, digits: int = 4) -> str:
    if value is None:
        return "-"
    if isinstance(value, list):      # a complex root [re, im]
        return f"{value[0]:.{digits}g}{value[1]:+.{digits}g}j"
    return f"{value:.{digits}g}"


def _percent(value) -> str:
    return "-" if value is None else f"{100 * value:+.2f} %"


def _value_rows(node: str, entry: dict) -> list[str]:
    truth = entry.get("truth", {})
    rows = []
    if "inertia_kg_m2" in entry:
        rows.append(f"| {node} | inertia (kg m^2) | {_g(entry['inertia_kg_m2'])} | {_g(entry['inertia_std_kg_m2'], 2)} | "
                    f"{_g(truth.get('inertia_kg_m2'))} | {_percent(truth.get('inertia_error'))} |")
    loop = entry.get("current_loop")
    if loop and loop.get("poles"):
        stds = loop.get("poles_std_rad_s") or [None] * len(loop["poles"])
        true_poles = sorted(truth.get("current_loop_poles", []), key=abs)
        for k, (pole, std) in enumerate(zip(sorted(loop["poles"], key=lambda p: abs(p) if isinstance(p, float)
                                                   else abs(complex(*p))), stds)):
            true = true_poles[k] if len(true_poles) == len(loop["poles"]) else None
            error = None if true is None or not isinstance(pole, float) else pole / true - 1
            rows.append(f"| {node} | current-loop pole {k + 1} (rad/s) | {_g(pole)} | {_g(std, 2)} | {_g(true)} | "
                        f"{_percent(error)} |")
        zeros = loop.get("zeros") or []
        stds = loop.get("zeros_std_rad_s") or []
        true_zeros = truth.get("current_loop_zeros", [])
        for k, zero in enumerate(zeros):
            std = stds[k] if k < len(stds) else None
            true = true_zeros[k] if k < len(true_zeros) and len(true_zeros) == len(zeros) else None
            rows.append(f"| {node} | current-loop zero {k + 1} (rad/s) | {_g(zero)} | {_g(std, 2)} | {_g(true)} | |")
        rows.append(f"| {node} | current-loop gain (1/s) | {_g(loop.get('gain'))} | {_g(loop.get('gain_std'), 2)} "
                    f"| | fit {loop.get('fit_percent', 0):.1f} % |")
    if "friction_map" in entry:
        f = entry["friction_map"]
        error = truth.get("friction_rms_error_nm")
        rows.append(f"| {node} | friction map ({len(f['speeds_rad_s'])} speeds x {len(f['theta_rad'])} bins, Nm) | "
                    f"up to {_g(max(max(abs(v) for v in row) for row in f['tau_nm']), 3)} | "
                    f"{_g(f['standard_error_nm'], 2)} per bin | amplitude {_g(truth.get('friction_amplitude_nm'), 3)} | "
                    f"{'rms error ' + _g(error, 2) + ' Nm = ' + _percent(truth.get('friction_relative_error')).lstrip('+') if error is not None else ''} |")
    if "pendulum" in entry:
        p = entry["pendulum"]
        rows.append(f"| {node} | free swing I_pivot (kg m^2) | {_g(p['I_pivot'])} | | | "
                    f"omega_e {_g(p['omega_e'])} rad/s |")
    return rows


def _model_table(entry: dict) -> list[str]:
    lines = ["| fit | order | continuous poles (rad/s) | fit % | autocorr 99 % | cross-corr 99 % |",
             "|---|---|---|---|---|---|"]
    for m in entry["current_loop"]["models"]:
        poles = ", ".join(_g(p) for p in m["poles"][:4]) if m["poles"] else "none (no real stable d2c)"
        if m["poles"] and len(m["poles"]) > 4:
            poles += f", ... ({len(m['poles'])} poles)"
        mark = lambda ok: "pass" if ok else "**fail**"  # noqa: E731
        lines.append(f"| {m['method'].upper()} | {m['order']} | {poles} | {m['fit_percent']:.1f} | "
                     f"{mark(m['autocorr_pass_99'])} | {mark(m['crosscorr_pass_99'])} |")
    loop = entry["current_loop"]
    lines.append(f"\nChosen: {loop['method'].upper()} order {loop['order']} ({loop.get('chosen_because', '')}, "
                 "thesis 4.5).")
    return lines


def check_stops(check: dict | None) -> list[str]:
    """The "variant: why" of each of the check move's streams (none, default, identified) that was
    stopped; none without a check move."""
    stopped = (check or {}).get("stopped_by") or {}
    return [f"{name}: {stopped[name]}" for name in ("none", "default", "identified") if stopped.get(name)]


def _check_lines(check: dict) -> list[str]:
    peak = check["peak_following_error_rad"]
    nodes = sorted(check["per_axis"]["none"])
    lines = ["## The move with each feedforward", "",
             "The same planned move (all axes, there and back) streamed three ways; peak following error (mrad):", "",
             "| feedforward | " + " | ".join(f"axis {n}" for n in nodes) + " | peak |",
             "|---|" + "---|" * (len(nodes) + 1)]
    for name in ("none", "default", "identified"):
        cells = " | ".join(f"{check['per_axis'][name][n] * 1e3:.4f}" for n in nodes)
        lines.append(f"| {name} | {cells} | {peak[name] * 1e3:.4f} |")
    stops = check_stops(check)
    if stops:
        lines += ["", "Stream stops (the peak covers what was streamed): " + "; ".join(stops)]
    lines += ["", f"Identified / default: {100 * check['identified_over_default']:.1f} % (must be <= 50 %); "
                  f"identified / none: {100 * check['identified_over_none']:.1f} % (must be <= 10 %).", "",
              "Models used:", ""]
    for name in ("default", "identified"):
        for node, line in check["models"][name].items():
            lines.append(f"- {name}, axis {node}: {line}")
    return lines


def write_report(path: Path, status: str, axes: dict, check: dict | None, taken: list, reused: list,
                 rig_file: Path | None, simulated: bool) -> Path:
    """DIR/report.md from the session's summary (`axes` as --json prints it)."""
    lines = ["# Rig session", "", f"Status: **{status}**.", ""]
    if taken:
        lines.append("Taken in this run: " + ", ".join(f"axis {n} {s}" for n, s in taken) + ".")
    if reused:
        lines.append("Kept from an earlier run (not taken again): " + ", ".join(f"axis {n} {s}" for n, s in reused) + ".")
    lines += ["", "## Identified values", "",
              "Uncertainty: 1 sigma (inertia: standard error over the oscillation's periods; poles, zeros, gain: "
              "the fit's parameter covariance drawn through d2c; friction: standard error of a bin's mean)."
              + (" Truth: the simulated rig's parameters." if simulated else ""), "",
              "| axis | quantity | identified | +- (1 sigma) | truth | error |", "|---|---|---|---|---|---|"]
    for node, entry in axes.items():
        lines += _value_rows(node, entry)
    for node, entry in axes.items():
        lines += ["", f"## Axis {node}", ""]
        if "current_loop" in entry:
            lines += ["Current-loop models (PRBS record 3 for validation):", ""] + _model_table(entry) + [""]
        for name, caption in FIGURES:
            if (path.parent / f"axis{node}" / name).exists():
                lines.append(f"![{caption}](axis{node}/{name})")
    if check is not None:
        lines += [""] + _check_lines(check)
    if rig_file is not None:
        lines += ["", f"Rig file using the identified models: `{rig_file}`."]
    return write_whole(path, "\n".join(lines) + "\n")
