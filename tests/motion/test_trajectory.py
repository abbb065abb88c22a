"""Time scalings and joint-space moves: limits respected, durations from the limits, exact ends."""

from __future__ import annotations

import math

import numpy as np
import pytest

import robokin
from robokin import InputError, JointLimitError
from robokin.errors import CollisionError
from robokin.motion import PROFILES, TimeScaling, Trajectory, plan_joint_move, validate_trajectory
from robokin.motion.profile import fastest, sample_times, with_duration
from robokin.scene import Scene


def _accelerations(traj: Trajectory) -> np.ndarray:
    return np.gradient(traj.qd, traj.t, axis=0)


@pytest.fixture(scope="module")
def omx():
    return robokin.load("omx")


@pytest.fixture(scope="module")
def ur5e():
    return robokin.load("ur5e")


# ---------------------------------------------------------------------- time scalings
@pytest.mark.parametrize(
    "scaling",
    [TimeScaling("quintic", 1.7), TimeScaling("trapezoid", 2.0, 0.5), TimeScaling("trapezoid", 1.0, 0.5)],
)
def test_a_time_scaling_goes_from_zero_to_one_at_rest_and_peaks_where_it_says(scaling):
    t = np.linspace(0.0, scaling.duration, 20001)
    s, sd, sdd = scaling.evaluate(t)
    assert s[0] == 0.0 and s[-1] == pytest.approx(1.0, abs=1e-15)
    assert sd[0] == 0.0 and sd[-1] == pytest.approx(0.0, abs=1e-12)
    assert np.all(np.diff(s) >= 0.0)
    assert np.max(sd) == pytest.approx(scaling.peak_velocity, rel=1e-6)
    assert np.max(np.abs(sdd)) == pytest.approx(scaling.peak_acceleration, rel=1e-3)
    np.testing.assert_allclose(np.gradient(s, t), sd, atol=1e-3)


@pytest.mark.parametrize("profile", PROFILES)
@pytest.mark.parametrize(("v", "a"), [(2.0, 3.0), (0.5, 10.0), (10.0, 0.5)])
def test_the_fastest_scaling_touches_its_velocity_or_acceleration_limit_and_breaks_neither(profile, v, a):
    f = fastest(profile, v, a)
    assert f.peak_velocity <= v * (1 + 1e-12) and f.peak_acceleration <= a * (1 + 1e-12)
    assert max(f.peak_velocity / v, f.peak_acceleration / a) == pytest.approx(1.0)


def test_a_trapezoid_of_a_given_duration_accelerates_at_the_limit_and_arrives_on_time():
    s = with_duration("trapezoid", 3.0, 2.0)
    assert s.peak_acceleration == pytest.approx(2.0)
    assert s.evaluate(3.0)[0] == pytest.approx(1.0)


def test_samples_are_at_most_one_period_apart_and_end_exactly_at_the_duration():
    t = sample_times(1.234, 100.0)
    assert t[0] == 0.0 and t[-1] == 1.234
    assert np.max(np.diff(t)) <= 0.01 + 1e-15
    assert len(sample_times(2.0, 100.0)) == 201


# ---------------------------------------------------------------------- joint moves
@pytest.mark.parametrize("profile", PROFILES)
def test_a_joint_move_starts_and_ends_exactly_on_its_end_points_at_rest(omx, profile):
    start, goal = omx.pose("home"), np.array([0.5, 0.2, -0.4, 1.0])
    traj = plan_joint_move(omx, start, goal, profile=profile)
    np.testing.assert_array_equal(traj.q[0], start)
    np.testing.assert_array_equal(traj.q[-1], goal)
    assert np.all(traj.qd[0] == 0.0) and np.allclose(traj.qd[-1], 0.0, atol=1e-12)
    assert traj.t.shape == (len(traj.q),) and traj.q.shape == traj.qd.shape == (len(traj.t), 4)


@pytest.mark.parametrize("profile", PROFILES)
def test_every_joint_moves_along_the_same_straight_segment_and_arrives_together(omx, profile):
    start, goal = omx.pose("home"), np.array([-1.0, 0.3, 0.2, -0.5])  # the arm clear of the table all along
    traj = plan_joint_move(omx, start, goal, profile=profile)
    fraction = (traj.q - start) / (goal - start)
    np.testing.assert_allclose(fraction, np.repeat(fraction[:, :1], 4, axis=1), atol=1e-12)


@pytest.mark.parametrize("profile", PROFILES)
def test_random_moves_keep_every_joint_within_its_velocity_and_acceleration_limits_and_use_them(omx, ur5e, profile):
    rng = np.random.default_rng(11)
    # the OMX without its servos: with them, a sweep near their no-load speed is slowed down (below)
    for robot in (unservoed(omx), ur5e.with_scene(Scene(table=False))):
        planned = 0
        while planned < 12:
            start, goal = robot.random_configurations(2, rng)
            try:
                traj = plan_joint_move(robot, start, goal, profile=profile, rate=1000.0)
            except CollisionError:
                continue  # through the table or the arm itself: another move
            planned += 1
            v = np.max(np.abs(traj.qd), axis=0) / robot.velocity_limits
            a = np.max(np.abs(_accelerations(traj)), axis=0) / robot.acceleration_limits
            assert np.all(v <= 1.0 + 1e-9)
            assert np.all(a <= 1.0 + 0.02)  # finite differences of qd
            assert max(v.max(), a.max()) > 0.97  # the duration follows from the limits: no slack


def test_velocities_are_the_time_derivative_of_the_positions(omx):
    traj = plan_joint_move(omx, omx.pose("home"), [1.0, 0.0, 0.0, 1.0], rate=1000.0)
    np.testing.assert_allclose(np.gradient(traj.q, traj.t, axis=0), traj.qd, atol=2e-3)


def test_a_long_trapezoidal_move_cruises_at_the_velocity_limit(omx):
    traj = plan_joint_move(unservoed(omx), [-3.0, 0.0, 0.0, 0.0], [3.0, 0.0, 0.0, 0.0], profile="trapezoid")
    assert np.max(traj.qd[:, 0]) == pytest.approx(omx.velocity_limits[0])
    assert traj.duration == pytest.approx(6.0 / 4.8 + 4.8 / 8.0)


@pytest.mark.parametrize("profile", PROFILES)
def test_a_sweep_the_servos_cannot_drive_at_the_velocity_limit_is_slowed_until_they_can(omx, profile):
    # 4.8 rad/s is 99.6 % of the XM430's no-load speed: it has 0.015 N m left there, and joint 1
    # needs its friction (0.1 N m) at least
    traj = plan_joint_move(omx, [-3.0, 0.0, 0.0, 0.0], [3.0, 0.0, 0.0, 0.0], profile=profile)
    fastest = plan_joint_move(unservoed(omx), [-3.0, 0.0, 0.0, 0.0], [3.0, 0.0, 0.0, 0.0], profile=profile)
    assert fastest.duration < traj.duration < 2.0 * fastest.duration
    assert np.max(np.abs(traj.qd[:, 0])) < 0.95 * omx.velocity_limits[0]
    from robokin.motion.torque import torque_problem

    assert torque_problem(omx, traj) is None and torque_problem(omx, fastest) is not None


def unservoed(robot: robokin.Robot) -> robokin.Robot:
    """``robot`` with its servos unknown: no torque check, so plans use the joint limits fully."""
    import dataclasses

    return dataclasses.replace(robot, servos=())


def test_a_given_duration_is_honoured(omx):
    traj = plan_joint_move(omx, omx.pose("home"), [0.2, -0.8, 0.9, 0.1], duration=3.0)
    assert traj.duration == 3.0 and len(traj.t) == 301


def test_a_duration_too_short_for_the_limits_is_refused_with_the_shortest_allowed(omx):
    shortest = plan_joint_move(omx, omx.pose("home"), [1.0, 0.0, 0.0, 0.0]).duration
    with pytest.raises(
        JointLimitError, match=rf"0\.1 s move is too fast: joint1 .* shortest allowed .* {shortest:.3g} s"
    ):
        plan_joint_move(omx, omx.pose("home"), [1.0, 0.0, 0.0, 0.0], duration=0.1)


def test_a_move_to_where_the_arm_already_is_is_one_sample(omx):
    traj = plan_joint_move(omx, omx.pose("home"), omx.pose("home"))
    assert traj.duration == 0.0 and traj.q.shape == (1, 4)
    np.testing.assert_array_equal(traj.goal, omx.pose("home"))


def test_a_goal_outside_the_limits_is_refused_naming_the_joint_and_its_range(omx):
    with pytest.raises(JointLimitError, match=r"joint2 = 2\.0000 rad \(114\.6°\) is above its range -1\.5000 to 1\.5"):
        plan_joint_move(omx, omx.pose("home"), [0.0, 2.0, 0.0, 0.0])


def test_a_start_just_beyond_a_limit_is_moved_onto_it_and_one_further_away_is_refused(omx):
    traj = plan_joint_move(omx, [0.0, 1.5 + 1e-4, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0])
    assert traj.q[0, 1] == 1.5
    with pytest.raises(JointLimitError, match="the arm starts outside its limits"):
        plan_joint_move(omx, [0.0, 1.6, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0])


@pytest.mark.parametrize(
    ("kwargs", "words"),
    [
        ({"profile": "cubic"}, "unknown motion profile 'cubic'; use one of: quintic, trapezoid"),
        ({"duration": -1.0}, "positive number of seconds"),
        ({"duration": math.nan}, "positive number of seconds"),
        ({"rate": 0.0}, "sample rate must be a positive number"),
    ],
)
def test_bad_planning_options_are_input_errors_that_say_what_is_valid(omx, kwargs, words):
    with pytest.raises(InputError, match=words):
        plan_joint_move(omx, omx.pose("home"), [0.1, 0.0, 0.0, 0.0], **kwargs)


def test_a_goal_of_the_wrong_length_is_an_input_error(omx):
    with pytest.raises(InputError, match="expected 4 joint values"):
        plan_joint_move(omx, omx.pose("home"), [0.1, 0.0])


# ---------------------------------------------------------------------- validation of any trajectory
def _good(omx):
    return plan_joint_move(omx, omx.pose("home"), [0.5, 0.0, 0.0, 0.5], duration=2.0)


def test_a_planned_trajectory_passes_validation_from_where_it_starts(omx):
    validate_trajectory(omx, _good(omx), start=omx.pose("home"))


def test_validation_refuses_a_sample_beyond_a_joint_limit_and_says_when(omx):
    traj = _good(omx)
    q = traj.q.copy()
    q[100, 3] = 2.5
    with pytest.raises(JointLimitError, match=r"breaks a joint limit at 1\.00 s: joint4 = 2\.5000 rad"):
        validate_trajectory(omx, Trajectory(traj.t, q, traj.qd))


def test_validation_refuses_a_velocity_above_the_limit(omx):
    traj = _good(omx)
    qd = traj.qd.copy()
    qd[50, 0] = 5.0
    with pytest.raises(
        JointLimitError, match=r"moves joint1 at 5\.000 rad/s at 0\.50 s, above its velocity limit 4\.800"
    ):
        validate_trajectory(omx, Trajectory(traj.t, traj.q, qd))


def test_validation_refuses_a_jump_between_samples_even_when_the_velocities_look_fine(omx):
    traj = _good(omx)
    q = traj.q.copy()
    q[120:, 0] += 0.2
    q = np.clip(q, omx.lower, omx.upper)
    with pytest.raises(JointLimitError, match=r"jumps joint1 by .* between 1\.190 s and 1\.200 s"):
        validate_trajectory(omx, Trajectory(traj.t, q, traj.qd))


def test_validation_refuses_a_trajectory_that_does_not_end_at_rest(omx):
    traj = _good(omx)
    qd = traj.qd.copy()
    qd[-1, 2] = 0.1
    with pytest.raises(JointLimitError, match="must end at rest"):
        validate_trajectory(omx, Trajectory(traj.t, traj.q, qd))


def test_validation_refuses_a_trajectory_that_starts_away_from_the_arm(omx):
    with pytest.raises(InputError, match=r"starts 0\.5000 from where joint1 is"):
        validate_trajectory(omx, _good(omx), start=[0.5, -1.0, 1.0, 0.0])


@pytest.mark.parametrize(
    ("t", "q", "words"),
    [
        (np.zeros(3), np.zeros((3, 3)), "a trajectory is t"),
        (np.array([0.0, 0.5, 0.5]), np.zeros((3, 4)), "strictly increase"),
        (np.array([0.1, 0.5, 0.6]), np.zeros((3, 4)), "start at 0"),
        (np.array([0.0, 0.5, np.nan]), np.zeros((3, 4)), "only finite numbers"),
    ],
)
def test_validation_refuses_malformed_trajectories(omx, t, q, words):
    with pytest.raises(InputError, match=words):
        validate_trajectory(omx, Trajectory(t, q, np.zeros_like(q)))


def test_interpolation_holds_the_ends_and_is_linear_between_samples(omx):
    traj = _good(omx)
    q, qd = traj.interpolate([-1.0, 0.005, 10.0])
    np.testing.assert_allclose(q[0], traj.q[0])
    np.testing.assert_allclose(q[1], (traj.q[0] + traj.q[1]) / 2)
    np.testing.assert_allclose(q[2], traj.q[-1])
    assert qd.shape == (3, 4)
