"""What the ROS 1 and ROS 2 backends share: joint states in, trajectories (or ROBOTIS's services,
or control_msgs' actions) out, and every wait bounded.

The arm is read from ``sensor_msgs/JointState`` messages and commanded in one of these ways:

- ``command="action"`` (ros2_control's or ros_control's ``joint_trajectory_controller``, which
  ROBOTIS's Humble/Jazzy stack, Gazebo and MoveIt use; ROS 1 through actionlib): the validated
  trajectory as a ``control_msgs`` FollowJointTrajectory goal on ``trajectory_action``, with tolerances
  from the plan (:func:`plan_tolerances`: per joint, the path and goal tolerance cover where the
  robot's P-only servos are predicted to carry the arm, its sag and lag, and a margin; the goal
  time tolerance is ``settle_timeout``); the feedback is the move's progress, the result ends
  it (every failure one sentence, :func:`result_text`), and a cancel (Ctrl-C) cancels the goal,
  which the controller answers by holding the arm where it is. The gripper goes through
  ``control_msgs`` GripperCommand on ``gripper_action`` (position and ``gripper_effort``;
  the result says whether it reached its goal or stalled on something, :attr:`RosBackend.last_gripper`);
- ``command="auto"`` (the default): the best the arm offers (:attr:`RosBackend.via` says which,
  :meth:`RosBackend.command_text` in a sentence). ROS 2: the action where the controller offers
  it, else the topic. ROS 1: what the master lists, the FollowJointTrajectory action (its
  ``status`` published and its ``goal`` subscribed to) before ROBOTIS's ``/goal_joint_space_path``
  service before a subscriber of the trajectory topic (a lesser one once it has been alone for
  :data:`AUTO_GRACE_ROS1` s); the gripper through its GripperCommand action where that is offered
  too, else as the arm (ROBOTIS's ``/goal_tool_control`` with the service, else its topic);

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
interleaving its motion with the first one's. The lock is per command target, named before
connecting: ``command="service"`` locks the service, every other mode (the action and ``"auto"``
too, whatever it finds) the trajectory topic. A ``read_only=True`` backend takes no lock, only reads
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
from robokin.backends.ros.messages import (
    GOAL_TOLERANCE_VIOLATED,
    INVALID_GOAL,
    INVALID_JOINTS,
    OLD_HEADER_TIMESTAMP,
    PATH_TOLERANCE_VIOLATED,
    RESULT_CODES,
    SUCCESSFUL,
    ActionResult,
    GripperGoal,
    GripperResult,
    JointPathRequest,
    JointToleranceMsg,
    TrajectoryFeedback,
    TrajectoryGoal,
    TrajectoryMsg,
    TrajectoryPoint,
)
from robokin.backends.ros.states import JointStates, Sample
from robokin.backends.ros.transport import (
    GoalHandle,
    GripperActionClient,
    JointPathHandler,
    Publisher,
    TrajectoryActionClient,
    Transport,
    open_transport,
)
from robokin.errors import BackendError, MissingExtraError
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
#: ``command="auto"``: once the controller's topic is found, seconds to wait for its action too
#: (DDS discovers a node's endpoints one by one)
AUTO_GRACE = 2.0
#: ROS 1, ``command="auto"``: once ROBOTIS's service or the trajectory topic is found, seconds to
#: wait for the action too (a controller registers its topics and services one by one)
AUTO_GRACE_ROS1 = 1.0
#: ... and seconds between two questions to the master
DETECT_PERIOD = 0.05
#: an action goal's path tolerance beyond the deviation the servo model predicts (rad or m): their
#: transients, friction band and the command stream's latency, which it leaves out
PATH_MARGIN = 0.05
#: ... and the seconds of each joint's top speed added for the latency of the controller's loop
PATH_LAG = 0.03
#: an action goal's goal tolerance beyond the predicted sag (rad or m): the servos' friction band
#: and the pulse they cannot resolve
SAG_MARGIN = 0.01


def plan_tolerances(robot: Robot, trajectory: Trajectory, goal_tolerance: float) -> tuple[Array, Array]:
    """``(path, goal)`` ``(n,)``: the tolerances per joint (rad or m) an action goal of ``trajectory``
    is sent with. With P-only servos (:func:`robokin.motion.torque.predicted_path`) the path
    tolerance is the farthest the servos are predicted to carry each joint off the plan, plus
    :data:`PATH_MARGIN` and :data:`PATH_LAG` s of its top speed; the goal tolerance is the predicted
    sag at the goal plus :data:`SAG_MARGIN`, at least ``goal_tolerance``. Otherwise: no path
    tolerance (0: the controller's default) and ``goal_tolerance``."""
    from robokin.motion.torque import predicted_path, predicted_sag

    n = robot.dof
    goal = np.full(n, goal_tolerance)
    path = predicted_path(robot, trajectory)
    if path is None:
        return np.zeros(n), goal
    speed = np.max(np.abs(trajectory.qd), axis=0)
    off = np.max(np.abs(path - trajectory.q), axis=0)
    sag = np.abs(np.nan_to_num(predicted_sag(robot, trajectory.goal)))
    return off + PATH_MARGIN + PATH_LAG * speed, np.maximum(goal, sag + SAG_MARGIN)


def result_text(action: str, result: ActionResult) -> str:
    """One sentence saying why a FollowJointTrajectory goal on ``action`` did not succeed."""
    code, why = result.error_code, result.error_string.strip().rstrip(".") or "no reason given"
    name = RESULT_CODES.get(code, f"error code {code}")
    if result.status == "rejected":
        return f"the controller rejected the trajectory sent to {action}; check its log (and its joint names)"
    if result.status == "canceled":
        return f"the controller canceled the trajectory sent to {action} ({why}); check who else commands the arm"
    if code == INVALID_JOINTS:
        return (
            f"the controller at {action} does not know the joints robokin sent ({name}: {why}); "
            "set the arm's ROS joint names ([hardware.ros] joints)"
        )
    if code == INVALID_GOAL:
        return f"the controller at {action} refused or dropped the trajectory ({name}: {why})"
    if code == OLD_HEADER_TIMESTAMP:
        return f"the controller at {action} found the trajectory's start time already past ({name}: {why})"
    if code == PATH_TOLERANCE_VIOLATED:
        return (
            f"the arm left its trajectory by more than the path tolerance ({name}: {why}); "
            "check what it may be pushing against"
        )
    if code == GOAL_TOLERANCE_VIOLATED:
        return (
            f"the arm did not reach its goal within the goal tolerance in time ({name}: {why}); "
            "check what it may be pushing against"
        )
    return f"the controller at {action} aborted the trajectory ({name}: {why})"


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
    gripper_effort : float
        The ``max_effort`` (N) of GripperCommand goals (0: no limit).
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
        gripper_effort: float = 0.0,
        **names: Any,
    ) -> None:
        super().__init__(robot)
        self.config: RosConfig = ros_config(robot, self.version, timeout=timeout, **names)
        self.read_only = bool(read_only)
        self.gripper_effort = float(validate.finite_scalar(gripper_effort, "gripper_effort"))
        if self.gripper_effort < 0.0:
            raise BackendError(f"gripper_effort is a force in N, 0 (no limit) or more, got {gripper_effort}")
        self._arm_action: TrajectoryActionClient | None = None
        self._hand_action: GripperActionClient | None = None
        self._goal: GoalHandle[ActionResult] | None = None
        #: how the arm is commanded once connected: "action", "topic" or "service" (None before)
        self.via: str | None = None
        #: how the gripper is commanded: "action", "service" or "topic" (None until its first command)
        self.gripper_via: str | None = None
        #: why ``command="auto"`` chose the topic although actions were asked about (or None)
        self.note: str | None = None
        #: the last GripperCommand result (reached_goal, stalled, position, effort), or None
        self.last_gripper: GripperResult | None = None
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
        """Whether the arm is commanded through ROBOTIS's service (``command="service"``, or what
        ``"auto"`` found on ROS 1)."""
        return self.via == "service" if self.via is not None else self.config.command == "service"

    def command_text(self) -> str:
        """One sentence saying how the arm is commanded (after connecting)."""
        c = self.config
        if self.via == "action":
            return f"the arm through the FollowJointTrajectory action {c.trajectory_action}"
        if self.via == "service":
            why = f" ({self.note})" if self.note else ""
            return f"the arm through ROBOTIS's service {c.joint_path_service}{why}"
        if self.via == "topic":
            why = f" ({self.note})" if self.note else ""
            return f"the arm through JointTrajectory messages on {c.trajectory_topic}{why}"
        return "nothing: read-only" if self.read_only else "not connected yet"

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
                if c.command == "action" or (c.command == "auto" and self.version != 1):
                    self._make_action_clients(t)
            self.states.wait_first(c.timeout)
            if c.command == "auto" and self.version == 1:
                self.via = self._detect(t)
                if self.via == "service":
                    self._joint_path = t.joint_path_client(c.joint_path_service, c.timeout)
                elif self.via == "topic":
                    self._await_subscriber(self._arm, c.trajectory_topic, "arm")
                else:
                    self._await_ready(self._arm_action, c.trajectory_action, "arm")
            elif self.uses_service:
                self._joint_path = t.joint_path_client(c.joint_path_service, c.timeout)
                self.via = "service"
            elif self._arm_action is None:
                self._await_subscriber(self._arm, c.trajectory_topic, "arm")
                self.via = "topic"
            else:
                self.via = self._choose(self._arm_action, self._arm, c.trajectory_action, c.trajectory_topic, "arm")
        except BaseException:
            self._drop()
            raise

    def _make_action_clients(self, t: Transport) -> None:
        c = self.config
        try:
            self._arm_action = t.trajectory_action_client(c.trajectory_action)
            if c.gripper_joint is not None:
                self._hand_action = t.gripper_action_client(c.gripper_action)
        except MissingExtraError as e:
            if c.command == "action":
                raise
            self.note = f"robokin cannot use the actions: {e}"

    def _detect(self, t: Transport) -> str:
        """ROS 1, ``command="auto"``: what the master says the arm offers, the best of the
        FollowJointTrajectory action (its ``status`` published, its ``goal`` subscribed to),
        ROBOTIS's joint-path service and a subscriber of the trajectory topic; a lesser one is
        taken once it has been there :data:`AUTO_GRACE_ROS1` s without a better one. Makes the
        action clients for "action" (the gripper's when its action is offered too); BackendError
        naming what was looked for after ``timeout`` s of none."""
        c = self.config
        deadline = time.monotonic() + c.timeout
        lesser_since: float | None = None
        unusable: MissingExtraError | None = None
        while True:
            offered = t.offered(c.timeout)
            if offered.action(c.trajectory_action) and unusable is None:
                try:
                    self._arm_action = t.trajectory_action_client(c.trajectory_action)
                    if c.gripper_joint is not None and offered.action(c.gripper_action):
                        self._hand_action = t.gripper_action_client(c.gripper_action)
                    return "action"
                except MissingExtraError as e:
                    self._arm_action = self._hand_action = None
                    unusable = e
            service = c.joint_path_service in offered.services
            topic = c.trajectory_topic in offered.subscribed
            now = time.monotonic()
            if service or topic:
                lesser_since = now if lesser_since is None else lesser_since
                if unusable is not None or now - lesser_since >= AUTO_GRACE_ROS1:
                    why = f"robokin cannot use {c.trajectory_action}: {unusable}" if unusable else ""
                    why = why or f"no action server at {c.trajectory_action}"
                    self.note = why if service else f"{why}; no service {c.joint_path_service}"
                    return "service" if service else "topic"
            if now > deadline:
                if unusable is not None:
                    raise unusable
                raise BackendError(
                    f"found neither the FollowJointTrajectory action {c.trajectory_action}, nor ROBOTIS's service "
                    f"{c.joint_path_service}, nor a subscriber of {c.trajectory_topic} on the master within "
                    f"{c.timeout:g} s; check that the arm's controller (or robokin sim serve --ros1) is running, "
                    "or set its names ([hardware.ros] or the backend's options)"
                )
            time.sleep(DETECT_PERIOD)  # the master has no way to announce what appears: ask it again

    def _await_ready(self, client: Any, action: str, what: str) -> None:
        """Wait (at most ``timeout`` s) until ``client`` has found the server of ``action`` that
        the master lists (ROS 1, ``command="auto"``)."""
        deadline = time.monotonic() + self.config.timeout
        after: Sample | None = None
        while not client.ready():
            if time.monotonic() > deadline:
                raise BackendError(
                    f"the master lists an action server at {action}, but it did not answer within "
                    f"{self.config.timeout:g} s; check the {what}'s controller"
                )
            after = self.states.wait_next(after)

    def _choose(
        self, client: Any, publisher: Publisher[TrajectoryMsg] | None, action: str, topic: str, what: str
    ) -> str:
        """ "action" once ``client`` finds its server, "topic" when only ``topic`` is listened to
        (after :data:`AUTO_GRACE` s; ``command="auto"``); BackendError after ``timeout`` s."""
        assert publisher is not None
        c = self.config
        deadline = time.monotonic() + c.timeout
        topic_since: float | None = None
        after: Sample | None = None
        while not client.ready():
            now = time.monotonic()
            if c.command == "auto" and publisher.subscribers() > 0:
                topic_since = now if topic_since is None else topic_since
                if now - topic_since >= AUTO_GRACE:
                    self.note = f"no action server at {action}"
                    return "topic"
            if now > deadline:
                if c.command == "action":
                    raise BackendError(
                        f"no action server at {action} after {c.timeout:g} s; check that the "
                        f"{what}'s controller (or robokin sim serve --ros{self.version}) is running, or use "
                        "command = 'topic'"
                    )
                raise BackendError(
                    f"neither an action server at {action} nor a subscriber of {topic} after {c.timeout:g} s; "
                    f"check that the {what}'s controller (or robokin sim serve --ros{self.version}) is running"
                )
            after = self.states.wait_next(after)
        return "action"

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
        for client in (self._arm_action, self._hand_action):
            if client is not None:
                client.close()
        if self._transport is not None:
            self._transport.close()
        self._transport = self._arm = self._hand = None
        self._joint_path = self._tool = None
        self._arm_action = self._hand_action = None
        self._goal = None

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
        if self.via == "action":
            goal = self._goal
            if goal is not None:
                goal.cancel()  # the controller holds the arm where it is
            return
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
        if self.via == "action":
            return self._execute_action(trajectory, progress, cancelled)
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

    def _pause(self) -> Callable[[], object]:
        """A wait for the next joint state (BackendError when they stop), while a server answers."""
        last: list[Sample | None] = [None]

        def pause() -> None:
            last[0] = self.states.wait_next(last[0])

        return pause

    def _execute_action(
        self, trajectory: Trajectory, progress: Progress | None, cancelled: Callable[[], bool]
    ) -> tuple[bool, float]:
        """The trajectory as a FollowJointTrajectory goal (see the module's notes)."""
        c = self.config
        assert self._arm_action is not None
        T = trajectory.duration
        path, goal = plan_tolerances(self.robot, trajectory, self.goal_tolerance)
        message = TrajectoryGoal(
            self._trajectory_msg(trajectory),
            tuple(JointToleranceMsg(n, float(x)) for n, x in zip(c.joints, path, strict=True) if x > 0.0),
            tuple(JointToleranceMsg(n, float(x)) for n, x in zip(c.joints, goal, strict=True)),
            self.settle_timeout,
        )
        latest: list[float] = []

        def on_feedback(f: TrajectoryFeedback) -> None:
            latest[:] = [f.desired.time_from_start]

        self.sent_at = time.monotonic()
        handle = self._arm_action.send(message, on_feedback, c.timeout, self._pause())
        if not handle.accepted:
            raise BackendError(result_text(c.trajectory_action, ActionResult("rejected")))
        self._goal = handle
        deadline = self.sent_at + T + 2.0 * self.settle_timeout + c.timeout
        shown, stopped_at = -1.0, None
        s: Sample | None = None
        try:
            while (result := handle.result()) is None:
                if stopped_at is None and cancelled():
                    handle.cancel()
                    stopped_at = min(time.monotonic() - self.sent_at, T)
                if time.monotonic() > deadline:
                    handle.cancel()
                    raise BackendError(
                        f"the controller at {c.trajectory_action} gave no result {deadline - self.sent_at:.1f} s after "
                        "the goal was sent; check its controller"
                    )
                if progress is not None and latest and stopped_at is None and latest[0] / T > shown:
                    shown = min(latest[0] / T, 1.0)
                    progress(shown)
                s = self.states.wait_next(s)
        finally:
            self._goal = None
            if handle.result() is None:  # given up (no joint states, no result): leave nothing running
                handle.cancel()
        if stopped_at is not None or (result.status == "canceled" and cancelled()):
            self._come_to_rest()
            return False, stopped_at if stopped_at is not None else min(time.monotonic() - self.sent_at, T)
        if result.status != "succeeded" or result.error_code != SUCCESSFUL:
            raise BackendError(result_text(c.trajectory_action, result))
        if progress is not None:
            progress(1.0)
        return True, T

    # ------------------------------------------------------------------ gripper
    def _gripper_action(self, position: float, travel: float) -> float:
        """The gripper through a GripperCommand goal; its measured position at the end."""
        c = self.config
        assert self._hand_action is not None
        self.sent_at = time.monotonic()
        handle = self._hand_action.send(GripperGoal(position, self.gripper_effort), None, c.timeout, self._pause())
        if not handle.accepted:
            raise BackendError(
                f"the gripper's controller at {c.gripper_action} rejected the command to {position:.4f} m; "
                "check its log"
            )
        deadline = self.sent_at + travel + self.settle_timeout + c.timeout
        s: Sample | None = None
        while (result := handle.result()) is None:
            if time.monotonic() > deadline:
                handle.cancel()
                raise BackendError(
                    f"the gripper's controller at {c.gripper_action} gave no result within "
                    f"{deadline - self.sent_at:.1f} s; check it"
                )
            s = self.states.wait_next(s)
        self.last_gripper = result
        if result.status != "succeeded" and not result.stalled:
            raise BackendError(
                f"the gripper's controller at {c.gripper_action} {result.status} the command to {position:.4f} m "
                f"at {result.position:.4f} m; check its log"
            )
        return self._read_gripper()

    def _gripper_uses_action(self) -> bool:
        """Decide (once) how the gripper is commanded: the action where it is offered."""
        c = self.config
        if self.gripper_via is None:
            if self._hand_action is None:
                self.gripper_via = "topic"
            elif self.version == 1 and c.command == "auto":  # the master listed the gripper's action
                self._await_ready(self._hand_action, c.gripper_action, "gripper")
                self.gripper_via = "action"
            else:
                client, topic = self._hand_action, c.gripper_topic
                self.gripper_via = self._choose(client, self._hand, c.gripper_action, topic, "gripper")
        return self.gripper_via == "action"

    def _gripper(self, position: float) -> float:
        self._refuse_if_read_only("gripper commands")
        c, g = self.config, self.robot.gripper
        assert g is not None and c.gripper_joint is not None
        start = self._read_gripper()
        travel = max(abs(position - start) / g.velocity, MIN_GRIPPER_TIME)
        if not self.uses_service and self._gripper_uses_action():
            return self._gripper_action(position, travel)
        if self.uses_service:
            self.gripper_via = "service"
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
