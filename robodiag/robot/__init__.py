"""Robot model: one description -> Pinocchio model and MuJoCo model.

from robodiag.robot import load_robot, RobotModel
robot = load_robot(cfg.robot)
traj = robodiag.robot.motion.plan(robot, cfg.task)
"""

from __future__ import annotations

from robodiag.robot.control import ClosedLoop, Gains, closed_loop, controller_gains
from robodiag.robot.model import RobotModel, load_robot
from robodiag.robot.motion import Trajectory, plan

__all__ = [
    "ClosedLoop",
    "Gains",
    "RobotModel",
    "Trajectory",
    "closed_loop",
    "controller_gains",
    "load_robot",
    "plan",
]
