"""Every failure users really hit becomes one sentence that says what to check.

Faults are injected in the emulator (tests/support/dxl_emulator.py); the backend talks to it through
the unmodified ``dynamixel-sdk`` over a pseudo-terminal.
"""

from __future__ import annotations

import os
import re
import stat

import pytest

import robokin
from robokin.backends.dynamixel import (
    Bus,
    CorruptReplyError,
    DynamixelBackend,
    HardwareErrorStatusError,
    NoReplyError,
    PortError,
    ServoLostError,
    TrackingError,
    WrongModelError,
)
from robokin.errors import JointLimitError
from robokin.motion import plan_joint_move
from tests.support.dxl_emulator import DxlEmulator
from tests.support.dxl_testing import after_goal_writes, assert_every_goal_within_limits

JOINT_IDS = (11, 12, 13, 14)
FAR = [1.2, 0.9, -0.9, 1.2]


@pytest.fixture(scope="module")
def omx():
    return robokin.load("omx")


@pytest.fixture
def emu():
    with DxlEmulator() as e:
        yield e
        assert_every_goal_within_limits(e)


def one_sentence(e: BaseException) -> str:
    text = str(e)
    assert "\n" not in text and text.count(". ") == 0, text
    assert isinstance(e, robokin.RobokinError)
    return text


def connect(omx, emu, **options):
    return DynamixelBackend(omx, port=emu.port, **options).__enter__()


# ---------------------------------------------------------------------------------- silent servos
def test_an_id_that_never_answers_is_named(omx, emu):
    emu[14].faults.silent = True
    with pytest.raises(NoReplyError) as info:
        connect(omx, emu)
    text = one_sentence(info.value)
    assert text.startswith("no status packet from ID 14 (joint4) on /dev/")
    assert "at 1000000 baud while the others answer" in text
    assert "check the cable to that servo, its ID and its baud rate" in text
    assert info.value.dxl_id == 14


def test_a_whole_arm_at_the_wrong_baud_says_power_cable_baud(omx):
    with DxlEmulator(baudrate=57_600) as emu:  # factory-new XM430s
        with pytest.raises(NoReplyError) as info:
            connect(omx, emu)
        text = one_sentence(info.value)
        assert "no servo answers on" in text and "at 1000000 baud (expected IDs 11, 12, 13, 14, 15)" in text
        assert "powered (12 V), the cable and the baud rate (robokin scan" in text
        assert emu.ignored_wrong_baud > 0 and emu.last_line_speed == 1_000_000
        # at the right baud the same arm connects
        with DynamixelBackend(omx, port=emu.port, baudrate=57_600, retries=4) as b:
            assert b.read_joints().shape == (4,)


# ---------------------------------------------------------------------------------- damaged and slow replies
def test_a_corrupted_reply_says_check_cables_and_duplicate_ids(omx, emu):
    emu[12].faults.corrupt_replies = -1
    with pytest.raises(CorruptReplyError) as info:
        connect(omx, emu)
    text = one_sentence(info.value)
    assert text.startswith("corrupted status packet from ID 12 (joint2)")
    assert "loose contact or noise, that no two servos share an ID" in text


def test_an_occasional_corrupted_reply_is_retried(omx, emu):
    emu[12].faults.corrupt_replies = 2
    b = connect(omx, emu, retries=4)
    try:
        assert emu[12].faults.corrupt_replies == 0
        assert b.read_joints().shape == (4,)
    finally:
        b.close()


def test_slow_replies_within_the_sdk_timeout_work(omx, emu):
    emu[13].faults.reply_delay = 0.004
    with DynamixelBackend(omx, port=emu.port, retries=4) as b:
        traj = plan_joint_move(omx, b.read_joints(), [0.2, 0.1, 0.1, 0.2])
        assert b.execute(traj).completed


def test_replies_slower_than_the_sdk_timeout_say_return_delay_and_latency(omx, emu):
    bus = Bus(emu.port, 1_000_000, names={13: "joint3"}, retries=1)
    bus.open()
    try:
        emu[13].faults.reply_delay = 0.06  # the SDK gives up after about 34 ms
        with pytest.raises(NoReplyError) as info:
            bus.ping(13)
        text = one_sentence(info.value)
        assert info.value.late
        assert text.startswith("ID 13 (joint3) answered too late on")
        assert "Return Delay Time (address 9) to 0" in text and "latency timer to 1 ms" in text
        emu[13].faults.reply_delay = 0.0
        assert bus.ping(13) == 1020  # the late replies did not poison the next exchange
    finally:
        bus.close()


# ---------------------------------------------------------------------------------- hardware errors
def test_a_hardware_error_bit_refuses_to_connect_and_names_the_bit(omx, emu):
    emu[13].fail(1 << 5)
    with pytest.raises(HardwareErrorStatusError) as info:
        connect(omx, emu)
    text = one_sentence(info.value)
    assert text.startswith("ID 13 (joint3) reports a hardware error: overload error (bit 5)")
    assert "remove what blocks or overloads the joint" in text and "until rebooted" in text
    assert info.value.errors == {13: 32}
    assert not emu.goal_writes(13)  # nothing was sent to move


def test_two_bits_are_both_named(omx, emu):
    emu[11].fail((1 << 0) | (1 << 4))
    with pytest.raises(
        HardwareErrorStatusError, match=r"input voltage error \(bit 0\).*electrical shock error \(bit 4\)"
    ):
        connect(omx, emu)


def test_reboot_on_error_clears_it_and_connects(omx, emu):
    emu[13].fail(1 << 2)
    with DynamixelBackend(omx, port=emu.port, reboot_on_error=True, retries=4) as b:
        assert emu[13].get("hardware_error_status") == 0
        assert b.status()[2].hardware_error == 0


def test_a_hardware_error_mid_move_stops_the_arm(omx, emu):
    with DynamixelBackend(omx, port=emu.port, retries=4) as b:
        traj = plan_joint_move(omx, b.read_joints(), FAR)

        def overload() -> None:
            with emu.lock:
                emu[12].fail(1 << 5)

        after_goal_writes(emu, 12, 20, overload)
        with pytest.raises(HardwareErrorStatusError) as info:
            b.execute(traj)
        text = one_sentence(info.value)
        assert text.startswith("ID 12 (joint2) reports a hardware error: overload error (bit 5)")
        assert "into the move, so the arm stopped and holds" in text
        b.read_joints()  # a round trip: the emulator has handled the hold
        for dxl_id in (11, 13, 14):
            assert emu[dxl_id].get("goal_position") == emu.goal_writes(dxl_id)[-1]
        assert emu.wait_until(lambda: all(emu[i].get("moving") == 0 for i in JOINT_IDS))
        assert abs(emu[11].get("present_position") - 2048) < 700  # stopped well short of the goal (+782)


# ---------------------------------------------------------------------------------- servos going away
def test_a_servo_vanishing_mid_move_stops_the_others_and_is_reported(omx, emu):
    with DynamixelBackend(omx, port=emu.port, retries=4) as b:
        traj = plan_joint_move(omx, b.read_joints(), FAR)
        emu[13].faults.vanish_after_goal_writes = 30
        with pytest.raises(ServoLostError) as info:
            b.execute(traj)
        text = one_sentence(info.value)
        assert text.startswith("ID 13 (joint3) stopped answering")
        assert "into the move; the other servos hold where they are; check that servo's cable and power" in text
        assert info.value.lost == (13,)
        b.read_joints  # noqa: B018 (the bus still works for the others)
        holds = {}
        for dxl_id in (11, 12, 14):
            goals = emu.goal_writes(dxl_id)
            holds[dxl_id] = goals[-1]
            assert len(goals) > 30
        assert emu.wait_until(lambda: all(emu[i].get("moving") == 0 for i in (11, 12, 14)))
        for dxl_id, goal in holds.items():
            assert emu[dxl_id].get("goal_position") == goal == emu[dxl_id].get("present_position")
        assert emu[11].get("present_position") < 2048 + 760  # held short of the goal (+782)


def test_unplugging_the_adapter_mid_move_says_check_the_usb_cable(omx):
    emu = DxlEmulator()
    try:
        b = DynamixelBackend(omx, port=emu.port, retries=4)
        b.connect()
        traj = plan_joint_move(omx, b.read_joints(), FAR)
        after_goal_writes(emu, 11, 20, emu.unplug)
        with pytest.raises(PortError) as info:
            b.execute(traj)
        text = one_sentence(info.value)
        assert text.startswith(f"serial port {emu.port} stopped working")
        assert "check that the USB adapter is still plugged in" in text
        b.close()  # closing after the device went away is harmless
        assert_every_goal_within_limits(emu)
    finally:
        emu.close()


# ---------------------------------------------------------------------------------- the port itself
def test_a_missing_port_says_check_the_adapter_and_the_name(omx):
    with pytest.raises(PortError) as info:
        DynamixelBackend(omx, port="/dev/ttyUSB-robokin-missing").connect()
    text = one_sentence(info.value)
    assert text.startswith("serial port /dev/ttyUSB-robokin-missing does not exist")
    assert "(ls /dev/ttyUSB* /dev/ttyACM*, or robokin scan)" in text


def test_permission_denied_says_join_the_dialout_group(omx, emu):
    os.chmod(emu.port, 0)
    try:
        if os.geteuid() == 0:
            # root opens anything: try from a child process that has dropped to "nobody"
            read, write = os.pipe()
            pid = os.fork()
            if pid == 0:  # pragma: no cover - the child
                try:
                    os.setgid(65534)
                    os.setuid(65534)
                    Bus(emu.port, 1_000_000).open()
                    message = "opened"
                except BaseException as e:
                    message = f"{type(e).__name__}: {e}"
                os.write(write, message.encode())
                os._exit(0)
            os.close(write)
            os.waitpid(pid, 0)
            with os.fdopen(read) as f:
                text = f.read()
            assert text.startswith("PortError: permission denied opening /dev/"), text
        else:
            with pytest.raises(PortError) as info:
                DynamixelBackend(omx, port=emu.port).connect()
            text = "PortError: " + one_sentence(info.value)
        assert "add your user to the dialout group (sudo usermod -aG dialout $USER)" in text
    finally:
        os.chmod(emu.port, stat.S_IRUSR | stat.S_IWUSR)


def test_a_path_that_is_not_a_serial_port(omx, tmp_path):
    path = tmp_path / "not-a-tty"
    path.write_text("")
    with pytest.raises(PortError, match="is not a serial port"):
        DynamixelBackend(omx, port=str(path)).connect()


# ---------------------------------------------------------------------------------- the wrong arm
def test_a_servo_of_another_model_is_named(omx, emu):
    emu[13].set("model_number", 1060)
    with pytest.raises(WrongModelError) as info:
        connect(omx, emu)
    text = one_sentence(info.value)
    assert text.startswith("ID 13 (joint3) reports model 1060 (XL430-W250), but the robot file expects XM430-W350-T")


def test_a_joint_resting_outside_its_limits_is_not_powered(omx, emu):
    emu[12].set("present_position", 500)  # -2.37 rad, below joint2's -1.5
    with pytest.raises(JointLimitError) as info:
        connect(omx, emu)
    text = one_sentence(info.value)
    assert text.startswith("joint2 is at -2.375 rad, outside its limits [-1.500, 1.500] rad")
    assert "with the torque off, move it by hand into that range" in text
    assert not emu[12].torque


def test_a_blocked_joint_stops_the_move(omx, emu):
    with DynamixelBackend(omx, port=emu.port, max_lag=0.2, retries=4) as b:
        traj = plan_joint_move(omx, b.read_joints(), FAR)
        emu[11].frozen = True  # the joint cannot move
        with pytest.raises(TrackingError) as info:
            b.execute(traj)
        text = one_sentence(info.value)
        assert re.match(
            r"joint1 is \d\.\d{3} rad away from where the trajectory puts it \d\.\d\d s into the move", text
        )
        assert "not catching up (max_lag = 0.2 rad), so the arm stopped and holds; check that nothing blocks" in text
        b.read_joints()  # a round trip: the emulator has handled the hold
        assert emu[11].get("goal_position") == emu[11].get("present_position") == 2048  # told to hold where it is
