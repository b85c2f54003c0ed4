"""The host's rig against simulated drives in lockstep, on a virtual bus channel of its own."""
from __future__ import annotations

import contextlib
import dataclasses
import itertools
import os

import numpy as np
from sim_bus import SimRig

from axisrig.drives_cmd import IN_PROCESS_SIM_TIMEOUTS
from drives.config import default_config
from drives.rig import Rig

_channels = itertools.count()
# As `axisrig ... --sim` and tests/test_ident_rig.py: the simulated drives answer from a thread of this
# process, which two shared, loaded cores may hold back for seconds.
SIM_TIMEOUTS = IN_PROCESS_SIM_TIMEOUTS


def unique_channel(name: str) -> str:
    return f"drives-test-{name}-{os.getpid()}-{next(_channels)}"


@contextlib.contextmanager
def sim_and_rig(name: str, node_ids=(1, 2, 3, 4), sim_config=None, config=None, **config_fields):
    """(SimRig, Rig) on a fresh channel; the rig's config defaults to the IRB 340 rig (with `config_fields`
    replaced), the sim to its ideal profile."""
    channel = unique_channel(name)
    config = config or dataclasses.replace(default_config(node_ids=node_ids, channel=channel), timeouts=SIM_TIMEOUTS,
                                           **config_fields)
    # the drive tests run on the nominal physics (sim_bus' ideal profile) unless they ask otherwise
    sim_config = {"profile": "ideal", **(sim_config or {})}
    with SimRig(channel=channel, node_ids=list(node_ids), config=sim_config, lockstep=True) as sim:
        with Rig.open(config) as rig:
            yield sim, rig


def true_friction_map(plant, theta_rad=np.linspace(-0.1, 0.1, 53), speeds_rad_s=(-0.76, -0.076, 0.076, 0.76)) -> dict:
    """The model file's `friction` (drives/feedforward.py) an exact identification of the simulated axis
    finds: the motor torque a constant-speed run needs, friction against the motion less tau_ext."""
    tau = [(np.sign(w) * plant.coulomb(theta_rad) + plant.viscous_nm_per_rad_s * w - plant.tau_ext(theta_rad)).tolist()
           for w in speeds_rad_s]
    return {"theta_rad": theta_rad.tolist(), "speeds_rad_s": list(speeds_rad_s), "tau_nm": tau}


def at_progress(count, action):
    """An on_progress callback that runs `action` once, at the `count`-th report set."""
    calls = []

    def on_progress(fraction):
        calls.append(fraction)
        if len(calls) == count:
            action()
    return on_progress
