"""Teach: record waypoints while the arm is moved by hand, then save them as a teach file.

A backend that can be taught implements :class:`TeachMode` (the simulator does; a servo backend
turns its torque off). During a session the torque is off on the joints (and on the gripper
unless it is kept), and each line typed does one thing:

=====================  ==============================================================
(Enter)                record a waypoint where the arm is (not again right after typed
                       joints: they recorded it already)
``q1 q2 ...``          (simulator) move the arm there "by hand" and record it: one
                       typed line, one waypoint
``gripper open``       move the gripper when it is kept: ``open``, ``close`` or a width
                       between the fingers (m)
``undo``               forget the last waypoint
``q`` / ``save``       save and end (end of input saves too)
``help``               this list
=====================  ==============================================================

With a ``rate`` the waypoints are instead recorded continuously, ``rate`` times a second,
until ``q``. The torque is turned back on when the session ends, whatever happens.
"""

from __future__ import annotations

import math
import queue
import threading
import time
from collections.abc import Callable, Iterable
from typing import Any, Protocol, TextIO, runtime_checkable

import numpy as np

from robokin import gripper, validate
from robokin.backends.base import Backend
from robokin.errors import BackendError, InputError, RobokinError, UnsupportedError
from robokin.geometry import Array
from robokin.tasks.teachfile import TeachFile, Waypoint

#: the lowest and the highest continuous recording rate (waypoints per second)
MIN_RATE, MAX_RATE = 0.001, 1000.0

HELP = (
    "Enter: record a waypoint | q1 q2 ...: move there by hand (simulator) and record it, once | "
    "gripper open|close|W: move the gripper (when kept) | undo | q: save and end"
)


@runtime_checkable
class TeachMode(Protocol):
    """What a backend needs for ``robokin teach``: switch its torque off and on.

    With the torque off the joints can be moved by hand and :meth:`Backend.read_joints` keeps
    reading them; ``keep_gripper`` leaves the gripper's torque on (so it can still hold and be
    commanded). Turning the torque on again must hold the arm where it is (goal = present
    position first), never jump back to an old goal.
    """

    @property
    def torque_enabled(self) -> bool: ...

    def set_torque(self, enabled: bool, *, keep_gripper: bool = False) -> None: ...


@runtime_checkable
class HandGuide(Protocol):
    """A simulated hand: a backend that can be put at joints while its torque is off."""

    def guide(self, q: object) -> Array: ...


class _TorqueSwitch:
    """:class:`TeachMode` for a backend that only switches every servo's torque together, with
    ``torque_off()`` and ``torque_on()`` (the DYNAMIXEL backend until it has ``set_torque``)."""

    def __init__(self, backend: Any) -> None:
        self._backend = backend
        self._on = True

    @property
    def torque_enabled(self) -> bool:
        return self._on

    def set_torque(self, enabled: bool, *, keep_gripper: bool = False) -> None:
        if enabled:
            self._backend.torque_on()
        else:
            if keep_gripper:
                raise UnsupportedError(
                    f"the {self._backend.name} backend turns every servo's torque off together, so it cannot keep "
                    "the gripper's; teach without --keep-gripper"
                )
            self._backend.torque_off()
        self._on = bool(enabled)


def teach_mode(backend: Backend) -> TeachMode:
    """``backend`` as a :class:`TeachMode`, or a one-sentence error naming what would work."""
    if isinstance(backend, TeachMode):
        return backend
    if callable(getattr(backend, "torque_off", None)) and callable(getattr(backend, "torque_on", None)):
        return _TorqueSwitch(backend)
    raise UnsupportedError(
        f"the {backend.name} backend cannot turn its torque off for teaching; teach on the sim or dynamixel backend"
    )


class _Lines:
    """Lines of input read by a thread, so that continuous recording is not blocked by input."""

    def __init__(self, source: Iterable[str]) -> None:
        self._queue: queue.Queue[str | None] = queue.Queue()
        self._thread = threading.Thread(target=self._read, args=(source,), daemon=True)
        self._thread.start()

    def _read(self, source: Iterable[str]) -> None:
        try:
            for line in source:
                self._queue.put(line)
        finally:
            self._queue.put(None)

    def get(self, timeout: float | None) -> str | None:
        """The next line; None at the end of input; raises queue.Empty after ``timeout``."""
        return self._queue.get(timeout=timeout)


def check_rate(rate: float | None, typed: str | None = None) -> None:
    """InputError unless ``rate`` (recordings per second, or None: on Enter) is within
    [MIN_RATE, MAX_RATE]; ``typed`` is how the user wrote it, for the message."""
    if rate is not None and not (math.isfinite(rate) and MIN_RATE <= rate <= MAX_RATE):
        got = repr(typed) if typed is not None else f"{rate}"
        raise InputError(f"--rate must be from {MIN_RATE:g} to {MAX_RATE:g} waypoints per second, got {got}")


def teach(
    backend: Backend,
    source: Iterable[str],
    out: TextIO,
    *,
    rate: float | None = None,
    keep_gripper: bool = False,
    degrees: bool = False,
    parse_gripper: Callable[[str], float] | None = None,
) -> TeachFile:
    """Run a teach session on ``backend`` (see the module) and return what was recorded.

    Parameters
    ----------
    backend : Backend
        Connected; must implement :class:`TeachMode`.
    source : iterable of str
        The typed lines (e.g. ``sys.stdin``).
    out : text stream
        Where the session talks to the user.
    rate : float, optional
        Record continuously this many times a second instead of on Enter.
    keep_gripper : bool
        Keep the gripper's torque on (it can then be commanded with ``gripper ...``).
    degrees : bool
        Typed joint values are in degrees.
    parse_gripper : callable, optional
        Turns the word after ``gripper`` into the gripper joint's value (m); by default ``open``,
        ``close`` or a width between the fingers in metres, as ``robokin gripper`` takes them.
    """
    robot = backend.robot
    mode = teach_mode(backend)
    check_rate(rate)
    recorded: list[Waypoint] = []
    has_gripper = robot.gripper is not None
    t0 = time.perf_counter()
    # True while the last waypoint was recorded by typed joints and the arm has not moved since:
    # Enter then records nothing (one typed line is one waypoint, not one more on the next Enter)
    typed_last = False

    def record() -> Waypoint:
        wp = Waypoint(backend.read_joints(), backend.read_gripper() if has_gripper else None, time.perf_counter() - t0)
        recorded.append(wp)
        return wp

    def say(text: str) -> None:
        out.write(text + "\n")
        out.flush()

    def shown(q: Array) -> str:
        vals = np.degrees(q) if degrees else q
        return "(" + ", ".join(f"{round(float(v), 3) + 0.0:.3f}" for v in vals) + (")°" if degrees else ") rad")

    mode.set_torque(False, keep_gripper=keep_gripper)
    try:
        lines = _Lines(source)  # read only once the torque is off
        kept = " (the gripper keeps its torque)" if keep_gripper else ""
        say(f"teach mode on {backend.name}: the torque is off{kept}; move the arm by hand")
        say(f"continuous recording at {rate:g} Hz; q then Enter ends" if rate else HELP)
        next_at = time.perf_counter()
        while True:
            if rate is not None:
                now = time.perf_counter()
                if now >= next_at:  # due: recorded before the next line, even while lines queue up
                    record()
                    next_at = max(next_at, now) + 1.0 / rate  # late: no burst to catch up
                try:
                    line = lines.get(timeout=max(0.0, next_at - time.perf_counter()))
                except queue.Empty:
                    continue
            else:
                line = lines.get(timeout=None)
            if line is None:
                break
            word = line.strip()
            low = word.lower()
            if low in ("q", "quit", "save", "exit"):
                break
            try:
                if low == "":
                    if rate is None and typed_last:
                        say(f"waypoint {len(recorded)} is recorded already (typed joints record themselves)")
                    elif rate is None:
                        wp = record()
                        say(f"waypoint {len(recorded)}: {shown(wp.q)}")
                elif low == "help":
                    say(HELP)
                elif low == "undo":
                    if recorded:
                        recorded.pop()
                    typed_last = False
                    say(f"{len(recorded)} waypoint(s)")
                elif low.startswith("gripper"):
                    if not keep_gripper:
                        raise InputError("the gripper's torque is off; start teach with --keep-gripper to drive it")
                    arg = word[len("gripper") :].strip()
                    value = parse_gripper(arg) if parse_gripper is not None else _gripper_words(backend, arg)
                    reached = backend.gripper(value)
                    g = gripper.of(robot)
                    say(f"gripper open {gripper.width(g, reached) * 1000:.2f} mm between the fingers")
                    typed_last = False  # the gripper moved: Enter records the new waypoint
                else:
                    q = _typed_joints(word, robot.dof, degrees)
                    if not isinstance(backend, HandGuide):
                        raise InputError("move the arm by hand and press Enter; typed joints only move a simulated arm")
                    backend.guide(q)
                    if rate is None:
                        wp = record()
                        typed_last = True
                        say(f"waypoint {len(recorded)}: {shown(wp.q)}")
            except RobokinError as e:
                say(f"error: {e}")
    finally:
        try:
            mode.set_torque(True)
        except BackendError as e:
            say(f"error: {e}")
    say(f"recorded {len(recorded)} waypoint(s)")
    return TeachFile(
        robot.name,
        robot.joint_names,
        recorded,
        "deg" if degrees else "rad",
        "m",
        rate,
    )


def _gripper_words(backend: Backend, arg: str) -> float:
    """The gripper joint value for ``open``, ``close`` or a width between the fingers (m), as
    ``robokin gripper`` takes them."""
    word = arg.strip()
    if word.lower() in ("open", "close", "closed"):
        return gripper.target(backend.robot, word)
    return gripper.target(backend.robot, validate.text_number(word, "the gripper width (m)"))


def _looks_numeric(word: str) -> bool:
    """Whether ``word`` reads as a number to Python (which :func:`validate.text_number` may refuse)."""
    try:
        float(word)
    except ValueError:
        return False
    return True


def _typed_joints(word: str, n: int, degrees: bool) -> Array:
    parts = word.replace(",", " ").split()
    try:
        vals = [validate.text_number(p, "a joint value") for p in parts]
    except InputError:
        if any(_looks_numeric(p) for p in parts):
            raise
        raise InputError(f"unknown command {validate.shown(word)}; type help for the list") from None
    if len(vals) != n or not all(math.isfinite(v) for v in vals):
        raise InputError(f"type {n} finite joint values ({'degrees' if degrees else 'radians'}), got {len(vals)}")
    return np.radians(vals) if degrees else np.array(vals)
