"""The joint states of one robot as they arrive from ROS: the latest, a short history, and waits.

:class:`JointStates` is fed by the transport's thread (:meth:`JointStates.receive`) and read by
the backend's: every wait is on a condition that each new message signals, with a deadline, and
raises :class:`~robokin.errors.BackendError` when the messages stop.
"""

from __future__ import annotations

import threading
import time
from collections import deque
from collections.abc import Callable
from typing import NamedTuple

import numpy as np

from robokin.backends.ros.config import RosConfig
from robokin.backends.ros.messages import JointStateMsg
from robokin.errors import BackendError
from robokin.geometry import Array

#: seconds of history kept (for telling whether the arm is still)
HISTORY = 1.0


class Sample(NamedTuple):
    """One joint state of the robot: when it arrived (``time.monotonic()``), the joints in the
    robot's order, the gripper (None without one) and its number since the start."""

    time: float
    q: Array
    gripper: float | None
    number: int


class JointStates:
    """The joint states of the robot that ``config`` names, from the messages given to
    :meth:`receive`; waits give up after ``stale`` s without a message."""

    def __init__(self, config: RosConfig, stale: float) -> None:
        self.config = config
        self.stale = stale
        self._cond = threading.Condition()
        self._latest: Sample | None = None
        self._history: deque[Sample] = deque()
        self._layout: tuple[tuple[str, ...], list[int] | None, int | None] = ((), None, None)
        #: the names of the last message that lacked some of the robot's joints
        self.incomplete: tuple[str, ...] | None = None
        #: called with each new sample, on the transport's thread (for measurements)
        self.listeners: list[Callable[[Sample], None]] = []

    # ------------------------------------------------------------------ feeding
    def _columns(self, names: tuple[str, ...]) -> tuple[list[int] | None, int | None]:
        if self._layout[0] != names:
            where = {n: i for i, n in enumerate(names)}
            cols = [where[j] for j in self.config.joints] if all(j in where for j in self.config.joints) else None
            g = self.config.gripper_joint
            self._layout = (names, cols, where.get(g) if g is not None else None)
        return self._layout[1], self._layout[2]

    def receive(self, msg: JointStateMsg) -> None:
        """Take one ``sensor_msgs/JointState`` (messages without every joint of the robot are
        noted in :attr:`incomplete` and otherwise ignored)."""
        cols, g = self._columns(msg.names)
        if cols is None or len(msg.position) != len(msg.names):
            self.incomplete = msg.names
            return
        q = np.array([msg.position[i] for i in cols], dtype=float)
        gripper = None if g is None else float(msg.position[g])
        now = time.monotonic()
        with self._cond:
            number = 1 if self._latest is None else self._latest.number + 1
            sample = Sample(now, q, gripper, number)
            self._latest = sample
            self._history.append(sample)
            while self._history and self._history[0].time < now - HISTORY:
                self._history.popleft()
            self._cond.notify_all()
        for listener in self.listeners:
            listener(sample)

    # ------------------------------------------------------------------ reading
    @property
    def latest(self) -> Sample | None:
        """The newest sample, or None before the first."""
        with self._cond:
            return self._latest

    def fresh(self) -> Sample:
        """The newest sample; BackendError when there is none, or it is older than ``stale`` s."""
        s = self.latest
        if s is None:
            raise BackendError(self.missing_text())
        age = time.monotonic() - s.time
        if age > self.stale:
            raise BackendError(self.stopped_text(age))
        return s

    def missing_text(self) -> str:
        topic = self.config.joint_states
        if self.incomplete is not None:
            return (
                f"the joint states on {topic} name {', '.join(self.incomplete) or 'no joints'} but not every one of "
                f"{', '.join(self.config.joints)}; set the ROS names of the joints ([hardware.ros] joints)"
            )
        return (
            f"no joint states on {topic}; check that the robot's driver (or robokin sim serve "
            f"--ros{self.config.version}) is running and publishes there"
        )

    def stopped_text(self, age: float) -> str:
        return (
            f"the joint states on {self.config.joint_states} stopped {age:.1f} s ago; check the robot's driver "
            "and the ROS connection"
        )

    def wait_first(self, timeout: float) -> Sample:
        """The first sample, waiting at most ``timeout`` s; BackendError when none comes."""
        deadline = time.monotonic() + timeout
        with self._cond:
            while self._latest is None:
                left = deadline - time.monotonic()
                if left <= 0.0:
                    raise BackendError(f"{self.missing_text()} (waited {timeout:g} s)")
                self._cond.wait(left)
            return self._latest

    def wait_next(self, after: Sample | None) -> Sample:
        """The first sample newer than ``after``; BackendError after ``stale`` s without one."""
        deadline = time.monotonic() + self.stale
        seen = -1 if after is None else after.number
        with self._cond:
            while self._latest is None or self._latest.number <= seen:
                left = deadline - time.monotonic()
                if left <= 0.0:
                    s = self._latest
                    raise BackendError(self.stopped_text(time.monotonic() - s.time) if s else self.missing_text())
                self._cond.wait(left)
            return self._latest

    def still(self, window: float, band: float) -> bool:
        """True when every joint (and the gripper) has stayed within ``band`` over the last
        ``window`` s of samples, and the history covers that long."""
        with self._cond:
            if not self._history:
                return False
            now = self._history[-1].time
            if now - self._history[0].time < window:
                return False
            recent = [s for s in self._history if s.time >= now - window]
        Q = np.array([s.q for s in recent])
        if float(np.max(np.ptp(Q, axis=0))) > band:
            return False
        grips = [s.gripper for s in recent if s.gripper is not None]
        return not grips or max(grips) - min(grips) <= band
