"""The simulator's servo model against numbers a person can check by hand: the XM430-W350's
datasheet (stall torque, no-load speed) and control table (P gain 800, PWM limit 885, 4096 pulses a
turn), and MuJoCo's own gravity torques.

These drive the simulated servos directly (a goal held, no plan), so that what is measured is the
servo model alone; planned moves on it are tested with the other backend tests."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

import robokin
from robokin.backends.servo import ServoBank
from robokin.backends.sim import SimBackend, tuned_mjcf
from robokin.model import Robot, Servo

OMX = robokin.load("omx").with_scene(robokin.Scene(table=False))
SERVO = OMX.servos[0]
assert SERVO is not None
#: the arm stretched out level: upper arm and forearm along x (the upper arm's link leans by atan(24/128))
LEAN = math.atan2(0.024, 0.128)
LEVEL = np.array([0.0, LEAN, -LEAN, 0.0])


@pytest.fixture
def servo_sim(tmp_path: Path) -> Iterator[SimBackend]:
    yield from _sim(OMX, tmp_path)


def _sim(robot: Robot, tmp_path: Path) -> Iterator[SimBackend]:
    b = SimBackend(robot, state_dir=tmp_path, mode="servo")
    b.connect()
    try:
        b._physics()
        yield b
    finally:
        b.close()


def _hold(b: SimBackend, q: np.ndarray, seconds: float, goal: np.ndarray | None = None) -> np.ndarray:
    """Put the arm at ``q`` at rest, its servos' goal at ``goal`` (default ``q``); run; joints (T, n)."""
    b._place(q, None)
    if goal is not None:
        b._command(goal)
    out = []
    for _ in range(round(seconds / b.timestep)):
        b._run(1, lambda k: None, lambda: False)
        out.append(b._data.qpos[b._qadr].copy())
    return np.array(out)


def _gravity(b: SimBackend, q: np.ndarray) -> np.ndarray:
    """The joint torques gravity puts on the arm at rest at ``q`` (MuJoCo's bias forces)."""
    b._place(q, None)
    b._mj.mj_forward(b._model, b._data)
    out: np.ndarray = b._data.qfrc_bias[b._qadr].copy()
    return out


def test_the_servo_stiffness_is_the_control_tables_gain_through_the_motor() -> None:
    # K_P = 800 / 128 = 6.25 PWM per pulse; full duty (885) at 141.6 pulses = 0.2172 rad; 4.1 N m there
    assert SERVO.stiffness == pytest.approx(4.1 / (885 / 6.25 * 2 * math.pi / 4096), rel=1e-12)
    assert SERVO.stiffness == pytest.approx(18.9, abs=0.05)


def test_the_arm_held_level_sags_by_its_gravity_torque_over_the_servo_stiffness(servo_sim: SimBackend) -> None:
    g = _gravity(servo_sim, LEVEL)
    assert abs(g[1]) > 0.3  # the shoulder carries the whole arm out level: a sag worth measuring
    q = _hold(servo_sim, LEVEL, 3.0)
    sag = q[-1] - LEVEL
    expected = -g / SERVO.stiffness  # the spring K dq balances gravity
    for j in (1, 2):
        assert sag[j] == pytest.approx(expected[j], rel=0.10), (j, sag, expected)
    # and it has come to rest there
    assert np.max(np.abs(q[-1] - q[-50])) < 2e-3


def test_a_payload_beyond_the_stall_torque_makes_the_shoulder_give_way(tmp_path: Path) -> None:
    # out level the tool is 0.27 m beyond the shoulder: 1.5 kg there alone needs 1.5 * 9.81 * 0.27 = 4.0 N m
    heavy = OMX.with_payload(1.5)
    for b in _sim(heavy, tmp_path):
        need = abs(_gravity(b, LEVEL)[1])
        assert need > SERVO.stall_torque  # more than the servo has at stall
        q = _hold(b, LEVEL, 1.0)
        assert abs(q[-1, 1] - LEVEL[1]) > 0.3  # it does not hold: the arm falls
        # the servo was pushing all it could on the way: full duty
        assert abs(b._data.ctrl[b._aduty[1]]) == pytest.approx(SERVO.pwm_limit / 885.0)
    light = OMX.with_payload(0.3)
    for b in _sim(light, tmp_path / "light"):
        need = abs(_gravity(b, LEVEL)[1])
        assert need < 0.6 * SERVO.stall_torque
        q = _hold(b, LEVEL, 3.0)
        assert q[-1, 1] - LEVEL[1] == pytest.approx(need / SERVO.stiffness, rel=0.10)


@pytest.mark.parametrize("friction", [0.1, 1.0])
def test_the_top_speed_follows_the_torque_speed_line(tmp_path: Path, friction: float) -> None:
    # joint 1 turns about the vertical: no gravity, only friction loads it at full duty, so it
    # runs at the speed where stall_torque * (1 - w / no_load_speed) = friction
    servo = dataclasses.replace(SERVO, friction=friction)
    robot = dataclasses.replace(OMX, servos=(servo,) * OMX.dof)
    for b in _sim(robot, tmp_path):
        start = np.array([-2.5, -1.0, 1.0, 0.0])
        q = _hold(b, start, 1.5, goal=start + [5.0, 0.0, 0.0, 0.0])
        top = np.max(np.diff(q[:, 0]) / b.timestep)
        assert top == pytest.approx(servo.no_load_speed * (1.0 - friction / servo.stall_torque), rel=0.03)
        assert servo.no_load_speed == pytest.approx(46 * 2 * math.pi / 60, rel=1e-9)  # 46 rpm at 12 V


def test_the_servo_counts_whole_pulses_and_rests_within_a_few_of_its_goal(servo_sim: SimBackend) -> None:
    bank = ServoBank([SERVO])
    assert bank.pulses(np.array([2 * math.pi / 4096 * 10.4]))[0] == 10.0  # 0.088 deg a pulse
    start = np.array([0.0, -1.0, 1.0, 0.0])
    goal = start + [0.05, 0.0, 0.0, 0.0]  # joint 1: no gravity, friction only
    q = _hold(servo_sim, start, 1.0, goal=goal)
    err = abs(q[-1, 0] - goal[0]) * 4096 / (2 * math.pi)
    # it stops where the duty of the error no longer beats friction: 0.1 N m = 2.4 % duty = 3.5 pulses
    assert err <= SERVO.friction / SERVO.stall_torque * 885 / 6.25 + 1.0


def test_goals_reach_the_servos_at_100_hz_one_cycle_late(servo_sim: SimBackend) -> None:
    from robokin.motion.plan import plan_joints

    b = servo_sim
    start = np.array([0.0, -1.0, 1.0, 0.0])
    b._place(start, None)
    plan = plan_joints(OMX, start, start + [0.6, 0.0, 0.0, 0.0])
    goals: list[tuple[float, float]] = []
    b.recorder = lambda t, p: goals.append((t, float(b._goal[0])))
    b.execute(plan.trajectory)
    t = np.array([x[0] for x in goals])
    g = np.array([x[1] for x in goals])
    changes = t[1:][np.diff(g) != 0]
    assert len(changes) > 10
    cycles = changes / 0.01
    assert np.allclose(cycles, np.round(cycles), atol=1e-6)  # only on the 10 ms ticks
    # the goal in force from each tick is the plan's joint one tick (10 ms) before it, in pulses
    tick = np.floor(t / 0.01 + 1e-9) * 0.01
    sent = np.where(tick >= 0.01, tick - 0.01, 0.0)
    want = ServoBank([SERVO]).pulses(plan.trajectory.interpolate(np.minimum(sent, plan.trajectory.duration))[0][:, 0])
    assert np.max(np.abs(g - want)) <= 1.0  # (a tick's time computed two ways may round across a half pulse)
    assert np.mean(g == want) > 0.95


def test_the_servo_model_has_no_gravity_compensation_and_the_ideal_one_does() -> None:
    assert "gravcomp" not in tuned_mjcf(OMX, mode="servo")
    assert 'gravcomp="1"' in tuned_mjcf(OMX, mode="ideal")


def test_a_robot_without_servos_in_its_file_runs_only_ideal(tmp_path: Path) -> None:
    ur = robokin.load("ur5e")
    assert all(s is None for s in ur.servos)
    with pytest.raises(robokin.InputError, match="ideal"):
        SimBackend(ur, state_dir=tmp_path, mode="servo")
    assert SimBackend(ur, state_dir=tmp_path).mode == "ideal"


def test_servo_fields_are_what_the_model_uses() -> None:
    assert isinstance(SERVO, Servo)
    assert SERVO.back_emf == pytest.approx(SERVO.stall_torque / SERVO.no_load_speed)
