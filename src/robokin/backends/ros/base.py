"""What the ROS 1 and ROS 2 backends share: joint states in, trajectories (or ROBOTIS's services)
out, and every wait bounded.

The arm is read from ``sensor_msgs/JointState`` messages and commanded in one of two ways:

- ``command="topic"`` (ROS 2, and ROS 1 with a ``joint_trajectory_controller``): the whole
  validated trajectory as one ``trajectory_msgs/JointTrajectory``, every sample with its
  position and velocity; stopping sends a trajectory with no points, which such a controller
  takes as "hold where you are";
- ``command="service"`` (ROS 1, ROBOTIS's Noetic ``open_manipulator_controller``, as the original
  project did): the goal and the duration through ``/goal_joint_space_path``; the controller plans
  its own straight joint-space path, so only trajectories that are one (robokin's joint moves)
  are accepted; stopping sends the present position with a short path time.

A move has completed when, after its duration, the joints are within ``goal_tolerance`` of the
goal and still. Nothing waits forever: connecting gives up after ``timeout`` s without a master,
joint states or a controller, and every later wait after ``state_timeout`` s without joint states
or ``settle_timeout`` s of not arriving, each with a :class:`~robokin.errors.BackendError` that
says what to check.

One process at a time drives a controller: connecting takes the lock of the arm's controller on
its ROS graph (:func:`robokin.locking.ros_lock` through :meth:`RosBackend._resource_lock`; ROS 1:
the master's URI and the ``joint_path_service`` or ``trajectory_topic``, ROS 2: ``ROS_DOMAIN_ID``
and the ``trajectory_topic``), so a second robokin process on this machine gets a
:class:`~robokin.locking.LockedError` ("... is in use by PID n", exit code 6) instead of
interleaving its motion with the first one's. The lock is per command target: the service and
the topic of ROS 1 are two controllers. A ``read_only=True`` backend takes no lock, only reads
the joint states and commands nothing (for watching an arm that another process drives).
"""

from __future__ import annotations

import time
from abc import abstractmethod
from collections.abc import Callable
from typing import Any, ClassVar

import numpy as np

from robokin import validate
from robokin.backends.base import Backend, Progress
from robokin.backends.ros.config import RosConfig, ros_config
from robokin.backends.ros.messages import JointPathRequest, TrajectoryMsg, TrajectoryPoint
from robokin.backends.ros.states import JointStates, Sample
from robokin.backends.ros.transport import JointPathHandler, Publisher, Transport, open_transport
from robokin.errors import BackendError
from robokin.geometry import Array
from robokin.locking import ResourceLock, ros_lock
from robokin.model import Robot
from robokin.motion.trajectory import Trajectory

#: a finished move is within this of its goal (rad or m)
GOAL_TOLERANCE = 2e-3
#: the gripper is within this of its goal (m)
GRIPPER_TOLERANCE = 5e-4
#: seconds a move may take, after its duration, to arrive and come to rest
SETTLE_TIMEOUT = 3.0
#: seconds without joint states after which the connection counts as lost (200 missed messages at
#: 100 Hz: a loaded machine can pause a process for a second; the controller holds the trajectory)
STATE_TIMEOUT = 2.0
#: the arm is still when no joint moved more than STILL_BAND (rad or m) over STILL_WINDOW s
STILL_WINDOW = 0.15
STILL_BAND = 1e-3
#: seconds ROBOTIS's controller gets to stop the arm where it is (service mode)
HOLD_TIME = 0.1
#: a trajectory is one straight joint-space segment when no sample is farther than this from it
SEGMENT_TOLERANCE = 1e-3
#: the shortest time given to a gripper command (s)
MIN_GRIPPER_TIME = 0.05


class RosBackend(Backend):
    """An arm behind ROS (see the module's notes). Subclasses set :attr:`version`.

    Parameters
    ----------
    robot : Robot
    timeout : float, optional
        Seconds to wait for the master, the joint states and the controller when connecting
        (default: the robot file's, else 5 for ROS 1 and 10 for ROS 2).
    goal_tolerance : float
        How close (rad or m) to its goal a finished move must come.
    settle_timeout : float
        Seconds a move may take after its duration to come within ``goal_tolerance`` and rest.
    state_timeout : float
        Seconds without joint states after which the connection counts as lost.
    still_band : float
        The arm is still when no joint moves more than this (rad or m) over 0.15 s.
    realtime : bool
        Accepted for the command line's ``--realtime`` and ignored: an arm behind ROS always
        moves in real time.
    read_only : bool
        Only read the joint states: take no lock (so it works while another process drives the
        arm), wait for no controller, and refuse every command (moves and the gripper) with a
        BackendError; :meth:`stop` sends nothing.
    **names
        ROS names and the command mode, as :func:`robokin.backends.ros.config.ros_config` takes them
        (``joints``, ``joint_states``, ``trajectory_topic``, ``gripper_topic``, ``command``, ...).
    """

    version: ClassVar[int] = 0
    tool_pose_source = "robokin fk of the joint states"

    def __init__(
        self,
        robot: Robot,
        *,
        timeout: float | None = None,
        goal_tolerance: float = GOAL_TOLERANCE,
        settle_timeout: float = SETTLE_TIMEOUT,
        state_timeout: float = STATE_TIMEOUT,
        still_band: float = STILL_BAND,
        realtime: bool = True,
        read_only: bool = False,
        **names: Any,
    ) -> None:
        super().__init__(robot)
        self.config: RosConfig = ros_config(robot, self.version, timeout=timeout, **names)
        self.read_only = bool(read_only)
        self.goal_tolerance = validate.positive(goal_tolerance, "goal_tolerance")
        self.settle_timeout = validate.positive(settle_timeout, "settle_timeout")
        self.still_band = validate.positive(still_band, "still_band")
        self.states = JointStates(self.config, validate.positive(state_timeout, "state_timeout"))
        self._transport: Transport | None = None
        self._arm: Publisher[TrajectoryMsg] | None = None
        self._hand: Publisher[TrajectoryMsg] | None = None
        self._joint_path: JointPathHandler | None = None
        self._tool: JointPathHandler | None = None
        #: ``time.monotonic()`` when the last command was sent (for measurements)
        self.sent_at = 0.0
        #: the lock taken when connecting (None when read-only); see the module's notes
        self.lock: ResourceLock | None = None if self.read_only else ros_lock(self.controller, graph=self.graph())

    @property
    def uses_service(self) -> bool:
        return self.config.command == "service"

    @property
    def controller(self) -> str:
        """The ROS name the arm is commanded on: the joint-path service or the trajectory topic."""
        return self.config.joint_path_service if self.uses_service else self.config.trajectory_topic

    @abstractmethod
    def graph(self) -> str:
        """The ROS graph this backend's node joins, as the lock names it (see the subclasses)."""

    def _resource_lock(self) -> ResourceLock | None:
        """One process at a time per controller and ROS graph; no lock when read-only."""
        return self.lock

    # ------------------------------------------------------------------ lifecycle
    def _connect(self) -> None:
        c = self.config
        self._transport = t = open_transport(self.version, c.node_name, c.timeout)
        try:
            t.subscribe_joint_states(c.joint_states, self.states.receive)
            if self.read_only:
                self.states.wait_first(c.timeout)
                return
            if not self.uses_service:
                self._arm = t.trajectory_publisher(c.trajectory_topic)
                if c.gripper_joint is not None:
                    self._hand = t.trajectory_publisher(c.gripper_topic)
            self.states.wait_first(c.timeout)
            if self.uses_service:
                self._joint_path = t.joint_path_client(c.joint_path_service, c.timeout)
            else:
                self._await_subscriber(self._arm, c.trajectory_topic, "arm")
        except BaseException:
            self._drop()
            raise

    def _await_subscriber(self, publisher: Publisher[TrajectoryMsg] | None, topic: str, what: str) -> None:
        """Wait (at most ``timeout`` s) until the controller listens on ``topic``."""
        assert publisher is not None
        deadline = time.monotonic() + self.config.timeout
        after: Sample | None = None
        while publisher.subscribers() == 0:
            if time.monotonic() > deadline:
                raise BackendError(
                    f"nothing subscribes to {topic} after {self.config.timeout:g} s; check that the {what}'s "
                    f"controller (or robokin sim serve --ros{self.version}) is running and listens there"
                )
            # joint states arrive at a steady rate: waiting for the next is a bounded, event-driven pause
            after = self.states.wait_next(after)

    def _drop(self) -> None:
        if self._transport is not None:
            self._transport.close()
        self._transport = self._arm = self._hand = None
        self._joint_path = self._tool = None

    def _close(self) -> None:
        self._drop()

    # ------------------------------------------------------------------ reading
    def _read_joints(self) -> Array:
        return self.states.fresh().q.copy()

    def _read_gripper(self) -> float:
        g = self.states.fresh().gripper
        if g is None:
            raise BackendError(
                f"the joint states on {self.config.joint_states} have no gripper joint {self.config.gripper_joint}; "
                "set its ROS name ([hardware.ros] gripper_joint)"
            )
        return g

    # ------------------------------------------------------------------ sending
    def _trajectory_msg(self, trajectory: Trajectory) -> TrajectoryMsg:
        points = tuple(
            TrajectoryPoint(tuple(q.tolist()), tuple(qd.tolist()), float(t))
            for t, q, qd in zip(trajectory.t, trajectory.q, trajectory.qd, strict=True)
        )
        return TrajectoryMsg(self.config.joints, points)

    def _check_segment(self, trajectory: Trajectory) -> None:
        start, goal = trajectory.start, trajectory.goal
        d = goal - start
        s = np.clip((trajectory.q - start) @ d / float(d @ d), 0.0, 1.0)
        off = float(np.max(np.abs(trajectory.q - start - s[:, None] * d)))
        if off > SEGMENT_TOLERANCE:
            raise BackendError(
                f"{self.config.joint_path_service} plans its own straight joint-space path, and this trajectory "
                f"leaves that path by {off:.4f}; send it with command='topic' to a joint trajectory controller"
            )

    def _send(self, trajectory: Trajectory) -> None:
        c = self.config
        if self.uses_service:
            assert self._joint_path is not None
            self._check_segment(trajectory)
            request = JointPathRequest(c.planning_group, c.joints, tuple(trajectory.goal.tolist()), trajectory.duration)
            self.sent_at = time.monotonic()
            if not self._joint_path(request):
                raise BackendError(
                    f"the controller refused the move ({c.joint_path_service} answered is_planned = false); "
                    "check its log"
                )
        else:
            assert self._arm is not None
            message = self._trajectory_msg(trajectory)
            self.sent_at = time.monotonic()
            self._arm.publish(message)

    def _refuse_if_read_only(self, what: str) -> None:
        if self.read_only:
            raise BackendError(
                f"this {self.name} backend is read-only (read_only=True) and sends no {what}; "
                "open one without read_only to drive the arm"
            )

    def _halt(self) -> None:
        c = self.config
        if self.read_only:
            return  # nothing of ours moves
        if self.uses_service:
            if self._joint_path is not None:
                q = self.states.fresh().q
                self._joint_path(JointPathRequest(c.planning_group, c.joints, tuple(q.tolist()), HOLD_TIME))
        elif self._arm is not None:
            self._arm.publish(TrajectoryMsg(c.joints, ()))

    # ------------------------------------------------------------------ waiting
    def _settle(self, arrived: Callable[[Sample], bool], deadline: float, failure: Callable[[Sample], str]) -> Sample:
        """Wait, one joint state at a time, until ``arrived`` and still; BackendError at ``deadline``."""
        s = self.states.fresh()
        while not (arrived(s) and self.states.still(STILL_WINDOW, self.still_band)):
            if time.monotonic() > deadline:
                raise BackendError(failure(s))
            s = self.states.wait_next(s)
        return s

    def _come_to_rest(self) -> None:
        self._settle(
            lambda s: True,
            time.monotonic() + self.settle_timeout,
            lambda s: f"the arm did not come to rest within {self.settle_timeout:g} s of being stopped",
        )

    def _far_text(self, s: Sample, goal: Array) -> str:
        gap = np.abs(s.q - goal)
        i = int(np.argmax(gap))
        return (
            f"the arm did not reach its goal within {self.settle_timeout:g} s of the move's end: "
            f"{self.robot.joint_names[i]} is {gap[i]:.4f} from it (tolerance {self.goal_tolerance:g}); "
            "check the controller and what the arm may be pushing against"
        )

    def _execute(
        self, trajectory: Trajectory, progress: Progress | None, cancelled: Callable[[], bool]
    ) -> tuple[bool, float]:
        self._refuse_if_read_only("moves")
        if len(trajectory.t) == 1:
            return True, 0.0
        T = trajectory.duration
        self._send(trajectory)
        t0 = self.sent_at
        shown = -1.0
        s: Sample | None = None
        while True:
            elapsed = time.monotonic() - t0
            if cancelled():
                self._halt()
                self._come_to_rest()
                return False, min(elapsed, T)
            if elapsed >= T:
                break
            if progress is not None and elapsed / T > shown:
                shown = elapsed / T
                progress(shown)
            s = self.states.wait_next(s)
        goal = trajectory.goal
        tol = self.goal_tolerance

        def arrived(x: Sample) -> bool:
            if cancelled():
                raise _CancelledError
            return bool(np.max(np.abs(x.q - goal)) <= tol)

        try:
            self._settle(arrived, time.monotonic() + self.settle_timeout, lambda x: self._far_text(x, goal))
        except _CancelledError:
            self._halt()
            self._come_to_rest()
            return False, T
        if progress is not None:
            progress(1.0)
        return True, T

    # ------------------------------------------------------------------ gripper
    def _gripper(self, position: float) -> float:
        self._refuse_if_read_only("gripper commands")
        c, g = self.config, self.robot.gripper
        assert g is not None and c.gripper_joint is not None
        start = self._read_gripper()
        travel = max(abs(position - start) / g.velocity, MIN_GRIPPER_TIME)
        if self.uses_service:
            if self._tool is None:
                assert self._transport is not None
                self._tool = self._transport.joint_path_client(c.tool_control_service, c.timeout)
            self.sent_at = time.monotonic()
            if not self._tool(JointPathRequest(c.planning_group, (c.gripper_joint,), (position,), travel)):
                raise BackendError(
                    f"the controller refused the gripper command ({c.tool_control_service} answered "
                    "is_planned = false); check its log"
                )
        else:
            self._await_subscriber(self._hand, c.gripper_topic, "gripper")
            assert self._hand is not None
            point = TrajectoryPoint((position,), (0.0,), travel)
            self.sent_at = time.monotonic()
            self._hand.publish(TrajectoryMsg((c.gripper_joint,), (point,)))
        t0 = self.sent_at

        def arrived(s: Sample) -> bool:
            # there, or stopped (on an object) after the time the move needs
            return s.gripper is not None and (
                abs(s.gripper - position) <= GRIPPER_TOLERANCE or time.monotonic() - t0 >= travel
            )

        end = self._settle(
            arrived,
            t0 + travel + self.settle_timeout,
            lambda s: (
                f"the gripper did not come to rest within {travel + self.settle_timeout:.1f} s; check its controller"
            ),
        )
        assert end.gripper is not None
        return end.gripper


class _CancelledError(Exception):
    """Raised inside a wait when the move is cancelled."""
