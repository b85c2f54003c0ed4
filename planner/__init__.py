"""Time-optimal trajectories for one servo axis by iterating forward and backward in time."""
