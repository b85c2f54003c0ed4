"""The experiments as the CLI runs them: record, evaluate, write report, figures and the axis model.

Each writes into out_dir: its recordings (see ident.recording), `<name>_report.json`
(whole or not at all), PNG figures, and its part of the axis-model file.
"""
from __future__ import annotations

import json
from pathlib import Path

from ident import figures
from ident.experiment_axis import ExperimentAxis, Progress, no_progress
from ident.friction_session import FrictionSettings, run_friction, summary as friction_summary
from ident.model_file import update_axis_model, write_whole
from ident.oscillation_session import OscillationSettings, run_oscillation, summary as oscillation_summary
from ident.prbs_session import PrbsSettings, fit_prbs, io_of, record_prbs
from ident.report import model_dict


def _report(out_dir: Path, name: str, report: dict) -> Path:
    return write_whole(out_dir / f"{name}_report.json", json.dumps(report, indent=2) + "\n")


def prbs_experiment(axis: ExperimentAxis, settings: PrbsSettings, out_dir: str | Path, model_path: str | Path,
                    progress: Progress = no_progress) -> dict:
    """Thesis 3.2 / 4.5: PRBS records, LS and IV fits, validation, Figs. 4.4-4.8, current_loop in the model."""
    out_dir = Path(out_dir)
    paths = record_prbs(axis, settings, out_dir, progress)
    report, validations, chosen = fit_prbs(paths, settings.sample_time_s)
    ls = [v for v in validations if v.model.method == "ls"]
    iv = [v for v in validations if v.model.method == "iv"]
    figures.correlation_figure(ls, "autocorrelation", out_dir / "ls_autocorrelation.png", "LS: residual autocorrelation")
    figures.correlation_figure(ls, "cross_correlation", out_dir / "ls_crosscorrelation.png",
                               "LS: residual/input cross-correlation")
    figures.correlation_figure(iv, "autocorrelation", out_dir / "iv_autocorrelation.png", "IV: residual autocorrelation")
    figures.correlation_figure(iv, "cross_correlation", out_dir / "iv_crosscorrelation.png",
                               "IV: residual/input cross-correlation")
    u, y, _ = io_of(paths[-1])
    figures.step_figure(iv, settings.sample_time_s, out_dir / "iv_step_responses.png", record=(u, y))
    loop = model_dict(chosen.model, settings.sample_time_s)
    current_loop = {**loop["continuous"], "input": "torque reference (Nm)", "output": "torque (Nm)",
                    "discrete": {"h": loop["h"], "a": loop["a"], "b": loop["b"]}}
    update_axis_model(model_path, current_loop=current_loop,
                      identified={"current_loop": f"{chosen.model.method.upper()} order {chosen.model.order}, "
                                                  f"validated on {paths[-1].name}"})
    _report(out_dir, "prbs", report)
    return report


def oscillation_experiment(axis: ExperimentAxis, settings: OscillationSettings, out_dir: str | Path,
                           model_path: str | Path, progress: Progress = no_progress, friction=None,
                           centre_rad: float | None = None) -> dict:
    """Thesis 3.1 / Table 4.3: inertia per frequency; the lowest-variance one goes into the model.
    friction (drives.feedforward.FrictionMap) and centre_rad: see run_oscillation."""
    out_dir = Path(out_dir)
    report = oscillation_summary(run_oscillation(axis, settings, out_dir, progress, friction, centre_rad))
    update_axis_model(model_path, inertia=report["inertia_kg_m2"],
                      identified={"inertia": f"oscillation torque (Eq. 2.26), "
                                             f"omega = {report['chosen_omega_rad_s']:.4g} rad/s"})
    _report(out_dir, "oscillation", report)
    return report


def friction_experiment(axis: ExperimentAxis, settings: FrictionSettings, out_dir: str | Path,
                        model_path: str | Path, progress: Progress = no_progress) -> dict:
    """Thesis 4.4: friction maps (Fig. 4.1), feedforward re-runs (Figs. 4.2-4.3), the table into the model."""
    out_dir = Path(out_dir)
    passes = run_friction(axis, settings, out_dir, progress)
    figures.friction_figure({"low": passes["low"].friction, "high": passes["high"].friction},
                            out_dir / "friction.png", "Measured torque per 0.109 deg (no feedforward)")
    figures.friction_figure({"low": passes["low_ff"].feedback, "high": passes["high_ff"].feedback},
                            out_dir / "friction_with_feedforward.png",
                            "Torque left to the feedback with the low-speed feedforward")
    figures.friction_figure({"high, low-speed table": passes["high_ff"].feedback,
                             "high, high-speed table": passes["high_ff_high"].feedback},
                            out_dir / "friction_high_feedforward.png", "High speed: feedforward from either run")
    report = friction_summary(passes)
    update_axis_model(model_path, friction=passes["low"].friction,
                      identified={"friction": "constant-speed run at "
                                              f"{passes['low'].friction.speed_rad_s:.4g} rad/s"})
    _report(out_dir, "friction", report)
    return report
