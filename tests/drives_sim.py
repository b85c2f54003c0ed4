"""The host's rig against simulated drives in lockstep, on a virtual bus channel of its own."""
from __future__ import annotations

import contextlib
import dataclasses
import itertools
import os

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


def at_progress(count, action):
    """An on_progress callback that runs `action` once, at the `count`-th report set."""
    calls = []

    def on_progress(fraction):
        calls.append(fraction)
        if len(calls) == count:
            action()
    return on_progress
