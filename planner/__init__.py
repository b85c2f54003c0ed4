"""Time-optimal trajectories for one servo axis by iterating forward and backward in time.

    from planner import AxisModel, Limits, State, plan
    traj = plan(State(0.0), State(0.05), Limits.symmetric(100.0, 0.5, 2.0), AxisModel(inertia=0.1))
    moved = retarget(traj, 50, State(0.02), Limits.symmetric(100.0, 0.5, 2.0), AxisModel(inertia=0.1))
"""
from planner.errors import PlannerInputError, PlanningFailed
from planner.model import AxisModel, Limits, State
from planner.plan import plan
from planner.retarget import retarget
from planner.trajectory import Trajectory

__all__ = ["AxisModel", "Limits", "State", "Trajectory", "plan", "retarget", "PlannerInputError", "PlanningFailed"]
