"""Does the identified model help? One planned move, streamed with three feedforwards.

All axes move together from `start_rad` to `to_rad` and back, planned with the
identified model (so the move is one the real axes can follow). It is streamed

- `none`: position only, no torque feedforward;
- `default`: the torque the rig file's own model gives for that motion (its
  inertia, no friction) led by the drive's ICTRL_MODEL delay: what the rig did
  before identification;
- `identified`: through the rig file DIR/rig.yaml writes (each axis' model file:
  identified inertia, friction map, current-loop lead; drives/feedforward.py).

Same motion from the same state, so the peak following errors differ only by
the feedforward: each stream starts from a freshly enabled drive (target = the
position actual, the speed loop's integral empty). Otherwise a run inherits what
the last one left: an axis held against Coulomb friction stands still with its
integral anywhere within +-Coulomb (0.075 Nm on the simulated rig), which the
next stream's first milliseconds carry as an unplanned torque (axis 4 of the
simulated IRB 340, 0.028 kg m^2: about 0.4 mrad of following error, more than the
identified feedforward leaves).
"""
from __future__ import annotations

import contextlib

import numpy as np

from drives.feedforward import Profile
from drives.stream import StreamOptions
from drives.trajectory_file import join
from ident.errors import ExperimentConfigError

CHECK_SETTLE_S = 0.2
AT_START_RAD = 1e-5     # an axis this close to the start is not moved there first


@contextlib.contextmanager
def _config(rig, config):
    """The rig streaming as if opened with `config` (same bus and drives, other axis models)."""
    before = rig.config
    rig.config = config
    try:
        yield rig
    finally:
        rig.config = before


def _constant(value, what: str, node: int) -> float:
    if callable(value):
        raise ExperimentConfigError(f"node {node}: the check move needs a constant {what}; the model varies")
    return float(value)


def default_torque(trajectory, identified_model, default_model, node: int) -> np.ndarray:
    """Motor torque (Nm) the default model gives for the trajectory's motion: the acceleration
    gear (tau + tau_ext) / I of the identified model, times the default inertia, less its tau_ext."""
    inertia = _constant(identified_model.inertia, "inertia", node)
    acceleration = identified_model.gear * (np.asarray(trajectory.tau) + _constant(identified_model.tau_ext,
                                                                                   "tau_ext", node)) / inertia
    return (_constant(default_model.inertia, "inertia", node) * acceleration / default_model.gear
            - _constant(default_model.tau_ext, "tau_ext", node))


def _position(rig, node: int) -> float:
    return float(rig.scalings[node].to_rad(rig.drive(node).read_at(0x6064)))


def check_move(rig, identified_config, start_rad: float, to_rad: float) -> dict:
    """{variant: {max_following_error_rad, per_axis, model, stopped_by}} for none, default, identified."""
    from planner import State, plan

    nodes = identified_config.node_ids
    quiet = dict(log=lambda line: None, settle_s=CHECK_SETTLE_S)

    def planned(config, node, here, there):
        axis = config.axis(node)
        return plan(State(here), State(there), axis.planner_limits, axis.model)

    away = {n: here for n in nodes if abs((here := _position(rig, n)) - start_rad) > AT_START_RAD}
    if away:
        with _config(rig, identified_config):   # to the start, with the identified feedforward
            result = rig.stream({n: planned(identified_config, n, here, start_rad) for n, here in away.items()},
                                StreamOptions(trace_signals=None, **quiet))
        if result.stopped_by == "SIGINT":
            raise KeyboardInterrupt
    plans = {n: join([planned(identified_config, n, start_rad, to_rad),
                      planned(identified_config, n, to_rad, start_rad)]) for n in nodes}
    default = {n: Profile(m.theta, default_torque(m, identified_config.axis(n).model, rig.config.axis(n).model, n),
                          m.h) for n, m in plans.items()}
    results = {}
    for name, config, trajectories, feedforward in (("none", rig.config, plans, False),
                                                   ("default", rig.config, default, True),
                                                   ("identified", identified_config, plans, True)):
        for node in nodes:         # the stream enables it again (the brake holds it meanwhile)
            rig.drive(node).disable()
        with _config(rig, config):
            result = rig.stream(trajectories, StreamOptions(feedforward=feedforward,
                                                            model_feedforward=name == "identified",
                                                            trace_signals=(7,), **quiet))
        if result.stopped_by == "SIGINT":
            raise KeyboardInterrupt
        results[name] = {"max_following_error_rad": result.max_following_error_rad,
                         "per_axis": {str(n): a.max_following_error_rad for n, a in result.axes.items()},
                         "model": {str(n): line for n, line in result.models.items()},
                         "stopped_by": result.stopped_by}
    return results
