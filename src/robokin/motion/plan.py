"""Moves to a Cartesian target: pick the IK solution (or follow a line), then plan and validate."""

from __future__ import annotations

from typing import Literal, NamedTuple

from robokin import validate
from robokin.geometry import Array
from robokin.ik.result import IKResult
from robokin.model import Robot
from robokin.motion.cartesian import plan_line
from robokin.motion.trajectory import DEFAULT_RATE, Trajectory, plan_joint_move

MoveKind = Literal["joint", "line"]


class MotionPlan(NamedTuple):
    """A validated move and what it aims at.

    Attributes
    ----------
    trajectory : Trajectory
    goal : (n,) array
        The last joint values (rad or m).
    target : (4, 4) array
        ``T_world_tool`` at ``goal`` by robokin's FK: where the tool should end.
    kind : "joint" or "line"
        Straight in joint space, or a straight Cartesian line of the tool.
    ik : IKResult or None
        For a Cartesian target, every IK solution of it (``best`` is nearest the start).
    """

    trajectory: Trajectory
    goal: Array
    target: Array
    kind: MoveKind
    ik: IKResult | None


def plan_joints(
    robot: Robot,
    start: object,
    goal: object,
    *,
    duration: float | None = None,
    profile: str = "quintic",
    rate: float = DEFAULT_RATE,
    opening: float | None = None,
) -> MotionPlan:
    """:func:`~robokin.motion.trajectory.plan_joint_move` with its target pose."""
    traj = plan_joint_move(robot, start, goal, duration=duration, profile=profile, rate=rate, opening=opening)
    return MotionPlan(traj, traj.goal, robot.fk(traj.goal), "joint", None)


def plan_pose_move(
    robot: Robot,
    start: object,
    position: object,
    pitch: object,
    *,
    line: bool = False,
    duration: float | None = None,
    profile: str = "quintic",
    rate: float = DEFAULT_RATE,
    opening: float | None = None,
) -> MotionPlan:
    """A validated move that puts the tool at ``position`` (m) with ``pitch`` (rad, +pi/2 = down).

    With ``line=False`` the arm moves straight in joint space to the IK solution within limits
    nearest ``start`` that is clear of the table, the obstacles and the arm itself; with
    ``line=True`` the tool follows a straight line (see :func:`~robokin.motion.cartesian.plan_line`).
    Raises :class:`~robokin.UnreachableError` or
    :class:`~robokin.JointLimitError` with the reason when the target cannot be reached, and
    :class:`~robokin.CollisionError` when the way there (or every solution) collides.
    ``opening`` is the gripper's (m) for the check of the way (default fully open).
    """
    p = validate.position(position)
    w = validate.finite_scalar(pitch, "pitch")
    if line:
        traj = plan_line(robot, start, p, w, duration=duration, profile=profile, rate=rate, opening=opening)
        ik = robot.ik(p, w, near=traj.goal)
        return MotionPlan(traj, traj.goal, robot.fk(traj.goal), "line", ik)
    from robokin.collision.check import collision_free
    from robokin.motion.limits import start_configuration
    from robokin.motion.torque import rest_configuration

    q0 = start_configuration(robot, start)
    ik = collision_free(robot, robot.ik(p, w, near=q0), q0, rest=lambda q: rest_configuration(robot, q))
    traj = plan_joint_move(robot, start, ik.require(), duration=duration, profile=profile, rate=rate, opening=opening)
    return MotionPlan(traj, traj.goal, robot.fk(traj.goal), "joint", ik)
