"""A rig session: every axis identified in order, the models written, the rig file that uses them.

Per axis, in DIR/axisN/ (thesis 3.1, 3.2, 4.3-4.5):

1. `prbs`: PRBS torque excitation (offsets in the drive's stream, see prbs_session),
   LS of orders 1-4 and 30 beside IV of orders 1-3, every model's residual tests on
   the third record; the current loop is the lowest-order IV model whose
   cross-correlation test passes.
2. `friction`: the range crossed at a low and a high speed, both ways: the
   friction map over angle and speed (drives/feedforward.py uses it).
3. `oscillation`: inertia from the torque of a sine (Eq. 2.26), per frequency, centred
   in the friction map's range with the map fed forward (thesis 4.3 measured the torque
   "where friction compensation has been included"), sped up at the same peak speed on
   an axis whose friction is large beside its inertia torque (oscillation_session:
   Coulomb friction sticking at each reversal biased the light axis 4 by +1.5 % and
   scattered it by 1.2 %). At the lowest-variance frequency, the rigid-body fit with the
   actual acceleration per period (oscillation.rigid_body_inertia: friction has its own
   regressor, the harmonics friction puts in the motion are in the acceleration), with the
   standard error over the periods. Friction comes before it for that reason; a resumed
   session keeps what it finds done, in either order.
4. `pendulum`, where the rig file's `session.axes.N.pendulum` asks: a free swing.

Each step writes its recordings as they are taken and its result `STEP.json`
whole when it is done; a step whose result exists is not taken again (a
resumed session continues where it stopped) unless `redo`. Then the model files
DIR/axisN.yaml, DIR/rig.yaml (the input rig file, each axis pointing at its
model, every other section as it was) and the check move: the same planned move
streamed without feedforward, with the default model's and with the identified
one (drives/feedforward.py), to compare the peak following errors.
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Callable

import numpy as np
import yaml

from drives.feedforward import friction_map
from ident import figures
from ident.experiment_axis import window
from ident.experiments import oscillation_experiment, prbs_experiment
from ident.friction import averaged_over, friction_grid
from ident.friction_session import run_map
from ident.iv import fit_iv
from ident.model_file import HEADER, read_axis_model, update_axis_model, write_whole
from ident.oscillation_session import for_friction
from ident.pendulum_session import run_free_swing
from ident.prbs_session import chosen_entry, io_of
from ident.recording import read_recording
from ident.session_config import SessionSettings
from ident.uncertainty import continuous_spread, inertia_per_period

STEPS = ("prbs", "friction", "oscillation", "pendulum")   # the oscillation feeds the friction map forward
FRICTION_WINDOW_S = 0.02   # motion per friction-map bin, at least (12 correlation times of 100 Hz noise)


@dataclass
class SessionState:
    """What a session has done so far; `status` is 'complete' or 'interrupted: <why>'."""

    out_dir: Path
    axes: dict = field(default_factory=dict)       # node -> {step: result dict}
    taken: list = field(default_factory=list)      # (node, step) measured in this run
    reused: list = field(default_factory=list)     # (node, step) found done and kept
    check: dict | None = None
    status: str = "running"


def step_path(out_dir: Path, node: int, step: str) -> Path:
    return out_dir / f"axis{node}" / f"{step}.json"


def model_path(out_dir: Path, node: int) -> Path:
    return out_dir / f"axis{node}.yaml"


def run_axis_steps(axes: dict, settings: SessionSettings, state: SessionState, redo: bool = False,
                   say: Callable[[str], None] = lambda line: None) -> None:
    """The identification of every axis in order (axes: node -> ExperimentAxis); results into state."""
    for node, axis in axes.items():
        steps = [s for s in STEPS if s != "pendulum" or node in settings.pendulum]
        results = state.axes.setdefault(node, {})
        for step in steps:
            path = step_path(state.out_dir, node, step)
            if path.exists() and not redo:
                results[step] = json.loads(path.read_text())
                state.reused.append((node, step))
                continue
            say(f"axis {node}: {step}")
            results[step] = STEP_RUNS[step](axis, settings, state.out_dir / f"axis{node}", node, results)
            write_whole(path, json.dumps(results[step], indent=1) + "\n")
            state.taken.append((node, step))


def _prbs(axis, settings: SessionSettings, out: Path, node: int, done: dict) -> dict:
    report = prbs_experiment(axis, settings.prbs, out, model_path(out.parent, node))
    entry = chosen_entry(report)
    why = report["chosen"]["because"]
    paths = [Path(p) for p in report["records"]]
    (u1, y1, _), (u2, y2, _) = io_of(paths[0]), io_of(paths[1])
    model = fit_iv(u1, y1, entry["order"], u2, y2)   # refitted for its covariance
    loop = {**entry["continuous"], "fit_percent": entry["tests"]["fit_percent"], "method": "iv",
            "order": entry["order"], "chosen_because": why,
            "discrete": {"h": entry["h"], "a": entry["a"], "b": entry["b"]}}
    loop.update(continuous_spread(model, settings.prbs.sample_time_s))
    models = [{"method": m["method"], "order": m["order"], "poles": m["continuous"].get("poles"),
               "fit_percent": m["tests"]["fit_percent"], "autocorr_pass_99": m["tests"]["autocorr_pass_99"],
               "crosscorr_pass_99": m["tests"]["crosscorr_pass_99"]} for m in report["models"]]
    return {"current_loop": loop, "models": models, "output_lead_samples": report["output_lead_samples"]}


def _oscillation(axis, settings: SessionSettings, out: Path, node: int, done: dict) -> dict:
    """Needs done["friction"]: its map is fed forward and its slow rows' Coulomb level picks the frequency."""
    friction = friction_map(done["friction"], f"axis{node}/friction.json")
    slow = np.abs(friction.speeds_rad_s) == np.min(np.abs(friction.speeds_rad_s))
    centre = float(np.mean(friction.theta_rad[[0, -1]]))
    oscillation = for_friction(settings.oscillation, axis.model_inertia_kg_m2(centre), axis.gear,
                               float(np.mean(np.abs(friction.tau_nm[slow]))))
    report = oscillation_experiment(axis, oscillation, out, model_path(out.parent, node),
                                    friction=friction, centre_rad=centre)
    omega = report["chosen_omega_rad_s"]
    frequency = omega / (2 * np.pi)
    data, sidecar = read_recording(out / f"oscillation_{frequency:g}hz.csv")
    meta = sidecar["settings"]
    start = meta["full_amplitude_from_s"]
    traced = window(data, start, start + meta["periods"] * 2 * np.pi / omega)
    mean, error, periods = inertia_per_period(traced["t_s"] - start, traced["tau_nm"],
                                              traced["theta_rad"] - meta["theta_0_rad"], omega, axis.gear)
    return {"inertia_kg_m2": mean, "inertia_std_kg_m2": error, "periods": periods, "chosen_omega_rad_s": omega,
            "eq_2_26_per_sample_kg_m2": report["inertia_kg_m2"], "table": report["table"]}


def _friction(axis, settings: SessionSettings, out: Path, node: int, done: dict) -> dict:
    passes = run_map(axis, settings.friction, out)
    maps = {name: averaged_over(p.friction, FRICTION_WINDOW_S) for name, p in passes.items()}
    grid = friction_grid(list(maps.values()))
    figures.friction_figure(maps, out / "friction_map.png",
                            f"Friction map: torque per 0.109 deg, averaged over {FRICTION_WINDOW_S * 1e3:g} ms of motion")
    return {**grid.as_dict(), "standard_error_nm": float(np.sqrt(np.mean(grid.standard_error_nm() ** 2)))}


def _pendulum(axis, settings: SessionSettings, out: Path, node: int, done: dict) -> dict:
    return run_free_swing(axis, settings.pendulum[node], out).as_dict()


STEP_RUNS = {"prbs": _prbs, "oscillation": _oscillation, "friction": _friction, "pendulum": _pendulum}


def write_models(state: SessionState, gears: dict) -> dict:
    """DIR/axisN.yaml for every axis whose identification is complete; node -> path."""
    written = {}
    for node, results in state.axes.items():
        if not {"prbs", "oscillation", "friction"} <= set(results):
            continue
        loop = results["prbs"]["current_loop"]
        current_loop = {key: loop[key] for key in ("num", "den", "poles", "zeros", "gain", "discrete") if key in loop}
        friction = {key: results["friction"][key] for key in ("bin_width_rad", "theta_rad", "speeds_rad_s",
                                                               "tau_nm", "std_nm")}
        path = model_path(state.out_dir, node)
        path.unlink(missing_ok=True)   # whole from this session's results, never merged with an older file
        update_axis_model(path, inertia=results["oscillation"]["inertia_kg_m2"], gear=gears[node],
                          current_loop=current_loop,
                          identified={"current_loop": f"{loop['method'].upper()} order {loop['order']} (PRBS)",
                                      "inertia": "oscillation torque, rigid-body fit (Eq. 2.25), "
                                                 f"omega = {results['oscillation']['chosen_omega_rad_s']:.4g} rad/s",
                                      "friction": "constant-speed runs, both ways, two speeds"})
        data = read_axis_model(path)   # the friction map is a grid over speeds, not ident friction's one run
        data["friction"] = friction
        write_whole(path, HEADER + yaml.safe_dump(data, sort_keys=False))
        written[node] = path
    return written


def write_rig_file(rig_data: dict, models: dict, out_dir: Path, base_dir: Path) -> Path:
    """DIR/rig.yaml: the input rig file with each identified axis pointing at its model file.

    An axis keeps its name, gear and limits and loses inertia/tau_ext (its model file
    gives them); relative paths of the input (eds, other model files) are made to
    point from DIR to where they pointed from the input's folder.
    """
    data = json.loads(json.dumps(rig_data))    # a deep copy of plain YAML data
    if isinstance(data.get("eds"), str) and not Path(data["eds"]).is_absolute():
        data["eds"] = str((base_dir / data["eds"]).resolve())
    for entry in data["axes"]:
        node = entry["node_id"]
        if node in models:
            for key in ("inertia", "tau_ext"):
                entry.pop(key, None)
            entry["model_file"] = models[node].name
        elif isinstance(entry.get("model_file"), str) and not Path(entry["model_file"]).is_absolute():
            entry["model_file"] = str((base_dir / entry["model_file"]).resolve())
    return write_whole(out_dir / "rig.yaml", "# written by axisrig session: each axis uses its identified model\n"
                       + yaml.safe_dump(data, sort_keys=False))


def summary_json(state: SessionState, truth: dict | None) -> dict:
    """The `--json` object's `axes`, by node: `inertia_kg_m2` (and `inertia_std_kg_m2`), `current_loop`
    (`poles`, `zeros` in rad/s, `gain`, each with its `*_std`), `friction_map` (a grid over angle and
    speed with `standard_error_nm`), 1 sigma each, and the truth beside them on a simulated rig."""
    axes = {}
    for node, results in state.axes.items():
        entry = {"steps": sorted(results)}
        if "oscillation" in results:
            o = results["oscillation"]
            entry["inertia_kg_m2"], entry["inertia_std_kg_m2"] = o["inertia_kg_m2"], o["inertia_std_kg_m2"]
        if "prbs" in results:
            loop = results["prbs"]["current_loop"]
            entry["current_loop"] = {key: loop.get(key) for key in
                                     ("poles", "zeros", "gain", "poles_std_rad_s", "zeros_std_rad_s", "gain_std",
                                      "fit_percent", "method", "order", "chosen_because")}
            entry["current_loop"]["models"] = results["prbs"]["models"]
        if "friction" in results:
            f = results["friction"]
            entry["friction_map"] = {key: f[key] for key in ("theta_rad", "speeds_rad_s", "tau_nm", "std_nm")}
            entry["friction_map"]["standard_error_nm"] = f["standard_error_nm"]
        if "pendulum" in results:
            entry["pendulum"] = results["pendulum"]
        if truth and node in truth:
            entry["truth"] = compare(entry, truth[node])
        axes[str(node)] = entry
    return axes


def compare(entry: dict, truth: dict) -> dict:
    """The simulated rig's true values and the identified ones' relative errors."""
    out = {"inertia_kg_m2": truth["inertia_kg_m2"], "current_loop_poles": truth["poles"],
           "current_loop_zeros": truth["zeros"]}
    if "inertia_kg_m2" in entry:
        out["inertia_error"] = entry["inertia_kg_m2"] / truth["inertia_kg_m2"] - 1
    poles = entry.get("current_loop", {}).get("poles")
    if poles and all(isinstance(p, float) for p in poles) and len(poles) == len(truth["poles"]):
        out["pole_errors"] = (np.sort(poles) / np.sort(truth["poles"]) - 1).tolist()
    if "friction_map" in entry:
        f = entry["friction_map"]
        theta, speeds = np.asarray(f["theta_rad"]), np.asarray(f["speeds_rad_s"])
        true_map = np.array([truth["friction"](theta, np.full_like(theta, s)) for s in speeds])
        error = np.asarray(f["tau_nm"]) - true_map
        out["friction_rms_error_nm"] = float(np.sqrt(np.mean(error ** 2)))
        out["friction_amplitude_nm"] = float(np.max(np.abs(true_map)))
        out["friction_relative_error"] = out["friction_rms_error_nm"] / out["friction_amplitude_nm"]
    return out


def check_summary(results: dict) -> dict:
    """Peak following error per feedforward (rad) and the ratios must-show 2 asks for."""
    peak = {name: r["max_following_error_rad"] for name, r in results.items()}
    return {"peak_following_error_rad": peak,
            "identified_over_default": peak["identified"] / peak["default"],
            "identified_over_none": peak["identified"] / peak["none"],
            "per_axis": {name: r["per_axis"] for name, r in results.items()},
            "models": {name: r["model"] for name, r in results.items()},
            "stopped_by": {name: r["stopped_by"] for name, r in results.items()}}


def run_session(rig, config, rig_data: dict, settings: SessionSettings, out_dir: Path, base_dir: Path,
                truth: dict | None = None, redo: bool = False, say: Callable[[str], None] = lambda line: None) -> dict:
    """The whole session on an open rig (see the module doc); returns the `--json` object.

    The report and DIR/session.json are written however the session ends: an
    interruption (Ctrl-C, a drive or the bus gone) leaves the finished steps'
    recordings and results, and a report of what was done, then propagates.
    """
    from drives.config import load_config

    from ident.drive_axis import DriveAxis
    from ident.feedforward_check import check_move
    from ident.session_report import write_report

    out_dir = Path(out_dir)
    state = SessionState(out_dir)
    rig_file = None
    try:
        run_axis_steps({node: DriveAxis(rig, node) for node in config.node_ids}, settings, state, redo, say)
        models = write_models(state, {a.node_id: a.gear for a in config.axes})
        rig_file = write_rig_file(rig_data, models, out_dir, base_dir)
        if set(models) == set(config.node_ids):
            say("check move: no feedforward, the default model, the identified one")
            identified = replace(load_config(rig_file), bus=config.bus)
            state.check = check_summary(check_move(rig, identified, settings.check.start_rad, settings.check.to_rad))
        state.status = "complete"
    except BaseException as error:
        state.status = f"interrupted: {type(error).__name__}{': ' + str(error) if str(error) else ''}"
        raise
    finally:
        axes = summary_json(state, truth)
        report = out_dir / "report.md"
        result = {"status": state.status, "axes": axes, "rig_file": str(rig_file) if rig_file else None,
                  "report": str(report), "check": state.check}
        write_whole(out_dir / "session.json", json.dumps(result, indent=1) + "\n")
        write_report(report, state.status, axes, state.check, state.taken, state.reused, rig_file, truth is not None)
    return result
