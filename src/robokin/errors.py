"""The exceptions robokin raises.

Every error a user can cause derives from :class:`RobokinError`. Its message is one sentence that
says what was wrong, the value received where there is one, and what would be valid. The CLI turns
each class into one line on stderr and the exit code in :attr:`RobokinError.exit_code`.
"""

from __future__ import annotations


class RobokinError(Exception):
    """Base class of every error robokin raises on purpose."""

    exit_code = 1


class InputError(RobokinError, ValueError):
    """A value given to robokin is malformed: not a number, not finite, the wrong count or shape."""

    exit_code = 2


class RobotFileError(RobokinError):
    """A robot file (robokin TOML or URDF) is missing, unreadable or describes no valid robot."""

    exit_code = 5


class UnknownRobotError(RobotFileError):
    """A robot name is neither built in nor a path to a robot file."""


class UnreachableError(RobokinError):
    """The target lies outside the arm's workspace; the message says by how much."""

    exit_code = 3


class JointLimitError(RobokinError):
    """Every way to reach the target, or the requested joint values, break a joint limit."""

    exit_code = 4


class MissingExtraError(RobokinError, ImportError):
    """An optional dependency (an extra: ``sim``, ``viz``, ``explain``, ``hw``, ``ros2``) is not installed.

    The message names what needed it, the missing module and the ``pip install 'robokin[extra]'``
    that brings it. Every missing extra exits with the same code, 7.
    """

    exit_code = 7


class UnsupportedError(RobokinError):
    """What was asked is valid, but this robot or backend cannot do it: no closed-form IK, no
    gripper, no DH table, no teach mode. Exit code 8, so that it never reads as a bug (1)."""

    exit_code = 8


class BackendError(RobokinError):
    """A backend (simulator, servos, ROS) failed or refused a command."""

    exit_code = 6


class CollisionError(RobokinError):
    """A planned motion would bring two bodies (two parts of the arm, the arm and an obstacle, the
    arm and the table) closer than the clearance margin. Exit code 9; nothing moves.

    Attributes (for JSON output): ``a`` and ``b`` (the two bodies' names), ``time`` (s into the
    move), ``tool`` (the tool point then, world, m), ``distance`` (their signed distance at the
    worst moment, m: negative = how deep one goes into the other), ``margin`` (m), ``predicted``
    (True: on the path the servos would carry the arm along, behind the plan, not the plan itself).
    """

    exit_code = 9

    def __init__(
        self,
        message: str,
        *,
        a: str = "",
        b: str = "",
        time: float = 0.0,
        tool: tuple[float, float, float] = (0.0, 0.0, 0.0),
        distance: float = 0.0,
        margin: float = 0.0,
        predicted: bool = False,
    ) -> None:
        super().__init__(message)
        self.a, self.b, self.time, self.tool, self.distance, self.margin = a, b, time, tool, distance, margin
        self.predicted = predicted

    def fields(self) -> dict[str, object]:
        """What ``--json`` prints: the bodies, when, where the tool is (m) and how deep (m)."""
        return {
            "collision": [self.a, self.b],
            "time": self.time,
            "tool": list(self.tool),
            "distance": self.distance,
            "depth": max(0.0, -self.distance),
            "margin": self.margin,
            "predicted": self.predicted,
        }


class TorqueError(RobokinError):
    """A planned motion needs more torque from a joint's servo than it has at that speed (with the
    margin of :data:`robokin.motion.torque.TORQUE_MARGIN`): the payload is too heavy or the move too
    fast. Exit code 10; nothing moves.

    Attributes (for JSON output): ``joint``, ``time`` (s into the move), ``needed`` and
    ``available`` (N m: what the joint needs then, and what the servo may give at that speed),
    ``speed`` (rad/s), ``payload`` (kg).
    """

    exit_code = 10

    def __init__(
        self,
        message: str,
        *,
        joint: str = "",
        time: float = 0.0,
        needed: float = 0.0,
        available: float = 0.0,
        speed: float = 0.0,
        payload: float = 0.0,
    ) -> None:
        super().__init__(message)
        self.joint, self.time, self.needed, self.available = joint, time, needed, available
        self.speed, self.payload = speed, payload

    def fields(self) -> dict[str, object]:
        """What ``--json`` prints: the joint, when, the torque it needs and has (N m), its speed, the payload."""
        return {
            "joint": self.joint,
            "time": self.time,
            "needed": self.needed,
            "available": self.available,
            "speed": self.speed,
            "payload": self.payload,
        }
