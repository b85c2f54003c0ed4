# ABB IRB 340 FlexPicker: the robot file of axisrig's robot package (SI units).
# Frame (thesis 2.2): origin at the middle of the three arm axes, y up, x toward axis 1;
# a joint angle is the upper arm's angle below the horizontal (positive = down).
# ABB does not publish the IRB 340's link lengths; where each value comes from is said beside it.
sources: >-
  Geometry: public estimates for the IRB 360 (same family): base radius 200 mm, upper arm 350 mm,
  lower arm 800 mm, plate radius 45 mm (a university's ROS kinematics plugin; DESIGN.md).
  Inertias and masses of the lower arms and the middle axis: the thesis' pendulum tests (4.1-4.2);
  upper-arm inertia: fitted to the thesis' oscillation test (4.3). The rest are plausible estimates, marked so.
geometry:
  r0_m: 0.200        # axis to centre, IRB 360 estimate
  r1_m: 0.350        # axis to elbow, IRB 360 estimate
  r2_m: 0.800        # lower arm, IRB 360 estimate
  r3_m: 0.045        # plate centre to lower-arm attachment, IRB 360 estimate
  beta_rad: 0.0      # upper arm straight (estimate; the thesis' beta is not printed)
upper_arm:
  # About its motor axis, arm side, with the reflected rotor. The thesis' 0.22 kg m^2 (4.3) is all
  # that motor 1 moved (M_11) at a pose it does not print; 0.11 gives M_11 = 0.22 at the workspace's
  # top centre (0, -0.60, 0), the other bodies adding 0.11 there and 0.22 at its bottom.
  inertia_kg_m2: 0.11
  mass_kg: 1.2           # estimate (carbon-fibre tube, elbow fittings)
  com_m: 0.15            # estimate
  com_angle_rad: 0.0
lower_arm_pair:
  mass_kg: 0.17          # two rods of 0.085 kg (thesis 4.1)
  com_fraction: 0.5      # the rods are symmetric (thesis 4.1: l_mass 0.372 m of about 0.75-0.8 m)
  inertia_kg_m2: 0.01922 # two rods of 0.00961 kg m^2 about their centre of mass (thesis 4.1, DESIGN.md errata)
plate:
  mass_kg: 0.60          # estimate (travelling plate with the tool flange)
payload:
  mass_kg: 0.10          # the pick-and-place benchmark's 0.1 kg (DESIGN.md)
middle_axis:
  inertia_kg_m2: 0.0225  # what the fourth motor turns, arm side: sim_bus' axis 4 (thesis 4.2: 0.0141 + 0.0084)
  top_joint_y_m: 0.0     # the top cardan joint at the base's centre (estimate)
  m_t_kg: 0.575          # top part (thesis 4.2)
  l_t_m: 0.286           # its centre of mass below the top joint (thesis 4.2)
  i_t_kg_m2: 0.0141      # about its centre of mass (thesis 4.2)
  m_b_kg: 0.22           # bottom (telescopic) part (thesis 4.2)
  l_b_m: 0.3695          # its centre of mass above the plate's joint (thesis 4.2)
  i_b_kg_m2: 0.0084      # about its centre of mass (thesis 4.2: 0.008314 from its own inputs)
gear: [33, 33, 33, 33]   # DESIGN.md: gear ratio 33 on every axis
gravity_m_s2: 9.81
joint_limits:
  arm_min_rad: -0.75     # estimate: upper arm 43 deg above the horizontal
  arm_max_rad: 1.70      # estimate: 97 deg below (the workspace needs -0.61..1.52)
  rotation_min_rad: -6.2832
  rotation_max_rad: 6.2832
workspace:
  # The data sheet's 1130 mm diameter needs longer arms than the IRB 360 estimate above; with these
  # lengths a 900 mm x 250 mm cylinder (the data sheet's height) stays 0.4 from any singularity.
  radius_m: 0.45
  y_top_m: -0.60
  y_bottom_m: -0.85
  min_singularity_distance: 0.05
