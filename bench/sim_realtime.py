"""Can the simulated rig keep up? Four axes, 2500 drive cycles/s each, plant at 10 kHz, on this machine.

    .venv/bin/python bench/sim_realtime.py [seconds]

1. Lockstep throughput: a host (plain python-can) sends SYNC + four setpoint
   frames per 0.8 ms as fast as the simulation takes them; prints simulated
   seconds per wall second and the CPU the process used for it.
2. Real time: the same stream on the wall clock (SYNC every 0.8 ms from a host
   thread in the same process, as the drives package does with --sim); prints
   the drive cycles per second achieved, the latest cycle start, skips, and the
   setpoint underruns the drives counted.
"""
from __future__ import annotations

import struct
import sys
import time

import can

from sim_bus import SimRig

NODES = (1, 2, 3, 4)
# as drives/rig.example.yaml: a busy 2-core machine delays either thread by several ms at times
MISSED_CYCLES_ALLOWED = 30
SETPOINTS = struct.pack("<hhhh", 40, 10, 40, 10)


def _start_streaming(host: can.BusABC, rig: SimRig, missed_cycles_allowed: int) -> None:
    def sdo(node, index, sub, value, size):
        command = {1: 0x2F, 2: 0x2B, 4: 0x23}[size]
        host.send(can.Message(arbitration_id=0x600 + node, data=struct.pack("<BHBI", command, index, sub, value),
                              is_extended_id=False))
    host.send(can.Message(arbitration_id=0, data=[1, 0], is_extended_id=False))          # all operational
    for node in NODES:
        for controlword in (6, 7, 15):
            sdo(node, 0x6040, 0, controlword, 2)
        sdo(node, 0x2200, 6, missed_cycles_allowed, 1)
        sdo(node, 0x2200, 3, 1, 1)                                                           # stream run
        for _ in range(20):                                                                  # prefill 40
            host.send(can.Message(arbitration_id=0x200 + node, data=SETPOINTS, is_extended_id=False))
    rig.wait_idle()


def _frames_for_one_sync(host: can.BusABC) -> None:
    for node in NODES:
        host.send(can.Message(arbitration_id=0x200 + node, data=SETPOINTS, is_extended_id=False))
    host.send(can.Message(arbitration_id=0x80, data=b"", is_extended_id=False))


def lockstep(seconds: float) -> None:
    with SimRig(channel="bench-lockstep", node_ids=list(NODES)) as rig:
        host = can.Bus(interface="virtual", channel="bench-lockstep")
        _start_streaming(host, rig, 3)
        syncs = int(seconds / 8e-4)
        wall, cpu = time.perf_counter(), time.process_time()
        for _ in range(syncs):
            _frames_for_one_sync(host)
        rig.wait_idle()
        wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
        host.shutdown()
        faults = [rig.truth(n).state for n in NODES]
    print(f"lockstep: {seconds:.1f} s simulated (4 axes) in {wall:.2f} s wall, {cpu:.2f} s CPU "
          f"-> {seconds / wall:.2f} x real time; states {set(faults)}")


def realtime(seconds: float) -> None:
    with SimRig(channel="bench-realtime", node_ids=list(NODES), lockstep=False) as rig:
        host = can.Bus(interface="virtual", channel="bench-realtime")
        _start_streaming(host, rig, MISSED_CYCLES_ALLOWED)
        cycles0, cpu = rig.cycles_run, time.process_time()
        rig.max_late_s = 0.0
        start = time.perf_counter()
        due = start
        sent = 0
        while time.perf_counter() - start < seconds:
            due += 8e-4
            _frames_for_one_sync(host)
            sent += 1
            pause = due - time.perf_counter()
            if pause > 0:
                time.sleep(pause)
        wall = time.perf_counter() - start
        cpu = time.process_time() - cpu
        cycles = rig.cycles_run - cycles0
        underruns = [rig.drives[n].v[(0x2200, 5)] for n in NODES]
        faults = {hex(rig.drives[n].v[(0x603F, 0)]) for n in NODES}
        host.shutdown()
    print(f"real time: {cycles / wall:.0f} drive cycles/s (2500 due), {sent / wall:.0f} SYNC/s sent (1250 due), "
          f"latest cycle start {rig.max_late_s * 1e3:.1f} ms late, skips {rig.overruns}, "
          f"underruns per axis {underruns}, CPU {cpu / wall * 100:.0f} % of one core (host + sim), "
          f"error codes {faults} (0x2200:6 = {MISSED_CYCLES_ALLOWED})")


if __name__ == "__main__":
    duration = float(sys.argv[1]) if len(sys.argv) > 1 else 5.0
    lockstep(duration)
    realtime(duration)
