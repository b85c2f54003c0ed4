"""axisrig: identify servo axes, plan time-optimal trajectories, stream them to CAN drives."""
