"""Independent references the planner is checked against; not the planner.

The LP discrete optimum (`discrete_optimum`), ruckig's continuous
time-optimal profile (`ruckig_reference`), seeded random and thesis cases
(`random_cases`) and the benchmark that times the planner beside them
(`benchmark`). They share the planner's data types (`reference_inputs`),
never its stepping code, so a test that compares the two can fail. The
planner never imports this package.
"""
