"""Straight Cartesian lines and moves to a pose: on the line, continuous, within limits, or refused."""

from __future__ import annotations

import math

import numpy as np
import pytest

import robokin
from robokin import JointLimitError, RobokinError, UnreachableError
from robokin.motion import plan_joints, plan_line, plan_pose_move

DOWN = math.pi / 2


@pytest.fixture(scope="module")
def omx():
    return robokin.load("omx")


def _at(omx, position, pitch):
    return omx.ik(position, pitch, near=omx.pose("home")).require()


@pytest.mark.parametrize("profile", ["quintic", "trapezoid"])
def test_every_sample_of_a_line_puts_the_tool_on_the_line_with_the_pitch_turning_evenly(omx, profile):
    start = omx.pose("home")
    p0, w0 = omx.fk(start)[:3, 3], float(omx.pitch(start))
    p1, w1 = np.array([0.2, 0.05, 0.1]), DOWN
    traj = plan_line(omx, start, p1, w1, profile=profile)
    P = omx.fk(traj.q)[:, :3, 3]
    s = (P - p0) @ (p1 - p0) / np.dot(p1 - p0, p1 - p0)  # progress along the line
    np.testing.assert_allclose(P, p0 + s[:, None] * (p1 - p0), atol=1e-12)
    np.testing.assert_allclose(omx.pitch(traj.q), w0 + s * (w1 - w0), atol=1e-9)
    assert np.all(np.diff(s) >= -1e-12) and s[0] == pytest.approx(0.0) and s[-1] == pytest.approx(1.0)


def test_a_line_keeps_every_joint_within_its_velocity_and_acceleration_limits(omx):
    traj = plan_line(omx, omx.pose("home"), [0.25, -0.1, 0.05], 1.0, rate=500.0)
    v = np.max(np.abs(np.gradient(traj.q, traj.t, axis=0)), axis=0) / omx.velocity_limits
    a = np.max(np.abs(np.gradient(traj.qd, traj.t, axis=0)), axis=0) / omx.acceleration_limits
    assert np.all(v <= 1.0) and np.all(a <= 1.0)
    assert max(v.max(), a.max()) > 0.9  # the duration follows from the limits


def test_the_velocities_of_a_line_are_the_derivative_of_its_positions(omx):
    traj = plan_line(omx, omx.pose("home"), [0.2, 0.0, 0.1], DOWN, rate=1000.0)
    np.testing.assert_allclose(np.gradient(traj.q, traj.t, axis=0), traj.qd, atol=0.02)


def test_a_line_stays_on_the_ik_branch_it_starts_on(omx):
    start = _at(omx, [0.18, -0.08, 0.1], DOWN)
    traj = plan_line(omx, start, [0.18, 0.08, 0.1], DOWN)
    assert np.max(np.abs(np.diff(traj.q, axis=0))) < 0.05
    assert np.sign(traj.q[-1, 2]) == np.sign(start[2])  # the elbow keeps its side


def test_a_given_duration_slows_a_line_down(omx):
    traj = plan_line(omx, omx.pose("home"), [0.2, 0.0, 0.1], DOWN, duration=4.0)
    assert traj.duration == 4.0
    np.testing.assert_allclose(omx.fk(traj.goal)[:3, 3], [0.2, 0.0, 0.1], atol=1e-12)


def test_a_line_too_fast_for_the_given_duration_is_refused_with_the_shortest_allowed(omx):
    with pytest.raises(JointLimitError, match=r"0\.2 s move is too fast: .* shortest allowed duration is"):
        plan_line(omx, omx.pose("home"), [0.2, 0.0, 0.1], DOWN, duration=0.2)


def test_a_line_that_leaves_the_workspace_is_refused_saying_where(omx):
    with pytest.raises(
        UnreachableError, match=r"the line leaves the workspace \d+% along it, at \(.*\) m.*beyond reach"
    ):
        plan_line(omx, omx.pose("home"), [0.45, 0.0, 0.166], 0.0)


def test_a_line_through_a_joint_limit_is_refused_naming_the_joint_and_where(omx):
    start = _at(omx, [0.2, 0.0, 0.1], DOWN)
    with pytest.raises(JointLimitError, match=r"breaks a joint limit 4% along it, at \(0\.2090, .*joint4 = .* above"):
        plan_line(omx, start, [0.4, 0.0, 0.1], DOWN)


def test_a_line_that_needs_a_joint_jump_is_refused(omx):
    """Passing a millimetre from joint 1's axis with the tool pointing up whips joint 1 around."""
    start = _at(omx, [0.062, 0.001, 0.30], -DOWN)
    with pytest.raises(JointLimitError, match=r"needs joint1 to jump by .* no continuous straight line"):
        plan_line(omx, start, [-0.038, 0.001, 0.30], -DOWN)


def test_a_line_of_no_length_is_one_sample(omx):
    start = omx.pose("home")
    traj = plan_line(omx, start, omx.fk(start)[:3, 3], float(omx.pitch(start)))
    assert traj.q.shape == (1, 4)


def test_lines_need_an_arm_with_closed_form_ik():
    ur = robokin.load("ur5e")
    with pytest.raises(RobokinError, match="no closed-form IK"):
        plan_line(ur, np.zeros(6), [0.3, 0.0, 0.3], 0.0)


def test_a_pose_move_goes_to_the_allowed_solution_nearest_the_start(omx):
    plan = plan_pose_move(omx, omx.pose("home"), [0.2, 0.0, 0.1], DOWN)
    assert plan.kind == "joint" and plan.ik is not None
    np.testing.assert_array_equal(plan.goal, plan.ik.best)
    np.testing.assert_allclose(plan.target[:3, 3], [0.2, 0.0, 0.1], atol=1e-12)
    np.testing.assert_array_equal(plan.trajectory.q[-1], plan.goal)


def test_a_pose_move_along_a_line_ends_on_the_target(omx):
    plan = plan_pose_move(omx, omx.pose("home"), [0.2, 0.0, 0.1], DOWN, line=True)
    assert plan.kind == "line"
    np.testing.assert_allclose(plan.target[:3, 3], [0.2, 0.0, 0.1], atol=1e-12)


@pytest.mark.parametrize(
    ("target", "pitch", "error", "words"),
    [
        ([0.6, 0.0, 0.1], DOWN, UnreachableError, "beyond reach"),
        ([0.2, 0.0, 0.1], -DOWN, JointLimitError, "break joint limits"),
    ],
)
def test_an_impossible_pose_move_is_refused_with_the_ik_reason(omx, target, pitch, error, words):
    with pytest.raises(error, match=words):
        plan_pose_move(omx, omx.pose("home"), target, pitch)


def test_a_joint_plan_targets_the_fk_of_its_goal(omx):
    plan = plan_joints(omx, omx.pose("home"), [0.1, 0.1, 0.3, 0.4])
    np.testing.assert_allclose(plan.target, omx.fk([0.1, 0.1, 0.3, 0.4]))
    assert plan.ik is None and plan.kind == "joint"
