"""`axisrig session [--sim] [--config FILE] --out DIR [--json] [--redo]`: identify every axis, use it, report.

The flow is ident/session.py. Prints a short summary per axis (or `--json`:
`axes` by node, `rig_file`, `report`, `check`, `status`); progress on a
terminal only. A check-move stream that a drive stopped or that ended off target
(outside the rig file's in-position window) is one line and exit 1 after the
summary. A drive or bus failure is one line and exit 1, Ctrl-C exit 130;
both leave the finished recordings, DIR/session.json and the report of what
was done, and the next run with the same --out continues from there.
"""
from __future__ import annotations

import json
import os
import sys
from pathlib import Path

import numpy as np

from axisrig.drives_cmd import bus_errors, open_rig, rig_config
from axisrig.out_folder import out_folder


def register(subparsers) -> None:
    parser = subparsers.add_parser("session", help="identify every axis (PRBS, inertia, friction), write the "
                                                   "models, a rig file that uses them, and a report")
    parser.add_argument("--config", help="rig file (default: the IRB 340 rig); its session: section sets the experiments")
    parser.add_argument("--sim", action="store_true", help="run on the simulated rig, in-process (the config's sim: section)")
    parser.add_argument("--out", required=True, help="directory for recordings, models, rig.yaml and report.md")
    parser.add_argument("--redo", action="store_true", help="take every step again, also those already recorded")
    parser.add_argument("--json", action="store_true", help="print the result as one JSON object")
    parser.set_defaults(run=run)


def _rig_data(path: str | None, config) -> tuple[dict, Path]:
    """The rig file as plain data (to write DIR/rig.yaml from), and the folder its paths are relative to.

    Without a rig file: `config`'s axes and in-position window (with --sim the realistic simulated
    rig's, which its encoder noise sets), so a stream of DIR/rig.yaml ends against the same window.
    """
    import yaml

    if path is None:
        return {"in_position_window_increments": config.in_position_window_increments,
                "axes": [{"node_id": a.node_id, "inertia": a.inertia} for a in config.axes]}, Path(".")
    return yaml.safe_load(Path(path).read_text()) or {}, Path(path).parent


def sim_truth(rig_data: dict, node_ids) -> dict:
    """The simulated rig's true values per node (sim_bus' plant), as the report compares them."""
    from sim_bus.config import rig_config

    plants = rig_config({"sim": rig_data.get("sim") or {}}, node_ids=list(node_ids)).axes
    truth = {}
    for node, plant in plants.items():
        def friction(theta, omega, plant=plant):
            # what a constant-speed run needs: friction against the motion, less the external torque
            return np.sign(omega) * plant.coulomb(theta) + plant.viscous_nm_per_rad_s * omega - plant.tau_ext(theta)
        truth[node] = {"inertia_kg_m2": plant.inertia_kg_m2,
                       "poles": sorted([-plant.current_pole_1_rad_s, -plant.current_pole_2_rad_s]),
                       "zeros": [-plant.current_zero_rad_s], "friction": friction}
    return truth


@bus_errors
def run(args) -> int:
    from ident.session import run_session
    from ident.session_config import check_within_limits, session_settings
    from ident.session_report import check_stops

    config = rig_config(args)   # --sim without a rig file: the realistic simulated rig's in-position window
    rig_data, base_dir = _rig_data(args.config, config)
    settings = session_settings(rig_data.get("session"), config.node_ids)
    check_within_limits(settings, config)
    truth = sim_truth(rig_data, config.node_ids) if args.sim or rig_data.get("sim") else None
    terminal = sys.stderr.isatty()
    say = (lambda line: print(line, file=sys.stderr, flush=True)) if terminal else (lambda line: None)
    with out_folder("--out", args.out) as out, open_rig(args, config, channel=f"axisrig-session-{os.getpid()}") as rig:
        result = run_session(rig, rig.config, rig_data, settings, out, base_dir, truth, args.redo, say)
    if args.json:
        print(json.dumps(result))
    else:
        print("\n".join(summary_lines(result)))
    stops = check_stops(result["check"])
    if stops:   # as a stream's: an axis off target (not settled in its window) is never exit 0
        print(f"axisrig: the check move's streams stopped ({'; '.join(stops)}); report in {result['report']}",
              file=sys.stderr)
        return 1
    return 0


def _poles(values) -> str:
    return ", ".join(f"{v:.5g}" if isinstance(v, float) else f"{v[0]:.4g}{v[1]:+.4g}j" for v in values or [])


def summary_lines(result: dict) -> list[str]:
    """A few lines per axis, then the check move and the files (under 40 lines for 4 axes)."""
    lines = []
    for node, entry in result["axes"].items():
        truth = entry.get("truth", {})
        if "inertia_kg_m2" in entry:
            beside = f" (truth {truth['inertia_kg_m2']:.4g}, {100 * truth['inertia_error']:+.2f} %)" if truth else ""
            lines.append(f"axis {node}: inertia {entry['inertia_kg_m2']:.5g} +- {entry['inertia_std_kg_m2']:.2g} "
                         f"kg m^2{beside}")
        else:
            lines.append(f"axis {node}: steps done {', '.join(entry['steps']) or 'none'}")
        loop = entry.get("current_loop")
        if loop:
            beside = f" (truth {_poles(truth['current_loop_poles'])})" if truth else ""
            lines.append(f"  current loop {loop['method'].upper()} {loop['order']}: poles {_poles(loop['poles'])} rad/s"
                         f"{beside}, zeros {_poles(loop['zeros'])}, gain {loop['gain']:.5g}, fit {loop['fit_percent']:.1f} %")
            tests = "; ".join(f"{m['method'].upper()}{m['order']} auto {'pass' if m['autocorr_pass_99'] else 'FAIL'} "
                              f"cross {'pass' if m['crosscorr_pass_99'] else 'FAIL'}"
                              for m in loop["models"] if m["order"] == loop["order"])
            lines.append(f"  residual tests (99 %): {tests}")
        f = entry.get("friction_map")
        if f:
            beside = (f"; rms error {truth['friction_rms_error_nm']:.2g} Nm = "
                      f"{100 * truth['friction_relative_error']:.1f} % of its amplitude") if truth else ""
            lines.append(f"  friction map {len(f['speeds_rad_s'])} speeds x {len(f['theta_rad'])} bins, "
                         f"+- {f['standard_error_nm']:.2g} Nm per bin{beside}")
        p = entry.get("pendulum")
        if p:
            lines.append(f"  free swing: omega_e {p['omega_e']:.5g} rad/s, I_pivot {p['I_pivot']:.5g} kg m^2")
    check = result.get("check")
    if check:
        peak = check["peak_following_error_rad"]
        lines.append(f"check move, peak following error: none {peak['none'] * 1e3:.4f} mrad, default model "
                     f"{peak['default'] * 1e3:.4f} mrad, identified {peak['identified'] * 1e3:.4f} mrad "
                     f"({100 * check['identified_over_default']:.1f} % of default, "
                     f"{100 * check['identified_over_none']:.1f} % of none)")
    lines.append(f"status: {result['status']}")
    lines.append(f"rig file: {result['rig_file']}")
    lines.append(f"report: {result['report']}")
    return lines
