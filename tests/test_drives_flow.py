"""Flow control of the setpoint buffers: the target depth, the overflow cap, the re-anchored clock."""
from drives.flow import FlowControl


def books(target=128, capacity=256, total_frames=1000):
    return FlowControl(target=target, capacity=capacity, total_frames=total_frames)


def test_lockstep_keeps_the_target_depth_one_frame_per_sync():
    flow = books()
    flow.sent_now(flow.frames_to_send(taken=0), sync_count=0)   # prefill
    assert flow.sent == 128
    for sync in range(1, 6):
        n = flow.frames_to_send(taken=2 * sync)
        assert n == 1                             # two setpoints taken per SYNC, one frame back
        flow.sent_now(n, sync)
    assert flow.min_level == 126 and flow.sent - 10 == 128


def test_stream_end_sends_no_more_than_the_trajectory():
    flow = books(total_frames=70)
    flow.sent_now(flow.frames_to_send(0), 0)
    assert flow.frames_to_send(taken=100) == 70 - 64


def test_a_stalled_drive_is_never_sent_more_than_a_buffer_beyond_what_it_took():
    flow = books()
    flow.sent_now(flow.frames_to_send(0), 0)
    flow.on_report(sync_count=50, seconds_since_start=0.04, levels=[128])   # took nothing yet
    assert flow.confirmed_taken == 0
    # the host's clock says 400 setpoints are gone, no report since: cap at a full buffer
    assert flow.sent_frames + flow.frames_to_send(taken=400, reports_overdue=True) == 256 // 2
    # while the reports come, the clock is trusted: the target depth ahead of it
    assert flow.sent_frames + flow.frames_to_send(taken=400) == (400 + 128) // 2


def test_reports_re_anchor_the_clock_on_a_drive_that_lags():
    flow = books()
    flow.sent_now(64, sync_count=0)
    flow.sent_now(50, sync_count=49)              # 228 sent before SYNC 50
    # 40 ms after the start the host's clock says 100 taken; the drive held 148 -> took 80: 20 behind
    flow.on_report(sync_count=50, seconds_since_start=0.04, levels=[148])
    assert flow.confirmed_taken == 80 and flow.clock_offset == 20
    assert flow.clock_cycles(0.08) == 200 - 20


def test_the_slowest_axis_counts_and_a_misplaced_report_is_ignored():
    flow = books()
    flow.sent_now(114, sync_count=0)
    flow.on_report(50, 0.04, levels=[130, 128])    # 228 - 130 = 98 taken by the slower axis
    assert flow.confirmed_taken == 98
    flow.on_report(50, 0.04, levels=[200])         # would un-take setpoints: placed at the wrong SYNC
    assert flow.confirmed_taken == 98 and flow.clock_offset == 2


def test_an_empty_buffer_moves_the_confirmation_not_the_clock():
    flow = books()
    flow.sent_now(114, sync_count=0)
    flow.on_report(50, 0.04, levels=[128])
    offset = flow.clock_offset
    flow.on_report(100, 0.5, levels=[0])           # finished: all 228 taken long ago
    assert flow.confirmed_taken == 228 and flow.clock_offset == offset
