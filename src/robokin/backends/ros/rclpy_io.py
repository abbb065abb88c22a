"""The ROS 2 transport, on ``rclpy`` (imported here only, when a transport opens).

Each transport has its own rclpy context, node and executor thread, so a process may open and
close as many as it likes. ``ROS_AUTOMATIC_DISCOVERY_RANGE`` is set to ``LOCALHOST`` unless it
is set already, so that discovery stays on this computer; Fast DDS may still open sockets on
every interface, so where nothing may leave loopback run inside a network namespace that has
loopback alone (``unshare -n``, then ``ip link set lo up``), as robokin's tests do.

The ``control_msgs`` actions (``FollowJointTrajectory``, ``GripperCommand``) come from the
package that ``robokin ros build-interfaces`` builds into the venv (no wheel ships it); it is
imported when an action client is first made, and its absence is one sentence saying to build it.
"""

from __future__ import annotations

import contextlib
import itertools
import os
import re
import threading
import time
from collections.abc import Callable
from typing import Any

from robokin import extras
from robokin.backends.ros.messages import (
    ActionResult,
    GripperGoal,
    GripperResult,
    JointStateMsg,
    TrajectoryFeedback,
    TrajectoryGoal,
    TrajectoryMsg,
    TrajectoryPoint,
)
from robokin.backends.ros.transport import (
    ActionClient,
    GoalHandle,
    GripperActionClient,
    Publisher,
    TrajectoryActionClient,
    Transport,
)
from robokin.errors import BackendError

#: messages kept per topic (reliable delivery, as ROS 2's controllers use)
QUEUE = 10
#: seconds to wait for the executor thread when closing
CLOSE_TIMEOUT = 2.0

_count = itertools.count()

#: what needs rclpy and ROS 2's messages, as the error says
NEEDS_ROS2 = "ROS 2"
#: what needs control_msgs, as the error says
NEEDS_ACTIONS = "ROS 2's trajectory and gripper actions"
#: what to do when control_msgs is missing
BUILD_HINT = "run `robokin ros build-interfaces` in this venv (it builds control_msgs)"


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

    @property
    def context(self) -> Any:
        """This transport's rclpy context (its DDS participant), for other nodes to join."""
        return self._context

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

    # ------------------------------------------------------------------ actions
    def trajectory_action_client(self, action: str) -> TrajectoryActionClient:
        control = extras.require("control_msgs.action", NEEDS_ACTIONS, "ros2", hint=BUILD_HINT)
        return _ActionClient(self, control.FollowJointTrajectory, action, self._trajectory_goal, self._feedback, _fjt)

    def gripper_action_client(self, action: str) -> GripperActionClient:
        control = extras.require("control_msgs.action", NEEDS_ACTIONS, "ros2", hint=BUILD_HINT)
        return _ActionClient(self, control.GripperCommand, action, self._gripper_goal, None, _gripper)

    def _trajectory_goal(self, action: Any, g: TrajectoryGoal) -> Any:
        tolerance = extras.require("control_msgs.msg", NEEDS_ACTIONS, "ros2", hint=BUILD_HINT).JointTolerance
        goal = action.Goal()
        goal.trajectory = self._trajectory(g.trajectory)
        if g.start:
            goal.trajectory.header.stamp = self._Time(sec=int(g.start), nanosec=round((g.start % 1.0) * 1e9) % 10**9)
        for name, entries in (("path_tolerance", g.path_tolerance), ("goal_tolerance", g.goal_tolerance)):
            values = [
                tolerance(name=t.name, position=t.position, velocity=t.velocity, acceleration=t.acceleration)
                for t in entries
            ]
            setattr(goal, name, values)
        goal.goal_time_tolerance = _duration(self._Duration, g.goal_time_tolerance)
        return goal

    @staticmethod
    def _gripper_goal(action: Any, g: GripperGoal) -> Any:
        goal = action.Goal()
        goal.command.position, goal.command.max_effort = float(g.position), float(g.max_effort)
        return goal

    @staticmethod
    def _feedback(msg: Any) -> TrajectoryFeedback:
        def point(p: Any) -> TrajectoryPoint:
            return TrajectoryPoint(tuple(p.positions), tuple(p.velocities), _seconds(p.time_from_start))

        fb = msg.feedback
        return TrajectoryFeedback(tuple(fb.joint_names), point(fb.desired), point(fb.actual), point(fb.error))

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        self._executor.shutdown(timeout_sec=CLOSE_TIMEOUT)
        self._node.destroy_node()
        self._rclpy.try_shutdown(context=self._context)
        self._thread.join(CLOSE_TIMEOUT)


#: action_msgs/GoalStatus's final states, by robokin's names
_STATUS = {4: "succeeded", 5: "canceled", 6: "aborted"}


def _status(code: int) -> str:
    return _STATUS.get(int(code), "aborted")


def _fjt(status: int, result: Any) -> ActionResult:
    return ActionResult(_status(status), int(result.error_code), str(result.error_string))


def _gripper(status: int, result: Any) -> GripperResult:
    return GripperResult(
        _status(status), float(result.position), float(result.effort), bool(result.stalled), bool(result.reached_goal)
    )


class _GoalHandle(GoalHandle[Any]):
    def __init__(self, handle: Any, convert: Callable[[int, Any], Any], rejected: Any) -> None:
        self._handle, self._convert = handle, convert
        self.accepted = bool(handle.accepted)
        self._result: Any = None if self.accepted else rejected
        self._done = threading.Event()
        if self.accepted:
            handle.get_result_async().add_done_callback(self._finished)
        else:
            self._done.set()

    def _finished(self, future: Any) -> None:
        try:
            answer = future.result()
            self._result = self._convert(answer.status, answer.result)
        except Exception as e:  # the transport closed under the goal
            self._result = ("error", str(e))
        self._done.set()

    def result(self) -> Any:
        if not self._done.is_set():
            return None
        if isinstance(self._result, tuple) and len(self._result) == 2 and self._result[0] == "error":
            raise BackendError(f"the action's result was lost: {self._result[1]}")
        return self._result

    def cancel(self) -> None:
        if self.accepted and not self._done.is_set():
            self._handle.cancel_goal_async()


class _ActionClient(ActionClient[Any, Any, Any]):
    def __init__(
        self,
        transport: Ros2Transport,
        action: Any,
        name: str,
        make: Callable[[Any, Any], Any],
        feedback: Callable[[Any], Any] | None,
        result: Callable[[int, Any], Any],
    ) -> None:
        action_module = extras.require("rclpy.action", NEEDS_ROS2, "ros2")
        self._action, self._name, self._make, self._feedback, self._convert = action, name, make, feedback, result
        self._client = action_module.ActionClient(transport._node, action, name)
        self._rejected = result(0, action.Result())._replace(status="rejected")

    def ready(self) -> bool:
        return bool(self._client.server_is_ready())

    def send(
        self,
        goal: Any,
        feedback: Callable[[Any], None] | None,
        timeout: float,
        pause: Callable[[], object] | None = None,
    ) -> GoalHandle[Any]:
        message = self._make(self._action, goal)
        on_feedback = None
        if feedback is not None and self._feedback is not None:
            convert = self._feedback

            def on_feedback(msg: Any) -> None:
                feedback(convert(msg))

        future = self._client.send_goal_async(message, feedback_callback=on_feedback)
        answered = threading.Event()
        future.add_done_callback(lambda _: answered.set())
        deadline = time.monotonic() + timeout
        try:
            while not answered.is_set() and time.monotonic() < deadline:
                if pause is None:
                    answered.wait(max(0.0, deadline - time.monotonic()))
                else:
                    pause()
        except BaseException:
            future.cancel()
            raise
        if not answered.is_set():
            future.cancel()
            raise BackendError(
                f"the action server {self._name} did not answer a goal within {timeout:g} s; check its controller"
            )
        return _GoalHandle(future.result(), self._convert, self._rejected)

    def close(self) -> None:
        with contextlib.suppress(Exception):  # the node is going down anyway
            self._client.destroy()


def open_transport(node_name: str, timeout: float) -> Ros2Transport:
    """A new ROS 2 node for ``node_name`` (``timeout`` is unused: ROS 2 has no master to wait for)."""
    return Ros2Transport(node_name)
