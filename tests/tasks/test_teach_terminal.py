"""``robokin teach`` on the simulator, typed at a terminal (issue 13): one typed line of joints moves
the arm there and records one waypoint; the Enter after it records nothing more.

The session runs in its own process on a pseudo-terminal, as a person would type it, and each line
is typed only once robokin has answered the one before.
"""

from __future__ import annotations

import os
import pty
import select
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import robokin
from robokin.backends.sim import SimBackend
from robokin.tasks.teachfile import read_teach_file

pytestmark = pytest.mark.slow

TIMEOUT = 30.0


class Terminal:
    """A process on a pseudo-terminal: type a line, wait for what it says."""

    def __init__(self, argv: list[str], cwd: Path, env: dict[str, str]) -> None:
        self.master, slave = pty.openpty()
        self.proc = subprocess.Popen(argv, stdin=slave, stdout=slave, stderr=slave, cwd=cwd, env=env, close_fds=True)
        os.close(slave)
        self.seen = ""

    def read_until(self, text: str, start: int = 0) -> str:
        deadline = time.monotonic() + TIMEOUT
        while text not in self.seen[start:]:
            left = deadline - time.monotonic()
            assert left > 0, f"waited for {text!r}; the terminal shows {self.seen!r}"
            ready, _, _ = select.select([self.master], [], [], left)
            if ready:
                try:
                    chunk = os.read(self.master, 4096)
                except OSError:  # the process ended and closed the terminal
                    chunk = b""
                assert chunk, f"the process ended before {text!r}; the terminal shows {self.seen!r}"
                self.seen += chunk.decode("utf-8", "replace").replace("\r\n", "\n")
        return self.seen

    def type(self, line: str, answer: str) -> None:
        """Type ``line`` and Enter, then wait until robokin's ``answer`` appears after it."""
        mark = len(self.seen)
        os.write(self.master, line.encode() + b"\r")
        self.read_until(answer, mark)

    def kill(self) -> None:
        """End the process (a test that failed midway) and close the terminal."""
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()
        os.close(self.master)

    def finish(self) -> int:
        try:
            while True:
                ready, _, _ = select.select([self.master], [], [], TIMEOUT)
                if not ready:
                    break
                try:
                    chunk = os.read(self.master, 4096)
                except OSError:
                    break
                if not chunk:
                    break
                self.seen += chunk.decode("utf-8", "replace").replace("\r\n", "\n")
            return self.proc.wait(timeout=TIMEOUT)
        finally:
            os.close(self.master)
            if self.proc.poll() is None:
                self.proc.kill()
                self.proc.wait()


def test_typed_joints_then_enter_at_a_terminal_record_one_waypoint_each(tmp_path: Path) -> None:
    env = dict(os.environ, ROBOKIN_STATE_DIR=str(tmp_path), COLUMNS="120")
    env.pop("ROBOKIN_DEBUG", None)
    term = Terminal([sys.executable, "-m", "robokin", "teach", "-o", "moves.yaml", "--deg"], tmp_path, env)
    try:
        term.read_until("q: save and end")
        term.type("0 -60 60 0", "waypoint 1: (0.000, -60.000, 60.000, 0.000)°")
        term.type("", "waypoint 1 is recorded already")
        term.type("30 -20 40 10", "waypoint 2: (30.000, -20.000, 40.000, 10.000)°")
        term.type("", "waypoint 2 is recorded already")
        term.type("", "waypoint 2 is recorded already")
        term.type("-30 -20 40 10", "waypoint 3: (-30.000, -20.000, 40.000, 10.000)°")
        term.type("undo", "2 waypoint(s)")
        term.type("", "waypoint 3: (-30.000, -20.000, 40.000, 10.000)°")  # the arm is still there
        term.type("", "waypoint 4: (-30.000, -20.000, 40.000, 10.000)°")  # Enter alone always records
        term.type("q", "saved 4 waypoint(s) to moves.yaml")
    except BaseException:
        term.kill()
        raise
    code = term.finish()
    assert code == 0, term.seen
    assert "Traceback" not in term.seen and "error" not in term.seen
    taught = read_teach_file(tmp_path / "moves.yaml", robokin.load("omx"))
    got = np.degrees([w.q for w in taught.waypoints])
    np.testing.assert_allclose(
        got, [[0, -60, 60, 0], [30, -20, 40, 10], [-30, -20, 40, 10], [-30, -20, 40, 10]], atol=1e-6
    )
    # the simulated arm stays where the last typed joints put it
    with SimBackend(robokin.load("omx"), state_dir=tmp_path) as sim:
        np.testing.assert_allclose(np.degrees(sim.read_joints()), [-30, -20, 40, 10], atol=1e-6)


def test_piped_lines_record_exactly_the_typed_joints(tmp_path: Path) -> None:
    env = dict(os.environ, ROBOKIN_STATE_DIR=str(tmp_path), COLUMNS="120")
    env.pop("ROBOKIN_DEBUG", None)
    lines = ["0 -60 60 0", "", "", "20 -30 40 10", "", "0 300 0 0", "", "-20 -30 40 10", "", "q"]
    r = subprocess.run(
        [sys.executable, "-m", "robokin", "teach", "-o", "m.yaml", "--deg"],
        input="".join(line + "\n" for line in lines),
        capture_output=True,
        text=True,
        timeout=TIMEOUT,
        env=env,
        cwd=tmp_path,
    )
    assert r.returncode == 0, r.stderr
    assert "saved 3 waypoint(s) to m.yaml" in r.stdout
    assert r.stdout.count("is recorded already") == 5
    taught = read_teach_file(tmp_path / "m.yaml", robokin.load("omx"))
    np.testing.assert_allclose(
        np.degrees([w.q for w in taught.waypoints]), [[0, -60, 60, 0], [20, -30, 40, 10], [-20, -30, 40, 10]], atol=1e-6
    )
