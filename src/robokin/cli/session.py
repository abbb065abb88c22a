"""The backend session the commands that drive an arm share, and the command-line options that
choose and configure its backend (``--backend``, ``--realtime``, ``--port``, ``--baud``,
``--raise-limits``).

Commands plan with :meth:`Session.planning_robot`, the backend's robot: on the dynamixel backend the
robot file's within the limits its servos report, so that a plan is slower rather than refused.

A one-shot command opens its own session and closes it when it ends; inside ``robokin shell`` every
command uses the shell's. No backend module is imported until a session opens its backend.
"""

from __future__ import annotations

import argparse
import contextlib
import signal
import threading
from collections.abc import Iterator
from typing import TYPE_CHECKING, Any

from robokin.cli import parse
from robokin.errors import InputError, JointLimitError

if TYPE_CHECKING:
    from robokin.backends.base import Backend
    from robokin.model import Robot
    from robokin.motion.trajectory import Trajectory

EXIT_INTERRUPTED = 130
DEFAULT_BACKEND = "sim"


class Session:
    """The robot and the backend that the commands of one process (or one shell) share.

    The backend is opened on first use and kept open until :meth:`close`.
    """

    def __init__(
        self,
        robot: Robot,
        backend: str = "sim",
        *,
        realtime: bool = False,
        port: str | None = None,
        baud: int | None = None,
        watch: bool = False,
        raise_limits: bool = False,
        sim: str | None = None,
        ros_command: str | None = None,
    ) -> None:
        self.robot = robot
        #: sim: the servos' model (``--sim servo|ideal``; default the simulator's)
        self.sim = sim
        self.backend_name = backend
        self.realtime = realtime
        self.port = port
        self.baud = baud
        #: dynamixel: raise the servos' EEPROM limits to the robot file's (``--raise-limits``)
        self.raise_limits = raise_limits
        #: only reading the arm (``robokin state``): a ROS backend is opened read-only, without the
        #: controller's lock, so it works while another process moves the arm
        self.watch = watch
        #: ros1, ros2: how the arm is commanded (``--ros-command auto|action|service|topic``)
        self.ros_command = ros_command
        self.verbose = False
        self._backend: Backend | None = None

    def backend(self) -> Backend:
        if self._backend is None:
            from robokin.backends.base import open_backend

            self._backend = open_backend(self.backend_name, self.robot, **self._options())
        return self._backend

    def _options(self) -> dict[str, Any]:
        """The command-line options that apply to this backend; the others are refused."""
        options: dict[str, Any] = {}
        given = {
            "--realtime": self.realtime,
            "--port": self.port is not None,
            "--baud": self.baud is not None,
            "--raise-limits": self.raise_limits,
            "--sim": self.sim is not None,
            "--ros-command": self.ros_command is not None,
        }
        accepted = {
            "sim": ("--realtime", "--sim"),
            "dynamixel": ("--port", "--baud", "--raise-limits"),
            "ros1": ("--ros-command",),
            "ros2": ("--ros-command",),
        }.get(self.backend_name, ())
        for flag, used in given.items():
            if used and flag not in accepted:
                raise InputError(f"{flag} does not apply to the {self.backend_name} backend")
        if self.ros_command is not None:
            from robokin.backends.ros.config import COMMANDS  # names only: no ROS is imported

            allowed = COMMANDS[1 if self.backend_name == "ros1" else 2]
            if self.ros_command not in allowed:
                raise InputError(
                    f"--ros-command must be one of {', '.join(allowed)} for the {self.backend_name} backend, "
                    f"got {parse.shown(self.ros_command)}"
                )
            options["command"] = self.ros_command
        if self.realtime:
            options["realtime"] = True
        if self.sim is not None:
            options["mode"] = self.sim
        if self.port is not None:
            options["port"] = self.port
        if self.baud is not None:
            options["baudrate"] = self.baud
        if self.raise_limits:
            options["raise_limits"] = True
        if self.watch and self.backend_name in ("ros1", "ros2"):
            options["read_only"] = True
        return options

    def planning_robot(self) -> Robot:
        """The robot to plan with: the backend's, opened if need be. On the dynamixel backend it is
        the robot file's within the limits the servos report (a slower plan, not a refused one)."""
        return self.backend().robot

    @contextlib.contextmanager
    def explained(self) -> Iterator[None]:
        """Inside, a JointLimitError naming a joint whose range a servo narrows says so too."""
        try:
            yield
        except JointLimitError as e:
            note = getattr(self._backend, "limit_note", None)
            text = note(str(e)) if callable(note) else None
            if text:
                e.args = (f"{e}; {text}",)
            raise

    def bound_note(self, trajectory: Trajectory) -> str | None:
        """One sentence when a servo's own limit is what bounds ``trajectory``'s speed, else None."""
        note = getattr(self._backend, "bound_note", None)
        text = note(trajectory) if callable(note) else None
        return text if isinstance(text, str) else None

    @property
    def is_open(self) -> bool:
        return self._backend is not None

    def close(self) -> None:
        if self._backend is not None:
            self._backend.close()
            self._backend = None


@contextlib.contextmanager
def session_for(args: argparse.Namespace) -> Iterator[Session]:
    """The shell's session when a command runs inside ``robokin shell``, else a new one that is
    closed afterwards."""
    shared: Session | None = getattr(args, "session", None)
    wanted: str | None = getattr(args, "backend", None)
    if shared is not None:
        if wanted not in (None, shared.backend_name):
            raise InputError(
                f"this shell drives the {shared.backend_name} backend; start it with --backend {wanted} for that one"
            )
        if getattr(args, "raise_limits", False) and not shared.raise_limits:
            raise InputError("--raise-limits applies to the whole shell: start robokin shell with it")
        if getattr(args, "ros_command", None) not in (None, shared.ros_command):
            raise InputError("--ros-command applies to the whole shell: start robokin shell with it")
        yield shared
        return
    baud = getattr(args, "baud", None)
    session = Session(
        parse.robot_from(args),
        wanted or DEFAULT_BACKEND,
        realtime=getattr(args, "realtime", False),
        port=getattr(args, "port", None),
        baud=None if baud is None else parse_baud(baud),
        watch=getattr(args, "watch", False),
        raise_limits=getattr(args, "raise_limits", False),
        sim=getattr(args, "sim", None),
        ros_command=getattr(args, "ros_command", None),
    )
    try:
        yield session
    finally:
        session.close()


@contextlib.contextmanager
def interrupt_cancels() -> Iterator[threading.Event]:
    """An event that Ctrl-C sets (instead of raising KeyboardInterrupt) while inside; a second
    Ctrl-C interrupts as usual."""
    cancel = threading.Event()
    if threading.current_thread() is not threading.main_thread():
        yield cancel
        return

    def handler(signum: int, frame: Any) -> None:
        if cancel.is_set():
            raise KeyboardInterrupt
        cancel.set()

    previous = signal.signal(signal.SIGINT, handler)
    try:
        yield cancel
    finally:
        signal.signal(signal.SIGINT, previous)


# ---------------------------------------------------------------------- options
def add_backend_options(p: argparse.ArgumentParser) -> None:
    from robokin.backends import backend_names  # names only: no backend module is imported

    p.add_argument(
        "--backend",
        choices=backend_names(),
        help=f"where the arm is (default: {DEFAULT_BACKEND}, the MuJoCo simulator)",
    )
    p.add_argument(
        "--realtime", action="store_true", help="sim: run physics at wall-clock speed, not as fast as it can"
    )
    p.add_argument(
        "--sim",
        choices=("servo", "ideal"),
        help="sim: the servos' model: 'servo' (the robot file's XM430s: torque-speed line, no gravity "
        "compensation, the arm sags) or 'ideal' (stiff, gravity-compensated, no torque limit; for teaching)",
    )
    p.add_argument(
        "--ros-command",
        metavar="HOW",
        help="ros1, ros2: how the arm is commanded: auto (the default: the best the arm offers), action "
        "(control_msgs' FollowJointTrajectory and GripperCommand), service (ros1: ROBOTIS's /goal_joint_space_path) "
        "or topic (JointTrajectory messages)",
    )
    p.add_argument("--port", help="dynamixel: the serial device (default: the robot file's, else /dev/ttyUSB0)")
    p.add_argument("--baud", metavar="BPS", help="dynamixel: the bus speed (default: the robot file's)")
    p.add_argument(
        "--raise-limits",
        action="store_true",
        help="dynamixel: raise the servos' Velocity, Acceleration and Current Limits and position limits (EEPROM, "
        "written with the torque off) to the robot file's; by default robokin plans within the servos' own",
    )


def parse_baud(text: str) -> int:
    value = parse.number(text, "--baud")
    if value <= 0 or value != int(value):
        raise InputError(f"--baud must be a positive whole number of bits per second, got {parse.shown(text)}")
    return int(value)
