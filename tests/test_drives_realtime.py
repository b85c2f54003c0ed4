"""Real time on the simulated rig: the SYNC thread's missed and late cycles count (issue 15 item 2).

In lockstep the SYNC waits for the host and nothing can be missed; in real time the drives' clocks run
on, and a host that stalls misses their SYNC deadlines. The stall here is injected: the host holds the
SYNC thread off (its lock) for STALL_S in the middle of a stream, as a stalled process would.
"""
import dataclasses
import time

import pytest

from drives.config import default_config
from drives.rig import Rig
from drives.stream import StreamOptions
from drives.sync_clock import RealtimeSync
from planner import State, plan
from sim_bus import SimRig
from tests.drives_sim import SIM_TIMEOUTS, at_progress, unique_channel

STALL_S = 0.012   # 15 SYNC periods of 0.8 ms; the drives tolerate 50 without SYNC (missed_cycles_allowed)


def test_a_host_stall_mid_stream_shows_as_missed_sync_cycles():
    """A stall of S holds back the SYNC due in it: the thread wakes at least S - T after that deadline
    (it sent one at most a period T before the stall), so at least floor(S / T) - 1 deadlines are gone
    and counted as missed, and the worst lateness is at least S - T. Load can only add to both; a
    counter that does not count (as in lockstep) stays at 0 and fails."""
    channel = unique_channel("stall")
    config = dataclasses.replace(default_config(node_ids=(1,), channel=channel), timeouts=SIM_TIMEOUTS)
    with SimRig(channel=channel, node_ids=[1], lockstep=False), Rig.open(config, realtime=True) as rig:
        period = rig.config.sync_period_s
        axis = rig.config.axis(1)
        move = plan(State(0.0), State(0.3), axis.planner_limits, axis.model)
        stalls = []

        def stall():
            with rig.sync.lock:
                time.sleep(STALL_S)
            stalls.append(STALL_S)
        result = rig.stream({1: move}, StreamOptions(on_progress=at_progress(2, stall), trace_signals=None,
                                                     log=lambda line: None))
    assert stalls, "the stall came mid-stream"
    assert result.missed_cycles >= int(STALL_S / period) - 1
    assert result.jitter.max_s >= STALL_S - period


@pytest.mark.parametrize("late_periods, missed, late", [
    (0.2, 0, 0),     # on time within half a period
    (0.6, 0, 1),     # more than half a period: late
    (2.3, 2, 0),     # two deadlines gone, the SYNC for the third on time within half a period
    (3.7, 3, 1),     # three gone, and late for the fourth
])
def test_lateness_counts_whole_periods_as_missed_and_more_than_half_a_period_as_late(late_periods, missed, late):
    sync = RealtimeSync(network=None, period_s=8e-4)
    assert sync.count_lateness(late_periods * 8e-4) == missed
    assert (sync.missed, sync.late) == (missed, late)
