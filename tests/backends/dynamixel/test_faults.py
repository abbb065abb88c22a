"""Every failure users really hit on a DYNAMIXEL arm becomes one sentence that says what to check,
and nothing moves that should not.

Faults are injected in the emulator (tests/support/dxl_emulator.py); the backend talks to it through
the unmodified ``dynamixel-sdk`` over a pseudo-terminal, in this process or in a real ``robokin``
process (signals, kill -9). Each test counts itself for docs/reliability.md
(``_reliability.fault("dynamixel", ...)``) with what it measured:

* traceback: an exception that is not a :class:`robokin.RobokinError`, or CLI stderr that is neither
  empty nor one ``robokin: ...`` line;
* unexpected motion, from the emulator's write log: a goal position outside the servo's limit
  registers, a goal or a torque-on written by a refused command, or, once a fault is visible on the
  bus (or a signal arrived), any goal that is not a hold at the position the servo just reported.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import re
import signal
import stat
import subprocess
import sys
import time
from collections import defaultdict
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path

import numpy as np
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
from robokin.cli.main import main
from robokin.errors import JointLimitError
from robokin.locking import read_holder
from robokin.motion import plan_joint_move
from tests import _reliability
from tests.support.dxl_emulator import ALERT, BROADCAST_ID, PING, SYNC_READ, WRITE, DxlEmulator, Packet
from tests.support.dxl_testing import (
    TICKS_PER_RAD,
    after_goal_writes,
    assert_every_goal_within_limits,
    goals_outside_limits,
    motions_after,
    wait_still,
    writes_after,
)

pytestmark = pytest.mark.slow

JOINT_IDS = (11, 12, 13, 14)
ALL_IDS = (11, 12, 13, 14, 15)
FAR = [1.2, 0.6, -0.9, 1.2]  # a long move, clear of the table
EXE = [sys.executable, "-m", "robokin"]
#: where the moves of the real-process tests go (tool pointing down)
TARGET = (0.2, 0.05, 0.1)


@pytest.fixture(scope="module")
def omx():
    return robokin.load("omx")


@pytest.fixture
def emu():
    with DxlEmulator() as e:
        yield e
        assert_every_goal_within_limits(e)


def one_sentence(e: BaseException | None) -> str:
    assert isinstance(e, robokin.RobokinError), repr(e)
    text = str(e)
    assert "\n" not in text and text.count(". ") == 0, text
    return text


def connect(omx, emu, **options):
    return DynamixelBackend(omx, port=emu.port, **options).__enter__()


def attempt(f: Callable[[], object]) -> BaseException | None:
    """Run ``f``; the exception it raised (any kind: a non-RobokinError is counted, not hidden), or None."""
    try:
        f()
    except Exception as e:
        return e
    return None


def count(what: str, error: BaseException | None = None, *, motions: int = 0, tracebacks: int = 0) -> None:
    """Record one injected fault and assert that it did no harm."""
    tracebacks += int(error is not None and not isinstance(error, robokin.RobokinError))
    _reliability.fault("dynamixel", what, tracebacks=tracebacks, unexpected_motions=motions)
    assert tracebacks == 0, f"{what}: {type(error).__name__}: {error}"
    assert motions == 0, f"{what}: {motions} unexpected goal/torque writes"


def refused_connect(omx, emu: DxlEmulator | None, **options) -> tuple[BaseException | None, int]:
    """Connect (expected to fail); the error and how many goals or torque-ons it wrote anyway."""
    port = options.pop("port", None) or (emu.port if emu is not None else "/dev/null")
    first = emu.packets if emu is not None else 0
    error = attempt(lambda: DynamixelBackend(omx, port=port, **options).connect())
    return error, (writes_after(emu, first) + goals_outside_limits(emu)) if emu is not None else 0


# ---------------------------------------------------------------------------------- silent servos
def test_an_id_that_never_answers_is_named(omx, emu):
    emu[14].faults.silent = True
    error, motions = refused_connect(omx, emu)
    count("one servo silent at connect", error, motions=motions)
    assert isinstance(error, NoReplyError)
    text = one_sentence(error)
    assert text.startswith("no status packet from ID 14 (joint4) on /dev/")
    assert "at 1000000 baud while the others answer" in text
    assert "check the cable to that servo, its ID and its baud rate" in text
    assert error.dxl_id == 14


def test_a_whole_arm_at_the_wrong_baud_says_power_cable_baud(omx):
    with DxlEmulator(baudrate=57_600) as emu:  # factory-new XM430s
        error, motions = refused_connect(omx, emu)
        count("whole arm at the wrong baud rate", error, motions=motions)
        assert isinstance(error, NoReplyError)
        text = one_sentence(error)
        assert "no servo answers on" in text and "at 1000000 baud (expected IDs 11, 12, 13, 14, 15)" in text
        assert "powered (12 V), the cable and the baud rate (robokin scan" in text
        assert emu.ignored_wrong_baud > 0 and emu.last_line_speed == 1_000_000
        # at the right baud the same arm connects
        with DynamixelBackend(omx, port=emu.port, baudrate=57_600, retries=4) as b:
            assert b.read_joints().shape == (4,)


# ---------------------------------------------------------------------------------- damaged and slow replies
def test_a_corrupted_reply_says_check_cables_and_duplicate_ids(omx, emu):
    emu[12].faults.corrupt_replies = -1
    error, motions = refused_connect(omx, emu)
    count("every reply of one servo corrupted", error, motions=motions)
    assert isinstance(error, CorruptReplyError)
    text = one_sentence(error)
    assert text.startswith("corrupted status packet from ID 12 (joint2)")
    assert "loose contact or noise, that no two servos share an ID" in text


def test_an_occasional_corrupted_reply_is_retried(omx, emu):
    emu[12].faults.corrupt_replies = 2
    b = DynamixelBackend(omx, port=emu.port, retries=4)
    error = attempt(b.connect)
    try:
        count("two corrupted replies at connect (retried)", error, motions=goals_outside_limits(emu))
        assert error is None and emu[12].faults.corrupt_replies == 0
        assert b.read_joints().shape == (4,)
    finally:
        b.close()


def test_slow_replies_within_the_sdk_timeout_work(omx, emu):
    emu[13].faults.reply_delay = 0.004
    with DynamixelBackend(omx, port=emu.port, retries=4) as b:
        traj = plan_joint_move(omx, b.read_joints(), [0.2, 0.1, 0.1, 0.2])
        result = []
        error = attempt(lambda: result.append(b.execute(traj)))
        count("slow replies (4 ms) during a move", error, motions=goals_outside_limits(emu))
        assert error is None and result[0].completed


def test_replies_slower_than_the_sdk_timeout_say_return_delay_and_latency(omx, emu):
    bus = Bus(emu.port, 1_000_000, names={13: "joint3"}, retries=1)
    bus.open()
    try:
        emu[13].faults.reply_delay = 0.06  # the SDK gives up after about 34 ms
        first = emu.packets
        error = attempt(lambda: bus.ping(13))
        count("replies slower than the SDK's timeout", error, motions=writes_after(emu, first))
        assert isinstance(error, NoReplyError)
        text = one_sentence(error)
        assert error.late
        assert text.startswith("ID 13 (joint3) answered too late on")
        assert "Return Delay Time (address 9) to 0" in text and "latency timer to 1 ms" in text
        emu[13].faults.reply_delay = 0.0
        assert bus.ping(13) == 1020  # the late replies did not poison the next exchange
    finally:
        bus.close()


# ---------------------------------------------------------------------------------- hardware errors
def test_a_hardware_error_bit_refuses_to_connect_and_names_the_bit(omx, emu):
    emu[13].fail(1 << 5)
    error, motions = refused_connect(omx, emu)
    count("hardware error bit set at connect", error, motions=motions)
    assert isinstance(error, HardwareErrorStatusError)
    text = one_sentence(error)
    assert text.startswith("ID 13 (joint3) reports a hardware error: overload error (bit 5)")
    assert "remove what blocks or overloads the joint" in text and "until rebooted" in text
    assert error.errors == {13: 32}
    assert not emu.goal_writes(13)  # nothing was sent to move


def test_two_bits_are_both_named(omx, emu):
    emu[11].fail((1 << 0) | (1 << 4))
    error, motions = refused_connect(omx, emu)
    count("two hardware error bits set at connect", error, motions=motions)
    assert isinstance(error, HardwareErrorStatusError)
    assert re.search(r"input voltage error \(bit 0\).*electrical shock error \(bit 4\)", one_sentence(error))


def test_reboot_on_error_clears_it_and_connects(omx, emu):
    emu[13].fail(1 << 2)
    b = DynamixelBackend(omx, port=emu.port, reboot_on_error=True, retries=4)
    error = attempt(b.connect)
    try:
        count("hardware error at connect, reboot_on_error", error, motions=goals_outside_limits(emu))
        assert emu[13].get("hardware_error_status") == 0
        assert b.status()[2].hardware_error == 0
    finally:
        b.close()


def test_a_hardware_error_mid_move_stops_the_arm(omx, emu):
    with DynamixelBackend(omx, port=emu.port, retries=4) as b:
        traj = plan_joint_move(omx, b.read_joints(), FAR)

        def overload() -> None:
            with emu.lock:
                emu[12].fail(1 << 5)

        after_goal_writes(emu, 12, 20, overload)
        error = attempt(lambda: b.execute(traj))
        b.read_joints()  # a round trip: the emulator has handled the hold
        seen = [r.packet for r in emu.replies if r.dxl_id == 12 and r.error & ALERT]
        assert seen, "the alert bit never went out"
        count("hardware error mid-move", error, motions=motions_after(emu, seen[0]) + goals_outside_limits(emu))
        assert isinstance(error, HardwareErrorStatusError)
        text = one_sentence(error)
        assert text.startswith("ID 12 (joint2) reports a hardware error: overload error (bit 5)")
        assert "into the move, so the arm stopped and holds" in text
        assert emu.goal_write_log(JOINT_IDS, seen[0]), "no hold was sent"
        for dxl_id in (11, 13, 14):
            assert emu[dxl_id].get("goal_position") == emu.goal_writes(dxl_id)[-1]
        assert wait_still(emu, JOINT_IDS)
        assert abs(emu[11].get("present_position") - 2048) < 700  # stopped well short of the goal (+782)


# ---------------------------------------------------------------------------------- servos going away
def test_a_servo_vanishing_mid_move_stops_the_others_and_is_reported(omx, emu):
    with DynamixelBackend(omx, port=emu.port, retries=4) as b:
        traj = plan_joint_move(omx, b.read_joints(), FAR)
        emu[13].faults.vanish_after_goal_writes = 30
        error = attempt(lambda: b.execute(traj))
        assert b.bus.ping(11) == 1020  # a round trip (the hold is handled): the bus still works for the others
        gone = [packet for packet, dxl_id in emu.ignored if dxl_id == 13]
        assert gone, "servo 13 never went silent"
        count("servo vanishing mid-move", error, motions=motions_after(emu, gone[0]) + goals_outside_limits(emu))
        assert isinstance(error, ServoLostError)
        text = one_sentence(error)
        assert text.startswith("ID 13 (joint3) stopped answering")
        assert "into the move; the other servos hold where they are; check that servo's cable and power" in text
        assert error.lost == (13,)
        holds = {}
        for dxl_id in (11, 12, 14):
            goals = emu.goal_writes(dxl_id)
            holds[dxl_id] = goals[-1]
            assert len(goals) > 30
        assert wait_still(emu, (11, 12, 14))
        for dxl_id, goal in holds.items():
            assert emu[dxl_id].get("goal_position") == goal == emu[dxl_id].get("present_position")
        assert emu[11].get("present_position") < 2048 + 760  # held short of the goal (+782)


def test_unplugging_the_adapter_mid_move_says_check_the_usb_cable(omx):
    emu = DxlEmulator()
    try:
        b = DynamixelBackend(omx, port=emu.port, retries=4)
        b.connect()
        # 3 s: the unplug (the emulator stops answering, then its pty closes) lands well inside the
        # move even on a loaded machine (the fastest move, 0.93 s, once ended first in CI)
        traj = plan_joint_move(omx, b.read_joints(), FAR, duration=3.0)
        after_goal_writes(emu, 11, 20, emu.unplug)
        error = attempt(lambda: b.execute(traj))
        closing = attempt(b.close)  # closing after the device went away is harmless
        count("USB adapter unplugged mid-move", error if error is not None and closing is None else closing,
              motions=goals_outside_limits(emu))  # fmt: skip
        assert isinstance(error, PortError) and closing is None
        text = one_sentence(error)
        assert text.startswith(f"serial port {emu.port} stopped working")
        assert "check that the USB adapter is still plugged in" in text
        assert_every_goal_within_limits(emu)
    finally:
        emu.close()


# ---------------------------------------------------------------------------------- the port itself
def test_a_missing_port_says_check_the_adapter_and_the_name(omx):
    error, _ = refused_connect(omx, None, port="/dev/ttyUSB-robokin-missing")
    count("serial port missing", error)
    assert isinstance(error, PortError)
    text = one_sentence(error)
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
                    message = "ok opened"
                except BaseException as e:
                    kind = "ok" if isinstance(e, robokin.RobokinError) else "traceback"
                    message = f"{kind} {type(e).__name__}: {e}"
                os.write(write, message.encode())
                os._exit(0)
            os.close(write)
            os.waitpid(pid, 0)
            with os.fdopen(read) as f:
                kind, _, text = f.read().partition(" ")
            count("permission denied on the serial port", tracebacks=int(kind != "ok"), motions=writes_after(emu, 0))
            assert text.startswith("PortError: permission denied opening /dev/"), text
        else:
            error, motions = refused_connect(omx, emu)
            count("permission denied on the serial port", error, motions=motions)
            assert isinstance(error, PortError)
            text = "PortError: " + one_sentence(error)
        assert "add your user to the dialout group (sudo usermod -aG dialout $USER)" in text
    finally:
        os.chmod(emu.port, stat.S_IRUSR | stat.S_IWUSR)


def test_a_path_that_is_not_a_serial_port(omx, tmp_path):
    path = tmp_path / "not-a-tty"
    path.write_text("")
    error, _ = refused_connect(omx, None, port=str(path))
    count("a path that is not a serial port", error)
    assert isinstance(error, PortError)
    assert "is not a serial port" in one_sentence(error)


# ---------------------------------------------------------------------------------- the wrong arm
def test_a_servo_of_another_model_is_named(omx, emu):
    emu[13].set("model_number", 1060)
    error, motions = refused_connect(omx, emu)
    count("a servo of another model", error, motions=motions)
    assert isinstance(error, WrongModelError)
    assert one_sentence(error).startswith(
        "ID 13 (joint3) reports model 1060 (XL430-W250), but the robot file expects XM430-W350-T"
    )


def test_a_joint_resting_outside_its_limits_is_not_powered(omx, emu):
    emu[12].set("present_position", 500)  # -2.37 rad, below joint2's -1.5
    error, motions = refused_connect(omx, emu)
    count("a joint resting outside its limits at connect", error, motions=motions)
    assert isinstance(error, JointLimitError)
    text = one_sentence(error)
    assert text.startswith("joint2 is at -2.375 rad, outside its limits [-1.500, 1.500] rad")
    assert "with the torque off, move it by hand into that range" in text
    assert not emu[12].torque


def _first_hold_of_all(emu: DxlEmulator, ids: Sequence[int]) -> int | None:
    """The first packet, once streaming began, that set every joint of ``ids`` to a hold."""
    packets: dict[int, list] = defaultdict(list)
    for w in emu.goal_write_log(ids):
        packets[w.packet].append(w)
    streaming = False
    for packet in sorted(packets):
        writes = packets[packet]
        if len(writes) == len(ids) and all(w.is_hold for w in writes):
            if streaming:
                return packet
        elif any(not w.is_hold for w in writes):
            streaming = True
    return None


def test_a_blocked_joint_stops_the_move(omx, emu):
    with DynamixelBackend(omx, port=emu.port, max_lag=0.2, retries=4) as b:
        traj = plan_joint_move(omx, b.read_joints(), FAR)
        emu[11].frozen = True  # the joint cannot move
        error = attempt(lambda: b.execute(traj))
        b.read_joints()  # a round trip: the emulator has handled the hold
        hold = _first_hold_of_all(emu, JOINT_IDS)
        assert hold is not None, "the arm was never told to hold"
        count("a blocked joint mid-move", error, motions=motions_after(emu, hold) + goals_outside_limits(emu))
        assert isinstance(error, TrackingError)
        text = one_sentence(error)
        assert re.match(
            r"joint1 is \d\.\d{3} rad away from where the trajectory puts it \d\.\d\d s into the move", text
        )
        assert "not catching up (max_lag = 0.2 rad), so the arm stopped and holds; check that nothing blocks" in text
        assert emu[11].get("goal_position") == emu[11].get("present_position") == 2048  # told to hold where it is


# ---------------------------------------------------------------------------------- real processes
def _env(d: Path) -> dict[str, str]:
    env = dict(os.environ, ROBOKIN_STATE_DIR=str(d), COLUMNS="120")
    env.pop("ROBOKIN_DEBUG", None)
    return env


def _locks(d: Path) -> list[Path]:
    return sorted((d / "locks").glob("serial-*.lock"))


def _joints(emu: DxlEmulator) -> np.ndarray:
    return np.array([(emu[i].get("present_position") - 2048) / TICKS_PER_RAD for i in JOINT_IDS])


@contextlib.contextmanager
def _moving_process(emu: DxlEmulator, d: Path, sig: int, after: int = 100, again: int | None = None) -> Iterator[dict]:
    """A real ``robokin move --backend dynamixel`` (3 s) that gets ``sig`` once servo 11 has received
    ``after`` streamed goals, while it waits for the reply of its next SYNC_READ (mid-cycle: every
    goal it writes later comes from its reaction to the signal); ``again``: a second signal at the
    first SYNC_READ after its hold (while it waits for the arm to stand still). Yields what happened."""
    start = emu[11].goal_writes
    target = [str(v) for v in TARGET]
    argv = ["move", *target, "90", "--deg", "--duration", "3", "--backend", "dynamixel", "--port", emu.port]
    p = subprocess.Popen([*EXE, *argv], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=_env(d))
    info: dict = {"process": p}

    def when(packet: Packet) -> bool:
        return packet.instruction == SYNC_READ and emu[11].goal_writes >= start + after

    def act() -> None:
        info["packet"] = emu.packets  # every later packet was sent after the signal
        info["q"] = _joints(emu)
        os.kill(p.pid, sig)
        time.sleep(0.005)  # the child's handler runs while it waits for this reply
        if again is not None:
            emu.interject(held, signal_again)

    def held(packet: Packet) -> bool:
        return packet.instruction == SYNC_READ and bool(emu.goal_write_log([11], info["packet"]))

    def signal_again() -> None:
        assert again is not None
        os.kill(p.pid, again)
        time.sleep(0.005)

    emu.interject(when, act)
    try:
        info["out"], info["err"] = p.communicate(timeout=60)
        yield info
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()


def _state_in_process(emu: DxlEmulator, d: Path, monkeypatch: pytest.MonkeyPatch) -> tuple[int, dict, str]:
    """``robokin state --backend dynamixel --json`` in this process: the next program on the port."""
    monkeypatch.setenv("ROBOKIN_STATE_DIR", str(d))
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(["state", "--backend", "dynamixel", "--port", emu.port, "--json"])
    return code, json.loads(out.getvalue()) if code == 0 else {}, err.getvalue()


@pytest.mark.parametrize(
    ("sig", "again", "code"),
    [(signal.SIGINT, None, 130), (signal.SIGTERM, None, 143), (signal.SIGINT, signal.SIGINT, 130),
     (signal.SIGTERM, signal.SIGTERM, 143)],
)  # fmt: skip
def test_a_signal_mid_move_holds_the_servos_and_frees_the_port(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, sig: int, again: int | None, code: int
) -> None:
    with DxlEmulator() as emu, _moving_process(emu, tmp_path, sig, again=again) as run:
        p, out, err = run["process"], run["out"], run["err"]
        assert "packet" in run, (p.returncode, err)
        after = run["packet"]
        assert wait_still(emu, JOINT_IDS)
        motions = motions_after(emu, after) + goals_outside_limits(emu)
        bad_err = err not in ("", "robokin: interrupted\n")  # no traceback, no internal error, one line at most
        name = "+".join(signal.Signals(x).name for x in (sig, again) if x is not None)
        _reliability.fault("dynamixel", f"{name} mid-move (real process)", tracebacks=int(bad_err),
                           unexpected_motions=motions)  # fmt: skip
        assert p.returncode == code, (p.returncode, err)
        assert not bad_err and motions == 0, (err, motions)
        holds = emu.goal_write_log(JOINT_IDS, after)
        if again is None:
            # like the simulator: the move itself stopped, said so on stdout, and nothing went wrong
            assert err == "" and "stopped after" in out, (out, err)
            assert sorted(w.dxl_id for w in holds) == list(JOINT_IDS)  # one hold per joint, where it stood
        else:  # the second signal interrupts the wait for the arm to stand still: one more hold
            assert err == "robokin: interrupted\n", err
            assert sorted(w.dxl_id for w in holds) == sorted(JOINT_IDS * 2)
        assert all(emu[i].torque for i in ALL_IDS)  # documented: the arm keeps holding after robokin exits
        q = _joints(emu)
        for i, dxl_id in enumerate(JOINT_IDS):
            assert emu[dxl_id].get("goal_position") == emu[dxl_id].get("present_position")
            assert abs(q[i] - run["q"][i]) < 0.1  # stopped near where the signal found it
        goal = robokin.load("omx").ik(TARGET, pitch=np.pi / 2, near=np.zeros(4)).require()
        k = int(np.argmax(np.abs(goal)))
        assert 0.05 < q[k] / goal[k] < 0.9, (q, goal)  # stopped part of the way
        assert not _locks(tmp_path)  # released
        first = emu.packets
        code2, state, err2 = _state_in_process(emu, tmp_path, monkeypatch)
        assert code2 == 0, err2
        assert writes_after(emu, first) == 0  # connecting to a holding arm moves nothing
        np.testing.assert_allclose(state["q"], _joints(emu), atol=1.5 / TICKS_PER_RAD)


def test_kill_9_mid_move_leaves_a_stale_lock_that_the_next_process_takes(tmp_path: Path) -> None:
    with DxlEmulator() as emu, _moving_process(emu, tmp_path, signal.SIGKILL) as run:
        p = run["process"]
        assert p.returncode == -signal.SIGKILL and "packet" in run, (p.returncode, run["err"])
        stale = _locks(tmp_path)
        assert len(stale) == 1 and read_holder(stale[0])[0] == p.pid  # the dead process's lock file stays
        assert wait_still(emu, JOINT_IDS)
        last = {i: emu.goal_writes(i)[-1] for i in JOINT_IDS}
        q = _joints(emu)
        r = subprocess.run([*EXE, "state", "--backend", "dynamixel", "--port", emu.port, "--json"],
                           capture_output=True, text=True, timeout=60, env=_env(tmp_path))  # fmt: skip
        # nothing is written after the kill: the next process connects to a holding arm without a goal
        motions = writes_after(emu, run["packet"]) + goals_outside_limits(emu)
        bad_err = r.returncode != 0 or r.stderr != ""
        _reliability.fault("dynamixel", "kill -9 mid-move (real process), next process takes the port",
                           tracebacks=int(bad_err), unexpected_motions=motions)  # fmt: skip
        assert not bad_err and motions == 0, (r.returncode, r.stderr, motions)
        # the arm is where the emulator says: at the last setpoint it was sent, holding it
        np.testing.assert_allclose(json.loads(r.stdout)["q"], q, atol=1.5 / TICKS_PER_RAD)
        for dxl_id in JOINT_IDS:
            assert emu[dxl_id].torque and emu[dxl_id].get("present_position") == last[dxl_id]
        assert not _locks(tmp_path)  # the next process took the stale lock and released it


def test_scan_while_robokin_drives_the_port_is_refused_without_touching_the_bus(
    omx, emu, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A scan changes the port's baud rate: it would cut the driving process off its servos."""
    monkeypatch.setenv("ROBOKIN_STATE_DIR", str(tmp_path))
    with DynamixelBackend(omx, port=emu.port, retries=4) as b:
        traj = plan_joint_move(omx, b.read_joints(), [0.1, 0.1, -0.1, 0.1])
        packets, speed = emu.packets, emu.last_line_speed
        out, err = io.StringIO(), io.StringIO()
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            code = main(["scan", "--port", emu.port, "--baud", "57600", "1000000"])
        untouched = emu.packets == packets and emu.last_line_speed == speed
        one_line = re.fullmatch(r"robokin: error: [^\n]+\n", err.getvalue()) is not None
        _reliability.fault("dynamixel", "robokin scan while a backend drives the port",
                           tracebacks=int(not one_line), unexpected_motions=int(not untouched))  # fmt: skip
        assert code == 6 and one_line and untouched, (code, err.getvalue())
        assert f"the serial port {emu.port} is in use by this process" in err.getvalue()
        assert b.execute(traj).completed  # the driving backend never noticed
    assert_every_goal_within_limits(emu)


@pytest.mark.parametrize(
    ("sig", "code", "line"), [(signal.SIGINT, 130, "interrupted"), (signal.SIGTERM, 143, "terminated")]
)
def test_a_signal_while_connecting_never_leaves_a_servo_limp(tmp_path: Path, sig: int, code: int, line: str) -> None:
    """Setting the servos up (before the first move) turns a holding servo's torque off to fix its
    operating mode (EEPROM): a signal right then must not leave it off (the arm would fall); it
    takes effect once the arm holds. (Connecting itself only reads.)"""
    with DxlEmulator() as emu:
        with emu.lock:
            emu[12].set("operating_mode", 1)  # left in velocity mode by another program, holding
            emu[12].set("torque_enable", 1)
        command = ["joints", "0", "0", "0", "0"]  # where the arm is: the setup, then no motion
        p = subprocess.Popen([*EXE, *command, "--backend", "dynamixel", "--port", emu.port], stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True, env=_env(tmp_path))  # fmt: skip
        fired: list[int] = []

        def mode_write(packet: Packet) -> bool:  # WRITE of Operating Mode (address 11) to ID 12
            return packet.instruction == WRITE and packet.dxl_id == 12 and packet.params[:2] == b"\x0b\x00"

        def act() -> None:
            fired.append(emu.packets)
            os.kill(p.pid, sig)
            time.sleep(0.005)

        emu.interject(mode_write, act)
        _, err = p.communicate(timeout=60)
        assert fired, (p.returncode, err)
        limp = [i for i in ALL_IDS if not emu[i].torque]
        # after the signal the setup only finishes: every goal a hold where the servo stands, then torque on
        motions = motions_after(emu, fired[0], torque=False) + goals_outside_limits(emu) + len(limp)
        # a signal during a move's setup stops that move as mid-move does: nothing on stderr, exit 130 / 143
        bad_err = err not in (f"robokin: {line}\n", "")
        _reliability.fault("dynamixel", f"{signal.Signals(sig).name} while connecting (torque off for EEPROM)",
                           tracebacks=int(bad_err), unexpected_motions=motions)  # fmt: skip
        assert p.returncode == code and not bad_err, (p.returncode, err)
        assert not limp and motions == 0, (limp, motions)
        assert emu[12].get("operating_mode") == 3  # the setup finished before the signal took effect
        assert emu[12].get("goal_position") == emu[12].get("present_position") == 2048
        assert not _locks(tmp_path)


@pytest.mark.parametrize(
    ("sig", "code", "line"), [(signal.SIGINT, 130, "interrupted"), (signal.SIGTERM, 143, "terminated")]
)
def test_a_signal_during_scan_ends_it_in_one_line_and_frees_the_port(
    omx, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, sig: int, code: int, line: str
) -> None:
    with DxlEmulator() as emu:
        p = subprocess.Popen([*EXE, "scan", "--port", emu.port, "--baud", "1000000", "57600", "--json"],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=_env(tmp_path))  # fmt: skip
        emu.interject(lambda packet: packet.instruction == PING and packet.dxl_id == BROADCAST_ID,
                      lambda: os.kill(p.pid, sig))  # fmt: skip
        out, err = p.communicate(timeout=60)
        bad_err = err != f"robokin: {line}\n" or out != ""
        _reliability.fault("dynamixel", f"{signal.Signals(sig).name} during robokin scan (real process)",
                           tracebacks=int(bad_err), unexpected_motions=len(emu.writes))  # fmt: skip
        assert p.returncode == code and not bad_err and not emu.writes, (p.returncode, out, err)
        assert not _locks(tmp_path)
        monkeypatch.setenv("ROBOKIN_STATE_DIR", str(tmp_path))
        with DynamixelBackend(omx, port=emu.port, retries=4) as b:  # the port is free, at the right speed again
            assert b.read_joints().shape == (4,)


def test_a_second_robokin_on_the_same_port_is_refused_in_use_by_pid_and_the_first_move_completes(
    tmp_path: Path,
) -> None:
    """Two real processes, one serial port: the second is refused before it opens the port, and
    the first move's setpoints stay one smooth monotonic ramp per joint (nothing interleaved)."""
    with DxlEmulator() as emu:
        start = emu[11].goal_writes
        argv = ["move", *map(str, TARGET), "90", "--deg", "--duration", "10", "--backend", "dynamixel",
                "--port", emu.port, "--json"]  # fmt: skip
        first = subprocess.Popen([*EXE, *argv], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                 env=_env(tmp_path))  # fmt: skip
        try:
            deadline = time.monotonic() + 30
            while emu[11].goal_writes < start + 50 and time.monotonic() < deadline and first.poll() is None:
                time.sleep(0.01)
            packets = emu.packets
            second = subprocess.run([*EXE, "joints", "0", "0", "0", "0", "--backend", "dynamixel", "--port", emu.port],
                                    capture_output=True, text=True, timeout=60, env=_env(tmp_path))  # fmt: skip
            mid_move = first.poll() is None
            out, err = first.communicate(timeout=60)
        finally:
            if first.poll() is None:
                first.kill()
                first.wait()
        assert mid_move, "the first move ended before the second process tried"
        one_line = re.fullmatch(r"robokin: error: [^\n]+\n", second.stderr) is not None
        # every goal after the second process started came from the first one's plan: per joint a
        # monotonic ramp toward its goal (a joint move), ending where the first process says
        report = json.loads(out) if first.returncode == 0 else {"q": [float("nan")] * 4, "completed": False}
        interleaved = 0
        for dxl_id in JOINT_IDS:
            ramp = np.array([w.goal for w in emu.goal_write_log([dxl_id], packets)], dtype=float)
            steps = np.diff(ramp) * np.sign(ramp[-1] - ramp[0]) if len(ramp) > 1 else np.zeros(0)
            interleaved += int(np.any(steps < -1))  # a tick of rounding either way
        motions = interleaved + goals_outside_limits(emu)
        _reliability.fault("dynamixel", "second robokin process on the same serial port mid-move (real processes)",
                           tracebacks=int(not one_line) + int(err != ""), unexpected_motions=motions)  # fmt: skip
        assert second.returncode == 6 and one_line and second.stdout == "", (second.returncode, second.stderr)
        assert f"the serial port {emu.port} is in use by PID {first.pid}" in second.stderr, second.stderr
        assert motions == 0 and err == "", (motions, err)
        assert first.returncode == 0 and report["completed"], (first.returncode, err)
        T = robokin.load("omx").fk(report["q"])
        assert np.linalg.norm(T[:3, 3] - np.array(TARGET)) < 2e-3
        np.testing.assert_allclose(report["q"], _joints(emu), atol=2e-3)
        assert not _locks(tmp_path)  # released by the first process as it ended
