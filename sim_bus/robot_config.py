"""A rig file's ``sim: robot: FILE``: the robot whose four axes the simulation moves as one.

    sim:
      robot: examples/flexpicker.yaml      # relative to the rig file's folder, else to the working directory

The robot file is validated by the robot package; the rig must then have four
nodes (arms 1-3, then the rotational axis), each axis' gear must be the robot
file's, and the arms' initial angles must meet at a plate position.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from robot import Robot, RobotError, load_robot
from robot.core import FK_OK, fk_many
from sim_bus.errors import SimConfigError


def rig_robot(value, rig_folder: Path | None, node_ids, axes: dict) -> Robot | None:
    """The Robot a rig file's ``sim: robot:`` names (None when absent), checked against the axes."""
    if value is None:
        return None
    if not isinstance(value, str):
        raise SimConfigError("sim.robot", value, "must be the path of a robot file (YAML)")
    path = Path(value)
    if not path.is_absolute() and rig_folder is not None and (rig_folder / path).exists():
        path = rig_folder / path
    try:
        model = load_robot(path)
    except RobotError as error:
        raise SimConfigError("sim.robot", value, f"bad robot file: {error}") from None
    if len(node_ids) != 4:
        raise SimConfigError("sim.node_ids", list(node_ids), "must be four nodes with a robot: arms 1-3, then the rotational axis")
    for k, node in enumerate(node_ids):
        if axes[node].gear != model.gear[k]:
            raise SimConfigError(f"sim.axes.{node}.gear", axes[node].gear, f"must be the robot file's gear {model.gear[k]:g}")
    angles = np.array([[axes[node].initial_angle_rad for node in node_ids[:3]]])
    if fk_many(model.params, angles)[1][0] != FK_OK:
        raise SimConfigError("sim.axes.initial_angle_rad", angles[0].tolist(),
                             "the three arms' start angles must meet at one plate position")
    return model
