"""The ROS 1 transport, on ``rospy`` (imported here only, when a transport opens).

``rospy`` allows one node per process, attached to one master for the life of the process: the
first transport starts it, later ones share it, and closing a transport drops only its own
topics and services. Before the node starts, the master is asked for its PID with a short
timeout, because ``rospy.init_node`` waits for a missing master forever.

Unless ``ROS_HOSTNAME`` or ``ROS_IP`` is set, it is set to ``127.0.0.1`` first, so that the
node listens on loopback only.

Topics are shared by the transports of a process and kept for its life: rospy loses a
connection when a node stops advertising a topic and advertises it again soon after (the
subscriber may never connect again), so one ``rospy.Publisher`` and one ``rospy.Subscriber`` per
topic serve every transport, and closing a transport only detaches its callbacks. For the same
reason one ``actionlib.ActionClient`` per action serves every transport of the process.

The ``control_msgs`` actions (``FollowJointTrajectory``, ``GripperCommand``) are clients of Debian's
``actionlib`` (``python3-actionlib``) with the message classes of
:mod:`robokin.backends.ros.control_msgs1` (built at run time: no Debian package ships control_msgs).
:meth:`Ros1Transport.offered` asks the master what the graph offers (published and subscribed
topics, services), which the backend's ``command="auto"`` decides by.
"""

from __future__ import annotations

import contextlib
import os
import threading
import time
import xmlrpc.client
from collections.abc import Callable
from http.client import HTTPConnection
from typing import Any

from robokin import extras
from robokin.backends.ros.messages import (
    ActionResult,
    GripperGoal,
    GripperResult,
    JointPathRequest,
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
    JointPathHandler,
    Offered,
    Publisher,
    TrajectoryActionClient,
    Transport,
)
from robokin.errors import BackendError

#: where rospy looks for the master when ROS_MASTER_URI is not set
DEFAULT_MASTER_URI = "http://localhost:11311"
#: the address robokin's node listens on unless ROS_HOSTNAME or ROS_IP says otherwise
LOOPBACK = "127.0.0.1"

_node_lock = threading.Lock()
_node_master: str | None = None
_topics_lock = threading.Lock()
#: (topic, message type) -> the process's rospy.Publisher
_publishers: dict[tuple[str, str], Any] = {}
#: (topic, message type) -> the callbacks of the process's one rospy.Subscriber
_fanouts: dict[tuple[str, str], _Fanout] = {}
#: (action, action type) -> the process's actionlib.ActionClient
_action_clients: dict[tuple[str, str], Any] = {}


class _Fanout:
    """The callback of one rospy.Subscriber, handing each message to every attached callback."""

    def __init__(self) -> None:
        self._callbacks: list[Callable[[Any], None]] = []
        self._lock = threading.Lock()

    def attach(self, callback: Callable[[Any], None]) -> Callable[[], None]:
        with self._lock:
            self._callbacks.append(callback)

        def detach() -> None:
            with self._lock:
                if callback in self._callbacks:
                    self._callbacks.remove(callback)

        return detach

    def __call__(self, msg: Any) -> None:
        with self._lock:
            callbacks = list(self._callbacks)
        for callback in callbacks:
            callback(msg)


def _subscribe(rospy: Any, topic: str, cls: Any, callback: Callable[[Any], None]) -> Callable[[], None]:
    """Attach ``callback`` to the process's subscriber of ``topic``; returns how to detach it."""
    key = (topic, cls._type)
    with _topics_lock:
        fanout = _fanouts.get(key)
        if fanout is None:
            fanout = _fanouts[key] = _Fanout()
            rospy.Subscriber(topic, cls, fanout, queue_size=10, tcp_nodelay=True)
    return fanout.attach(callback)


def _advertise(rospy: Any, topic: str, cls: Any) -> Any:
    """The process's publisher of ``topic``."""
    key = (topic, cls._type)
    with _topics_lock:
        if key not in _publishers:
            _publishers[key] = rospy.Publisher(topic, cls, queue_size=10)
        return _publishers[key]


#: what needs rospy and ROS 1's messages, as the error says (Debian's packages, not pip:
#: :data:`robokin.extras.ROS1_HINT`)
NEEDS_ROS1 = "ROS 1"
#: what needs actionlib, as the error says, and how to install it
NEEDS_ACTIONS = "ROS 1's trajectory and gripper actions"
ACTIONLIB_HINT = (
    "apt-get install python3-actionlib python3-actionlib-msgs, then run robokin in a venv made with "
    "/usr/bin/python3 -m venv --system-site-packages"
)


def _rospy() -> Any:
    return extras.require("rospy", NEEDS_ROS1, "ros1")


def _messages() -> tuple[Any, Any, Any]:
    """(JointState, JointTrajectory, JointTrajectoryPoint)."""
    JointState = extras.require("sensor_msgs.msg", NEEDS_ROS1, "ros1").JointState
    trajectory_msgs = extras.require("trajectory_msgs.msg", NEEDS_ROS1, "ros1")
    JointTrajectory, JointTrajectoryPoint = trajectory_msgs.JointTrajectory, trajectory_msgs.JointTrajectoryPoint
    if not hasattr(JointState, "_md5sum"):
        raise BackendError(
            "the sensor_msgs found are not ROS 1's (ROS 2's wheels shadow them); use separate venvs for ROS 1 and 2"
        )
    return JointState, JointTrajectory, JointTrajectoryPoint


def master_uri() -> str:
    """The master this process's node uses: ``ROS_MASTER_URI``, else rospy's default."""
    return os.environ.get("ROS_MASTER_URI", DEFAULT_MASTER_URI)


class _TimeoutTransport(xmlrpc.client.Transport):
    def __init__(self, timeout: float) -> None:
        super().__init__()
        self.timeout = timeout

    def make_connection(self, host: Any) -> HTTPConnection:
        connection = super().make_connection(host)
        connection.timeout = self.timeout
        return connection


def check_master(uri: str, timeout: float) -> None:
    """Raise BackendError unless a ROS master answers at ``uri`` within ``timeout`` s."""
    if not uri.startswith("http://"):
        raise BackendError(f"ROS_MASTER_URI must be an http:// address such as http://127.0.0.1:11311, got {uri!r}")
    proxy = xmlrpc.client.ServerProxy(uri, transport=_TimeoutTransport(timeout))
    try:
        answer: Any = proxy.getPid("/robokin")
        code = answer[0]
    except (OSError, xmlrpc.client.Error, ValueError, TypeError, IndexError):
        code = None
    if code != 1:
        raise BackendError(
            f"no ROS master answers at {uri} within {timeout:g} s; start one (roscore) or set ROS_MASTER_URI"
        )


def _start_node(node_name: str, timeout: float) -> Any:
    """Start this process's node (once), after checking its master."""
    global _node_master
    rospy = _rospy()
    uri = master_uri()
    with _node_lock:
        if _node_master is not None:
            if rospy.is_shutdown():
                raise BackendError("this process's ROS 1 node has shut down; start a new process")
            if uri != _node_master:
                raise BackendError(
                    f"this process's ROS 1 node is attached to the master at {_node_master}, not {uri}; "
                    "rospy allows one master per process"
                )
            check_master(uri, timeout)
            return rospy
        if "ROS_HOSTNAME" not in os.environ and "ROS_IP" not in os.environ:
            os.environ["ROS_HOSTNAME"] = LOOPBACK
        check_master(uri, timeout)
        rospy.init_node(node_name, argv=[node_name], anonymous=True, disable_signals=True)
        _node_master = uri
    return rospy


def _point(rospy: Any, point: Any) -> TrajectoryPoint:
    return TrajectoryPoint(tuple(point.positions), tuple(point.velocities), point.time_from_start.to_sec())


class _Publisher(Publisher[Any]):
    def __init__(self, publisher: Any, convert: Callable[[Any], Any]) -> None:
        self._publisher = publisher
        self._convert = convert

    def publish(self, message: Any) -> None:
        self._publisher.publish(self._convert(message))

    def subscribers(self) -> int:
        return int(self._publisher.get_num_connections())

    def close(self) -> None:
        """Nothing to do: the process keeps its publishers (see the module's notes)."""


class Ros1Transport(Transport):
    """Topics and services of this process's ROS 1 node (see the module's notes)."""

    version = 1

    def __init__(self, node_name: str, timeout: float) -> None:
        self._rospy = _start_node(node_name, timeout)
        self._JointState, self._JointTrajectory, self._JointTrajectoryPoint = _messages()
        self._handles: list[Callable[[], None]] = []
        self._lock = threading.Lock()

    def _keep(self, close: Callable[[], None]) -> None:
        with self._lock:
            self._handles.append(close)

    # ------------------------------------------------------------------ conversions
    def _joint_state(self, m: JointStateMsg) -> Any:
        msg = self._JointState()
        msg.header.stamp = self._rospy.Time.from_sec(m.stamp or time.time())
        msg.name, msg.position, msg.velocity = list(m.names), list(m.position), list(m.velocity)
        return msg

    def _trajectory(self, m: TrajectoryMsg) -> Any:
        rospy = self._rospy
        msg = self._JointTrajectory()
        msg.header.stamp = rospy.Time(0)
        msg.joint_names = list(m.joint_names)
        msg.points = [
            self._JointTrajectoryPoint(
                positions=list(p.positions),
                velocities=list(p.velocities),
                time_from_start=rospy.Duration.from_sec(p.time_from_start),
            )
            for p in m.points
        ]
        return msg

    # ------------------------------------------------------------------ topics
    def subscribe_joint_states(self, topic: str, callback: Callable[[JointStateMsg], None]) -> None:
        def receive(msg: Any) -> None:
            callback(
                JointStateMsg(tuple(msg.name), tuple(msg.position), tuple(msg.velocity), msg.header.stamp.to_sec())
            )

        self._keep(_subscribe(self._rospy, topic, self._JointState, receive))

    def subscribe_trajectory(self, topic: str, callback: Callable[[TrajectoryMsg], None]) -> None:
        rospy = self._rospy

        def receive(msg: Any) -> None:
            callback(TrajectoryMsg(tuple(msg.joint_names), tuple(_point(rospy, p) for p in msg.points)))

        self._keep(_subscribe(rospy, topic, self._JointTrajectory, receive))

    def joint_state_publisher(self, topic: str) -> Publisher[JointStateMsg]:
        return _Publisher(_advertise(self._rospy, topic, self._JointState), self._joint_state)

    def trajectory_publisher(self, topic: str) -> Publisher[TrajectoryMsg]:
        return _Publisher(_advertise(self._rospy, topic, self._JointTrajectory), self._trajectory)

    # ------------------------------------------------------------------ ROBOTIS's services
    def serve_joint_path(self, service: str, handler: JointPathHandler) -> None:
        from robokin.backends.ros.open_manipulator import set_joint_position

        cls = set_joint_position()

        def answer(req: Any) -> Any:
            jp = req.joint_position
            request = JointPathRequest(
                req.planning_group,
                tuple(jp.joint_name),
                tuple(jp.position),
                req.path_time,
                jp.max_accelerations_scaling_factor,
                jp.max_velocity_scaling_factor,
            )
            return cls._response_class(is_planned=bool(handler(request)))

        server = self._rospy.Service(service, cls, answer)
        self._keep(server.shutdown)

    def joint_path_client(self, service: str, timeout: float) -> JointPathHandler:
        from robokin.backends.ros.open_manipulator import set_joint_position

        rospy = self._rospy
        cls = set_joint_position()
        try:
            rospy.wait_for_service(service, timeout=timeout)
        except rospy.ROSException:
            raise BackendError(
                f"no {service} service within {timeout:g} s; check that the arm's controller "
                "(ROBOTIS's open_manipulator_controller, or robokin sim serve --ros1) is running"
            ) from None
        proxy = rospy.ServiceProxy(service, cls)

        def call(request: JointPathRequest) -> bool:
            req = cls._request_class()
            req.planning_group = request.planning_group
            req.joint_position.joint_name = list(request.joint_names)
            req.joint_position.position = list(request.positions)
            req.joint_position.max_accelerations_scaling_factor = request.max_accelerations_scaling_factor
            req.joint_position.max_velocity_scaling_factor = request.max_velocity_scaling_factor
            req.path_time = request.path_time
            answer: list[Any] = []
            failure: list[str] = []

            def run() -> None:
                try:
                    answer.append(proxy.call(req))
                except (rospy.ServiceException, rospy.ROSException, OSError) as e:
                    failure.append(str(e) or type(e).__name__)

            worker = threading.Thread(target=run, name=f"robokin call {service}", daemon=True)
            worker.start()
            worker.join(timeout)
            if worker.is_alive():
                raise BackendError(f"{service} did not answer within {timeout:g} s; check the arm's controller")
            if failure:
                raise BackendError(f"calling {service} failed ({failure[0]}); check the arm's controller")
            return bool(answer[0].is_planned)

        self._keep(proxy.close)
        return call

    # ------------------------------------------------------------------ the graph
    def offered(self, timeout: float) -> Offered:
        """The master's ``getSystemState``: who publishes and subscribes what, and the services."""
        uri = master_uri()
        proxy = xmlrpc.client.ServerProxy(uri, transport=_TimeoutTransport(timeout))
        try:
            answer: Any = proxy.getSystemState(self._rospy.get_name())
            code, _, (published, subscribed, services) = answer
        except (OSError, xmlrpc.client.Error, ValueError, TypeError) as e:
            raise BackendError(
                f"the ROS master at {uri} did not say what it offers ({e or type(e).__name__}); check it"
            ) from None
        if code != 1:
            raise BackendError(f"the ROS master at {uri} did not say what it offers; check it")

        def names(entries: Any) -> frozenset[str]:
            return frozenset(str(name) for name, nodes in entries if nodes)

        return Offered(names(published), names(subscribed), names(services))

    # ------------------------------------------------------------------ actions (actionlib)
    def trajectory_action_client(self, action: str) -> TrajectoryActionClient:
        from robokin.backends.ros import control_msgs1

        fjt = control_msgs1.follow_joint_trajectory()
        return _ActionClient(self._rospy, action, fjt.action, self._trajectory_goal, self._feedback, _fjt)

    def gripper_action_client(self, action: str) -> GripperActionClient:
        from robokin.backends.ros import control_msgs1

        gripper = control_msgs1.gripper_command()
        return _ActionClient(self._rospy, action, gripper.action, self._gripper_goal, None, _gripper)

    def _trajectory_goal(self, g: TrajectoryGoal) -> Any:
        from robokin.backends.ros import control_msgs1

        fjt = control_msgs1.follow_joint_trajectory()
        rospy = self._rospy
        goal = fjt.goal()
        traj = goal.trajectory
        traj.header.stamp = rospy.Time.from_sec(g.start) if g.start else rospy.Time(0)
        traj.joint_names = list(g.trajectory.joint_names)
        traj.points = [
            fjt.point(
                positions=list(p.positions),
                velocities=list(p.velocities),
                time_from_start=rospy.Duration.from_sec(p.time_from_start),
            )
            for p in g.trajectory.points
        ]
        for name, entries in (("path_tolerance", g.path_tolerance), ("goal_tolerance", g.goal_tolerance)):
            values = [
                fjt.tolerance(name=t.name, position=t.position, velocity=t.velocity, acceleration=t.acceleration)
                for t in entries
            ]
            setattr(goal, name, values)
        goal.goal_time_tolerance = rospy.Duration.from_sec(g.goal_time_tolerance)
        return goal

    @staticmethod
    def _gripper_goal(g: GripperGoal) -> Any:
        from robokin.backends.ros import control_msgs1

        goal = control_msgs1.gripper_command().goal()
        goal.command.position, goal.command.max_effort = float(g.position), float(g.max_effort)
        return goal

    def _feedback(self, fb: Any) -> TrajectoryFeedback:
        rospy = self._rospy
        return TrajectoryFeedback(
            tuple(fb.joint_names), _point(rospy, fb.desired), _point(rospy, fb.actual), _point(rospy, fb.error)
        )

    def close(self) -> None:
        with self._lock:
            handles, self._handles = self._handles, []
        for close in reversed(handles):
            with contextlib.suppress(Exception):  # dropping a topic of a node that is going away
                close()


#: actionlib_msgs/GoalStatus's final states, by robokin's names (PREEMPTED and RECALLED: canceled)
_STATUS = {2: "canceled", 3: "succeeded", 4: "aborted", 5: "rejected", 8: "canceled"}


def _status(code: int) -> str:
    return _STATUS.get(int(code), "aborted")


def _fjt(status: int, result: Any) -> ActionResult:
    if result is None:
        return ActionResult(_status(status))
    return ActionResult(_status(status), int(result.error_code), str(result.error_string))


def _gripper(status: int, result: Any) -> GripperResult:
    if result is None:
        return GripperResult(_status(status))
    return GripperResult(
        _status(status), float(result.position), float(result.effort), bool(result.stalled), bool(result.reached_goal)
    )


def _shared_action_client(action: str, spec: Any) -> Any:
    """The process's actionlib.ActionClient of ``action`` (see the module's notes)."""
    key = (action, spec._type)
    with _topics_lock:
        if key not in _action_clients:
            actionlib = extras.require("actionlib", NEEDS_ACTIONS, "ros1", hint=ACTIONLIB_HINT)
            _action_clients[key] = actionlib.ActionClient(action, spec)
        return _action_clients[key]


class _GoalHandle(GoalHandle[Any]):
    """One goal of an actionlib client (its ClientGoalHandle, kept: actionlib forgets a goal
    whose handles are gone)."""

    def __init__(self, handle: Any, convert: Callable[[int, Any], Any]) -> None:
        self._handle, self._convert = handle, convert
        self._states = extras.require("actionlib", NEEDS_ACTIONS, "ros1", hint=ACTIONLIB_HINT).CommState
        self.accepted = True

    def done(self) -> bool:
        return bool(self._handle.get_comm_state() == self._states.DONE)

    def answered(self) -> bool:
        """The server has accepted the goal (or ended it) by now."""
        states = self._states
        return bool(self._handle.get_comm_state() not in (states.WAITING_FOR_GOAL_ACK, states.PENDING))

    def result(self) -> Any:
        if not self.done():
            return None
        return self._convert(self._handle.get_terminal_state(), self._handle.get_result())

    def cancel(self) -> None:
        if not self.done():
            self._handle.cancel()


class _ActionClient(ActionClient[Any, Any, Any]):
    def __init__(
        self,
        rospy: Any,
        name: str,
        spec: Any,
        make: Callable[[Any], Any],
        feedback: Callable[[Any], Any] | None,
        result: Callable[[int, Any], Any],
    ) -> None:
        self._rospy, self._name = rospy, name
        self._make, self._feedback, self._convert = make, feedback, result
        self._client = _shared_action_client(name, spec)

    def ready(self) -> bool:
        return bool(self._client.wait_for_server(self._rospy.Duration.from_sec(0.001)))

    def send(
        self,
        goal: Any,
        feedback: Callable[[Any], None] | None,
        timeout: float,
        pause: Callable[[], object] | None = None,
    ) -> GoalHandle[Any]:
        message = self._make(goal)
        on_feedback = None
        if feedback is not None and self._feedback is not None:
            convert = self._feedback

            def on_feedback(_: Any, msg: Any) -> None:
                feedback(convert(msg))

        handle = _GoalHandle(self._client.send_goal(message, feedback_cb=on_feedback), self._convert)
        deadline = time.monotonic() + timeout
        try:
            while not handle.answered() and time.monotonic() < deadline:
                if pause is None:
                    time.sleep(0.005)  # actionlib has no event to wait on: poll its state machine
                else:
                    pause()
        except BaseException:
            handle.cancel()
            raise
        if not handle.answered():
            handle.cancel()
            raise BackendError(
                f"the action server {self._name} did not answer a goal within {timeout:g} s; check its controller"
            )
        if handle.done() and handle.result().status == "rejected":
            handle.accepted = False
        return handle

    def close(self) -> None:
        """Nothing to do: the process keeps its action clients (see the module's notes)."""


def open_transport(node_name: str, timeout: float) -> Ros1Transport:
    """This process's ROS 1 node (started on first use), for ``node_name``."""
    return Ros1Transport(node_name, timeout)
