"""Bus load of the stream (drives/PROTOCOL.md's arithmetic): frame lengths, the default rig, refusal, warning."""
import pytest

from drives.bus_load import check_bus_load, frame_bits, stream_load
from drives.errors import BusLoadError


def test_worst_case_frame_lengths_of_the_protocol():
    # 47 + 8 n + floor((34 + 8 n - 1) / 4): 8 bytes 135 bits, SYNC 55 bits, heartbeat 65 bits
    assert (frame_bits(8), frame_bits(0), frame_bits(1)) == (135, 55, 65)


def test_default_rig_is_78_8_percent_and_passes_without_warning():
    load = stream_load(1_000_000, axes=4, sync_period_s=8e-4, monitor_every_syncs=50, heartbeat_period_s=0.1)
    parts = {t.name: 100 * t.bits_per_s / load.bitrate for t in load.traffic}
    assert parts["setpoints"] == pytest.approx(67.5)
    assert parts["SYNC"] == pytest.approx(6.875)
    assert parts["monitoring"] == pytest.approx(2.7)
    assert parts["anchors"] == pytest.approx(1.35)          # one 8-byte frame per axis every 40 ms
    assert load.percent == pytest.approx(78.8, abs=0.05)
    assert load.percent <= 80.0
    assert check_bus_load(load) is None


def test_one_frame_per_axis_every_drive_cycle_is_refused():
    # the transport PROTOCOL.md rejects: 4 x 135 bits + SYNC every 0.4 ms is about 149 %
    load = stream_load(1_000_000, axes=4, sync_period_s=4e-4, monitor_every_syncs=50, heartbeat_period_s=0.1,
                       setpoints_per_frame=1)
    assert load.percent > 148.0
    with pytest.raises(BusLoadError, match="bus load"):
        check_bus_load(load)


def test_monitoring_every_tenth_sync_is_warned():
    load = stream_load(1_000_000, axes=4, sync_period_s=8e-4, monitor_every_syncs=10, heartbeat_period_s=0.1)
    assert 80.0 < load.percent < 100.0
    assert "warning" in check_bus_load(load)


def test_half_the_bitrate_is_refused():
    load = stream_load(500_000, axes=4, sync_period_s=8e-4, monitor_every_syncs=50, heartbeat_period_s=0.1)
    assert load.percent == pytest.approx(2 * 78.8, abs=0.1)
    with pytest.raises(BusLoadError):
        check_bus_load(load)
