"""`axisrig robot ik|fk|jacobian|dynamics|workspace`: the FlexPicker's kinematics and dynamics from the command line.

Every command takes `--robot FILE` (default examples/flexpicker.yaml) and `--json`;
ik, fk, jacobian and dynamics also `--batch FILE.jsonl`, one object per line keyed by
the flags' names ({"xyz": [x, y, z]}, {"joints": [...]}, {"xyz": .., "vel": .., "acc": ..}).
"""
from __future__ import annotations

import json

import numpy as np

import robot
from axisrig.batch import check_keys, run_batch
from axisrig.errors import UserError
from robot.workspace import axis_view_ranges, plot_axis_view

# command -> (flag, metavar, help, how many numbers or None for optional scalars)
INPUTS = {
    "ik": [("xyz", "X,Y,Z", "plate position (m)", 3), ("phi", "RAD", "tool angle, the rotational axis (rad)", None)],
    "fk": [("joints", "T1,T2,T3[,PHI]", "joint angles (rad)", (3, 4))],
    "jacobian": [("xyz", "X,Y,Z", "plate position (m)", 3)],
    "dynamics": [("xyz", "X,Y,Z", "plate position (m)", 3), ("vel", "VX,VY,VZ", "plate velocity (m/s)", 3),
                 ("acc", "AX,AY,AZ", "plate acceleration (m/s^2)", 3),
                 ("phi", "RAD", "tool angle (rad); default 0", None),
                 ("phi_vel", "RAD/S", "tool angular velocity (rad/s); default 0", None),
                 ("phi_acc", "RAD/S2", "tool angular acceleration (rad/s^2); default 0", None)],
}
REQUIRED = {"ik": ["xyz"], "fk": ["joints"], "jacobian": ["xyz"], "dynamics": ["xyz", "vel", "acc"]}


def register(subparsers) -> None:
    parser = subparsers.add_parser("robot", help="FlexPicker kinematics and rigid-body dynamics (robot file)")
    commands = parser.add_subparsers(dest="robot_command", required=True)
    for name, inputs in INPUTS.items():
        sub = commands.add_parser(name, help=SOLVERS[name].__doc__.splitlines()[0])
        for flag, metavar, text, _ in inputs:
            sub.add_argument("--" + flag.replace("_", "-"), dest=flag, metavar=metavar, help=text)
        _common(sub)
        sub.add_argument("--batch", metavar="FILE.jsonl", help="one case per line; one JSON result per line")
        sub.set_defaults(run=run)
    sub = commands.add_parser("workspace", help="ranges of I_i and tau_ext_i over the workspace (table, plot)")
    _common(sub)
    sub.add_argument("--plot", metavar="FILE.png", help="maps of axis 1's inertia and gravity torque")
    sub.set_defaults(run=run_workspace)


def _common(sub) -> None:
    sub.add_argument("--robot", metavar="FILE", help="robot file (YAML); default examples/flexpicker.yaml")
    sub.add_argument("--json", action="store_true", help="print one JSON object")


def run(args) -> int:
    model = robot.load_robot(args.robot)
    command = args.robot_command
    solve = SOLVERS[command]
    if args.batch:
        given = [flag for flag, *_ in INPUTS[command] if getattr(args, flag) is not None]
        if given:
            raise UserError(f"--batch takes its cases from the file; drop --{given[0].replace('_', '-')}")
        return run_batch(args.batch, lambda case: solve(model, _inputs(command, case, "")))
    result = solve(model, _inputs(command, vars(args), "--"))
    print(json.dumps(result) if args.json else HUMAN[command](result))
    return 0


def _inputs(command: str, given: dict, prefix: str) -> dict:
    """The command's numbers from the flags (prefix "--") or a batch line (no prefix); names the bad one."""
    known = {flag for flag, *_ in INPUTS[command]}
    if not prefix:
        check_keys(given, known | {"id"}, f"robot {command}")
    values = {}
    for flag, metavar, text, count in INPUTS[command]:
        name = prefix + flag.replace("_", "-") if prefix else flag
        value = given.get(flag)
        if value is None:
            if flag in REQUIRED[command]:
                raise UserError(f"{name} is required ({metavar}: {text})")
            continue
        values[flag] = _numbers(name, value, metavar, count)
    return values


def _numbers(name: str, value, metavar: str, count):
    parts = value.split(",") if isinstance(value, str) else (value if isinstance(value, list) else [value])
    try:
        # a JSON true is no length: float(True) would quietly make it 1
        numbers = [float(part) for part in parts if not isinstance(part, bool)]
    except (TypeError, ValueError):
        numbers = []
    if len(numbers) != len(parts):
        numbers = []
    counts = (1,) if count is None else (count if isinstance(count, tuple) else (count,))
    if len(numbers) not in counts or not all(np.isfinite(numbers)):
        raise UserError(f"{name} = {value!r}: must be {' or '.join(map(str, counts))} finite number(s) {metavar}")
    return numbers[0] if count is None else np.array(numbers)


def _geometry(model) -> dict:
    g = model.geometry
    return {"r0_m": g.r0_m, "r1_m": g.r1_m, "r2_m": g.r2_m, "r3_m": g.r3_m, "beta_rad": g.beta_rad}


def solve_ik(model, given: dict) -> dict:
    """joints of a plate position (elbow out)"""
    joints = robot.ik(model, given["xyz"], given.get("phi"))
    return {"xyz_m": given["xyz"].tolist(), "joints_rad": joints.tolist(), "geometry": _geometry(model),
            "singularity_distance": robot.singularity_distance(model, given["xyz"])}


def solve_fk(model, given: dict) -> dict:
    """plate position of joint angles"""
    return {"joints_rad": given["joints"].tolist(), "xyz_m": robot.fk(model, given["joints"]).tolist()}


def solve_jacobian(model, given: dict) -> dict:
    """dtheta/dp (3x3, rad/m) at a plate position"""
    return {"xyz_m": given["xyz"].tolist(), "jacobian": robot.jacobian(model, given["xyz"]).tolist(),
            "jacobian_inverse": robot.jacobian_inverse(model, given["xyz"]).tolist(),
            "singularity_distance": robot.singularity_distance(model, given["xyz"])}


def solve_dynamics(model, given: dict) -> dict:
    """arm and motor torques and energy of a plate motion"""
    q, qd, qdd = robot.plate_to_joints(model, given["xyz"], given["vel"], given["acc"], given.get("phi", 0.0),
                                       given.get("phi_vel", 0.0), given.get("phi_acc", 0.0))
    if not (np.all(np.isfinite(qd)) and np.all(np.isfinite(qdd))):
        # else the dynamics' NaN reads as a pose the arms cannot take, at a pose IK just solved
        raise UserError(f"vel = {given['vel'].tolist()}, acc = {given['acc'].tolist()}: the joint rates they need "
                        f"overflow (must give finite joint velocities and accelerations)")
    tau = robot.inverse_dynamics(model, q, qd, qdd)
    return {"joints_rad": q.tolist(), "joint_velocity_rad_s": qd.tolist(), "joint_acceleration_rad_s2": qdd.tolist(),
            "tau_arm_nm": tau.tolist(), "tau_motor_nm": (tau / model.gear_array).tolist(),
            "energy_j": robot.energy(model, q, qd)}


SOLVERS = {"ik": solve_ik, "fk": solve_fk, "jacobian": solve_jacobian, "dynamics": solve_dynamics}


def _listed(values, unit: str) -> str:
    return ", ".join(f"{v:.6g}" for v in values) + f" {unit}"


HUMAN = {
    "ik": lambda r: f"joints {_listed(r['joints_rad'], 'rad')} (singularity distance {r['singularity_distance']:.3f})",
    "fk": lambda r: f"plate at {_listed(r['xyz_m'], 'm')}",
    "jacobian": lambda r: "dtheta/dp (rad/m): " + "; ".join(_listed(row, '') .strip() for row in r["jacobian"]),
    "dynamics": lambda r: (f"tau arm {_listed(r['tau_arm_nm'], 'N m')}; motor {_listed(r['tau_motor_nm'], 'N m')}; "
                           f"energy {r['energy_j']:.6g} J"),
}


def run_workspace(args) -> int:
    model = robot.load_robot(args.robot)
    table = axis_view_ranges(model)
    if args.plot:
        from planner.trajectory import write_whole

        write_whole(args.plot, lambda handle: plot_axis_view(model, handle), binary=True)
        table["plot"] = args.plot
    if args.json:
        print(json.dumps(table))
        return 0
    print(f"over {table['samples']} workspace points (radius {model.workspace.radius_m:g} m, "
          f"y {model.workspace.y_bottom_m:g}..{model.workspace.y_top_m:g} m):")
    print("axis  I_min    I_max    max/min  (kg m^2, arm)   tau_ext_min  tau_ext_max (N m, motor)")
    for axis in table["axes"]:
        i, t = axis["inertia_kg_m2"], axis["tau_ext_nm"]
        print(f"{axis['axis']:>4}  {i['min']:.4f}   {i['max']:.4f}   {i['max_over_min']:.2f}                    "
              f"{t['min']:+.4f}      {t['max']:+.4f}")
    return 0
