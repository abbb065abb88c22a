"""The ROS 2 transport, on ``rclpy`` (imported here only, when a transport opens).

Each transport has its own rclpy context, node and executor thread, so a process may open and
close as many as it likes. ``ROS_AUTOMATIC_DISCOVERY_RANGE`` is set to ``LOCALHOST`` unless it
is set already, so that discovery stays on this computer; Fast DDS may still open sockets on
every interface, so where nothing may leave loopback run inside a network namespace that has
loopback alone (``unshare -n``, then ``ip link set lo up``), as robokin's tests do.

Discovery: a new participant finds one that is already running mostly when that one next announces
itself (measured on Fast DDS 3.2 with ``LOCALHOST``: the newcomer's own first announcements rarely
bring an answer, and sending more of them does not help), and Fast DDS announces every 3 s by
default, so finding the served simulator took 0.3 to 3.2 s (median 1.7 s). Unless Fast DDS is
configured already (``FASTDDS_DEFAULT_PROFILES_FILE``, ``FASTRTPS_DEFAULT_PROFILES_FILE``, a
``DEFAULT_FASTDDS_PROFILES.xml`` in the working directory, or another middleware in
``RMW_IMPLEMENTATION``), robokin's participants announce every :data:`ANNOUNCE_PERIOD` s instead,
through a default profile written to ``$XDG_CACHE_HOME/robokin/fastdds-discovery.xml`` (median 0.5
s, at most 1.5 s in the same measurement). The period matters on the side that is running first
(the served simulator, a server): a real arm's own ROS 2 stack keeps its own period.

The ``control_msgs`` actions (``FollowJointTrajectory``, ``GripperCommand``) come from the
package that ``robokin ros build-interfaces`` builds into the venv (no wheel ships it); it is
imported when an action client is first made, and its absence is one sentence saying to build it.
"""

from __future__ import annotations

import contextlib
import itertools
import os
import re
import tempfile
import threading
import time
from collections.abc import Callable
from pathlib import Path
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

#: seconds between the discovery announcements of robokin's participants (Fast DDS: 3 s by default)
ANNOUNCE_PERIOD = 0.5
#: the environment variables and files by which Fast DDS is configured already
FASTDDS_PROFILE_VARIABLES = ("FASTDDS_DEFAULT_PROFILES_FILE", "FASTRTPS_DEFAULT_PROFILES_FILE")
FASTDDS_PROFILE_FILES = ("DEFAULT_FASTDDS_PROFILES.xml", "DEFAULT_FASTRTPS_PROFILES.xml")
#: the middlewares that are Fast DDS (an unset RMW_IMPLEMENTATION is Fast DDS too)
FASTDDS_RMWS = ("", "rmw_fastrtps_cpp", "rmw_fastrtps_dynamic_cpp")

_PROFILE = """<?xml version="1.0" encoding="UTF-8" ?>
<!-- written by robokin: its ROS 2 participants announce themselves every {period:g} s (see
     robokin.backends.ros.rclpy_io); set FASTDDS_DEFAULT_PROFILES_FILE to use a profile of your own -->
<dds xmlns="http://www.eprosima.com">
  <profiles>
    <participant profile_name="robokin_discovery" is_default_profile="true">
      <rtps>
        <builtin>
          <discovery_config>
            <leaseAnnouncement><sec>{sec}</sec><nanosec>{nanosec}</nanosec></leaseAnnouncement>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>
"""


def _profile_path() -> Path:
    cache = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(cache) / "robokin" / "fastdds-discovery.xml"


def discovery_settings() -> None:
    """Set this process's ROS 2 discovery configuration where none is given (before its first
    participant): ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``, and for Fast DDS a default profile
    announcing every :data:`ANNOUNCE_PERIOD` s (see the module's notes). Nothing is changed where
    the user configured it; where the profile cannot be written, Fast DDS keeps its defaults."""
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    if os.environ.get("RMW_IMPLEMENTATION", "") not in FASTDDS_RMWS:
        return
    configured = any(os.environ.get(v) for v in FASTDDS_PROFILE_VARIABLES)
    if configured or any(Path(f).exists() for f in FASTDDS_PROFILE_FILES):
        return
    ns = round(ANNOUNCE_PERIOD * 1e9)
    text = _PROFILE.format(period=ANNOUNCE_PERIOD, sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)
    path = _profile_path()
    try:
        if not path.exists() or path.read_text() != text:
            path.parent.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".fastdds-", suffix=".xml")
            with os.fdopen(fd, "w") as f:
                f.write(text)
            os.replace(tmp, path)
    except OSError:
        return
    os.environ["FASTDDS_DEFAULT_PROFILES_FILE"] = str(path)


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
        discovery_settings()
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
