"""Test support for the ROS fault and lock tests of tests/ros (both versions): real ``robokin``
processes, a read-only watcher of the served arm's joint states, and how a fault's outcome is
counted for ``tests/_reliability.py``."""

from __future__ import annotations

import subprocess
import sys
import threading
import time
from typing import IO

import numpy as np

from robokin.backends.ros.base import RosBackend
from robokin.backends.ros.states import Sample
from robokin.model import Robot

#: what robokin prints when a move starts (the move itself follows at once)
STARTED = "(Ctrl-C stops)"
#: two joint goals far apart (rad); a test moves to the one farther from where the arm is
GOALS = (np.array([1.2, -0.5, 0.5, 0.3]), np.array([-1.2, -0.3, 0.2, 0.6]))
#: seconds a robokin process may take to start, connect and say its move starts
START = 30.0
#: seconds a process may take to end after what ends it (a signal, a fault, its move's end)
END = 20.0
#: seconds the tests' read-only watcher waits for a joint state before it calls them stopped (the
#: backend's default, 1 s, is for a robot: a loaded 2-core machine can pause the test process longer)
WATCH_STATE_TIMEOUT = 5.0


def farther(q: np.ndarray) -> np.ndarray:
    """The one of :data:`GOALS` farther from ``q``."""
    return max(GOALS, key=lambda g: float(np.max(np.abs(g - q))))


def args_of(q: np.ndarray) -> list[str]:
    """Joint values as command-line arguments."""
    return [f"{v:.4f}" for v in q]


def not_one_sentence(stderr: str) -> int:
    """1 unless ``stderr`` is exactly one ``robokin: error: ...`` line (no traceback), else 0."""
    lines = stderr.splitlines()
    one = len(lines) == 1 and lines[0].startswith("robokin: error: ") and stderr.endswith("\n")
    return int(not one or "Traceback" in stderr)


def not_one_sentence_error(message: str) -> int:
    """1 unless ``message`` (an exception's text) is one line with no traceback in it."""
    return int("\n" in message.strip() or "Traceback" in message or not message.strip())


class Robokin:
    """``python -m robokin ARGS`` in a child process; its output is read by threads as it comes."""

    def __init__(self, args: list[str], env: dict[str, str]) -> None:
        self.args = args
        self.process = subprocess.Popen(
            [sys.executable, "-m", "robokin", *args],
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        self.pid = self.process.pid
        self._out: list[str] = []
        self._err: list[str] = []
        self._started = threading.Event()
        assert self.process.stdout is not None and self.process.stderr is not None
        self._readers = [
            threading.Thread(target=self._read, args=(self.process.stdout, self._out, True), daemon=True),
            threading.Thread(target=self._read, args=(self.process.stderr, self._err, False), daemon=True),
        ]
        for reader in self._readers:
            reader.start()

    def _read(self, stream: IO[str], into: list[str], watch: bool) -> None:
        for line in stream:
            into.append(line)
            if watch and STARTED in line:
                self._started.set()
        if watch:
            self._started.set()  # it ended: nothing more will come

    def wait_started(self, timeout: float) -> None:
        """Until it says its move starts (it holds its lock and is connected); AssertionError when
        it ends or says nothing within ``timeout`` s."""
        ok = self._started.wait(timeout) and any(STARTED in line for line in self._out)
        assert ok, f"robokin {' '.join(self.args)} did not start its move: {''.join(self._err)}"

    def finish(self, timeout: float) -> tuple[int, str, str]:
        """(exit code, stdout, stderr) once it ends; AssertionError (a hang) when it has not ended
        within ``timeout`` s."""
        try:
            code = self.process.wait(timeout)
        except subprocess.TimeoutExpired:
            self.kill()
            raise AssertionError(f"robokin {' '.join(self.args)} hung: still running after {timeout:g} s") from None
        for reader in self._readers:
            reader.join(5.0)
        return code, "".join(self._out), "".join(self._err)

    def kill(self) -> None:
        if self.process.poll() is None:
            self.process.kill()
            self.process.wait(10)


class Watch:
    """Every joint state that the read-only ``backend`` receives, as ``(time.monotonic(), q)``."""

    def __init__(self, backend: RosBackend) -> None:
        assert backend.read_only
        self.backend = backend
        self.robot: Robot = backend.robot
        self._lock = threading.Lock()
        self._samples: list[tuple[float, np.ndarray]] = []
        backend.states.listeners.append(self._note)

    def _note(self, s: Sample) -> None:
        with self._lock:
            self._samples.append((s.time, s.q.copy()))
            del self._samples[: max(0, len(self._samples) - 20000)]

    def between(self, t0: float, t1: float = float("inf")) -> np.ndarray:
        """``(N, n)`` the joints received from ``t0`` to ``t1`` (``time.monotonic()``)."""
        with self._lock:
            rows = [q for t, q in self._samples if t0 <= t <= t1]
        return np.array(rows).reshape(-1, self.robot.dof)

    def q(self) -> np.ndarray:
        return self.backend.read_joints()

    def wait_until_away(self, start: np.ndarray, distance: float, timeout: float, mover: Robokin | None = None) -> None:
        """Until the arm is ``distance`` (rad, the largest joint) away from ``start``: it is moving
        (AssertionError when ``mover`` ends first, or after ``timeout`` s)."""
        deadline = time.monotonic() + timeout
        s = None
        while True:
            s = self.backend.states.wait_next(s)
            if float(np.max(np.abs(s.q - start))) >= distance:
                return
            if mover is not None and mover.process.poll() is not None:
                raise AssertionError(f"robokin {' '.join(mover.args)} ended before moving: {mover.finish(1.0)}")
            assert time.monotonic() < deadline, f"the arm did not move {distance} from {start} in {timeout} s"

    def wait_still(self, timeout: float, window: float = 0.3, band: float = 1e-4) -> np.ndarray:
        """The joints, once no joint has moved more than ``band`` over ``window`` s."""
        deadline = time.monotonic() + timeout
        s = None
        while not self.backend.states.still(window, band):
            assert time.monotonic() < deadline, f"the arm did not come to rest within {timeout} s"
            s = self.backend.states.wait_next(s)
        return self.q()

    def drift(self, t0: float, seconds: float) -> float:
        """The largest change of any joint over the ``seconds`` after ``t0`` (waiting for them)."""
        end = t0 + seconds
        s = None
        while time.monotonic() < end:
            s = self.backend.states.wait_next(s)
        Q = self.between(t0, end)
        assert len(Q) > 0, "no joint states after the fault"
        return float(np.max(np.ptp(Q, axis=0)))

    def outside_limits(self, Q: np.ndarray) -> int:
        """How many of the configurations ``Q`` break a joint limit."""
        return int(np.sum(~self.robot.within_limits(Q))) if len(Q) else 0


def off_segment(Q: np.ndarray, start: np.ndarray, goal: np.ndarray) -> float:
    """The largest distance (rad) of the joints ``Q`` from the straight joint-space path from
    ``start`` to ``goal`` (a robokin joint move follows it; another process's command does not)."""
    d = goal - start
    s = np.clip((Q - start) @ d / float(d @ d), 0.0, 1.0)
    return float(np.max(np.abs(Q - start - s[:, None] * d))) if len(Q) else 0.0
