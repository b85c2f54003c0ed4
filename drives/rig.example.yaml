# An axisrig rig configuration (drives/config.py checks every field on load).
# Units: positions rad (arm), velocities rad/s (arm), torques Nm (motor), u = dtau/dt Nm/s, times s.
bus:
  interface: virtual        # passed through to python-can: socketcan, pcan, kvaser, ...
  channel: axisrig-sim      # can0 on a SocketCAN rig
  bitrate: 1000000
# eds: axisrig_drive.eds    # default: the one in drives/
sync_period_s: 0.0008       # 0x1006: two 0.4 ms drive cycles per SYNC
monitor_every_syncs: 50     # TPDO reports every 40 ms
buffer_target_setpoints: 150   # of the drives' 256; 60 ms ahead
# 0x2200:6: empty cycles / SYNC periods a drive tolerates before it quick-stops. The default
# 50 covers a Python host's stalls on a busy machine; a real-time host can go down to 3.
missed_cycles_allowed: 50
# 0x6067: every stream ends within this of its planned end (mean of 8 readings, 80 ms in a row);
# about 5 standard deviations of the encoder's noise (20 for the realistic simulated rig, PROTOCOL.md)
in_position_window_increments: 1
timeouts: {sdo_s: 0.5, state_change_s: 1.0, monitor_s: 2.0}   # every wait on the bus ends
axes:
  - {node_id: 1, name: upper1, gear: 33, inertia: 0.22,
     limits: {u_max: 100, tau_max: 0.5, omega_max: 2.0, position_min: -1.0, position_max: 1.0}}
  - {node_id: 2, name: upper2, inertia: 0.22}
  - {node_id: 3, name: upper3, inertia: 0.22}
  - {node_id: 4, name: middle, inertia: 0.0225}   # or model_file: middle-model.yaml (identified)
