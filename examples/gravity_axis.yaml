# An axis whose dynamics vary along the move (thesis 1, 5): the upper arm folds in, so the
# inertia seen by the joint falls from 0.3 to 0.1 kg m^2 between 0 and 1 rad, and a 3 kg
# load 0.35 m out pulls with gravity: tau_ext(theta) = -(m g l / G) cos(theta) at the motor.
inertia: {theta_rad: [0.0, 1.0], values: [0.3, 0.1]}
gear: 33
tau_ext: {gravity: {mass_kg: 3.0, length_m: 0.35}}
h: 0.0004
limits: {u_max: 2000, tau_max: 10, w_max: 30}
