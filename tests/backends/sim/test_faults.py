"""Faults on the simulator backend: writers killed mid-write, Ctrl-C and SIGTERM mid-move, a full
disk, a crash inside the physics, corrupt state files. After each one the arm holds, its state
file loads (or the problem is reported in one line with how to start over) and the exit code says
what happened."""

from __future__ import annotations

import contextlib
import errno
import io
import json
import os
import random
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import robokin
from robokin.backends.sim import SimBackend
from robokin.backends.state import SimState, load_state, save_state
from robokin.cli.main import main
from robokin.motion import plan_joint_move
from robokin.paths import state_path
from tests import _reliability

pytestmark = pytest.mark.slow

EXE = [sys.executable, "-m", "robokin"]
OMX = robokin.load("omx")


def _env(d: Path) -> dict[str, str]:
    env = dict(os.environ, ROBOKIN_STATE_DIR=str(d), COLUMNS="120")
    env.pop("ROBOKIN_DEBUG", None)
    return env


def _loads(path: Path) -> bool:
    try:
        load_state(path)
    except robokin.BackendError:
        return False
    return True


WRITER = textwrap.dedent(
    """
    import sys
    from pathlib import Path
    from robokin.backends.state import SimState, save_state
    path, k = Path(sys.argv[1]), 0
    print("ready", flush=True)
    while True:
        k += 1
        q = tuple(((k * (i + 1)) % 1000) / 1000.0 for i in range(4))
        save_state(path, SimState("omx", ("joint1", "joint2", "joint3", "joint4"), q, 0.001 * (k % 10)))
    """
)


def test_kill_9_of_a_writer_in_a_loop_never_leaves_a_corrupt_state(tmp_path: Path) -> None:
    script = tmp_path / "writer.py"
    script.write_text(WRITER)
    path = state_path("omx", tmp_path)
    rng = random.Random(9)
    kills = 0
    for _ in range(15):
        p = subprocess.Popen([sys.executable, str(script), str(path)], stdout=subprocess.PIPE, text=True)
        assert p.stdout is not None and p.stdout.readline() == "ready\n"
        time.sleep(rng.uniform(0.0, 0.03))
        p.kill()
        p.wait(timeout=30)
        kills += 1
        ok = _loads(path)
        _reliability.fault("sim", "kill -9 of a state writer mid-write", corrupt_states=int(not ok))
        assert ok, path.read_bytes()[:200]
    assert kills == 15 and path.exists()
    with SimBackend(OMX, state_dir=tmp_path):  # the next connect sweeps what the killed writers left
        pass
    assert sorted(p.name for p in tmp_path.iterdir()) == ["sim-omx.json", "writer.py"]


def _mover(d: Path, seconds: float = 20.0) -> subprocess.Popen[str]:
    p = subprocess.Popen([*EXE, "joints", "1.2", "-0.5", "0.5", "0.3", "--duration", str(seconds), "--realtime"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=_env(d))  # fmt: skip
    assert p.stdout is not None and "(Ctrl-C stops)" in p.stdout.readline()
    return p


def _q(d: Path) -> np.ndarray:
    s = load_state(d / "sim-omx.json")
    assert s is not None
    return np.array(s.q)


@pytest.mark.parametrize(
    ("signals", "code"),
    [((signal.SIGTERM,), 143), ((signal.SIGINT,), 130), ((signal.SIGINT, signal.SIGINT), 130),
     ((signal.SIGTERM, signal.SIGTERM), 143)],
)  # fmt: skip
def test_a_signal_mid_move_holds_the_arm_saves_a_consistent_state_and_says_so(
    tmp_path: Path, signals: tuple[int, ...], code: int
) -> None:
    home = OMX.pose("home")
    p = _mover(tmp_path)
    time.sleep(3.0)  # well into the move (its first 0.4 s move it by 0.1 mrad), even on a loaded machine
    for s in signals:
        p.send_signal(s)
        time.sleep(0.05)
    out, err = p.communicate(timeout=30)
    ok = _loads(tmp_path / "sim-omx.json")
    name = "+".join(signal.Signals(s).name for s in signals)
    _reliability.fault("sim", f"{name} mid-move (real process)", corrupt_states=int(not ok),
                       tracebacks=int("Traceback" in err or "internal error" in err))  # fmt: skip
    # a second signal that comes after main() has returned ends the process by that signal,
    # which a shell reports as the same 128 + n
    assert p.returncode == code or (len(signals) > 1 and p.returncode == -signals[-1]), (p.returncode, err)
    assert ok and "Traceback" not in err
    if len(signals) == 1:
        assert "stopped after" in out and err == ""  # the move itself stopped and held
    else:  # a second SIGTERM after the move's handler is gone ends robokin with "terminated"
        allowed = ("", "robokin: interrupted\n") + (("robokin: terminated\n",) if signals[-1] == signal.SIGTERM else ())
        assert err in allowed, err
    q = _q(tmp_path)
    assert home[0] < q[0] < 1.2  # stopped part of the way, and saved there
    assert not OMX.check_limits(q)
    r = subprocess.run([*EXE, "state", "--json"], capture_output=True, text=True, timeout=60, env=_env(tmp_path))
    assert r.returncode == 0 and np.allclose(json.loads(r.stdout)["q"], q, atol=1e-9)


def test_kill_9_mid_move_leaves_the_last_saved_state_and_a_free_arm(tmp_path: Path) -> None:
    save_state(tmp_path / "sim-omx.json", SimState("omx", OMX.joint_names, (0.1, -0.9, 0.8, 0.2), 0.0))
    for _ in range(3):
        before = (tmp_path / "sim-omx.json").read_bytes()
        p = _mover(tmp_path)
        time.sleep(0.2)
        p.kill()
        p.wait(timeout=30)
        ok = _loads(tmp_path / "sim-omx.json")
        same = (tmp_path / "sim-omx.json").read_bytes() == before
        _reliability.fault("sim", "kill -9 mid-move (real process)", corrupt_states=int(not ok))
        assert ok and same  # a killed simulator saves nothing: the arm is where the last command left it
        r = subprocess.run([*EXE, "state"], capture_output=True, text=True, timeout=60, env=_env(tmp_path))
        assert r.returncode == 0, r.stderr


# ---------------------------------------------------------------------- in-process faults
def _invoke(argv: list[str]) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(argv)
    return code, out.getvalue(), err.getvalue()


class _Boom(Exception):
    pass


@pytest.mark.parametrize("where", ["json.dump", "fsync", "replace"])
@pytest.mark.parametrize("fault", [KeyboardInterrupt, OSError(errno.ENOSPC, "No space left on device")])
def test_ctrl_c_or_a_full_disk_while_saving_keeps_the_old_state_and_no_temporary_file(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, where: str, fault: Any
) -> None:
    path = tmp_path / "sim-omx.json"
    save_state(path, SimState("omx", OMX.joint_names, (0.1, -0.9, 0.8, 0.2), 0.0))
    before = path.read_bytes()

    def fail(*a: Any, **k: Any) -> None:
        raise fault

    target = {"json.dump": "json.dump", "fsync": "os.fsync", "replace": "os.replace"}[where]
    monkeypatch.setattr(f"robokin.backends.state.{target}", fail)
    expected = KeyboardInterrupt if fault is KeyboardInterrupt else robokin.BackendError
    with pytest.raises(expected):
        save_state(path, SimState("omx", OMX.joint_names, (0.5, 0.0, 0.0, 0.0), 0.0))
    monkeypatch.undo()
    intact = path.read_bytes() == before
    _reliability.fault("sim", f"{'Ctrl-C' if fault is KeyboardInterrupt else 'disk full'} during {where} of a save",
                       corrupt_states=int(not intact))  # fmt: skip
    assert intact and sorted(p.name for p in tmp_path.iterdir()) == ["sim-omx.json"]


def test_a_crash_inside_the_physics_mid_move_still_saves_where_the_arm_is_and_releases_it(tmp_path: Path) -> None:
    sim = SimBackend(OMX, state_dir=tmp_path)
    sim.connect()
    traj = plan_joint_move(OMX, sim.read_joints(), [0.8, -0.5, 0.5, 0.3])
    real = sim.model and sim._mj
    calls = [0]

    class Flaky:
        def __getattr__(self, name: str) -> Any:
            return getattr(real, name)

        def mj_step(self, m: Any, d: Any) -> None:
            calls[0] += 1
            if calls[0] == 200:
                raise _Boom("injected")
            real.mj_step(m, d)

    sim._mj = Flaky()
    with pytest.raises(_Boom):
        sim.execute(traj)
    sim._mj = real
    q = sim.read_joints()
    sim.close()
    ok = _loads(tmp_path / "sim-omx.json")
    _reliability.fault("sim", "exception inside the physics step mid-move", corrupt_states=int(not ok))
    assert ok and np.allclose(_q(tmp_path), q)
    with SimBackend(OMX, state_dir=tmp_path) as again:  # not left locked
        np.testing.assert_allclose(again.read_joints(), q)


CORRUPT: list[tuple[str, bytes]] = [
    ("empty", b""),
    ("truncated JSON", b'{"format": 1, "robot": "omx", "joints": ["joint1"'),
    ("binary garbage", bytes(range(256))),
    ("invalid UTF-8", b'{"format": 1, "robot": "\xff\xfe"}'),
    ("NaN joints", b'{"format": 1, "robot": "omx", "joints": ["joint1", "joint2", "joint3", "joint4"], '
                   b'"q": [NaN, 0, 0, 0], "gripper": 0}'),
    ("Infinity gripper", b'{"format": 1, "robot": "omx", "joints": ["joint1", "joint2", "joint3", "joint4"], '
                         b'"q": [0, 0, 0, 0], "gripper": Infinity}'),
    ("too few joint values", b'{"format": 1, "robot": "omx", "joints": ["joint1", "joint2", "joint3", "joint4"], '
                             b'"q": [0, 0], "gripper": 0}'),
    ("another format", b'{"format": 2}'),
    ("a JSON list", b"[1, 2, 3]"),
    ("null", b"null"),
    ("deep nesting", b"[" * 100_000),
    ("text q", b'{"format": 1, "robot": "omx", "joints": ["joint1", "joint2", "joint3", "joint4"], '
               b'"q": "abcd", "gripper": 0}'),
]  # fmt: skip


@pytest.mark.parametrize(("what", "data"), CORRUPT, ids=[c[0] for c in CORRUPT])
def test_a_corrupt_state_file_is_reported_in_one_line_with_how_to_reset_and_nothing_moves(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, what: str, data: bytes
) -> None:
    monkeypatch.setenv("ROBOKIN_STATE_DIR", str(tmp_path))
    path = tmp_path / "sim-omx.json"
    path.write_bytes(data)
    bad = 0
    for argv in (["state"], ["joints", "0", "-1", "1", "0"], ["move", "0.2", "0", "0.1", "90", "--deg"],
                 ["gripper", "open"], ["home"]):  # fmt: skip
        code, _, err = _invoke(argv)
        one_line = err.count("\n") == 1 and err.startswith("robokin: error: ")
        bad += int(code != 6 or not one_line or "robokin sim reset" not in err or path.read_bytes() != data)
        assert code == 6 and one_line and "robokin sim reset" in err, (argv, code, err)
        assert path.read_bytes() == data  # not overwritten, not moved
    _reliability.fault("sim", "corrupt state file (detected, reported)", tracebacks=bad)
    code, _, err = _invoke(["sim", "reset"])
    assert code == 0, err
    code, out, err = _invoke(["state", "--json"])
    assert code == 0 and json.loads(out)["q"] == [0.0, -1.0, 1.0, 0.0]
    assert not (tmp_path / "sim-omx.lock").exists()


def test_a_state_path_that_is_a_directory_is_a_one_line_backend_error(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("ROBOKIN_STATE_DIR", str(tmp_path))
    (tmp_path / "sim-omx.json").mkdir()
    for argv in (["state"], ["sim", "reset"]):
        code, _, err = _invoke(argv)
        _reliability.fault("sim", "state path is a directory", tracebacks=int(code != 6 or err.count("\n") != 1))
        assert code == 6 and err.count("\n") == 1 and str(tmp_path) in err, err


def test_sigterm_outside_a_move_ends_robokin_with_143_and_releases_the_arm(tmp_path: Path) -> None:
    """`robokin shell` reading a script from a pipe holds the simulator open; SIGTERM ends it."""
    p = subprocess.Popen([*EXE, "shell"], stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         text=True, env=_env(tmp_path))  # fmt: skip
    assert p.stdin is not None and p.stdout is not None
    p.stdin.write("state\n")
    p.stdin.flush()
    deadline = time.monotonic() + 60
    while "kept in" not in p.stdout.readline() and time.monotonic() < deadline:
        pass
    assert (tmp_path / "sim-omx.lock").exists()  # the shell's session holds the arm
    p.send_signal(signal.SIGTERM)
    _, err = p.communicate(timeout=30)
    _reliability.fault("sim", "SIGTERM outside a move (shell at its prompt)", tracebacks=int("Traceback" in err))
    assert p.returncode == 143 and err == "robokin: terminated\n", (p.returncode, err)
    assert not (tmp_path / "sim-omx.lock").exists()
