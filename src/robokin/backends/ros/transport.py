"""The small interface each ROS version implements for robokin: topics of joint states and
trajectories, (ROS 1) ROBOTIS's joint-path services, and (ROS 2) control_msgs' trajectory and
gripper actions as a client.

Open one with :func:`open_transport`; its module (and ``rospy`` or ``rclpy``) is imported then.
Callbacks run on the transport's own threads and must return quickly.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable
from typing import ClassVar, Generic, NamedTuple, TypeVar

from robokin.backends.ros.messages import (
    ActionResult,
    GripperGoal,
    GripperResult,
    JointPathRequest,
    JointStateMsg,
    TrajectoryFeedback,
    TrajectoryGoal,
    TrajectoryMsg,
)
from robokin.errors import BackendError

M = TypeVar("M")
G = TypeVar("G")
F = TypeVar("F")
R = TypeVar("R")

#: a handler of ROBOTIS's SetJointPosition requests; returns ``is_planned``
JointPathHandler = Callable[[JointPathRequest], bool]


class Offered(NamedTuple):
    """What a ROS 1 graph offers, as its master says: the topics someone publishes, the topics
    someone subscribes to, and the services (each a frozenset of names)."""

    published: frozenset[str]
    subscribed: frozenset[str]
    services: frozenset[str]

    def action(self, action: str) -> bool:
        """True when an action server of ``action`` is there (its ``status`` published and its
        ``goal`` subscribed to, as actionlib's servers do)."""
        ns = action.rstrip("/")
        return f"{ns}/status" in self.published and f"{ns}/goal" in self.subscribed


class Publisher(ABC, Generic[M]):
    """One advertised topic."""

    @abstractmethod
    def publish(self, message: M) -> None: ...

    @abstractmethod
    def subscribers(self) -> int:
        """How many subscribers are connected now."""

    @abstractmethod
    def close(self) -> None: ...


class GoalHandle(ABC, Generic[R]):
    """One goal sent to an action server."""

    #: False when the server rejected the goal (then :meth:`result` is at once a "rejected" one)
    accepted: bool

    @abstractmethod
    def result(self) -> R | None:
        """The goal's result once it has ended, else None (returns at once)."""

    @abstractmethod
    def cancel(self) -> None:
        """Ask the server to cancel the goal (returns at once; the result says how it ended)."""


class ActionClient(ABC, Generic[G, F, R]):
    """A client of one action."""

    @abstractmethod
    def ready(self) -> bool:
        """True once a server of the action has been found."""

    @abstractmethod
    def send(
        self,
        goal: G,
        feedback: Callable[[F], None] | None,
        timeout: float,
        pause: Callable[[], object] | None = None,
    ) -> GoalHandle[R]:
        """Send ``goal`` and wait (at most ``timeout`` s) until the server accepts or rejects it,
        calling ``pause`` (a short wait that raises when something else has gone wrong, e.g. the
        next joint state) until it answers; ``feedback`` is called (on the transport's thread)
        with each feedback message. BackendError when the server does not answer in time."""

    @abstractmethod
    def close(self) -> None: ...


#: a client of control_msgs/action/FollowJointTrajectory
TrajectoryActionClient = ActionClient[TrajectoryGoal, TrajectoryFeedback, ActionResult]
#: a client of control_msgs/action/GripperCommand
GripperActionClient = ActionClient[GripperGoal, None, GripperResult]


class Transport(ABC):
    """One ROS node of this process, with the topics and services robokin uses."""

    #: 1 or 2
    version: ClassVar[int]

    @abstractmethod
    def subscribe_joint_states(self, topic: str, callback: Callable[[JointStateMsg], None]) -> None: ...

    @abstractmethod
    def subscribe_trajectory(self, topic: str, callback: Callable[[TrajectoryMsg], None]) -> None: ...

    @abstractmethod
    def joint_state_publisher(self, topic: str) -> Publisher[JointStateMsg]: ...

    @abstractmethod
    def trajectory_publisher(self, topic: str) -> Publisher[TrajectoryMsg]: ...

    def serve_joint_path(self, service: str, handler: JointPathHandler) -> None:
        """Offer ``service`` as an ``open_manipulator_msgs/SetJointPosition`` server."""
        raise BackendError(f"ROS {self.version} has no open_manipulator_msgs here, so robokin cannot offer {service}")

    def joint_path_client(self, service: str, timeout: float) -> JointPathHandler:
        """A caller of the ``open_manipulator_msgs/SetJointPosition`` service ``service``, once it
        is offered (waiting at most ``timeout`` s); each call also gives up after ``timeout`` s."""
        raise BackendError(f"ROS {self.version} has no open_manipulator_msgs here, so robokin cannot call {service}")

    def offered(self, timeout: float) -> Offered:
        """What the graph offers now (ROS 1: its master's answer within ``timeout`` s)."""
        raise BackendError(f"ROS {self.version} has no master to ask what the graph offers")

    def trajectory_action_client(self, action: str) -> TrajectoryActionClient:
        """A client of the ``control_msgs/action/FollowJointTrajectory`` action ``action``."""
        raise BackendError(f"robokin's ROS {self.version} transport has no action clients, so it cannot use {action}")

    def gripper_action_client(self, action: str) -> GripperActionClient:
        """A client of the ``control_msgs/action/GripperCommand`` action ``action``."""
        raise BackendError(f"robokin's ROS {self.version} transport has no action clients, so it cannot use {action}")

    @abstractmethod
    def close(self) -> None:
        """Drop every subscription, publisher, service and action client of this transport (idempotent)."""


def open_transport(version: int, node_name: str, timeout: float) -> Transport:
    """A transport of ROS ``version`` (1 or 2) for a node named after ``node_name``.

    Raises
    ------
    BackendError
        When that ROS version's Python packages are missing, or (ROS 1) no master answers
        within ``timeout`` s.
    """
    if version not in (1, 2):
        raise BackendError(f"robokin speaks ROS 1 and ROS 2, not ROS {version!r}")
    if version == 1:
        from robokin.backends.ros import rospy_io  # imports rospy when the transport opens

        return rospy_io.open_transport(node_name, timeout)
    from robokin.backends.ros import rclpy_io  # imports rclpy when the transport opens

    return rclpy_io.open_transport(node_name, timeout)
