"""Kinematics as ROS services, as the original project offered them: ``robokin ros kinematics --ros1|--ros2``.

Two services of the original ``robot_kinematics/Transform`` type (``float64[] input`` ->
``float64[] output``), answered by robokin's solvers:

- ``/kinematics/inverse_transformation``: ``input`` is ``(x, y, z, pitch)`` in metres and radians
  (pitch +pi/2 = tool pointing down), optionally followed by one value per joint to stay near;
  ``output`` is the joint values of the allowed solution nearest those (default: the ``home`` pose);
- ``/kinematics/forward_transformation``: ``input`` is one value per joint (radians); ``output`` is
  the tool's ``(x, y, z, pitch)``.

A request that cannot be answered (a target out of reach, every solution outside the joint
limits, the wrong number of values, a value that is not finite) fails on the client's side with a
``rospy.ServiceException`` whose message ends in one sentence saying why (in ASCII: rospy's client
shows the message as ``b'...'``, escaping anything else).

ROS 1: no package ships ``robot_kinematics``, so the service class is built at run time from its fields
with ``genmsg`` and ``genpy`` (as :mod:`robokin.backends.ros.open_manipulator` builds ROBOTIS's); the MD5 sum
follows from the fields, so the original project's clients call these services unchanged.

ROS 2: the ``robot_kinematics/srv/Transform`` package that ``robokin ros build-interfaces`` builds
(:mod:`robokin.servers.ros2_interfaces`). A ROS 2 service has no way to fail, so a request that
cannot be answered gets an empty ``output``, and the same one sentence is logged as an error on
the node's logger, which ROS 2 publishes on ``/rosout`` (and prints on stderr).
"""

from __future__ import annotations

import functools
import math
import threading
from collections.abc import Callable, Sequence
from typing import Any

from robokin import extras
from robokin.errors import InputError, RobokinError
from robokin.model import Robot
from robokin.servers.serving import serve_until_stopped, until_signal

#: the original project's package and service type
PACKAGE = "robot_kinematics"
SERVICE_TYPE = f"{PACKAGE}/Transform"
#: its ROS 2 name
SERVICE_TYPE_ROS2 = f"{PACKAGE}/srv/Transform"
#: ``robot_kinematics/srv/Transform.srv``: request, ``---``, response
TRANSFORM_REQUEST = "float64[] input\n"
TRANSFORM_RESPONSE = "float64[] output\n"

#: the original project's service names
INVERSE_SERVICE = "/kinematics/inverse_transformation"
FORWARD_SERVICE = "/kinematics/forward_transformation"
#: the node's name (made unique per process)
NODE_NAME = "robokin_kinematics"
#: seconds to wait for the master
DEFAULT_TIMEOUT = 5.0

_TARGET = ("x", "y", "z", "pitch")


@functools.cache
def transform_service() -> Any:
    """The ``robot_kinematics/Transform`` service class for ``rospy`` (built once).

    It has what ``rospy.Service`` and ``rospy.ServiceProxy`` need: ``_type``, ``_md5sum``,
    ``_request_class`` and ``_response_class``.
    """
    genmsg = extras.require("genmsg", "the kinematics services", "ros1")
    extras.require("genmsg.gentools", "the kinematics services", "ros1")
    extras.require("genmsg.msg_loader", "the kinematics services", "ros1")
    generate_dynamic = extras.require("genpy.dynamic", "the kinematics services", "ros1").generate_dynamic
    context = genmsg.msg_loader.MsgContext.create_default()
    spec = genmsg.msg_loader.load_srv_from_string(
        context, TRANSFORM_REQUEST + "---\n" + TRANSFORM_RESPONSE, SERVICE_TYPE
    )
    md5 = genmsg.gentools.compute_md5(context, spec)
    request_type, response_type = SERVICE_TYPE + "Request", SERVICE_TYPE + "Response"
    request = generate_dynamic(request_type, TRANSFORM_REQUEST)[request_type]
    response = generate_dynamic(response_type, TRANSFORM_RESPONSE)[response_type]
    return type(
        "Transform",
        (),
        {"_type": SERVICE_TYPE, "_md5sum": md5, "_request_class": request, "_response_class": response},
    )


# ---------------------------------------------------------------------- the answers (no ROS)
def _finite(values: Sequence[float], names: Sequence[str], what: str) -> list[float]:
    out = [float(v) for v in values]
    for i, v in enumerate(out):
        if not math.isfinite(v):
            raise InputError(f"the {what}'s input value {i + 1} ({names[i]}) must be a finite number, got {v}")
    return out


def inverse(robot: Robot, values: Sequence[float]) -> list[float]:
    """The inverse transformation: ``(x, y, z, pitch[, near...])`` -> the joint values.

    Raises
    ------
    InputError
        For the wrong number of values or one that is not finite.
    UnreachableError, JointLimitError
        When no allowed solution reaches the target (the message says why, in one sentence).
    """
    n = robot.dof
    if len(values) not in (4, 4 + n):
        raise InputError(
            f"the inverse transformation takes 4 input values (x, y, z in metres, pitch in radians), "
            f"or {4 + n} with the {n} joint values to stay near, got {len(values)}"
        )
    v = _finite(values, (*_TARGET, *(f"near {j}" for j in robot.joint_names)), "inverse transformation")
    near = v[4:] or None
    q = robot.ik(v[:3], v[3], near=near).require()
    return [float(x) for x in q]


def forward(robot: Robot, values: Sequence[float]) -> list[float]:
    """The forward transformation: one value per joint -> ``(x, y, z, pitch)``.

    Raises
    ------
    InputError
        For the wrong number of values or one that is not finite.
    """
    n = robot.dof
    if len(values) != n:
        raise InputError(
            f"the forward transformation takes {n} input values (the joints {', '.join(robot.joint_names)} "
            f"in radians), got {len(values)}"
        )
    q = _finite(values, robot.joint_names, "forward transformation")
    p = robot.fk(q)[:3, 3]
    return [float(p[0]), float(p[1]), float(p[2]), float(robot.pitch(q))]


# ---------------------------------------------------------------------- the node
def _said(e: RobokinError) -> str:
    """The error's one sentence, in ASCII (rospy's client shows the message as ``b'...'``, escaping
    anything else: degrees are said in letters); ROS 2's log says the same."""
    return str(e).replace("\u00b0", " deg")


class KinematicsServer:
    """The two services of one robot on a ROS node of this process (``version`` 1 or 2). Use
    :meth:`start` and :meth:`close`."""

    def __init__(
        self,
        robot: Robot,
        *,
        version: int = 1,
        inverse_service: str = INVERSE_SERVICE,
        forward_service: str = FORWARD_SERVICE,
        timeout: float = DEFAULT_TIMEOUT,
    ) -> None:
        if version not in (1, 2):
            raise InputError(f"the kinematics services are offered on ROS 1 or ROS 2, not ROS {version!r}")
        robot.require_planar()  # position + pitch needs the closed form: say so before ROS starts
        self.robot = robot
        self.version = version
        self.inverse_service = inverse_service
        self.forward_service = forward_service
        self.timeout = timeout
        self._transport: Any = None
        self._servers: list[Any] = []

    def start(self) -> None:
        """Start the node (ROS 1: checking the master first) and offer both services."""
        if self.version == 2:
            self._start_ros2()
            return
        from robokin.backends.ros.rospy_io import open_transport

        self._transport = open_transport(NODE_NAME, self.timeout)
        try:
            rospy = extras.require("rospy", "the kinematics services", "ros1")
            cls = transform_service()
            for name, solve in ((self.inverse_service, inverse), (self.forward_service, forward)):
                self._servers.append(rospy.Service(name, cls, self._handler(rospy, cls, solve)))
        except BaseException:
            self.close()
            raise

    def _handler(
        self, rospy: Any, cls: Any, solve: Callable[[Robot, Sequence[float]], list[float]]
    ) -> Callable[[Any], Any]:
        robot = self.robot

        def answer(req: Any) -> Any:
            try:
                output = solve(robot, req.input)
            except RobokinError as e:
                raise rospy.ServiceException(_said(e)) from None
            return cls._response_class(output=output)

        return answer

    def _start_ros2(self) -> None:
        from robokin.servers.rclpy_node import RclpyNode, interfaces

        what = "the kinematics services on ROS 2"
        Transform = interfaces("robot_kinematics.srv", what).Transform
        node = RclpyNode(NODE_NAME, what=what)
        self._transport = node
        try:
            for name, solve in ((self.inverse_service, inverse), (self.forward_service, forward)):
                self._servers.append(
                    node.node.create_service(Transform, name, self._ros2_handler(node.node.get_logger(), name, solve))
                )
        except BaseException:
            self.close()
            raise

    def _ros2_handler(
        self, logger: Any, name: str, solve: Callable[[Robot, Sequence[float]], list[float]]
    ) -> Callable[[Any, Any], Any]:
        robot = self.robot

        def answer(request: Any, response: Any) -> Any:
            try:
                response.output = solve(robot, request.input)
            except RobokinError as e:
                logger.error(f"{name}: {_said(e)}")
                response.output = []
            return response

        return answer

    def close(self) -> None:
        """Stop offering the services (idempotent)."""
        servers, self._servers = self._servers, []
        for server in servers:
            if self.version == 1:
                server.shutdown()
            else:
                self._transport.node.destroy_service(server)
        if self._transport is not None:
            self._transport.close()
            self._transport = None

    def describe(self) -> str:
        """One line saying what is offered where."""
        return (
            f"serving {self.robot.name}'s kinematics on ROS {self.version} "
            f"({SERVICE_TYPE if self.version == 1 else SERVICE_TYPE_ROS2}): "
            f"{self.inverse_service} (x y z pitch [near...] -> joints), "
            f"{self.forward_service} (joints -> x y z pitch)"
        )


def serve_kinematics(
    robot: Robot,
    *,
    stop: threading.Event | None = None,
    ready: Callable[[KinematicsServer], None] | None = None,
    **options: Any,
) -> None:
    """Offer ``robot``'s kinematics services on ROS (1 unless ``version=2``) until ``stop`` is set.

    Parameters
    ----------
    robot : Robot
        An arm with a closed-form position + pitch IK (yaw + three parallel pitch joints).
    stop : threading.Event, optional
        Set it to end serving (default: serve until the process ends).
    ready : callable, optional
        Called with the :class:`KinematicsServer` once both services are offered.
    **options
        ``version``, ``inverse_service``, ``forward_service``, ``timeout``, as :class:`KinematicsServer`
        takes them.
    """
    serve_until_stopped(KinematicsServer(robot, **options), stop, ready)


def serve_kinematics_until_signal(robot: Robot, **options: Any) -> int:
    """Serve ``robot``'s kinematics on ROS (``options``' ``version``, default 1) until SIGINT (Ctrl-C)
    or SIGTERM; print one line saying what is offered once it is ready. Returns 0 (the exit code) when stopped.

    ``options`` are :func:`serve_kinematics`'s. Call it from the main thread (it sets signal
    handlers for its duration). Raises :class:`~robokin.errors.RobokinError` when serving cannot start.
    """
    return until_signal(lambda stop, ready: serve_kinematics(robot, stop=stop, ready=ready, **options))
