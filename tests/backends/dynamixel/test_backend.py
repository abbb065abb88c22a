"""DynamixelBackend on the OMX: setup, streaming, holding, gripper, safety. Real SDK + pty + emulator."""

from __future__ import annotations

import _thread
import dataclasses
import math
import subprocess
import sys
import threading

import numpy as np
import pytest

import robokin
from robokin.backends.dynamixel import DynamixelBackend, from_robot
from robokin.backends.dynamixel import ticks as tk
from robokin.errors import JointLimitError, RobotFileError
from robokin.motion import Trajectory, plan_joint_move
from tests.support.dxl_emulator import DxlEmulator
from tests.support.dxl_testing import (
    OMX_IDS,
    after_goal_writes,
    assert_every_goal_within_limits,
    expected_limit_ticks,
    wait_still,
)

JOINT_IDS = (11, 12, 13, 14)
#: a busy test machine can stall a reply past the SDK's 34 ms timeout now and then: retry more
RETRIES = 4


@pytest.fixture(scope="module")
def omx():
    return robokin.load("omx")


@pytest.fixture
def emu():
    with DxlEmulator() as e:
        yield e
        assert_every_goal_within_limits(e)


@pytest.fixture
def arm(omx, emu):
    b = DynamixelBackend(omx, port=emu.port, retries=RETRIES)
    b.connect()
    yield b
    b.close()


def present(emu, dxl_id):
    return emu[dxl_id].get("present_position")


# ---------------------------------------------------------------------------------- conversions and config
def test_ticks_conversions():
    assert tk.rad_to_ticks(0.0) == 2048
    assert tk.rad_to_ticks(math.pi / 2) == 3072
    assert tk.rad_to_ticks(-math.pi / 2) == 1024
    assert tk.ticks_to_rad(3072) == pytest.approx(math.pi / 2)
    assert math.degrees(tk.ticks_to_rad(2049)) == pytest.approx(0.088, abs=1e-3)
    assert tk.limit_ticks(-math.pi, math.pi) == (0, 4095)  # clipped to one turn
    lo, hi = tk.limit_ticks(-1.5, 1.5)
    assert tk.ticks_to_rad(lo) >= -1.5 and tk.ticks_to_rad(hi) <= 1.5  # rounded inward
    assert tk.ticks_to_rad(lo - 1) < -1.5 and tk.ticks_to_rad(hi + 1) > 1.5
    assert tk.velocity_to_units(4.8) == 201  # 4.8 rad/s = 45.8 rpm = 200.2 units of 0.229 rpm, rounded up


def test_the_servo_ids_baud_and_modes_come_from_the_robot_file(omx):
    cfg = from_robot(omx)
    assert cfg.joint_ids == JOINT_IDS and cfg.gripper_id == 15
    assert (cfg.baudrate, cfg.model_number, cfg.joint_operating_mode, cfg.gripper_operating_mode) == (
        1_000_000,
        1020,
        3,
        5,
    )
    assert cfg.names[13] == "joint3"


@pytest.mark.parametrize(
    ("hardware", "message"),
    [
        ({}, r"has no \[hardware.dynamixel\] table"),
        ({"dynamixel": {"ids": {"joint1": 11}}}, "no servo ID for joint 'joint2'"),
        ({"dynamixel": {"ids": {**OMX_IDS, "joint2": 11}}}, "the same servo ID"),
        ({"dynamixel": {"ids": OMX_IDS, "baudrate": 12345}}, "baudrate is 12345"),
        ({"dynamixel": {"ids": OMX_IDS, "protocol": 1.0}}, "Protocol 2.0 only"),
        ({"dynamixel": {"ids": OMX_IDS, "joint_operating_mode": 1}}, "robokin drives positions"),
        ({"dynamixel": {"ids": OMX_IDS, "model": "XQ999"}}, "not a DYNAMIXEL model robokin knows"),
        ({"dynamixel": {"ids": {**OMX_IDS, "elbow": 20}}}, "neither a joint"),
    ],
)
def test_a_bad_hardware_table_is_a_robot_file_error(omx, hardware, message):
    with pytest.raises(RobotFileError, match=message):
        DynamixelBackend(dataclasses.replace(omx, hardware=hardware))


def test_importing_robokin_and_the_backend_package_does_not_import_the_sdk():
    code = (
        "import sys, robokin, robokin.backends.dynamixel, robokin.cli.hardware, robokin.cli.main\n"
        "robokin.cli.main.build_parser()\n"
        "bad = [m for m in ('dynamixel_sdk', 'serial') if m in sys.modules]\n"
        "assert not bad, bad\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, timeout=60)


# ---------------------------------------------------------------------------------- connecting
def test_connecting_only_reads_then_the_setup_sets_modes_and_limits_with_the_torque_off_and_holds(omx, emu):
    # a servo left with its torque on, in velocity mode and time-based profile: all must be fixed
    with emu.lock:
        emu[11].set("operating_mode", 1)
        emu[11].set("torque_enable", 1)
        emu[12].set("drive_mode", 4 | 1)  # time-based profile + reverse direction (kept)
        emu[14].set("present_position", 2300)
    with DynamixelBackend(omx, port=emu.port, retries=RETRIES) as b:
        assert emu.writes == [] and not b.ready  # connecting reads only
        assert not emu[12].torque
        b.torque_on()  # what the first move or gripper command does
        assert b.ready
        modes = {i: emu[i].get("operating_mode") for i in OMX_IDS.values()}
        assert modes == {11: 3, 12: 3, 13: 3, 14: 3, 15: 5}
        assert emu[12].get("drive_mode") == 1
        for name, dxl_id in OMX_IDS.items():
            if name == "gripper":
                continue
            j = omx.chain.joints[omx.joint_names.index(name)]
            lo, hi = expected_limit_ticks(j.lower, j.upper)
            assert (emu[dxl_id].get("min_position_limit"), emu[dxl_id].get("max_position_limit")) == (lo, hi)
        # the gripper: its range in metres, through ROBOTIS's -0.015 m/rad, as limit registers
        g = omx.gripper
        ends = sorted(2048 + x / -0.015 * 4096 / (2 * math.pi) for x in (g.lower, g.upper))
        assert emu[15].get("min_position_limit") == math.ceil(ends[0])
        assert emu[15].get("max_position_limit") == math.floor(ends[1])
        assert emu[15].get("goal_current") == 200
        assert all(emu[i].torque for i in OMX_IDS.values())
        assert emu[14].get("goal_position") == 2300  # holds where it stood, no jump
        # the profile cap, 1.25 x 4.8 rad/s = 251 units, is above the factory Velocity Limit: the limit it is
        assert tk.velocity_to_units(4.8 * 1.25) == 251 > emu[11].get("velocity_limit") == 200
        assert emu[11].get("profile_velocity") == 200
        # every EEPROM write was made with the torque off: the emulator would have refused it otherwise
        assert all(w.accepted for w in emu.writes)
        eeprom = [w for w in emu.writes if w.address < 64]
        assert {w.dxl_id for w in eeprom} == set(OMX_IDS.values())


def test_a_second_connect_rewrites_no_eeprom(omx, emu):
    with DynamixelBackend(omx, port=emu.port, retries=RETRIES) as b:
        b.torque_on()
    before = len([w for w in emu.writes if w.address < 64])
    with DynamixelBackend(omx, port=emu.port, retries=RETRIES) as b:
        assert b.read_joints().shape == (4,)
        b.torque_on()
    assert len([w for w in emu.writes if w.address < 64]) == before
    assert all(emu[i].torque for i in OMX_IDS.values())  # never dropped the arm


def test_close_keeps_holding_unless_asked_and_torque_off_on_request(omx, emu):
    with DynamixelBackend(omx, port=emu.port, retries=RETRIES) as b:
        b.torque_on()
    assert all(emu[i].torque for i in OMX_IDS.values())
    with DynamixelBackend(omx, port=emu.port, retries=RETRIES) as b:
        b.torque_off()
        assert not any(emu[i].torque for i in OMX_IDS.values())
        b.torque_on()
        assert all(emu[i].torque for i in OMX_IDS.values())
    with DynamixelBackend(omx, port=emu.port, retries=RETRIES, torque_off_on_close=True):
        pass
    assert not any(emu[i].torque for i in OMX_IDS.values())


# ---------------------------------------------------------------------------------- moving
def test_a_move_is_streamed_and_reports_its_final_error(omx, emu, arm):
    goal = np.array([0.6, -0.5, 0.4, 0.8])
    arm.torque_on()
    traj = plan_joint_move(arm.robot, arm.read_joints(), goal)
    before = len(emu.goal_writes(14))  # the hold written by the setup
    result = arm.execute(traj)
    assert result.completed
    report = arm.last_report
    assert report is not None and report.completed and report.settled
    assert report.cycles >= 0.5 * traj.duration * arm.rate  # streamed, not one goal per joint
    assert np.all(np.abs(report.final_error) <= 1.0 / tk.TICKS_PER_RAD)  # within a tick
    np.testing.assert_allclose(result.q, goal, atol=1e-3)
    # the goals sent to joint4 rise monotonically from the start to the goal, one per cycle
    goals = emu.goal_writes(14)[before:]
    assert len(goals) == report.cycles
    assert goals == sorted(goals) and goals[-1] == tk.rad_to_ticks(0.8)
    assert 0 < report.rate <= arm.rate * 1.2
    assert np.max(report.max_lag) < arm.max_lag


def test_nothing_outside_the_limits_is_ever_written_even_near_them(omx, emu, arm):
    # goals exactly on the limits, including joint1 at +pi (its tick, 4096, is beyond the last one, 4095);
    # the arm leant back with the wrist up: clear of the table and itself (most other corners are not)
    goal = np.array([omx.upper[0], omx.lower[1], omx.lower[2], omx.upper[3]])
    traj = plan_joint_move(arm.robot, arm.read_joints(), goal)
    assert arm.execute(traj).completed
    assert emu.goal_writes(11)[-1] == 4095
    limits = {i: expected_limit_ticks(j.lower, j.upper) for i, j in zip(JOINT_IDS, omx.chain.joints, strict=True)}
    limits[15] = (emu[15].get("min_position_limit"), emu[15].get("max_position_limit"))
    assert_every_goal_within_limits(emu, limits)


def test_a_trajectory_beyond_a_limit_is_refused_before_any_write(omx, emu, arm):
    start = arm.read_joints()
    traj = plan_joint_move(arm.robot, start, [0.2, 0.2, 0.2, 0.2], duration=3.0)
    q = traj.q.copy()
    q[len(q) // 2, 1] = omx.upper[1] + 0.05
    before = len(emu.writes)
    with pytest.raises(JointLimitError, match="joint2"):
        arm.execute(Trajectory(traj.t, q, traj.qd))
    assert len(emu.writes) == before
    with pytest.raises(JointLimitError, match="refusing to send joint3"):
        arm.joints_to_ticks(np.array([0.0, 0.0, 1.6, 0.0]))


def test_stop_from_another_thread_holds_where_the_arm_is(omx, emu, arm):
    traj = plan_joint_move(arm.robot, arm.read_joints(), [1.2, 0.5, -0.5, 1.2])
    after_goal_writes(emu, 11, 25, arm.stop)
    result = arm.execute(traj)
    assert not result.completed
    assert 0.0 < result.motion_time < traj.duration
    # holding: every joint's last goal is where it stands, and it stands still (on a loaded machine the
    # backend's settle time may end while a joint still brakes onto that goal)
    assert wait_still(emu, JOINT_IDS)
    for dxl_id in JOINT_IDS:
        assert emu[dxl_id].get("goal_position") == present(emu, dxl_id)
        assert emu[dxl_id].get("moving") == 0
    assert abs(result.q[0]) < 1.1


def test_ctrl_c_holds_the_arm_then_interrupts(omx, emu, arm):
    traj = plan_joint_move(arm.robot, arm.read_joints(), [-1.2, 0.8, -0.8, -1.2])
    after_goal_writes(emu, 12, 25, _thread.interrupt_main)
    with pytest.raises(KeyboardInterrupt):
        arm.execute(traj)
    arm.read_joints()  # a round trip: the emulator has handled every packet sent before it
    last = {i: emu.goal_writes(i)[-1] for i in JOINT_IDS}
    assert emu.wait_until(lambda: all(emu[i].get("moving") == 0 for i in JOINT_IDS))
    for dxl_id in JOINT_IDS:
        # the hold: the last goal is where the joint was when Ctrl-C came, short of the target
        assert emu[dxl_id].get("goal_position") == last[dxl_id] == present(emu, dxl_id)
    assert 2048 - 800 < last[11] < 2048 - 10
    assert arm.read_joints().shape == (4,)  # the bus still works afterwards


def test_the_gripper_moves_within_its_range_and_reports_metres(omx, emu, arm):
    assert arm.gripper(0.015) == pytest.approx(0.015, abs=1e-4)
    goal = emu[15].get("goal_position")
    assert goal == round(2048 + 0.015 / -0.015 * 4096 / (2 * math.pi))
    assert arm.read_gripper() == pytest.approx(0.015, abs=1e-4)
    assert arm.gripper(omx.gripper.lower) == pytest.approx(omx.gripper.lower, abs=1e-4)


def test_status_reports_every_servo(omx, emu, arm):
    with emu.lock:
        emu[13].set("present_temperature", 41)
    assert not any(r.torque for r in arm.status())  # connecting only reads
    arm.torque_on()
    rows = arm.status()
    assert [r.dxl_id for r in rows] == [11, 12, 13, 14, 15]
    assert [r.name for r in rows] == ["joint1", "joint2", "joint3", "joint4", "gripper"]
    assert rows[2].temperature == 41
    assert all(r.torque and r.hardware_error == 0 for r in rows)


def test_a_hardware_error_blocks_a_move_and_names_the_bit(omx, emu, arm):
    with emu.lock:
        emu[12].fail(1 << 2)
    traj = plan_joint_move(arm.robot, arm.read_joints(), [0.3, 0.2, 0.2, 0.3])
    before = len(emu.goal_writes(11))
    with pytest.raises(robokin.BackendError, match=r"ID 12 \(joint2\) reports a hardware error: overheating error"):
        arm.execute(traj)
    assert len(emu.goal_writes(11)) == before
    arm.reboot()
    assert emu[12].get("hardware_error_status") == 0 and emu[12].torque
    assert arm.execute(plan_joint_move(arm.robot, arm.read_joints(), [0.3, 0.2, 0.2, 0.3])).completed


def test_stop_with_a_stop_event_is_thread_safe_while_streaming(omx, emu, arm):
    cancel = threading.Event()
    traj = plan_joint_move(arm.robot, arm.read_joints(), [0.9, 0.0, 0.0, 0.0])
    after_goal_writes(emu, 11, 10, cancel.set)
    result = arm.execute(traj, cancel=cancel)
    assert not result.completed
    assert arm.last_report is not None and not arm.last_report.completed


def test_open_backend_finds_it_by_name(omx, emu):
    from robokin.backends import open_backend

    with open_backend("dynamixel", omx, port=emu.port, retries=RETRIES) as b:
        assert isinstance(b, DynamixelBackend) and b.name == "dynamixel"
        np.testing.assert_allclose(b.read_joints(), np.zeros(4), atol=1e-9)


def test_an_error_in_a_progress_callback_holds_the_arm(omx, emu, arm):
    def boom(fraction: float) -> None:
        if fraction > 0.3:
            raise RuntimeError("progress display failed")

    with pytest.raises(RuntimeError, match="progress display failed"):
        arm.execute(plan_joint_move(arm.robot, arm.read_joints(), [0.9, 0.5, -0.5, 0.9]), progress=boom)
    arm.read_joints()  # a round trip: the emulator has handled the hold
    assert emu.wait_until(lambda: all(emu[i].get("moving") == 0 for i in JOINT_IDS))
    assert all(emu[i].get("goal_position") == present(emu, i) for i in JOINT_IDS)
    assert present(emu, 11) < tk.rad_to_ticks(0.9) - 50


def test_plans_start_from_the_goal_a_holding_servo_keeps_not_from_where_it_sagged_to(omx, emu, arm):
    goal = np.array([0.3, 0.2, -0.4, 0.9])
    arm.execute(plan_joint_move(arm.robot, arm.commanded_joints(), goal))
    np.testing.assert_allclose(arm.commanded_joints(), goal, atol=0.5 / tk.TICKS_PER_RAD)
    # the shoulder sags 20 pulses under a load: it rests short of the goal it still holds
    with emu.lock:
        shoulder = emu[12]
        shoulder.frozen = True
        shoulder.pos -= 20
        shoulder._sync_present()
    measured, held = arm.read_joints(), arm.commanded_joints()
    assert held[1] - measured[1] == pytest.approx(20 / tk.TICKS_PER_RAD, abs=1e-9)
    np.testing.assert_allclose(held, goal, atol=0.5 / tk.TICKS_PER_RAD)
    # the next move starts from the held goal: its first goal for the shoulder is the one it held
    shoulder.frozen = False
    before = len(emu.goal_writes(12))
    arm.execute(plan_joint_move(arm.robot, arm.commanded_joints(), goal + np.array([0.0, 0.1, 0.0, 0.0])))
    first = emu.goal_writes(12)[before]
    assert abs(first - tk.rad_to_ticks(goal[1])) <= 1
    # a limp servo holds nothing: with the torque off the arm's commanded joints are the measured ones
    arm.torque_off()
    np.testing.assert_array_equal(arm.commanded_joints(), arm.read_joints())
