"""The servos' own limits: read at connect, planned within, raised only on request. Real SDK + pty
+ the emulator at the XM430-W350's factory values (Velocity Limit 200 < the 251 robokin once wrote),
most of them with the older manual's strict rule on (a Profile Velocity above the Velocity Limit
is refused with a data range error)."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

import robokin
from robokin.backends.dynamixel import DynamixelBackend, ServoRefusedError
from robokin.backends.dynamixel import control_table as ct
from robokin.backends.dynamixel import ticks as tk
from robokin.backends.dynamixel.bus import Bus
from robokin.errors import BackendError, JointLimitError
from robokin.motion import plan_joint_move
from tests.support.dxl_emulator import ERR_DATA_RANGE, FACTORY_DEFAULTS, FIELDS, DxlEmulator
from tests.support.dxl_testing import OMX_IDS, TICKS_PER_RAD, assert_every_goal_within_limits

JOINT_IDS = (11, 12, 13, 14)
RETRIES = 4
VELOCITY_UNIT = 0.229 * 2 * math.pi / 60  # rad/s per unit, written here from the e-Manual, not imported
GOAL = [0.0, 1.2, -1.2, 0.0]  # joint2 and joint3 move 1.2 rad each: long enough to reach top speed


@pytest.fixture(scope="module")
def omx():
    return robokin.load("omx")


def profile_writes(emu: DxlEmulator, dxl_id: int, name: str) -> list[int]:
    f = FIELDS[name]
    return [v for w in emu.writes_to(dxl_id, f.address) if (v := w.value(f.address, f.size, signed=False)) is not None]


def assert_profiles_within_limits(emu: DxlEmulator) -> None:
    """No Profile Velocity / Acceleration above the servo's limit was ever written, and no write refused."""
    for dxl_id, servo in emu.servos.items():
        for name, limit in (("profile_velocity", "velocity_limit"), ("profile_acceleration", "acceleration_limit")):
            written = profile_writes(emu, dxl_id, name)
            assert written and max(written) <= servo.get(limit), (dxl_id, name, written, servo.get(limit))
    refused = [w for w in emu.writes if not w.accepted]
    assert not refused, refused[:3]


def test_the_emulator_starts_from_the_factory_table_and_its_strict_rule_refuses_251():
    assert FACTORY_DEFAULTS["velocity_limit"] == 200 < 251
    assert FACTORY_DEFAULTS["acceleration_limit"] == 32767
    assert (FACTORY_DEFAULTS["pwm_limit"], FACTORY_DEFAULTS["current_limit"]) == (885, 1193)
    assert (FACTORY_DEFAULTS["min_position_limit"], FACTORY_DEFAULTS["max_position_limit"]) == (0, 4095)
    for strict, accepted in ((False, True), (True, False)):
        with DxlEmulator(ids=(11,), strict=strict) as emu:
            bus = Bus(emu.port, 1_000_000, retries=RETRIES)
            bus.open()
            try:
                if accepted:
                    bus.write(11, ct.PROFILE_VELOCITY, 251)  # the current manual: 0..32767
                else:
                    with pytest.raises(ServoRefusedError, match="out of the item's range") as e:
                        bus.write(11, ct.PROFILE_VELOCITY, 251)  # the older one: at most the Velocity Limit
                    assert e.value.error == ERR_DATA_RANGE
                bus.write(11, ct.PROFILE_VELOCITY, 200)  # at the limit: always fine
            finally:
                bus.close()
            assert [w.accepted for w in emu.writes] == [accepted, True]


def test_connecting_reads_every_limit_register_and_writes_nothing(omx):
    with DxlEmulator(strict=True) as emu:
        with emu.lock:
            emu[12].set("velocity_limit", 150)
            emu[13].set("acceleration_limit", 800)
            emu[14].set("pwm_limit", 600)
            emu[15].set("current_limit", 150)
            emu[11].set("max_position_limit", 3500)
        with DynamixelBackend(omx, port=emu.port, retries=RETRIES) as b:
            lim = b.servo_limits
            assert sorted(lim) == sorted(OMX_IDS.values())
            assert lim[12].velocity == 150 and lim[11].velocity == 200
            assert lim[13].acceleration == 800 and lim[12].acceleration == 32767
            assert lim[14].pwm == 600 and lim[15].current == 150
            assert (lim[11].min_position, lim[11].max_position) == (0, 3500)
            # SI inside robokin: the backend's robot carries the servos' limits in rad/s and rad
            assert b.robot.velocity_limits[1] == pytest.approx(150 * VELOCITY_UNIT)
            assert b.robot.velocity_limits[0] == pytest.approx(200 * VELOCITY_UNIT)  # 4.796 < the file's 4.8
            assert b.robot.upper[0] == pytest.approx((3500 - 2048) / TICKS_PER_RAD)
            assert b.file_robot is omx and omx.velocity_limits[1] == 4.8
            assert emu.writes == []  # connecting only reads
            kinds = {(x.name, x.kind) for x in b.bounds}
            assert {("joint2", "velocity"), ("joint1", "position"), ("gripper", "current")} <= kinds


@pytest.mark.parametrize("strict", [False, True])
def test_a_factory_fresh_arm_moves_with_every_profile_within_the_servos_limits(omx, strict):
    with DxlEmulator(strict=strict) as emu:
        with DynamixelBackend(omx, port=emu.port, retries=RETRIES) as b:
            result = b.execute(plan_joint_move(b.robot, b.read_joints(), GOAL))
            assert result.completed
            np.testing.assert_allclose(result.q, GOAL, atol=2e-3)
            assert b.gripper(0.01) == pytest.approx(0.01, abs=2e-4)
        assert_profiles_within_limits(emu)
        assert_every_goal_within_limits(emu)
        assert profile_writes(emu, 12, "profile_velocity") == [200]  # min(1.25 x 4.8 rad/s = 251, 200)


TURN = [3.0, 0.0, 0.0, 0.0]  # joint1 turns 3 rad: fast enough to be bound by its speed at 100 units


def _timed_move(omx, velocity_limit):
    with DxlEmulator(strict=True, velocity_limit=velocity_limit) as emu:
        with DynamixelBackend(omx, port=emu.port, retries=RETRIES) as b:
            plan = plan_joint_move(b.robot, b.read_joints(), TURN)
            t0 = time.perf_counter()
            result = b.execute(plan)
            wall = time.perf_counter() - t0
            note = b.bound_note(plan)
            peak = np.abs(plan.qd).max(axis=0)
            assert result.completed and b.last_report is not None and b.last_report.settled
        assert_profiles_within_limits(emu)
        assert_every_goal_within_limits(emu)
        return plan.duration, wall, note, peak, profile_writes(emu, 11, "profile_velocity")


def test_a_low_velocity_limit_on_one_servo_makes_the_move_slower_not_refused(omx):
    fast, fast_wall, fast_note, _, _ = _timed_move(omx, 200)
    slow, slow_wall, note, peak, pv = _timed_move(omx, {11: 100})
    # measured: 1.47 s at the factory limit (bound by the robot file's 8 rad/s^2), 2.34 s at 100 units
    assert slow > 1.4 * fast and slow_wall > fast_wall + 0.5 * (slow - fast), (fast, slow, fast_wall, slow_wall)
    assert 0.99 * 100 * VELOCITY_UNIT < peak[0] <= 100 * VELOCITY_UNIT * (1 + 1e-6)
    assert pv == [100]  # never above the servo's Velocity Limit
    assert fast_note is None
    assert note is not None and note.startswith("joint1's servo (ID 11) bounds it: its Velocity Limit (address 44)")
    assert "of 100 units allows 2.398 rad/s, below the robot file's 4.800 rad/s" in note and "--raise-limits" in note
    assert "\n" not in note


def test_the_joint_range_is_the_intersection_and_the_registers_are_only_narrowed(omx):
    top = 2048 + round(0.5 * TICKS_PER_RAD)  # joint2's servo stops at +0.5 rad (the robot file: +1.5)
    with DxlEmulator(strict=True) as emu:
        with emu.lock:
            emu[12].set("max_position_limit", top)
        with DynamixelBackend(omx, port=emu.port, retries=RETRIES) as b:
            assert b.robot.upper[1] == pytest.approx((top - 2048) / TICKS_PER_RAD)
            assert b.robot.lower[1] == omx.lower[1]  # the servo's 0 is beyond the file's -1.5 rad: the file's
            with pytest.raises(JointLimitError, match="joint2") as e:
                plan_joint_move(b.robot, b.read_joints(), [0.0, 1.0, -1.0, 0.0])
            note = b.limit_note(str(e.value))
            assert note is not None and "ID 12" in note and "Max Position Limit" in note.replace("Min/Max", "Max")
            assert emu.writes == []
            assert b.execute(plan_joint_move(b.robot, b.read_joints(), [0.0, 0.4, -0.4, 0.0])).completed
        lo = 2048 + math.ceil(omx.lower[1] * TICKS_PER_RAD - 1e-9)
        assert (emu[12].get("min_position_limit"), emu[12].get("max_position_limit")) == (lo, top)
        assert_every_goal_within_limits(emu)


def test_raising_the_limits_happens_only_when_asked_and_with_the_torque_off(omx):
    with DxlEmulator(strict=True, velocity_limit={12: 100}) as emu:
        with emu.lock:
            emu[13].set("max_position_limit", 2048 + 300)
            emu[15].set("current_limit", 150)
        with DynamixelBackend(omx, port=emu.port, retries=RETRIES) as b:
            assert emu.writes == []
            b.torque_on()
        assert emu[12].get("velocity_limit") == 100 and emu[15].get("current_limit") == 150  # kept
        assert emu[13].get("max_position_limit") == 2048 + 300
        assert emu[15].get("goal_current") == 150  # the robot file's 200, within the Current Limit
        before = len(emu.writes)
        with DynamixelBackend(omx, port=emu.port, retries=RETRIES, raise_limits=True) as b:
            assert b.robot.velocity_limits[1] == 4.8 and b.robot.upper[2] == omx.upper[2]
            assert len(emu.writes) == before  # connecting wrote nothing, even when raising
            b.torque_on()
            assert all(emu[i].torque for i in OMX_IDS.values())
        assert emu[12].get("velocity_limit") == tk.velocity_to_units(4.8 * 1.25) == 251
        assert emu[13].get("max_position_limit") == 2048 + math.floor(omx.upper[2] * TICKS_PER_RAD)
        assert emu[15].get("current_limit") == 200 and emu[15].get("goal_current") == 200
        assert emu[12].get("profile_velocity") == 251
        assert all(w.accepted for w in emu.writes)  # EEPROM written with the torque off, profiles within limits


def test_a_servo_that_cannot_move_is_refused_at_connect_in_one_sentence(omx):
    with DxlEmulator(velocity_limit={14: 0}) as emu:
        with pytest.raises(BackendError) as e:
            DynamixelBackend(omx, port=emu.port, retries=RETRIES).connect()
        text = str(e.value)
        assert text.startswith("ID 14 (joint4) has a Velocity Limit (address 44) of 0, so it cannot move")
        assert "\n" not in text and emu.writes == []


def test_a_low_acceleration_limit_caps_the_profile_and_the_plan(omx):
    with DxlEmulator(strict=True) as emu:
        with emu.lock:
            emu[11].set("acceleration_limit", 15)  # 15 x 214.577 rev/min^2 = 5.62 rad/s^2 < the file's 8
        with DynamixelBackend(omx, port=emu.port, retries=RETRIES) as b:
            a = 15 * 214.577 * 2 * math.pi / 3600
            assert b.robot.acceleration_limits[0] == pytest.approx(a)
            assert b.execute(plan_joint_move(b.robot, b.read_joints(), [1.0, 0.0, 0.0, 0.0])).completed
        assert profile_writes(emu, 11, "profile_acceleration") == [15]
        assert_profiles_within_limits(emu)
