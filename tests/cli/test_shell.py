"""``robokin shell``: the original project's commands, every robokin command, errors that keep it
open, history, completion, and Ctrl-C that stops a move. Driven by prompt_toolkit's pipe input,
and once through a real pseudo-terminal."""

from __future__ import annotations

import json
import os
import pty
import re
import select
import signal
import sys
import time

import numpy as np
import pytest
from prompt_toolkit.document import Document
from prompt_toolkit.history import InMemoryHistory
from prompt_toolkit.input import create_pipe_input
from prompt_toolkit.output import DummyOutput

import robokin
from robokin.cli.session import Session
from robokin.cli.shell import Shell
from robokin.paths import state_path

pytestmark = pytest.mark.slow


@pytest.fixture
def state(tmp_path, monkeypatch):
    monkeypatch.setenv("ROBOKIN_STATE_DIR", str(tmp_path))
    return tmp_path


def shell_session(lines: list[str], capsys, history=None, sim: str | None = "ideal") -> tuple[str, str, Session]:
    """Type ``lines`` into a shell on the simulated OMX; returns (stdout, stderr, its session).

    The shell's text is checked to the digit, so its arm runs ideal servos (``sim``) that end on their
    targets; the default servo model's sag is tested in test_motion.py and tests/backends/sim/."""
    session = Session(robokin.load("omx"), sim=sim)
    with create_pipe_input() as keys:
        keys.send_text("".join(line + "\n" for line in [*lines, "exit"]))
        shell = Shell(session, input=keys, output=DummyOutput(), history=history or InMemoryHistory())
        assert shell.run() == 0
    session.close()
    out = capsys.readouterr()
    return out.out, out.err, session


def _saved_q(state) -> list[float]:
    return json.loads(state_path("omx", state).read_text())["q"]


def test_setpos_on_one_line_moves_the_tool_and_getpos_shows_it(state, capsys):
    out, err, _ = shell_session(["setPos 0.2 0 0.1 1.5707963", "getPos", "exit"], capsys)
    assert err == ""
    assert "target    (0.2000, 0.0000, 0.1000) m   error 0.000 mm" in out
    assert out.count("tool at   (0.2000, 0.0000, 0.1000) m") == 2  # after the move, and getPos


def test_on_the_default_servo_model_setpos_reports_the_sag_it_predicted(state, capsys):
    out, err, _ = shell_session(["setPos 0.2 0 0.1 1.5707963", "getPos"], capsys, sim=None)
    assert err == ""
    error = float(re.search(r"error (\d+\.\d+) mm", out).group(1))
    drop = float(re.search(r"the tool about (\d+\.\d+) mm lower", out).group(1))
    assert error > 3.0 and abs(error - drop) < 1.5  # mm: it sags as predicted, within the friction band


def test_setpos_without_values_asks_for_x_y_z_and_the_pitch_one_at_a_time(state, capsys):
    out, err, _ = shell_session(["setPos", "0.2", "-0.05", "0.1", "1.5707963", "q"], capsys)
    assert err == ""
    assert "tool at   (0.2000, -0.0500, 0.1000) m" in out
    np.testing.assert_allclose(robokin.load("omx").fk(_saved_q(state))[:3, 3], [0.2, -0.05, 0.1], atol=1e-4)


def test_the_original_aliases_work(state, capsys):
    out, err, _ = shell_session(["position 0.2 0 0.1 1.5707963", "g", "?", "v", "v", "clc"], capsys)
    assert err == ""
    assert "error 0.000 mm" in out and "joints    " in out
    assert "setPos X Y Z PITCH" in out and "verbose on" in out and "verbose off" in out


def test_home_goes_to_the_robots_home_pose_and_help_says_how_it_differs_from_the_original(state, capsys):
    out, _, _ = shell_session(["joints 0.5 0 0 0", "home", "help"], capsys)
    np.testing.assert_allclose(_saved_q(state), [0, -1, 1, 0], atol=1e-4)
    assert "home pose, (0, -1, 1, 0) rad" in out and "home sent all zeros" in out
    assert "+pi/2 (1.5708) points the tool straight down" in out


def test_every_one_shot_command_works_in_the_shell_on_the_same_arm(state, capsys):
    out, err, _ = shell_session(
        ["move 200 0 100 90 --mm --deg --line", "state --json", "gripper open", "fk 0 0 0 0", "ik 0.2 0 0.1 90 --deg"],
        capsys,
    )
    assert err == ""
    assert "line move of" in out and "mm open (gripper_left_joint at 19.00 mm) (asked 58.00 mm)" in out
    assert "x = 0.286000" in out and "front, elbow up" in out
    data = json.loads(out[out.index("{") : out.index("}\n") + 1])
    np.testing.assert_allclose(data["position"], [0.2, 0.0, 0.1], atol=1e-3)


def test_verbose_moves_show_every_ik_branch_and_each_transform(state, capsys):
    out, _, _ = shell_session(["verbose", "setPos 0.2 0 0.1 1.5707963"], capsys)
    assert "back, elbow down" in out and "breaks joint" in out
    assert "T_base_joint1" in out and "T_joint4_end_effector_link" in out and "T_world_end_effector_link" in out


@pytest.mark.parametrize(
    ("line", "words"),
    [
        ("setPos 0.6 0 0.1 1.57", "beyond reach"),
        ("setPos 0.2 0 0.1 -1.57", "break joint limits"),
        ("setPos 0.2 0 zero 1.57", "Z must be a number, got 'zero'"),
        ("joints 0 2 0 0", "is above its range"),
        ("fly", "unknown command 'fly'"),
        ("--robot ur5e state", "global options"),
        ('setPos "0.2', "cannot read that line"),
        ("shell", "already running"),
    ],
)
def test_errors_print_one_line_keep_the_shell_open_and_leave_the_arm_still(state, capsys, line, words):
    out, err, _ = shell_session(["joints 0.1 -0.9 0.8 0.2", line, "getPos"], capsys)
    assert words in err and err.count("\n") == 1
    assert out.count("joints    (0.1000, -0.9000, 0.8000, 0.2000) rad") == 2  # after joints, and getPos
    np.testing.assert_allclose(_saved_q(state), [0.1, -0.9, 0.8, 0.2], atol=1e-4)


def test_a_usage_error_keeps_the_shell_open_and_names_the_command_typed(state, capsys):
    out, err, _ = shell_session(["move 0.2 0", "setPos a b", "getPos --bogus", "getPos"], capsys)
    assert err.splitlines() == [
        "error: move: expected 4 values (X, Y, Z, PITCH) in metres and radians, got 2",
        "error: setPos: X must be a number, got 'a' (like 12.5 or -1e-3)",
        "error: getPos: unrecognized arguments: --bogus (see state --help)",
    ]
    assert "omx on sim" in out and "robokin move" not in err


def test_typed_lines_go_into_the_history(state, capsys):
    history = InMemoryHistory()
    shell_session(["getPos", "help"], capsys, history=history)
    assert list(history.load_history_strings()) == ["exit", "help", "getPos"]  # newest first


def test_completion_offers_the_commands_and_their_words(state):
    session = Session(robokin.load("omx"))
    with create_pipe_input() as keys:
        completer = Shell(session, input=keys, output=DummyOutput(), history=InMemoryHistory()).prompt.completer

        def complete(text: str) -> set[str]:
            return {c.text for c in completer.get_completions(Document(text), None)}

        assert {"setPos", "state", "sim"} <= complete("s")
        assert complete("gripper o") == {"open"}
        assert complete("home ") == {"home", "zero"}
        assert complete("sim r") == {"reset"}


def test_piped_input_is_read_as_a_script_without_a_terminal(tmp_path):
    import subprocess

    env = dict(os.environ, ROBOKIN_STATE_DIR=str(tmp_path))
    r = subprocess.run(
        [sys.executable, "-m", "robokin", "shell"],
        input="joints 0 0 0 0\ngetPos\n",
        capture_output=True,
        text=True,
        timeout=60,
        env=env,
    )
    assert r.returncode == 0 and r.stderr == ""
    # the servos hold all zeros; the arm, stretched out, sags off them (the servo model)
    assert "holding   (0.0000, 0.0000, 0.0000, 0.0000) rad" in r.stdout


class Terminal:
    """The master side of a pseudo-terminal: what the program shows, read up to a pattern."""

    def __init__(self, fd: int) -> None:
        self.fd, self.text, self.pos = fd, "", 0

    def expect(self, pattern: str, timeout: float = 30.0) -> str:
        """The output since the last match, up to and including ``pattern`` (a regular expression)."""
        deadline = time.monotonic() + timeout
        while (m := re.compile(pattern).search(self.text, self.pos)) is None:
            left = deadline - time.monotonic()
            if left <= 0:
                raise AssertionError(f"no {pattern!r} in {self.text[self.pos :]!r}")
            ready, _, _ = select.select([self.fd], [], [], left)
            if ready:
                try:
                    chunk = os.read(self.fd, 4096)
                except OSError:
                    chunk = b""
                if not chunk:
                    raise AssertionError(f"the program ended without {pattern!r}: {self.text[self.pos :]!r}")
                self.text += chunk.decode(errors="replace")
        seen, self.pos = self.text[self.pos : m.end()], m.end()
        return seen

    def type(self, keys: bytes) -> None:
        os.write(self.fd, keys)


def test_ctrl_c_in_a_real_terminal_stops_the_move_and_keeps_the_shell_open(tmp_path):
    env = dict(os.environ, ROBOKIN_STATE_DIR=str(tmp_path), TERM="xterm", PROMPT_TOOLKIT_NO_CPR="1")
    env.pop("ROBOKIN_DEBUG", None)
    pid, fd = pty.fork()
    if pid == 0:  # the child: the shell, on the pseudo-terminal, pacing physics at wall-clock speed
        os.execve(sys.executable, [sys.executable, "-m", "robokin", "shell", "--realtime"], env)
    term = Terminal(fd)
    try:
        term.expect("robokin>")
        term.type(b"joints 1.5 0 0 0 --duration 20\r")
        term.expect(r"\(Ctrl-C stops\)")
        term.expect(r"[^0-9][2-9]%")  # the progress bar: the arm is on its way
        term.type(b"\x03")  # Ctrl-C, through the terminal's line discipline
        assert "stopped after" in term.expect("robokin>")
        term.type(b"getPos\r")
        assert "omx on sim" in term.expect("pitch")
        term.type(b"exit\r")
        _, status = os.waitpid(pid, 0)
        assert os.waitstatus_to_exitcode(status) == 0
    finally:
        os.close(fd)
        try:
            os.kill(pid, signal.SIGKILL)
            os.waitpid(pid, 0)
        except (ProcessLookupError, ChildProcessError):
            pass
    # stopped on the way: the servos hold the last goal streamed (the arm itself may not have moved
    # yet this early: joint 1's friction holds it until its error is worth 5 mrad)
    saved = json.loads(state_path("omx", tmp_path).read_text())
    assert 0.0 < saved["goal"][0] < 1.5 and -1e-6 < saved["q"][0] < 1.5
