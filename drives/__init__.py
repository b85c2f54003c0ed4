"""The host side of the CAN bus: configure the drives and stream trajectories with feedforward torque.

    from drives.config import load_config
    from drives.rig import Rig
    from drives.stream import StreamOptions

    with Rig.open(load_config("rig.yaml")) as rig:          # realtime=True on a real bus
        result = rig.stream({1: trajectory}, StreamOptions())
        result.summary()     # cycles, missed/late cycles, underruns, following error, bus load, stopped_by

Modules: config (the rig file), parameters (names, units, ranges from the EDS),
drive (one CiA 402 node), rig (all drives, SYNC, start-up and shutdown),
setpoints (trajectory -> int16 setpoints), flow (buffer depth), monitor (the
reports every 40 ms), stream (the sequence and the safe stops), bus_load, plot.
The protocol with the drives is PROTOCOL.md; their object dictionary axisrig_drive.eds.
"""
