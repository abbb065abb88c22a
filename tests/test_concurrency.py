"""One process at a time per arm: robokin.locking, and the simulator taking its lock, with real
processes."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

import robokin
from robokin.backends.sim import SimBackend
from robokin.locking import LockedError, ResourceLock, read_holder, ros_lock, serial_lock, sim_lock
from tests import _reliability

pytestmark = pytest.mark.slow

EXE = [sys.executable, "-m", "robokin"]


def _env(d: Path) -> dict[str, str]:
    env = dict(os.environ, ROBOKIN_STATE_DIR=str(d), COLUMNS="120")
    env.pop("ROBOKIN_DEBUG", None)
    return env


def _holder(d: Path, seconds: float = 30.0) -> subprocess.Popen[str]:
    """A robokin process in the middle of a long move on the simulator in ``d``."""
    p = subprocess.Popen([*EXE, "joints", "1.2", "0", "0", "0", "--duration", str(seconds), "--realtime"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=_env(d))  # fmt: skip
    assert p.stdout is not None
    assert "(Ctrl-C stops)" in p.stdout.readline()
    return p


def test_a_second_process_gets_in_use_by_pid_and_does_not_move_the_arm(tmp_path: Path) -> None:
    first = _holder(tmp_path)
    try:
        state = tmp_path / "sim-omx.json"
        before = state.read_bytes() if state.exists() else b""
        for args in (["joints", "0", "0", "0", "0"], ["move", "0.2", "0", "0.1", "90", "--deg"], ["home"],
                     ["gripper", "open"], ["state", "--json"], ["sim", "reset"]):  # fmt: skip
            r = subprocess.run([*EXE, *args], capture_output=True, text=True, timeout=60, env=_env(tmp_path))
            moved = (state.read_bytes() if state.exists() else b"") != before
            _reliability.fault("sim", "second process while a move runs", unexpected_motions=int(moved),
                               tracebacks=int("Traceback" in r.stderr))  # fmt: skip
            assert r.returncode == 6, (args, r.stderr)
            assert f"is in use by PID {first.pid} (" in r.stderr and r.stderr.count("\n") == 1, r.stderr
            assert "wait for it to finish or stop it" in r.stderr
            assert not moved
    finally:
        first.send_signal(signal.SIGINT)
        first.communicate(timeout=30)
    assert first.returncode == 130
    r = subprocess.run([*EXE, "state", "--json"], capture_output=True, text=True, timeout=60, env=_env(tmp_path))
    assert r.returncode == 0, r.stderr  # the lock went with the first process
    assert 0.0 < json.loads(r.stdout)["q"][0] < 1.2
    assert not (tmp_path / "sim-omx.lock").exists()


def test_the_lock_of_a_killed_process_is_taken_over(tmp_path: Path) -> None:
    for _ in range(3):
        first = _holder(tmp_path)
        assert read_holder(tmp_path / "sim-omx.lock")[0] == first.pid
        first.kill()  # SIGKILL: no clean-up at all; the lock file stays with a dead PID in it
        first.wait(timeout=30)
        assert (tmp_path / "sim-omx.lock").exists()
        sim = SimBackend(robokin.load("omx"), state_dir=tmp_path)
        with sim:
            assert sim.lock.took_over == first.pid
            assert read_holder(tmp_path / "sim-omx.lock")[0] == os.getpid()
        _reliability.fault("sim", "kill -9 of the lock holder, then a new process")
        assert not (tmp_path / "sim-omx.lock").exists()


def test_two_backends_of_one_process_exclude_each_other(tmp_path: Path) -> None:
    omx = robokin.load("omx")
    with SimBackend(omx, state_dir=tmp_path):
        with pytest.raises(LockedError, match=rf"in use by this process \(PID {os.getpid()}\)") as e:
            SimBackend(omx, state_dir=tmp_path).connect()
        assert e.value.exit_code == 6 and e.value.pid == os.getpid()
        with SimBackend(robokin.load("ur5e"), state_dir=tmp_path):  # another arm: its own lock
            pass
    with SimBackend(omx, state_dir=tmp_path):  # released on close
        pass


def test_a_failed_connect_releases_the_lock(tmp_path: Path) -> None:
    omx = robokin.load("omx")
    (tmp_path / "sim-omx.json").write_text("{corrupt")
    with pytest.raises(robokin.BackendError, match="robokin sim reset"):
        SimBackend(omx, state_dir=tmp_path).connect()
    assert not (tmp_path / "sim-omx.lock").exists()
    lock = sim_lock(tmp_path / "sim-omx.json", "omx")
    lock.acquire()
    lock.release()


def test_serial_port_and_ros_controller_locks(tmp_path: Path) -> None:
    dev = tmp_path / "ttyUSB0"
    dev.touch()
    alias = tmp_path / "by-id-usb-ROBOTIS"
    alias.symlink_to(dev)
    with serial_lock(str(dev), tmp_path / "locks") as held:
        assert held.held and "serial-" in held.path.name
        with pytest.raises(LockedError, match=r"the serial port .*by-id-usb-ROBOTIS is in use by this process"):
            serial_lock(str(alias), tmp_path / "locks").acquire()
    with ros_lock("arm_controller/", tmp_path / "locks") as a:
        with pytest.raises(LockedError, match="the ROS controller /arm_controller is in use"):
            ros_lock("/arm_controller", tmp_path / "locks").acquire()
        with ros_lock("/gripper_controller", tmp_path / "locks"):
            pass
        a.acquire()  # idempotent while held
    a.release()  # and releasing twice is harmless


def test_an_unwritable_lock_directory_is_a_backend_error(tmp_path: Path) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("")
    with pytest.raises(robokin.BackendError, match="cannot lock the thing"):
        ResourceLock(blocker / "x.lock", "the thing").acquire()


HAMMER = textwrap.dedent(
    """
    import os, sys, time
    from robokin.locking import ResourceLock, LockedError
    lock = ResourceLock(sys.argv[1], "the arm")
    log = os.open(sys.argv[2], os.O_WRONLY | os.O_APPEND | os.O_CREAT)
    got = 0
    deadline = time.monotonic() + float(sys.argv[3])
    while time.monotonic() < deadline:
        try:
            lock.acquire()
        except LockedError:
            continue
        os.write(log, f"in {os.getpid()}\\n".encode())
        time.sleep(0.0005)
        os.write(log, f"out {os.getpid()}\\n".encode())
        lock.release()
        got += 1
    print(got)
    """
)


def test_many_processes_racing_for_one_lock_never_hold_it_together(tmp_path: Path) -> None:
    """Acquire, hold, release (which removes the file) in a tight loop from 4 processes: the log
    of who holds it must never show two holders at once."""
    script = tmp_path / "hammer.py"
    script.write_text(HAMMER)
    lock, log = tmp_path / "arm.lock", tmp_path / "log"
    procs = [subprocess.Popen([sys.executable, str(script), str(lock), str(log), "2.0"], stdout=subprocess.PIPE,
                              text=True) for _ in range(4)]  # fmt: skip
    counts = [int(p.communicate(timeout=60)[0]) for p in procs]
    lines = log.read_text().split("\n")[:-1]
    overlaps = 0
    holder = None
    for line in lines:
        what, pid = line.split()
        if what == "in":
            overlaps += holder is not None
            holder = pid
        else:
            overlaps += holder != pid
            holder = None
    # one injected fault: contention; two holders at once would be an unexpected (interleaved) motion
    _reliability.fault("lock", f"4 processes racing for one lock for 2 s ({sum(counts)} acquisitions)",
                       unexpected_motions=overlaps)  # fmt: skip
    assert overlaps == 0 and sum(counts) == len(lines) // 2 and sum(counts) > 50
    assert sum(1 for c in counts if c) >= 2  # it really was shared
    assert not lock.exists()


def test_sigint_of_the_holder_during_its_move_then_the_next_command_runs(tmp_path: Path) -> None:
    first = _holder(tmp_path, 20.0)
    time.sleep(0.2)
    first.send_signal(signal.SIGINT)
    out, err = first.communicate(timeout=30)
    assert first.returncode == 130 and "stopped after" in out and err == ""
    r = subprocess.run([*EXE, "joints", "0", "-1", "1", "0", "--json"], capture_output=True, text=True, timeout=60,
                       env=_env(tmp_path))  # fmt: skip
    assert r.returncode == 0, r.stderr


def test_a_very_long_port_name_gets_its_own_lock_file_of_a_legal_length(tmp_path):
    """Found by fuzzing: a 300-character port path made the lock file name too long."""
    from robokin.locking import serial_lock

    a = serial_lock("/tmp/" + "y" * 300, tmp_path)
    b = serial_lock("/tmp/" + "y" * 299 + "z", tmp_path)
    with a:
        assert len(a.path.name) < 255
        with b:  # a different port: a different lock
            assert a.path != b.path
