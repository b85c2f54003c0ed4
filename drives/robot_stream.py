"""Streaming a synchronised move of the whole robot (`axisrig stream --sim --robot`): feedforward and plate error.

The four axes get their setpoints in one stream (`Rig.stream`, one SYNC-aligned
start). The torque sent with each setpoint is one of FEEDFORWARDS:

    rigid     the robot's inverse dynamics along the planned motion (`planner.rigid_body`):
              coupling and gravity included
    axis      each axis' own planned torque: I_i(q) q_i'' / G + gravity, the per-axis model
    constant  each axis' I of the rig file, constant: I q_i'' / G (the per-axis practice before the robot)
    none      no torque (position only)

The plate's following error is the distance between the forward kinematics of
the joints the drives report (their trace's actual position) and that of the
joints they were commanded at the same instant (the trace's position demand),
in mm: its peak and rms over the move and the settling after it. A stream that
a drive stops (a following-error fault, 0x6065) is measured up to the stop: from
there on the demand is the drive's quick stop, not the plan, and an error
against it says nothing of the feedforward. Up to the stop the run is the one
that would have gone on, so its peak is a lower bound of the whole run's
(`PlateError.complete` False). That, and not a following-error window widened
for a comparison, is what the report gives: the window is the drive's
protection of the machine, and a feedforward that trips it at these limits is
the finding, not something to configure away.
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

import robot as rb
from drives.errors import TrajectoryError

FEEDFORWARDS = ("rigid", "axis", "constant", "none")


def with_feedforward(kind: str, robot: rb.Robot, trajectories: list, inertias_kg_m2: list[float]) -> list:
    """The trajectories with the torque of the given kind (module docstring); 'none' keeps them (send none)."""
    from planner.rigid_body import joint_motion, with_rigid_body_feedforward

    if kind == "rigid":
        return with_rigid_body_feedforward(robot, trajectories)
    if kind == "constant":
        _, _, qdd = joint_motion(trajectories)
        gear = np.asarray(robot.gear_array, dtype=float)
        return [replace(t, tau=inertias_kg_m2[i] * qdd[:, i] / gear[i]) for i, t in enumerate(trajectories)]
    return trajectories


# A drive's demand off the commanded setpoint by more than this (rad, about 3 increments of a gear-33
# axis' 16-bit encoder; the setpoints' own rounding is half an increment) is no longer the stream's.
DEMAND_OFF_STREAM_RAD = 1e-5


@dataclass(frozen=True)
class PlateError:
    """The plate's following error (mm) over the trace samples at which every drive's demand was the stream's."""

    peak_mm: float
    rms_mm: float
    until_s: float      # drive time of the last sample counted (s)
    complete: bool      # False: a drive stopped the stream (its demand left the setpoints) before the trace's end
    error_mm: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False)   # per trace sample k (setpoint k)

    def summary(self) -> dict:
        return {"peak": self.peak_mm, "rms": self.rms_mm, "until_s": self.until_s, "complete": self.complete}


def plate_following_error_mm(robot: rb.Robot, outcomes: list) -> PlateError | None:
    """|fk(actual joints) - fk(demanded joints)| (mm) over the axes' traces (node order), up to a stop; None untraced.

    Trace sample k (0.4 ms apart) holds the demand of setpoint k, or, sampled within the cycle, the drive's
    interpolation towards it from setpoint k - 1; after the last one the end is held. A demand outside that
    span is no longer the stream's.
    """
    if any(o.trace_time_s is None or "position_rad" not in o.trace for o in outcomes):
        return None
    times = outcomes[0].trace_time_s
    n = min(len(o.trace_time_s) for o in outcomes)
    actual = np.column_stack([o.trace["position_rad"][:n] for o in outcomes])
    demand = np.column_stack([o.trace["position_demand_rad"][:n] for o in outcomes])
    commanded = np.column_stack([o.commanded.theta_rad[np.minimum(np.arange(n), o.commanded.cycles - 1)]
                                 for o in outcomes])
    previous = np.vstack((commanded[:1], commanded[:-1]))
    low = np.minimum(previous, commanded) - DEMAND_OFF_STREAM_RAD
    high = np.maximum(previous, commanded) + DEMAND_OFF_STREAM_RAD
    off = np.flatnonzero(np.any((demand < low) | (demand > high), axis=1))
    counted = int(off[0]) if off.size else n
    if counted == 0:
        return PlateError(float("nan"), float("nan"), 0.0, False)
    error = 1e3 * np.linalg.norm(rb.fk(robot, actual[:counted]) - rb.fk(robot, demand[:counted]), axis=1)
    return PlateError(float(error.max()), float(np.sqrt(np.mean(error ** 2))), float(times[counted - 1]),
                      counted == n, error)


def sim_section(robot_file: str, start_joints: np.ndarray, node_ids) -> dict:
    """The rig file's `sim:` section that makes the simulated axes the robot, standing at start_joints (rad)."""
    return {"sim": {"robot": str(robot_file), "node_ids": list(node_ids),
                    "axes": {node: {"initial_angle_rad": float(q)} for node, q in zip(node_ids, start_joints)}}}


def torque_model(kind: str, robot_file: str, inertia_kg_m2: float, axis_feedforward, drive_lead_s: float) -> str:
    """The stream report's line for one axis: where its torque feedforward came from (FEEDFORWARDS), and the
    axis model file's friction map and current-loop lead that drives.stream adds on top (drives/feedforward.py)."""
    if kind == "none":
        return "no torque feedforward"
    torque = {"rigid": f"rigid-body inverse dynamics of {robot_file}",
              "axis": f"per-axis I(q) q'' / G + gravity of {robot_file}",
              "constant": f"constant inertia {inertia_kg_m2:.4g} kg m^2"}[kind]
    return f"{torque}; {axis_feedforward.describe(None, drive_lead_s)}"


# The synchronised move is planned within the drives' torque and torque-rate limits drawn in by each of
# these in turn, until the feedforward (which adds the coupling the per-axis plan leaves out) keeps them too.
FEEDFORWARD_MARGINS = (0.0, 0.1, 0.2, 0.3, 0.45)


def planned_with_feedforward(plan, kinds, robot: rb.Robot, limits: list, inertias_kg_m2: list[float], h: float,
                             axis_feedforwards: list | None = None):
    """(path, {kind: trajectories}): plan(limits) at the first margin whose rigid-body feedforward, and every kind
    to be sent, keep every axis' tau and u limits (one plan for every kind, so that they compare like with like).

    axis_feedforwards (drives.feedforward.AxisFeedforward per axis, from the rig file's model files): the
    friction the stream adds to every torque it sends counts against the limits too.
    """
    from drives.feedforward import DRIVE_DEFAULTS, applied

    extras = axis_feedforwards or [DRIVE_DEFAULTS] * len(limits)
    for margin in FEEDFORWARD_MARGINS:
        drawn_in = [replace(lim, u_max=lim.u_max * (1 - margin), u_min=lim.u_min * (1 - margin),
                            tau_max=lim.tau_max * (1 - margin), tau_min=lim.tau_min * (1 - margin)) for lim in limits]
        path = plan(drawn_in)
        planned = path.trajectories()
        # the margin is the rigid-body feedforward's whatever is sent, so that every kind streams one plan
        sent = {kind: with_feedforward(kind, robot, planned, inertias_kg_m2) for kind in ("rigid", *kinds)}
        taus = [applied(extra, t).tau if kind != "none" else t.tau
                for kind, trajectories in sent.items() for t, extra in zip(trajectories, extras)]
        if all(lim.tau_min <= tau.min() and tau.max() <= lim.tau_max
               and lim.u_min <= np.diff(tau).min() / h and np.diff(tau).max() / h <= lim.u_max
               for tau, lim in zip(taus, limits * len(sent))):
            return path, {kind: sent[kind] for kind in kinds}
    raise TrajectoryError("--ff", ",".join(kinds), f"leaves the drives' torque limits even with the plan's limits "
                                                   f"drawn in by {FEEDFORWARD_MARGINS[-1]:.0%}")
