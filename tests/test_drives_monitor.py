"""Report sets from TPDO frames: lockstep numbering, real-time placement by bus time, recording."""
import struct

from drives.monitor import Monitor
from drives.scaling import Scaling

SCALING = Scaling(65536, 33, 3.0)


class FakeNetwork:
    def __init__(self):
        self.subscribers = {}

    def subscribe(self, cob_id, callback):
        self.subscribers[cob_id] = callback

    def unsubscribe(self, cob_id, callback):
        del self.subscribers[cob_id]

    def report(self, node, level, bus_time):
        self.subscribers[0x180 + node](0x180 + node, struct.pack("<HiH", 0x1237, 1000, level), bus_time)
        self.subscribers[0x280 + node](0x280 + node, struct.pack("<ihh", 0, 0, 0), bus_time)


def test_lockstep_reports_are_the_report_syncs_in_order(tmp_path):
    network = FakeNetwork()
    monitor = Monitor(network, [1, 2], {1: SCALING, 2: SCALING}, every=50, sync_period_s=8e-4,
                      record_path=tmp_path / "monitor.csv")
    monitor.start(sync0=130)                     # stream SYNC 1 = SYNC 131: reports at 150, 200, ...
    for level in (126, 124):
        network.report(1, level, 0.0)
        network.report(2, level, 0.0)
    sets = monitor.poll()
    monitor.close()
    assert [[r.sync for r in s] for s in sets] == [[20, 20], [70, 70]]
    assert sets[0][0].time_s == 19 * 8e-4
    assert len((tmp_path / "monitor.csv").read_text().splitlines()) == 1 + 4   # header + 2 sets x 2 nodes


def test_real_time_reports_go_to_the_report_sync_sent_before_them():
    network = FakeNetwork()
    monitor = Monitor(network, [1], {1: SCALING}, every=50, sync_period_s=8e-4, record_path=None)
    sent = {100: 10.00, 150: 10.04, 200: 10.08}  # bus time (s) of the report SYNCs
    monitor.start(sync0=120, locate=lambda t: max((c for c, at in sent.items() if at <= t), default=None))
    network.report(1, 128, 10.041)   # after SYNC 150 went out: its answer
    network.report(1, 127, 10.0395)  # a late answer to SYNC 100 (before the stream): dropped
    network.report(1, 126, 10.0805)
    sets = monitor.poll()
    assert [(s[0].sync, s[0].buffer_level) for s in sets] == [(30, 128), (80, 126)]


def test_a_set_missing_a_node_is_skipped_once_a_later_one_is_complete():
    network = FakeNetwork()
    monitor = Monitor(network, [1, 2], {1: SCALING, 2: SCALING}, every=50, sync_period_s=8e-4, record_path=None)
    times = {50: 1.0, 100: 2.0}
    monitor.start(sync0=0, locate=lambda t: max((c for c, at in times.items() if at <= t), default=None))
    network.report(1, 128, 1.01)         # node 2 silent at SYNC 50
    assert monitor.poll() == []
    assert monitor.missing_node() == 2
    network.report(1, 120, 2.01)
    network.report(2, 121, 2.01)
    assert [s[0].sync for s in monitor.poll()] == [100]
