# The industry's pick-and-place benchmark ("Adept cycle"): up 25 mm, across 305 mm, down 25 mm,
# and back the same way, with a 35 ms gripper dwell at the pick and at the place (ABB quotes
# about 0.30 s per cycle with 0.1 kg for the IRB 360, the payload of examples/flexpicker.yaml).
# Thesis frame: y up, m; the cycle is centred in the workspace, 40 mm above its floor.
# Every corner is a stop (at rest); vendors round the corners into an arch, which is faster.
#   axisrig plan --robot --waypoints examples/adept-cycle.yaml --json
mode: time
points:
  - {xyz: [-0.1525, -0.810, 0.0], dwell_s: 0.035}   # pick: the gripper closes
  - {xyz: [-0.1525, -0.785, 0.0]}                   # up 25 mm
  - {xyz: [ 0.1525, -0.785, 0.0]}                   # across 305 mm
  - {xyz: [ 0.1525, -0.810, 0.0], dwell_s: 0.035}   # down 25 mm: place, the gripper opens
  - {xyz: [ 0.1525, -0.785, 0.0]}                   # up
  - {xyz: [-0.1525, -0.785, 0.0]}                   # back across
  - {xyz: [-0.1525, -0.810, 0.0]}                   # down to the pick
