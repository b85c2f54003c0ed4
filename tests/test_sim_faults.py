"""Must show 4: every injected fault leads to the documented reaction (PROTOCOL.md, Safe stop, faults
and EMCY): EMCY with its CiA code, the Fault state after a quick-stop ramp, no motion until a fault
reset; missed setpoints stop the axis within the configured count."""
from __future__ import annotations

import math

import pytest

from sim_bus import SimRig
from sim_master import Master, emcy_codes, unique_channel, wait_for

SPEED_INC = 100                       # increments per 0.4 ms drive cycle: 0.73 rad/s at the arm
FAULT_STATE = 0x08
OPERATION_ENABLED = 0x27


@pytest.fixture
def rig_and_master():
    channel = unique_channel("faults")
    master = Master(channel)
    with SimRig(channel=channel, node_ids=[1], config={"profile": "ideal"}) as rig:
        yield rig, master
    master.close()


def stream(master: Master, syncs: int, setpoints: bool = True, heartbeat_every: int = 0) -> None:
    for k in range(syncs):
        if setpoints:
            master.setpoints(1, [(SPEED_INC, 0), (SPEED_INC, 0)])
        if heartbeat_every and k % heartbeat_every == 0:
            master.network.send_message(0x77F, b"\x05")
        master.sync()


def start_streaming(rig: SimRig, master: Master) -> None:
    node = master.nodes[1]
    node.nmt.state = "OPERATIONAL"
    master.enable(1)
    node.sdo[0x2200]["stream_control"].raw = 1
    stream(master, 100)
    rig.wait_idle()
    assert node.sdo[0x6041].raw & 0x6F == OPERATION_ENABLED
    assert rig.truth(1).omega_rad_s == pytest.approx(SPEED_INC / 4e-4 * 2 * math.pi / (65536 * 33), rel=0.05)


def heartbeat_timeout(rig, master):
    node = master.nodes[1]
    node.sdo[0x1016][1].raw = (0x7F << 16) | 20                 # expect the master (0x7F) every 20 ms
    stream(master, 50, heartbeat_every=10)                      # heartbeats every 8 ms: fine
    rig.wait_idle()
    assert node.sdo[0x603F].raw == 0
    stream(master, 40)                                          # the master falls silent for 32 ms


def nmt_stop(rig, master):
    master.nodes[1].nmt.state = "STOPPED"
    stream(master, 20)
    master.nodes[1].nmt.state = "PRE-OPERATIONAL"               # SDO again, to look at the drive


def bus_off(rig, master):
    rig.inject_bus_off(1, 0.02)
    stream(master, 40)                                          # 32 ms: the drive is back after 20 ms


def frame_loss(rig, master):
    rig.set_frame_loss(1, 1.0)                                  # every setpoint frame lost
    stream(master, 20)


FAULTS = {
    "over_torque": (lambda rig, master: (rig.inject_over_torque(1), stream(master, 20)), 0x8311),
    "following_error": (lambda rig, master: (rig.inject_following_error(1), stream(master, 20)), 0x8611),
    "encoder": (lambda rig, master: (rig.inject_encoder_fault(1), stream(master, 20)), 0x7305),
    "bus_off": (bus_off, 0x8140),
    "heartbeat_timeout": (heartbeat_timeout, 0x8130),
    "nmt_stop": (nmt_stop, 0x8100),
    "sync_loss (stalled host)": (lambda rig, master: (rig.stall_host(0.01), stream(master, 20)), 0x8700),
    "setpoints stop": (lambda rig, master: stream(master, 20, setpoints=False), 0x8700),
    "frame_loss": (frame_loss, 0x8700),
}


@pytest.mark.parametrize("name", FAULTS)
def test_fault_emcy_fault_state_and_no_motion_until_reset(rig_and_master, name):
    rig, master = rig_and_master
    node = master.nodes[1]
    cause, code = FAULTS[name]
    start_streaming(rig, master)
    cause(rig, master)
    assert emcy_codes(node) == [code]                           # one EMCY, with the CiA 402 code
    rig.wait_idle()
    assert node.sdo[0x603F].raw == code
    assert node.sdo[0x6041].raw & 0x4F == FAULT_STATE            # Fault, after the quick-stop ramp
    assert node.sdo[0x1003][1].raw == code and node.sdo[0x1001].raw != 0
    truth = rig.truth(1)
    assert truth.state == "FAULT" and truth.omega_rad_s == 0.0  # stopped, holding brake on

    rig.set_frame_loss(1, 0.0)
    node.nmt.state = "OPERATIONAL"
    master.enable(1)                                            # refused: no motion before a reset
    node.sdo[0x2200]["stream_control"].raw = 1
    stream(master, 30)
    rig.wait_idle()
    assert node.sdo[0x6041].raw & 0x4F == FAULT_STATE
    assert rig.truth(1).theta_rad == truth.theta_rad

    node.sdo[0x6040].raw = 0x80                                 # fault reset
    assert node.sdo[0x6041].raw & 0x4F == 0x40                  # Switch On Disabled
    assert node.sdo[0x603F].raw == 0 and node.sdo[0x1001].raw == 0
    assert node.sdo[0x2200]["stream_control"].raw == 0          # the stream ended with the fault
    assert wait_for(lambda: len(node.emcy.log) == 2) and node.emcy.log[-1].code == 0x0000   # error reset
    master.enable(1)
    node.sdo[0x2200]["stream_control"].raw = 1                  # a fresh stream
    stream(master, 30, heartbeat_every=5)
    rig.wait_idle()
    assert node.sdo[0x6041].raw & 0x6F == OPERATION_ENABLED
    assert rig.truth(1).theta_rad > truth.theta_rad             # moves again


@pytest.mark.parametrize("allowed", [1, 3, 6])
def test_missed_setpoints_quick_stop_within_the_configured_count(rig_and_master, allowed):
    rig, master = rig_and_master
    node = master.nodes[1]
    node.sdo[0x1006].raw = 400                                  # one drive cycle per SYNC: count cycle by cycle
    node.sdo[0x2200]["missed_cycles_allowed"].raw = allowed
    node.nmt.state = "OPERATIONAL"
    master.enable(1)
    prefill = 40
    master.setpoints(1, [(SPEED_INC, 0)] * prefill)
    node.sdo[0x2200]["stream_control"].raw = 1
    master.sync(prefill + allowed - 1)                          # the buffer empties, allowed - 1 misses
    rig.wait_idle()
    assert rig.truth(1).state == "OPERATION ENABLED"
    assert node.sdo[0x2200]["underruns"].raw == allowed - 1
    speed = rig.truth(1).omega_rad_s
    master.sync()                                               # the allowed-th miss
    rig.wait_idle()
    assert rig.truth(1).state in ("FAULT REACTION ACTIVE", "FAULT")
    assert emcy_codes(node) == [0x8700]
    deceleration = node.sdo[0x6085].raw * 2 * math.pi / (65536 * 33)     # rad/s^2 at the arm
    stop_cycles = math.ceil(speed / deceleration / 4e-4) + 1
    master.sync(stop_cycles)
    rig.wait_idle()
    assert rig.truth(1).state == "FAULT" and rig.truth(1).omega_rad_s == 0.0


def test_host_quick_stop_holds_and_resumes_without_fault(rig_and_master):
    rig, master = rig_and_master
    node = master.nodes[1]
    start_streaming(rig, master)
    node.sdo[0x2200]["stream_control"].raw = 0
    node.sdo[0x6040].raw = 0x0B                                 # quick stop
    assert node.sdo[0x6041].raw & 0x6F == 0x07                  # Quick Stop Active
    master.sync(60)                                             # ramp (5 ms), the loops settle (40 ms)
    rig.wait_idle()
    assert abs(rig.truth(1).omega_rad_s) < 0.01
    node.sdo[0x6040].raw = 0x0F                                 # option 6: enable operation again
    assert node.sdo[0x6041].raw & 0x6F == OPERATION_ENABLED
    assert node.emcy.log == [] and node.sdo[0x603F].raw == 0
