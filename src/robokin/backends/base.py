"""The one interface every backend implements: simulator, servos or ROS.

A backend connects to an arm, reads its joints, executes a validated :class:`Trajectory` with
progress and cancellation, stops, drives the gripper and closes. :class:`Backend` does the
checks once for all of them: every trajectory is validated again against the robot's limits and
the arm's present joints before it reaches :meth:`Backend._execute`, and every gripper command
is checked against the gripper's range, so that nothing outside a limit is ever sent.

Backends are opened by name with :func:`open_backend` (names in
:data:`robokin.backends.REGISTRY`); their modules (and their heavy imports: MuJoCo, serial
ports, ROS) are imported only then.
"""

from __future__ import annotations

import contextlib
import threading
import time
from abc import ABC, abstractmethod
from collections.abc import Callable, Iterator
from types import TracebackType
from typing import Any, ClassVar, NamedTuple

import numpy as np

from robokin import gripper, validate
from robokin.backends import REGISTRY
from robokin.collision.check import check_opening
from robokin.errors import BackendError, InputError, UnsupportedError
from robokin.geometry import Array
from robokin.locking import ResourceLock
from robokin.model import Robot
from robokin.motion.limits import validate_trajectory
from robokin.motion.trajectory import Trajectory
from robokin.scene import Scene

#: called with the fraction (0..1) of the trajectory's time executed so far
Progress = Callable[[float], None]


class Execution(NamedTuple):
    """What happened when a trajectory ran.

    Attributes
    ----------
    q : (n,) array
        The joints when it ended (measured).
    completed : bool
        False when it was cancelled or stopped before the end.
    motion_time : float
        Seconds of the trajectory executed (simulated time for a simulator).
    wall_time : float
        Seconds it took on the wall clock, settling included.
    """

    q: Array
    completed: bool
    motion_time: float
    wall_time: float

    @property
    def real_time_factor(self) -> float:
        """Motion seconds per wall-clock second (> 1: faster than real time)."""
        return self.motion_time / self.wall_time if self.wall_time > 0.0 else float("inf")


class Backend(ABC):
    """An arm that robokin can move. Subclasses implement the underscored methods.

    Use it as a context manager, or call :meth:`connect` and :meth:`close`. All values are SI:
    joints in rad (m for prismatic), the gripper in m (the gripper joint's value).
    """

    #: the name :func:`open_backend` knows it by
    name: ClassVar[str] = ""
    #: where :meth:`tool_pose` comes from
    tool_pose_source: ClassVar[str] = "robokin fk of the measured joints"

    def __init__(self, robot: Robot) -> None:
        self.robot = robot
        self._state = "new"  # new -> open -> closed
        self._stop = threading.Event()
        self._held: ResourceLock | None = None

    # ------------------------------------------------------------------ lifecycle
    def connect(self) -> None:
        """Connect to the arm (idempotent while open)."""
        if self._state == "closed":
            raise BackendError(f"the {self.name} backend is closed; open a new one")
        if self._state == "new":
            lock = self._resource_lock()
            if lock is not None:
                lock.acquire()  # LockedError: another process (or backend) drives this arm
            try:
                self._connect()
            except BaseException:
                if lock is not None:
                    lock.release()
                raise
            self._held = lock
            self._state = "open"

    def close(self) -> None:
        """Disconnect, leaving the arm holding where it is (idempotent)."""
        if self._state == "open":
            try:
                self._close()
            finally:
                if self._held is not None:
                    self._held.release()
                    self._held = None
        self._state = "closed"

    def __enter__(self) -> Backend:
        self.connect()
        return self

    def __exit__(self, kind: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None) -> None:
        self.close()

    def _require_open(self) -> None:
        if self._state != "open":
            raise BackendError(f"the {self.name} backend is {self._state}: call connect() before using it")

    # ------------------------------------------------------------------ commands
    def read_joints(self) -> Array:
        """``(n,)`` the measured joint values."""
        self._require_open()
        return np.array(self._read_joints(), dtype=float)

    def commanded_joints(self) -> Array:
        """``(n,)`` the joints the arm is holding: where its servos were last sent, where every
        plan starts (:meth:`execute` checks that it does).

        A position servo holding the arm against gravity rests short of its goal by the sag its
        stiffness allows. A plan that started from the measured joints would send the servos that
        sagged position as their new goal, and the arm would sink a little further at every
        command. A backend that cannot tell (or whose servos are limp) returns the measured joints.
        """
        self._require_open()
        return np.array(self._commanded_joints(), dtype=float)

    @property
    def sags(self) -> bool:
        """Whether the arm rests off the joints its servos hold by the sag their stiffness predicts
        under gravity (:func:`robokin.motion.torque.predicted_sag`); False unless a backend says so."""
        return False

    def execute(
        self,
        trajectory: Trajectory,
        *,
        progress: Progress | None = None,
        cancel: threading.Event | None = None,
    ) -> Execution:
        """Run ``trajectory`` and return when it has ended, been cancelled or been stopped.

        The trajectory is validated first against the robot's limits and the joints the arm holds
        (:meth:`commanded_joints`, :func:`~robokin.motion.limits.validate_trajectory`); on any
        problem this raises and nothing moves. Setting ``cancel`` (or calling :meth:`stop` from another thread) ends the
        move early with the arm holding where it is.
        """
        self._require_open()
        validate_trajectory(self.robot, trajectory, start=self._commanded_joints(), opening=self._opening())
        self._stop.clear()
        stop = cancel if cancel is not None else threading.Event()
        t0 = time.perf_counter()
        done, motion_time = self._execute(trajectory, progress, lambda: stop.is_set() or self._stop.is_set())
        return Execution(self.read_joints(), done, motion_time, time.perf_counter() - t0)

    @contextlib.contextmanager
    def world(self, scene: Scene) -> Iterator[None]:
        """Inside, motions are checked against ``scene`` instead of the robot's own (a task whose
        objects move: the cube of pick-and-place is an obstacle, then carried, then set down)."""
        saved = self.robot
        self.robot = saved.with_scene(scene)
        try:
            yield
        finally:
            self.robot = saved

    def stop(self) -> None:
        """End the present move as soon as possible, holding where the arm is (safe when idle)."""
        self._stop.set()
        if self._state == "open":
            self._halt()

    def gripper(self, position: float) -> float:
        """Move the gripper to ``position`` (m, within the robot's gripper range); returns the
        measured position."""
        self._require_open()
        g = gripper.of(self.robot)
        x = validate.finite_scalar(position, "gripper position")
        if not g.lower <= x <= g.upper:
            raise InputError(
                f"gripper position {x:.4f} m is outside its range {g.lower:.4f} m (closed) to {g.upper:.4f} m (open)"
            )
        now = float(self._read_gripper())
        if x > now:  # opening: the fingers move out, into whatever is beside them
            check_opening(self.robot, self._read_joints(), gripper.width(g, now), gripper.width(g, x))
        return float(self._gripper(x))

    def gripper_opening(self) -> float | None:
        """The gripper's opening now (m) as :meth:`execute`'s collision check takes it: what a planner
        should check a move with (then that check passes the very same trajectory at once); None
        for a robot without a gripper."""
        self._require_open()
        return self._opening()

    def _opening(self) -> float | None:
        """The gripper's opening now (m), which the collision check places the fingers at; None
        (fully open, the widest) for a robot without a gripper."""
        if self.robot.gripper is None:
            return None
        return gripper.width(self.robot.gripper, float(self._read_gripper()))

    def read_gripper(self) -> float | None:
        """The measured gripper position (m), or None for a robot without one."""
        self._require_open()
        return None if self.robot.gripper is None else float(self._read_gripper())

    def tool_pose(self) -> Array:
        """``(4, 4)`` ``T_world_tool`` now; by default robokin's FK of the measured joints, but a
        backend with its own kinematics (a simulator, ROS tf) reports that instead."""
        return self.robot.fk(self.read_joints())

    # ------------------------------------------------------------------ to implement
    def _resource_lock(self) -> ResourceLock | None:
        """The lock that keeps a second process off this arm, or None (the default: no lock).

        :meth:`connect` takes it before :meth:`_connect` and :meth:`close` releases it after
        :meth:`_close`; while another process holds it, connecting raises
        :class:`robokin.locking.LockedError` ("... is in use by PID n"). Return
        ``robokin.locking.serial_lock(port)`` for a serial port, ``ros_lock(controller)`` for a
        ROS controller, or a :class:`~robokin.locking.ResourceLock` of your own.
        """
        return None

    @abstractmethod
    def _connect(self) -> None: ...

    @abstractmethod
    def _close(self) -> None: ...

    @abstractmethod
    def _read_joints(self) -> Array: ...

    def _commanded_joints(self) -> Array:
        """Where the servos were last sent (see :meth:`commanded_joints`); by default the measured joints."""
        return self._read_joints()

    @abstractmethod
    def _execute(
        self, trajectory: Trajectory, progress: Progress | None, cancelled: Callable[[], bool]
    ) -> tuple[bool, float]:
        """Run a validated trajectory; return (completed, seconds of it executed). Poll
        ``cancelled()`` often and hold position when it turns true."""

    @abstractmethod
    def _halt(self) -> None:
        """Hold the present position (called by :meth:`stop`, possibly from another thread)."""

    def _gripper(self, position: float) -> float:
        raise UnsupportedError(f"the {self.name} backend does not drive a gripper")

    def _read_gripper(self) -> float:
        raise UnsupportedError(f"the {self.name} backend does not read a gripper")


def open_backend(name: str, robot: Robot, **options: Any) -> Backend:
    """The backend ``name`` for ``robot``, connected. ``options`` go to its constructor.

    Raises
    ------
    InputError
        For an unknown name.
    BackendError
        When the backend's dependencies are missing or it cannot connect.
    """
    try:
        backend_class = REGISTRY[name]
    except KeyError:
        raise InputError(f"unknown backend {name!r}; known backends: {', '.join(REGISTRY)}") from None
    cls = backend_class()
    validate.keywords(cls.__init__, options, f"the {name} backend", given=("robot",))
    backend = cls(robot, **options)
    backend.connect()
    return backend
