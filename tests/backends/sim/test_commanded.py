"""Moves on the servo model start from the goal the servos hold, not from where the arm sagged to:
repeated commands do not walk the arm down, and the held goal survives between processes."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import robokin
from robokin.backends.sim import SimBackend
from robokin.motion import plan_joint_move

OMX = robokin.load("omx")
GOAL = np.array([0.0, 0.39, -0.72, 1.9])  # the tool 0.2 m out, 0.1 m up, pointing down


def _move(b: SimBackend, q: np.ndarray) -> None:
    assert b.execute(plan_joint_move(b.robot, b.commanded_joints(), q)).completed


def test_the_arm_rests_sagged_short_of_the_goal_it_holds_and_the_next_plan_starts_there(tmp_path: Path) -> None:
    with SimBackend(OMX, state_dir=tmp_path, mode="servo") as b:
        _move(b, GOAL)
        held, measured = b.commanded_joints(), b.read_joints()
        np.testing.assert_allclose(held, GOAL, rtol=0, atol=1e-12)
        assert measured[1] - GOAL[1] > 0.01  # the shoulder sags forward, under the arm's weight
        # a plan from the measured joints would not start where the servos hold: refused
        with pytest.raises(robokin.InputError, match="starts"):
            b.execute(plan_joint_move(b.robot, measured, GOAL))


def test_repeating_a_move_does_not_walk_the_sagging_arm_down(tmp_path: Path) -> None:
    with SimBackend(OMX, state_dir=tmp_path, mode="servo") as b:
        _move(b, GOAL)
        first = b.tool_pose()[2, 3]
        for _ in range(4):
            _move(b, GOAL + np.array([0.0, 0.0, 0.0, 0.05]))
            _move(b, GOAL)
        drop = first - b.tool_pose()[2, 3]
    # it rests anywhere within the servos' friction band around its sag (a few tenths of a mm);
    # planning from the sagged joints would lower the goal by the ~7 mm sag's share at every move
    assert abs(drop) < 0.5e-3, drop


def test_the_held_goal_and_the_sagged_joints_are_kept_between_processes(tmp_path: Path) -> None:
    with SimBackend(OMX, state_dir=tmp_path, mode="servo") as b:
        _move(b, GOAL)
        held, measured, tool = b.commanded_joints(), b.read_joints(), b.tool_pose()
    with SimBackend(OMX, state_dir=tmp_path, mode="servo") as b:
        np.testing.assert_allclose(b.commanded_joints(), held, rtol=0, atol=1e-12)
        np.testing.assert_allclose(b.read_joints(), measured, rtol=0, atol=1e-12)
        _move(b, GOAL)  # a null move: it settles where it was, give or take the friction band
        assert np.linalg.norm(b.tool_pose()[:3, 3] - tool[:3, 3]) < 0.5e-3


def test_with_the_torque_off_or_ideal_servos_the_commanded_joints_are_the_measured_ones(tmp_path: Path) -> None:
    with SimBackend(OMX, state_dir=tmp_path, mode="servo") as b:
        _move(b, GOAL)
        b.set_torque(False)
        np.testing.assert_array_equal(b.commanded_joints(), b.read_joints())
    with SimBackend(OMX, state_dir=tmp_path / "ideal", mode="ideal") as b:
        _move(b, GOAL)
        np.testing.assert_array_equal(b.commanded_joints(), b.read_joints())
