# The FlexPicker at the thesis' single-axis test limits (u 100 Nm/s, tau 0.5 Nm, w 2 rad/s), its arms with the
# friction maps identified on the realistic simulated axis (examples/flexpicker-axisN.yaml): at these limits
# the Coulomb friction (0.06 Nm) is an eighth of the torque and must be fed forward with the rigid-body torque.
#   axisrig bench feedforward --config examples/flexpicker-test-rig.yaml
bus: {interface: virtual, channel: axisrig-flexpicker-test, bitrate: 1000000}
sync_period_s: 0.0008
monitor_every_syncs: 50
buffer_target_setpoints: 150
missed_cycles_allowed: 50
# the realistic simulated rig's in-position window (sim_bus.config.REALISTIC_WINDOW_INCREMENTS: its encoder
# noise against Coulomb friction leaves the arm up to ~12 increments off; 20 increments = 58 urad at the arm)
in_position_window_increments: 20
axes:
  - {node_id: 1, name: upper1, gear: 33, model_file: flexpicker-axis1.yaml,
     limits: {u_max: 100, tau_max: 0.5, omega_max: 2, position_min: -0.7, position_max: 1.6}}
  - {node_id: 2, name: upper2, gear: 33, model_file: flexpicker-axis2.yaml,
     limits: {u_max: 100, tau_max: 0.5, omega_max: 2, position_min: -0.7, position_max: 1.6}}
  - {node_id: 3, name: upper3, gear: 33, model_file: flexpicker-axis3.yaml,
     limits: {u_max: 100, tau_max: 0.5, omega_max: 2, position_min: -0.7, position_max: 1.6}}
  - {node_id: 4, name: middle, gear: 33, inertia: 0.0225,
     limits: {u_max: 100, tau_max: 0.5, omega_max: 2, position_min: -3.0, position_max: 3.0}}
