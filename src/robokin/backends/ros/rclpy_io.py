"""The ROS 2 transport, on ``rclpy`` (imported here only, when a transport opens).

Each transport has its own rclpy context, node and executor thread, so a process may open and
close as many as it likes. ``ROS_AUTOMATIC_DISCOVERY_RANGE`` is set to ``LOCALHOST`` unless it
is set already, so that discovery stays on this computer; Fast DDS may still open sockets on
every interface, so where nothing may leave loopback run inside a network namespace that has
loopback alone (``unshare -n``, then ``ip link set lo up``), as robokin's tests do.

ROS 2 interfaces that need packages with no wheel on PyPI (``control_msgs``: the
``FollowJointTrajectory`` and ``GripperCommand`` actions) are not used: the arm and the gripper
are driven by ``trajectory_msgs/JointTrajectory`` topics.
"""

from __future__ import annotations

import contextlib
import itertools
import os
import re
import threading
from collections.abc import Callable
from typing import Any

from robokin import extras
from robokin.backends.ros.messages import JointStateMsg, TrajectoryMsg, TrajectoryPoint
from robokin.backends.ros.transport import Publisher, Transport
from robokin.errors import BackendError

#: messages kept per topic (reliable delivery, as ROS 2's controllers use)
QUEUE = 10
#: seconds to wait for the executor thread when closing
CLOSE_TIMEOUT = 2.0

_count = itertools.count()

#: what needs rclpy and ROS 2's messages, as the error says
NEEDS_ROS2 = "ROS 2"


def _modules() -> tuple[Any, Any, Any, Any, Any, Any]:
    """(rclpy, executors, signals, JointState, JointTrajectory, JointTrajectoryPoint)."""
    rclpy = extras.require("rclpy", NEEDS_ROS2, "ros2")
    executors = extras.require("rclpy.executors", NEEDS_ROS2, "ros2")
    signals = extras.require("rclpy.signals", NEEDS_ROS2, "ros2")
    JointState = extras.require("sensor_msgs.msg", NEEDS_ROS2, "ros2").JointState
    trajectory_msgs = extras.require("trajectory_msgs.msg", NEEDS_ROS2, "ros2")
    JointTrajectory, JointTrajectoryPoint = trajectory_msgs.JointTrajectory, trajectory_msgs.JointTrajectoryPoint
    if hasattr(JointState, "_md5sum"):
        raise BackendError("the sensor_msgs found are ROS 1's, not ROS 2's; use separate venvs for ROS 1 and ROS 2")
    return rclpy, executors, signals, JointState, JointTrajectory, JointTrajectoryPoint


def _seconds(duration: Any) -> float:
    return float(duration.sec) + float(duration.nanosec) * 1e-9


def _duration(cls: Any, seconds: float) -> Any:
    ns = max(0, round(seconds * 1e9))
    return cls(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


class _Publisher(Publisher[Any]):
    def __init__(self, node: Any, publisher: Any, convert: Callable[[Any], Any]) -> None:
        self._node, self._publisher, self._convert = node, publisher, convert

    def publish(self, message: Any) -> None:
        self._publisher.publish(self._convert(message))

    def subscribers(self) -> int:
        return int(self._publisher.get_subscription_count())

    def close(self) -> None:
        self._node.destroy_publisher(self._publisher)


class Ros2Transport(Transport):
    """A ROS 2 node with its own context and executor thread (see the module's notes)."""

    version = 2

    def __init__(self, node_name: str) -> None:
        os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        rclpy, executors, signals, self._JointState, self._JointTrajectory, self._JointTrajectoryPoint = _modules()
        builtin = extras.require("builtin_interfaces.msg", NEEDS_ROS2, "ros2")
        self._Duration, self._Time = builtin.Duration, builtin.Time
        self._rclpy = rclpy
        self._context = rclpy.context.Context()
        rclpy.init(context=self._context, signal_handler_options=signals.SignalHandlerOptions.NO)
        name = re.sub(r"[^A-Za-z0-9_]", "_", node_name) or "robokin"
        try:
            self._node = rclpy.create_node(
                f"{name}_{os.getpid()}_{next(_count)}",
                context=self._context,
                enable_rosout=False,
                start_parameter_services=False,
            )
            self._executor = executors.SingleThreadedExecutor(context=self._context)
            self._executor.add_node(self._node)
        except Exception:
            rclpy.try_shutdown(context=self._context)
            raise
        self._thread = threading.Thread(target=self._spin, name="robokin rclpy executor", daemon=True)
        self._thread.start()
        self._closed = False

    def _spin(self) -> None:
        with contextlib.suppress(Exception):  # the context was shut down under the executor: it is closing
            self._executor.spin()

    # ------------------------------------------------------------------ conversions
    def _joint_state(self, m: JointStateMsg) -> Any:
        msg = self._JointState()
        stamp = m.stamp if m.stamp else self._node.get_clock().now().nanoseconds * 1e-9
        ns = round(stamp * 1e9)
        msg.header.stamp = self._Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)
        msg.name, msg.position, msg.velocity = list(m.names), list(m.position), list(m.velocity)
        return msg

    def _trajectory(self, m: TrajectoryMsg) -> Any:
        msg = self._JointTrajectory()
        msg.joint_names = list(m.joint_names)
        msg.points = [
            self._JointTrajectoryPoint(
                positions=list(p.positions),
                velocities=list(p.velocities),
                time_from_start=_duration(self._Duration, p.time_from_start),
            )
            for p in m.points
        ]
        return msg

    # ------------------------------------------------------------------ topics
    def subscribe_joint_states(self, topic: str, callback: Callable[[JointStateMsg], None]) -> None:
        def receive(msg: Any) -> None:
            stamp = float(msg.header.stamp.sec) + float(msg.header.stamp.nanosec) * 1e-9
            callback(JointStateMsg(tuple(msg.name), tuple(msg.position), tuple(msg.velocity), stamp))

        self._node.create_subscription(self._JointState, topic, receive, QUEUE)

    def subscribe_trajectory(self, topic: str, callback: Callable[[TrajectoryMsg], None]) -> None:
        def receive(msg: Any) -> None:
            points = tuple(
                TrajectoryPoint(tuple(p.positions), tuple(p.velocities), _seconds(p.time_from_start))
                for p in msg.points
            )
            callback(TrajectoryMsg(tuple(msg.joint_names), points))

        self._node.create_subscription(self._JointTrajectory, topic, receive, QUEUE)

    def joint_state_publisher(self, topic: str) -> Publisher[JointStateMsg]:
        return _Publisher(self._node, self._node.create_publisher(self._JointState, topic, QUEUE), self._joint_state)

    def trajectory_publisher(self, topic: str) -> Publisher[TrajectoryMsg]:
        return _Publisher(
            self._node, self._node.create_publisher(self._JointTrajectory, topic, QUEUE), self._trajectory
        )

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        self._executor.shutdown(timeout_sec=CLOSE_TIMEOUT)
        self._node.destroy_node()
        self._rclpy.try_shutdown(context=self._context)
        self._thread.join(CLOSE_TIMEOUT)


def open_transport(node_name: str, timeout: float) -> Ros2Transport:
    """A new ROS 2 node for ``node_name`` (``timeout`` is unused: ROS 2 has no master to wait for)."""
    return Ros2Transport(node_name)
