"""A trajectory that passed :func:`robokin.motion.limits.validate_trajectory` is not checked again
for the same robot and gripper opening (the backend's check of what the planner just validated),
and nothing else ever skips a check: another robot or scene, another opening, changed numbers, or
another start are all checked in full."""

from __future__ import annotations

import numpy as np
import pytest

import robokin
from robokin.collision import check
from robokin.errors import CollisionError, InputError, JointLimitError
from robokin.motion import limits
from robokin.motion.trajectory import plan_joint_move
from robokin.shapes import Shape


@pytest.fixture(autouse=True)
def forgotten():
    """Each test starts with nothing remembered (the robot fixture is shared)."""
    limits._passed_log.clear()


@pytest.fixture
def counted(monkeypatch):
    """How often the collision check of a whole trajectory runs (the plan and the predicted path)."""
    calls = []
    real = check.check_trajectory

    def spy(*args, **kwargs):
        calls.append(kwargs.get("predicted", False))
        return real(*args, **kwargs)

    monkeypatch.setattr(check, "check_trajectory", spy)
    return calls


def _move(robot):
    home = robot.pose("home")
    return home, plan_joint_move(robot, home, [0.5, -0.2, 0.3, 0.6])


def test_a_second_check_of_the_same_plan_costs_no_collision_check(omx, counted):
    home, traj = _move(omx)
    assert counted == [False, True]  # the planner: the plan, then where the servos carry it
    limits.validate_trajectory(omx, traj, start=home)
    limits.validate_trajectory(omx, traj, start=home, opening=omx.collision.default_opening())
    assert counted == [False, True]  # fully open, said or not: the same check, passed


def test_the_start_is_always_checked_again(omx):
    home, traj = _move(omx)
    with pytest.raises(InputError, match="starts"):
        limits.validate_trajectory(omx, traj, start=np.asarray(home) + 0.2)


def test_another_opening_is_checked_again(omx, counted):
    home, traj = _move(omx)
    limits.validate_trajectory(omx, traj, start=home, opening=0.0)
    assert counted == [False, True, False, True]


def test_changed_numbers_are_checked_again(omx):
    home, traj = _move(omx)
    traj.q[len(traj.q) // 2, 1] = omx.upper[1] + 0.5  # changed in place, after it passed
    with pytest.raises(JointLimitError, match="breaks a joint limit"):
        limits.validate_trajectory(omx, traj, start=home)


def test_another_scene_is_checked_again(omx):
    home, traj = _move(omx)
    tool = omx.fk(traj.q[len(traj.q) // 2])[:3, 3]  # a box where the tool passes, halfway
    box = Shape("box", [0.02, 0.02, 0.02], name="in_the_way", pose=np.block([[np.eye(3), tool[:, None]], [0, 0, 0, 1]]))
    blocked = omx.with_scene(robokin.Scene(obstacles=(box,)))
    with pytest.raises(CollisionError, match="in_the_way"):
        limits.validate_trajectory(blocked, traj, start=home)
    limits.validate_trajectory(omx, traj, start=home)  # the first robot's pass still stands


def test_a_refused_trajectory_is_refused_every_time(omx, counted):
    home = omx.pose("home")
    goal = np.array([0.0, 0.9, 0.0, 0.9])  # the tool under the table
    t = np.linspace(0.0, 2.0, 201)
    s = t / 2.0
    f, df = 10 * s**3 - 15 * s**4 + 6 * s**5, (30 * s**2 - 60 * s**3 + 30 * s**4) / 2.0
    traj = robokin.motion.Trajectory(t, home + f[:, None] * (goal - home), df[:, None] * (goal - home))
    for _ in range(2):
        with pytest.raises(CollisionError):
            limits.validate_trajectory(omx, traj, start=home)
    assert counted == [False, False]
