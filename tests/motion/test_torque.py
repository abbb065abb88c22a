"""The torque check of every motion (robokin.motion.torque, through validate_trajectory) and the
predicted sag of an arm at rest."""

from __future__ import annotations

import re

import numpy as np
import pytest

import robokin
from robokin.dynamics import gravity_torques
from robokin.errors import TorqueError
from robokin.motion import plan_joint_move, plan_pose_move, validate_trajectory
from robokin.motion.torque import TORQUE_MARGIN, needed_torques, predicted_sag, servo_torques, torque_problem
from robokin.motion.trajectory import still

G = 9.81
#: q = 0: the tool is 0.024 + 0.124 + 0.126 m in front of joint 2's axis
R2 = 0.274


@pytest.fixture(scope="module")
def omx() -> robokin.Robot:
    return robokin.load("omx")


def test_a_payload_joint2_cannot_hold_out_flat_is_refused_with_numbers_checkable_by_hand(omx):
    own = -float(gravity_torques(omx, np.zeros(4))[1])  # the arm's own weight about joint 2 at q = 0
    assert 0.4 < own < 0.8
    heavy = omx.with_payload(1.2)
    need = own + 1.2 * G * R2  # 3.66 N m, more than 0.8 x 4.1 = 3.28 N m
    with pytest.raises(TorqueError) as e:
        validate_trajectory(heavy, still(np.zeros(4)))
    text = str(e.value)
    assert text == (
        f"joint2 would need {need:.2f} N m to hold the arm there with 1.2 kg at the tool, but its XM430-W350 "
        f"has 3.28 N m to give at 0.00 rad/s (80% of 4.10 N m); carry less or move slower"
    )
    assert e.value.exit_code == 10 and "\n" not in text
    assert e.value.fields() == {
        "joint": "joint2",
        "time": 0.0,
        "needed": pytest.approx(need, rel=1e-12),
        "available": pytest.approx(TORQUE_MARGIN * 4.1),
        "speed": 0.0,
        "payload": 1.2,
    }
    with pytest.raises(TorqueError, match=r"^joint2 would need .* with 1\.2 kg at the tool"):
        plan_joint_move(heavy, omx.pose("home"), np.zeros(4))  # slowing down cannot help: refused
    # just under what it can hold: 0.8 x 4.1 = own + m g r
    m = (TORQUE_MARGIN * 4.1 - own) / (G * R2)
    validate_trajectory(omx.with_payload(m - 0.01), still(np.zeros(4)))
    with pytest.raises(TorqueError):
        validate_trajectory(omx.with_payload(m + 0.01), still(np.zeros(4)))


def test_normal_moves_with_100_g_pass(omx):
    arm = omx.with_payload(0.1)
    home = omx.pose("home")
    plan_joint_move(arm, home, [0.5, -0.5, 0.5, 0.5])
    plan_joint_move(arm, home, np.zeros(4), profile="trapezoid")
    plan_pose_move(arm, home, [0.2, 0.0, 0.1], np.pi / 2)
    plan_pose_move(arm, home, [0.2, 0.05, 0.1], np.pi / 2, line=True)


def test_a_heavy_move_too_fast_for_the_torque_speed_line_is_refused_and_passes_slower(omx):
    arm = omx.with_payload(0.5)  # it holds 0.5 kg out flat (about 1.9 of 3.28 N m)
    validate_trajectory(arm, still(np.zeros(4)))
    # joint 2 lifts the arm from below horizontal (lowering it, the servo brakes and has more)
    start, goal = [0.0, 0.8, -0.6, 0.0], [0.0, -1.2, 0.3, 0.0]
    fastest = plan_joint_move(omx, start, goal).duration
    with pytest.raises(TorqueError) as e:
        plan_joint_move(arm, start, goal, duration=fastest)
    err = e.value
    assert err.joint == "joint2" and abs(err.speed) > 1.0 and 0.0 < err.time < fastest
    servo = omx.servos[1]
    assert servo is not None
    # driving: the line at that speed, with the margin
    assert err.available == pytest.approx(TORQUE_MARGIN * float(servo.available_torque(err.speed)), rel=1e-9)
    assert err.needed > err.available
    assert re.search(rf"at {abs(err.speed):.2f} rad/s \(80% of ", str(err))
    plan_joint_move(arm, start, goal, duration=3.0 * fastest)  # slower: within the line
    slowed = plan_joint_move(arm, start, goal)  # no duration: the planner slows it down itself
    assert slowed.duration > fastest


def test_what_a_joint_needs_is_rigid_bodies_armature_friction_and_damping(omx):
    traj = plan_joint_move(omx, omx.pose("home"), [0.6, -0.3, 0.4, 0.2], rate=1000.0)
    need = needed_torques(omx, traj)
    from robokin.dynamics import inverse_dynamics
    from robokin.motion.torque import accelerations

    qdd = accelerations(traj)
    np.testing.assert_allclose(qdd[1:-1], np.gradient(traj.qd, traj.t, axis=0)[1:-1], rtol=1e-12)

    rigid = inverse_dynamics(omx, traj.q, traj.qd, qdd)
    moving = np.abs(traj.qd) > 1e-9
    np.testing.assert_allclose(need - rigid, np.where(moving, 0.1 * np.sign(traj.qd), 0.0), atol=1e-12)
    assert need.shape == traj.q.shape


def test_braking_has_more_torque_than_driving(omx):
    speed = np.array([[1.0, 1.0, -1.0, 0.0]])
    have, known = servo_torques(omx, speed, np.array([[1.0, -1.0, 1.0, 1.0]]))
    s = omx.servos[0]
    assert s is not None and known.all()
    np.testing.assert_allclose(have[0], [4.1 - s.back_emf, 4.1 + s.back_emf, 4.1 + s.back_emf, 4.1])


def test_robots_without_servos_or_masses_are_not_checked(omx):
    ur = robokin.load("ur5e").with_payload(50.0)
    assert torque_problem(ur, still(np.zeros(6))) is None  # no servos: unknown torques
    import dataclasses

    bare = dataclasses.replace(omx, inertials=())
    assert torque_problem(bare, still(np.zeros(4))) is None


def test_the_predicted_sag_balances_gravity_against_the_servo_springs(omx):
    q = np.zeros(4)  # out flat
    sag = predicted_sag(omx, q)
    K = np.array([s.stiffness for s in omx.servos if s is not None])
    np.testing.assert_allclose(K * sag, -gravity_torques(omx, q + sag), atol=1e-9)  # K dq = -g(q + dq)
    assert sag[0] == 0.0 and 1.0 < np.degrees(sag[1]) < 2.0  # about a degree and a half at joint 2
    assert np.all(sag[1:] > 0.0)  # every pitch joint droops (+ about y is down)
    drop = omx.fk(q)[2, 3] - omx.fk(q + sag)[2, 3]
    assert 0.005 < drop < 0.02  # the tool 5 to 20 mm lower
    heavier = predicted_sag(omx.with_payload(0.3), q)
    assert np.all(heavier[1:] > sag[1:])
    up = predicted_sag(omx, [0.0, 0.0, -np.pi / 2 + 0.1, 0.0])  # forearm up: far less on joint 2
    assert abs(up[1]) < sag[1] / 2
    assert np.all(predicted_sag(robokin.load("ur5e"), np.zeros(6)) == 0.0)
    with pytest.raises(robokin.InputError):
        predicted_sag(omx, np.zeros((2, 4)))
