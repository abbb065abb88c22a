"""The small interface each ROS version implements for robokin: topics of joint states and
trajectories, and (ROS 1) ROBOTIS's joint-path services.

Open one with :func:`open_transport`; its module (and ``rospy`` or ``rclpy``) is imported then.
Callbacks run on the transport's own threads and must return quickly.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable
from typing import ClassVar, Generic, TypeVar

from robokin.backends.ros.messages import JointPathRequest, JointStateMsg, TrajectoryMsg
from robokin.errors import BackendError

M = TypeVar("M")

#: a handler of ROBOTIS's SetJointPosition requests; returns ``is_planned``
JointPathHandler = Callable[[JointPathRequest], bool]


class Publisher(ABC, Generic[M]):
    """One advertised topic."""

    @abstractmethod
    def publish(self, message: M) -> None: ...

    @abstractmethod
    def subscribers(self) -> int:
        """How many subscribers are connected now."""

    @abstractmethod
    def close(self) -> None: ...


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

    @abstractmethod
    def close(self) -> None:
        """Drop every subscription, publisher and service of this transport (idempotent)."""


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
