# The four drives of the FlexPicker at the limits its drives allow (axisrig_drive.eds: max torque
# 0x6072 = 3000 per mille of the rated 3 Nm, i.e. 9 Nm at the motor; max profile velocity 0x607F =
# 100 motor revolutions per second, 19 rad/s at the arm through the gear 33), a little inside them.
# The rig example's limits (u 100 Nm/s, tau 0.5 Nm, w 2 rad/s) are the thesis' single-axis test rig's: at them
# the arms' Coulomb friction (0.06 Nm) is an eighth of the torque, so `stream --robot` and `bench feedforward`
# take this file when no --config is given.
#   axisrig stream --sim --robot --waypoints examples/adept-cycle.yaml      (this file)
#   axisrig bench feedforward     (this file and the cycle: rigid-body against per-axis and no feedforward)
# An axis with `model_file: axisN.yaml` (from `axisrig ident friction`, instead of inertia) gets that file's
# friction map and current-loop lead on top of the torque sent (drives/feedforward.py; the report's "model").
bus: {interface: virtual, channel: axisrig-flexpicker, bitrate: 1000000}
sync_period_s: 0.0008
monitor_every_syncs: 50
buffer_target_setpoints: 150
missed_cycles_allowed: 50
# the realistic simulated rig's in-position window (sim_bus.config.REALISTIC_WINDOW_INCREMENTS: its encoder
# noise against Coulomb friction leaves the arm up to ~12 increments off; 20 increments = 58 urad at the arm)
in_position_window_increments: 20
axes:
  - {node_id: 1, name: upper1, gear: 33, inertia: 0.22,
     limits: {u_max: 2000, tau_max: 8.5, omega_max: 18, position_min: -0.7, position_max: 1.6}}
  - {node_id: 2, name: upper2, gear: 33, inertia: 0.22,
     limits: {u_max: 2000, tau_max: 8.5, omega_max: 18, position_min: -0.7, position_max: 1.6}}
  - {node_id: 3, name: upper3, gear: 33, inertia: 0.22,
     limits: {u_max: 2000, tau_max: 8.5, omega_max: 18, position_min: -0.7, position_max: 1.6}}
  - {node_id: 4, name: middle, gear: 33, inertia: 0.0225,
     limits: {u_max: 2000, tau_max: 8.5, omega_max: 18, position_min: -3.0, position_max: 3.0}}
