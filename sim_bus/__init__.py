"""Simulated servo drives (CANopen, CiA 402) with the rig's physics, on a python-can virtual bus.

    from sim_bus import SimRig
    with SimRig(channel="axisrig-sim", node_ids=[1, 2, 3, 4], config=None, lockstep=True) as rig:
        rig.plant(1)

The protocol is drives/PROTOCOL.md; the object dictionary drives/axisrig_drive.eds.
"""
from sim_bus.config import AxisPlant, RigConfig, rig_config
from sim_bus.errors import SimConfigError
from sim_bus.rig import AxisTruth, SimRig

__all__ = ["AxisPlant", "AxisTruth", "RigConfig", "SimConfigError", "SimRig", "rig_config"]
