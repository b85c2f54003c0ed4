"""ident: identify an axis on the rig (thesis 2.4, 2.5, 3.1, 3.2, 4.1-4.5).

Fits on arrays (arx, iv, validation, d2c), inertia (pendulum, oscillation),
friction maps, and experiments on a drive (the *_session modules) that end in
the axis-model file the planner reads. See ident/README.md.
"""
