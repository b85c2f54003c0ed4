"""`axisrig ident ...`: identification fits, d2c, inertia and experiments."""
from __future__ import annotations

import json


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


def _print(result: dict, as_json: bool) -> None:
    if as_json:
        print(json.dumps(result, indent=2))
        return
    for key, value in result.items():
        print(f"{key}: {value}")


def run_fit(args) -> int:
    from ident.report import fit_files

    result = fit_files(args.input, args.h, args.method, args.order, args.instruments, args.validate,
                       args.torque_constant, args.instrument_order)
    _print(result, args.json)
    return 0


def run_d2c(args) -> int:
    from ident.d2c import d2c_zoh
    from ident.report import continuous_dict

    model = d2c_zoh(_numbers(args.num), _numbers(args.den), args.h, scale=args.torque_constant)
    _print(continuous_dict(model), args.json)
    return 0


def run_pendulum(args) -> int:
    from axisrig.errors import UserError
    from ident.pendulum import StopwatchRun, inertia_from_omega, inertia_from_stopwatch

    times, counts = args.time or [], args.oscillations or []
    if args.omega is not None:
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
    fit.add_argument("--torque-constant", type=float, default=1.0,
                     help="scale of the continuous output, e.g. MOTOR_TORQ_CONST 0.4884 Nm/A for torque")
    fit.add_argument("--json", action="store_true")
    fit.set_defaults(run=run_fit)

    d2c = commands.add_parser("d2c", help="exact ZOH discrete-to-continuous conversion of num(z)/den(z)")
    d2c.add_argument("--num", nargs="+", required=True, help="numerator, descending powers of z")
    d2c.add_argument("--den", nargs="+", required=True, help="denominator, descending powers of z")
    d2c.add_argument("--h", type=float, required=True, help="sample time, s")
    d2c.add_argument("--torque-constant", type=float, default=1.0, help="output scale (Nm/A)")
    d2c.add_argument("--json", action="store_true")
    d2c.set_defaults(run=run_d2c)

    pendulum = commands.add_parser("pendulum", help="inertia from pendulum timings (or an eigenfrequency)")
    pendulum.add_argument("--time", type=float, action="append", help="total time T of one run, s (repeat)")
    pendulum.add_argument("--oscillations", type=float, action="append", help="oscillations N of that run")
    pendulum.add_argument("--omega", type=float, help="eigenfrequency, rad/s, instead of timings")
    pendulum.add_argument("--omega-std", type=float, default=0.0, help="std of --omega, rad/s")
    pendulum.add_argument("--stopwatch-std", type=float, default=0.1, help="std of one hand timing, s")
    pendulum.add_argument("--mass", type=float, required=True, help="mass of the arm, kg")
    pendulum.add_argument("--l-mass", type=float, required=True, help="pivot to centre of mass, m")
    pendulum.add_argument("--json", action="store_true")
    pendulum.set_defaults(run=run_pendulum)
