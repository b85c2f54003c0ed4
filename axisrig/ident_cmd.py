"""`axisrig ident ...`: identification fits, d2c, inertia and experiments."""
from __future__ import annotations

import contextlib
import json
import os
import sys

from axisrig.arg_types import finite_number, positive_number
from axisrig.drives_cmd import bus_errors, open_rig


def _numbers(items: list[str]) -> list[float]:
    """--num 0.1915 -0.1770 or --num 0.1915,-0.1770."""
    from ident.errors import BadDataError

    values = []
    for item in items:
        for part in item.split(","):
            if part.strip():
                try:
                    values.append(float(part))
                except ValueError:
                    raise BadDataError(f"coefficient {part!r} is not a number") from None
    return values


def _print(result: dict, as_json: bool, lines=None) -> None:
    """--json: the whole result; else `lines(result)` (a short summary), or key: value for a flat result."""
    if as_json:
        print(json.dumps(result, indent=2))
        return
    if lines is not None:
        print("\n".join(lines(result)))
        return
    for key, value in result.items():
        print(f"{key}: {value}")


def _roots(values) -> str:
    return ", ".join(f"{v:.5g}" if isinstance(v, float) else f"{v[0]:.4g}{v[1]:+.4g}j" for v in values) or "none"


def _continuous_lines(c: dict) -> list[str]:
    if "error" in c:
        return [f"  no continuous model: {c['error']}"]
    return [f"  G(s): poles {_roots(c['poles'])} rad/s, zeros {_roots(c['zeros'])}, gain {c['gain']:.5g}"]


def _tests(t: dict) -> str:
    word = lambda ok: "pass" if ok else "FAIL"  # noqa: E731
    return (f"fit {t['fit_percent']:.1f} %, autocorr 95/99 % {word(t['autocorr_pass_95'])}/{word(t['autocorr_pass_99'])}, "
            f"crosscorr 95/99 % {word(t['crosscorr_pass_95'])}/{word(t['crosscorr_pass_99'])}")


def _fit_lines(r: dict) -> list[str]:
    return [f"{r['method'].upper()} order {r['order']}: a = {_roots(r['a'])}, b = {_roots(r['b'])}, DC gain {r['dc_gain']:.5g}",
            *_continuous_lines(r["continuous"]), f"  {_tests(r['tests'])} (on {r['validated_on']})"]


def _d2c_lines(c: dict) -> list[str]:
    return [f"num(s) = {_roots(c['num'])}", f"den(s) = {_roots(c['den'])}", *_continuous_lines(c)]


def _prbs_lines(r: dict) -> list[str]:
    from ident.prbs_session import chosen_entry

    lines = [f"{'model':>7} {'poles (rad/s)':<48} {'fit %':>6}  residual tests (99 %)"]
    for m in r["models"]:
        poles = _roots(m["continuous"]["poles"][:3]) + (" ..." if len(m["continuous"].get("poles", [])) > 3 else "") \
            if "poles" in m["continuous"] else "no continuous model"
        t = m["tests"]
        lines.append(f"{m['method'].upper():>4} {m['order']:<2} {poles:<48} {t['fit_percent']:>6.1f}  "
                     f"auto {'pass' if t['autocorr_pass_99'] else 'FAIL'}, cross {'pass' if t['crosscorr_pass_99'] else 'FAIL'}")
    chosen = chosen_entry(r)
    lines += [f"chosen: {chosen['method'].upper()} order {chosen['order']} ({r['chosen']['because']})",
              *_continuous_lines(chosen["continuous"]), f"model file: {r['model_file']}"]
    return lines


def _oscillation_lines(r: dict) -> list[str]:
    lines = [f"{'omega rad/s':>12} {'A rad':>9} {'E[I] kg m^2':>12} {'std I':>9} {'samples':>8}"]
    lines += [f"{row['omega_rad_s']:>12.4g} {row['A_rad']:>9.4g} {row['E_I']:>12.5g} {row['V_I'] ** 0.5:>9.2g} "
              f"{row['samples']:>8d}" for row in r["table"]]
    return lines + [f"inertia {r['inertia_kg_m2']:.5g} kg m^2 (lowest variance, omega {r['chosen_omega_rad_s']:.4g} rad/s)",
                    f"model file: {r['model_file']}"]


def _friction_lines(r: dict) -> list[str]:
    lines = [f"feedback torque rms, {name}: {value * 1e3:.2f} mNm" for name, value in r["feedback_rms_nm"].items()]
    return lines + [f"low-speed feedforward reduces it by {100 * r['reduction_low']:.0f} % (low speed), "
                    f"{100 * r['reduction_high']:.0f} % (high speed)",
                    f"feedforward table: {len(r['feedforward_table']['theta_rad'])} bins; model file: {r['model_file']}"]


def run_fit(args) -> int:
    from ident.report import fit_files

    from axisrig.errors import UserError

    columns = tuple(name.strip() for name in args.columns.split(","))
    if len(columns) != 2:
        raise UserError(f"ident fit: --columns is {args.columns!r}; give two names, input,output")
    result = fit_files(args.input, args.h, args.method, args.order, args.instruments, args.validate,
                       args.torque_constant, args.instrument_order, columns, args.align)
    _print(result, args.json, _fit_lines)
    return 0


def run_d2c(args) -> int:
    from ident.d2c import d2c_zoh
    from ident.report import continuous_dict

    model = d2c_zoh(_numbers(args.num), _numbers(args.den), args.h, scale=args.torque_constant)
    _print(continuous_dict(model), args.json, _d2c_lines)
    return 0


def run_pendulum(args) -> int:
    from axisrig.errors import UserError
    from ident.pendulum import StopwatchRun, inertia_from_omega, inertia_from_stopwatch, inertia_from_swing
    from ident.signals import load_columns

    times, counts = args.time or [], args.oscillations or []
    if args.sim or args.config:
        return _run_free_swing(args)
    if args.swing is not None:
        result = inertia_from_swing(*load_columns(args.swing, ["t_s", "theta_rad"]), args.mass, args.l_mass)
    elif args.omega is not None:
        if times or counts:
            raise UserError("ident pendulum: give either --omega or --time/--oscillations, not both")
        result = inertia_from_omega(args.omega, args.mass, args.l_mass, args.omega_std)
    else:
        if not times or len(times) != len(counts):
            raise UserError(
                f"ident pendulum: {len(times)} --time and {len(counts)} --oscillations given; "
                "give one --oscillations for every --time (or --omega)"
            )
        runs = [StopwatchRun(t, n) for t, n in zip(times, counts)]
        result = inertia_from_stopwatch(runs, args.mass, args.l_mass, args.stopwatch_std)
    _print(result.as_dict(), args.json)
    return 0


class _ProgressBar:
    """A one-line bar on stderr, redrawn when the percentage changes (long experiments show progress)."""

    width = 30

    def __init__(self):
        self.shown = -1

    def __call__(self, done: int, total: int) -> None:
        percent = 100 * done // max(total, 1)
        if percent == self.shown:
            return
        self.shown = percent
        filled = self.width * percent // 100
        end = "\n" if percent >= 100 else ""
        print(f"\r[{'#' * filled}{'.' * (self.width - filled)}] {percent:3d} %", end=end, file=sys.stderr, flush=True)

    def close(self) -> None:
        """End the bar's line if the experiment stopped before 100 %."""
        if 0 <= self.shown < 100:
            print(file=sys.stderr)


@contextlib.contextmanager
def _experiment_axis(args, check=lambda axis_config: None):
    """The ExperimentAxis of --axis on the rig of --config, or on the in-process simulated rig (--sim).
    check(the axis' AxisConfig) refuses the experiment's settings before --out is made and the rig opens."""
    from axisrig.errors import UserError
    from axisrig.out_folder import out_folder
    from drives.config import default_config, load_config
    from ident.drive_axis import DriveAxis

    config = load_config(args.config) if args.config else default_config()
    if args.axis not in config.node_ids:   # as stream and drives: the IRB 340's axes 1-4 without a rig file
        raise UserError(f"ident {args.ident_command}: --axis {args.axis} is not one of the rig's nodes {config.node_ids}")
    check(config.axis(args.axis))
    if not args.config:   # that axis alone: the experiment moves no other
        config = default_config(node_ids=(args.axis,))
    # the folder before the axis moves: a file in the way is refused
    with out_folder("--out", args.out), open_rig(args, config, channel=f"axisrig-ident-{os.getpid()}") as rig:
        yield DriveAxis(rig, args.axis)


def _run_experiment(args, experiment, settings, lines, check) -> int:
    from pathlib import Path

    from ident.experiment_axis import no_progress

    out = Path(args.out)
    model_path = out / f"axis{args.axis}.yaml"
    bar = _ProgressBar() if sys.stderr.isatty() else None   # progress on a terminal only
    with _experiment_axis(args, check) as axis:
        try:
            report = experiment(axis, settings, out, model_path, bar or no_progress)
        finally:
            if bar is not None:
                bar.close()
    report["model_file"] = str(model_path)
    _print(report, args.json, lines)
    return 0


@bus_errors
def run_prbs(args) -> int:
    from ident.drive_axis import DriveAxis
    from ident.experiments import prbs_experiment
    from ident.prbs_session import PrbsSettings

    settings = PrbsSettings(amplitude_nm=args.amplitude, hold_samples=args.hold, samples=args.samples,
                            records=args.records, seed=args.seed)
    return _run_experiment(args, prbs_experiment, settings, _prbs_lines,
                           lambda axis_config: settings.checked(DriveAxis.cycle_s))


@bus_errors
def run_oscillation(args) -> int:
    from ident.experiments import oscillation_experiment
    from ident.oscillation_session import OscillationSettings

    settings = OscillationSettings(amplitude_rad=args.amplitude, frequencies_hz=tuple(args.frequencies),
                                   periods=args.periods)
    return _run_experiment(args, oscillation_experiment, settings, _oscillation_lines,
                           lambda axis_config: settings.check())


@bus_errors
def run_friction(args) -> int:
    from ident.experiments import friction_experiment
    from ident.friction_session import FrictionSettings

    settings = FrictionSettings(start_rad=args.start, end_rad=args.end, low_speed_rad_s=args.low_speed,
                                high_speed_rad_s=args.high_speed)
    return _run_experiment(args, friction_experiment, settings, _friction_lines,
                           lambda axis_config: _check_friction(args, settings, axis_config))


def _check_friction(args, settings, axis_config) -> None:
    """The passes' range and speeds within the axis' limits, the flag named (else the stream refuses a
    sample of the motion once the rig has started)."""
    from axisrig.errors import UserError

    limits = axis_config.limits
    lower, upper = ("--start", "--end") if args.start <= args.end else ("--end", "--start")
    low, high = settings.travel_rad()
    for flag, reach, inside in ((lower, low, low >= limits.position_min), (upper, high, high <= limits.position_max)):
        if not inside:
            raise UserError(f"ident friction: {flag} = {getattr(args, flag[2:]):g}: the passes run to {reach:g} rad "
                            f"with their {settings.run_up_rad:g} rad run-up, outside the position limits "
                            f"[{limits.position_min:g}, {limits.position_max:g}] rad of axis {args.axis}")
    top = limits.omega_max if args.end > args.start else -limits.omega_min
    if not args.high_speed <= top:
        raise UserError(f"ident friction: --high-speed = {args.high_speed:g}: above the axis' velocity limit "
                        f"{top:g} rad/s towards --end")
    settings.check()


@bus_errors
def _run_free_swing(args) -> int:
    from pathlib import Path

    from ident.model_file import update_axis_model
    from ident.pendulum_session import SwingSettings, run_free_swing

    settings = SwingSettings(mass_kg=args.mass, l_mass_m=args.l_mass, start_rad=args.start_angle,
                             swing_s=args.swing_time)
    settings.check()   # before the rig starts and --out is made
    with _experiment_axis(args) as axis:
        result = run_free_swing(axis, settings, args.out)
    report = result.as_dict()
    if args.model_inertia:
        model_path = Path(args.out) / f"axis{args.axis}.yaml"
        update_axis_model(model_path, inertia=result.I_pivot,
                          identified={"inertia": f"free swing, omega_e = {result.omega_e:.5g} rad/s"})
        report["model_file"] = str(model_path)
    _print(report, args.json)
    return 0


def _rig_arguments(parser) -> None:
    parser.add_argument("--config", help="rig configuration YAML (default: the IRB 340 defaults)")
    parser.add_argument("--sim", action="store_true", help="run on the simulated rig, in-process")
    parser.add_argument("--axis", type=int, default=1, help="node id of the axis")
    parser.add_argument("--out", default="ident-out", help="directory for recordings, report, figures, axis model")


def _experiment_parser(commands, name: str, help_text: str, run):
    parser = commands.add_parser(name, help=help_text)
    _rig_arguments(parser)
    parser.add_argument("--json", action="store_true")
    parser.set_defaults(run=run)
    return parser


def register(subparsers) -> None:
    parser = subparsers.add_parser("ident", help="identify an axis: fits, d2c, inertia, experiments")
    commands = parser.add_subparsers(dest="ident_command", required=True, parser_class=type(parser))

    fit = commands.add_parser("fit", help="ARX fit (LS or IV) of a u,y CSV record, validated, with its ZOH d2c")
    fit.add_argument("--input", required=True, help="CSV with header u,y (LS data; IV: the instrument-model data)")
    fit.add_argument("--h", type=float, required=True, help="sample time, s (thesis: 1e-4)")
    fit.add_argument("--method", choices=("ls", "iv"), default="ls")
    fit.add_argument("--order", type=int, required=True)
    fit.add_argument("--instruments", help="IV: second data set on which the instruments are simulated and the "
                                           "IV estimate is made (default: --input)")
    fit.add_argument("--instrument-order", type=int, default=30, help="order of the LS instrument model")
    fit.add_argument("--validate", help="CSV u,y for the residual tests (default: the fit data)")
    fit.add_argument("--torque-constant", type=positive_number, default=1.0,
                     help="scale of the continuous output, e.g. MOTOR_TORQ_CONST 0.4884 Nm/A for torque")
    fit.add_argument("--columns", default="u,y", help="input,output column names (a recording: tau_ref_nm,tau_nm)")
    fit.add_argument("--align", action="store_true",
                     help="move the output one sample later where it responds to the same sample's input")
    fit.add_argument("--json", action="store_true")
    fit.set_defaults(run=run_fit)

    d2c = commands.add_parser("d2c", help="exact ZOH discrete-to-continuous conversion of num(z)/den(z)")
    d2c.add_argument("--num", nargs="+", required=True, help="numerator, descending powers of z")
    d2c.add_argument("--den", nargs="+", required=True, help="denominator, descending powers of z")
    d2c.add_argument("--h", type=float, required=True, help="sample time, s")
    d2c.add_argument("--torque-constant", type=positive_number, default=1.0, help="output scale (Nm/A)")
    d2c.add_argument("--json", action="store_true")
    d2c.set_defaults(run=run_d2c)

    from ident.friction_session import FrictionSettings
    from ident.oscillation_session import OscillationSettings
    from ident.prbs_session import PrbsSettings

    prbs = _experiment_parser(commands, "prbs", "PRBS torque excitation, LS/IV fits of the current loop", run_prbs)
    defaults = PrbsSettings()
    prbs.add_argument("--amplitude", type=float, default=defaults.amplitude_nm, help="tau_amp, Nm")
    prbs.add_argument("--hold", type=int, default=defaults.hold_samples, help="samples of 0.1 ms per PRBS bit")
    prbs.add_argument("--samples", type=int, default=defaults.samples, help="samples per record")
    prbs.add_argument("--records", type=int, default=defaults.records)
    prbs.add_argument("--seed", type=int, default=defaults.seed, help="PRBS register start state")

    oscillation = _experiment_parser(commands, "oscillation", "inertia from a sinusoidal oscillation (Eq. 2.26)",
                                     run_oscillation)
    defaults = OscillationSettings()
    oscillation.add_argument("--amplitude", type=float, default=defaults.amplitude_rad, help="rad (arm)")
    oscillation.add_argument("--frequencies", type=float, nargs="+", default=list(defaults.frequencies_hz), help="Hz")
    oscillation.add_argument("--periods", type=int, default=defaults.periods, help="periods evaluated per frequency")

    friction = _experiment_parser(commands, "friction", "friction maps at low and high speed, feedforward table",
                                  run_friction)
    defaults = FrictionSettings()
    friction.add_argument("--start", type=finite_number, default=defaults.start_rad, help="rad (arm)")
    friction.add_argument("--end", type=finite_number, default=defaults.end_rad, help="rad (arm)")
    friction.add_argument("--low-speed", type=float, default=defaults.low_speed_rad_s, help="rad/s (arm)")
    friction.add_argument("--high-speed", type=float, default=defaults.high_speed_rad_s, help="rad/s (arm)")

    pendulum = commands.add_parser("pendulum", help="inertia from pendulum timings, an eigenfrequency, a recorded "
                                                     "swing (--swing), or a free-swing experiment (--sim/--config)")
    pendulum.add_argument("--time", type=float, action="append", help="total time T of one run, s (repeat)")
    pendulum.add_argument("--oscillations", type=float, action="append", help="oscillations N of that run")
    pendulum.add_argument("--omega", type=float, help="eigenfrequency, rad/s, instead of timings")
    pendulum.add_argument("--omega-std", type=float, default=0.0, help="std of --omega, rad/s")
    pendulum.add_argument("--stopwatch-std", type=float, default=0.1, help="std of one hand timing, s")
    pendulum.add_argument("--swing", help="CSV with columns t_s, theta_rad of a free swing (e.g. a recording)")
    _rig_arguments(pendulum)
    pendulum.add_argument("--start-angle", type=float, default=0.1, help="experiment: release angle, rad")
    pendulum.add_argument("--swing-time", type=float, default=10.0, help="experiment: seconds traced")
    pendulum.add_argument("--model-inertia", action="store_true",
                          help="experiment: write I_pivot as the inertia of the axis-model file")
    pendulum.add_argument("--mass", type=float, required=True, help="mass of the arm, kg")
    pendulum.add_argument("--l-mass", type=float, required=True, help="pivot to centre of mass, m")
    pendulum.add_argument("--json", action="store_true")
    pendulum.set_defaults(run=run_pendulum)
