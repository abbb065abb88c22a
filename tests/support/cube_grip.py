"""Closing the gripper on the pick-place scene's cube (:mod:`robokin.tasks.scene`), for the served
simulator's tests: where the tool goes to grasp it, computed as the pick-and-place task computes
it (:mod:`robokin.tasks.pickplace`), and where the fingers' blades are at a gripper position."""

from __future__ import annotations

import numpy as np

from robokin import gripper
from robokin.collision.pairs import bounding_box
from robokin.model import Robot
from robokin.motion.plan import plan_pose_move
from robokin.motion.trajectory import Trajectory
from robokin.shapes import FINGER_LEFT
from robokin.tasks.pickplace import HOVER, PITCH, grasp_height
from robokin.tasks.scene import CUBE_HALF, CUBE_START

#: where the scene's cube stands (x, y; m)
CUBE_XY = CUBE_START
#: how far (m) the blades' inner faces may be from the cube's faces when the fingers stop on it
#: (MuJoCo's soft contacts let a squeezing finger sink in a little)
ON_THE_CUBE = 1.5e-3
#: the largest force (N) each finger pushes with when the tests close the gripper
MAX_EFFORT = 1.0
#: how much higher (m) a ROS client grips: it plans from the joints it reads (the arm sagged below
#: its servos' goal), and the plan's check of where the servos would carry the arm lowers that
#: start by the sag once more (the line down would pass 4.7 mm from the table, inside the margin)
FROM_THE_READING = 0.002


def grasp_points(robot: Robot, above: float = 0.0) -> tuple[list[float], list[float]]:
    """The tool point (m) above the cube and where it grips it: the pick-and-place task's hover
    and grasp heights (the grasp raised by what the servos' sag lowers the tool there), the grasp
    ``above`` (m) higher still."""
    x, y = CUBE_XY
    return [x, y, HOVER], [x, y, grasp_height(robot, CUBE_XY) + above]


def plan_to(robot: Robot, start: object, xyz: list[float], *, line: bool = False) -> Trajectory:
    """The validated move from ``start`` that puts the tool at ``xyz`` pointing down, the gripper open."""
    opening = gripper.max_width(gripper.of(robot))
    return plan_pose_move(robot, start, xyz, PITCH, line=line, opening=opening).trajectory


def blade_face(robot: Robot, position: float) -> float:
    """How far (m) the inner faces of the finger blades (the finger shapes that reach past the tool
    point, along the tool's x axis) are from the tool's axis at the gripper ``position`` (m):
    half the opening (:mod:`robokin.gripper`) plus how far the blade's inner face is outside its
    finger frame (:mod:`robokin.shapes`). The fingers stop on the cube where it is :data:`CUBE_HALF`."""
    blades = [s for s in robot.collision.shapes if s.link == FINGER_LEFT]
    half = bounding_box(np.array([s.kind for s in blades]), np.array([s.half for s in blades]))
    inner = [
        float(s.pose[1, 3] - np.abs(s.pose[1, :3]) @ h)
        for s, h in zip(blades, half, strict=True)
        if float(s.pose[0, 3] + np.abs(s.pose[0, :3]) @ h) > 0.0
    ]
    assert inner, f"{robot.name} has no finger shape reaching past its tool point"
    return gripper.width(gripper.of(robot), position) / 2.0 + min(inner)


__all__ = [
    "CUBE_HALF",
    "CUBE_XY",
    "FROM_THE_READING",
    "MAX_EFFORT",
    "ON_THE_CUBE",
    "blade_face",
    "grasp_points",
    "plan_to",
]
