"""The served simulator's FollowJointTrajectory and GripperCommand goals, kept and watched without
any ROS: :mod:`robokin.servers.rclpy_actions` (ROS 2) and :mod:`robokin.servers.rospy_actions`
(ROS 1, actionlib) each hand the goals of their action servers to one :class:`ActionJobs` and
turn its :class:`ArmEnding` or :class:`GripperEnding` into their goal handle's end and result
message; how a goal handle is accepted and ended, how messages are built and which thread
watches a goal stays theirs.

What it does, for both (the rules are :mod:`robokin.servers.trajectory_goals`'):

- a goal is checked when it arrives; when the arm takes it, the goal running before it is
  preempted (it ends :attr:`End.PREEMPTED`, INVALID_GOAL "preempted by a new goal"); a refused
  goal is kept to be aborted with its code and one sentence, and leaves the running goal alone;
- a cancel marks the goal and holds the arm (or the gripper) at once if the goal is driving it;
  the goal's watch then ends it (:attr:`End.CANCELED`);
- a running goal is watched at every tick of the arm (:meth:`SimArm.wait_tick`), its progress
  reported at :data:`FEEDBACK_RATE` Hz and once more at its end; it ends when
  :func:`~robokin.servers.trajectory_goals.judge` gives its verdict (the arm holds on a failure),
  when a trajectory on the topic replaced it, or when the arm stopped ticking (or the jobs were
  closed).
"""

from __future__ import annotations

import enum
import threading
import time
from collections.abc import Callable, Hashable
from dataclasses import dataclass
from typing import Any

import numpy as np

from robokin.backends.ros.config import RosConfig
from robokin.backends.ros.messages import (
    INVALID_GOAL,
    JointToleranceMsg,
    TrajectoryGoal,
    TrajectoryMsg,
    TrajectoryPoint,
)
from robokin.errors import RobokinError
from robokin.geometry import Array
from robokin.servers.simarm import Desired, SimArm
from robokin.servers.trajectory_goals import GoalError, GripperWatch, Tolerances, check_goal, judge

#: feedback messages per second of a running goal
FEEDBACK_RATE = 25.0
#: seconds a goal's watch waits for the arm's next tick before giving up (the arm stopped)
TICK_TIMEOUT = 5.0

PREEMPTED_TEXT = "preempted by a new goal"
STOPPED_TEXT = "the simulator stopped stepping the arm"


def plain_goal(goal: Any, seconds: Callable[[Any], float]) -> TrajectoryGoal:
    """A FollowJointTrajectory goal message (ROS 1's or ROS 2's) as robokin's plain
    :class:`TrajectoryGoal`; ``seconds`` reads one of the middleware's durations or stamps."""
    traj = goal.trajectory
    points = tuple(
        TrajectoryPoint(tuple(p.positions), tuple(p.velocities), seconds(p.time_from_start)) for p in traj.points
    )

    def tolerances(entries: Any) -> tuple[JointToleranceMsg, ...]:
        return tuple(JointToleranceMsg(t.name, t.position, t.velocity, t.acceleration) for t in entries)

    return TrajectoryGoal(
        TrajectoryMsg(tuple(traj.joint_names), points),
        tolerances(goal.path_tolerance),
        tolerances(goal.goal_tolerance),
        seconds(goal.goal_time_tolerance),
        seconds(traj.header.stamp),
    )


class End(enum.Enum):
    """How a goal ended; each middleware says which end of its goal handle that is."""

    SUCCEEDED = "succeeded"
    #: refused, failed, replaced on the topic, or the arm stopped
    ABORTED = "aborted"
    CANCELED = "canceled"
    #: a newer goal took the arm (or the gripper)
    PREEMPTED = "preempted"


@dataclass(frozen=True)
class ArmEnding:
    """A FollowJointTrajectory goal's end: its result's ``error_code`` and ``error_string``."""

    end: End
    code: int
    text: str


@dataclass(frozen=True)
class GripperEnding:
    """A GripperCommand goal's end: its result (the gripper's position and effort then, whether it
    stalled or reached its goal) and a status text."""

    end: End
    text: str
    position: float
    effort: float
    stalled: bool = False
    reached: bool = False


@dataclass(frozen=True)
class ArmProgress:
    """One feedback of a running FollowJointTrajectory goal, ``elapsed`` s into its trajectory:
    where the controller wants the arm, where it is and the difference (``(n,)`` arrays in the
    arm's order of ``joints``), and ``index``, the trajectory's point it is heading for."""

    joints: tuple[str, ...]
    elapsed: float
    desired_q: Array
    desired_qd: Array
    q: Array
    qd: Array
    index: int

    def fill(self, feedback: Any, point: Callable[..., Any], duration: Callable[[float], Any]) -> Any:
        """``feedback`` (control_msgs' FollowJointTrajectory feedback) with the joint names and its
        desired, actual and error points, made by ``point`` (a JointTrajectoryPoint class) with the
        time from start as ``duration`` makes it; returns it."""
        t = duration(self.elapsed)
        feedback.joint_names = list(self.joints)
        for name, q, qd in (
            ("desired", self.desired_q, self.desired_qd),
            ("actual", self.q, self.qd),
            ("error", self.desired_q - self.q, self.desired_qd - self.qd),
        ):
            setattr(feedback, name, point(positions=q.tolist(), velocities=qd.tolist(), time_from_start=t))
        return feedback


def _never() -> bool:
    return False


@dataclass
class _ArmJob:
    """One accepted FollowJointTrajectory goal: refused (``refused``), or followed as ``serial``."""

    refused: GoalError | None = None
    serial: int = -1
    tolerances: Tolerances | None = None
    times: Array | None = None
    preempted: bool = False
    canceling: bool = False


@dataclass
class _GripperJob:
    refused: str | None = None
    goal: float = 0.0
    preempted: bool = False
    canceling: bool = False


class ActionJobs:
    """The goals of one served arm's two actions, each under the key its middleware gives it
    (a goal id), from :meth:`take_arm_goal` until :meth:`run_arm_goal` has returned.

    Parameters
    ----------
    arm : SimArm
    config : RosConfig
        The ROS names (the actions', the trajectory topic's, the joints).
    defaults : Tolerances
        The arm controller's default tolerances.
    log : callable
        Receives one line per refused or failed goal.
    convert : callable
        A FollowJointTrajectory goal message as a :class:`TrajectoryGoal` (may raise
        :class:`GoalError`).
    """

    def __init__(
        self,
        arm: SimArm,
        config: RosConfig,
        defaults: Tolerances,
        log: Callable[[str], None],
        convert: Callable[[Any], TrajectoryGoal],
    ) -> None:
        self.arm, self.config, self.defaults, self.log, self._convert = arm, config, defaults, log, convert
        self._lock = threading.Lock()
        self._arm_jobs: dict[Hashable, _ArmJob] = {}
        self._active_arm: _ArmJob | None = None
        self._gripper_jobs: dict[Hashable, _GripperJob] = {}
        self._active_gripper: _GripperJob | None = None
        self._closed = threading.Event()

    def close(self) -> None:
        """End the running watches (their goals end :attr:`End.ABORTED`, the arm stopped)."""
        self._closed.set()

    # ------------------------------------------------------------------ the arm
    def take_arm_goal(self, key: Hashable, goal: Any) -> None:
        """Check the FollowJointTrajectory ``goal`` (the middleware's message) and, when the arm
        takes it, preempt the running one; keep it under ``key`` either way."""
        job = _ArmJob()
        try:
            checked = check_goal(self.config.joints, self.defaults, self._convert(goal), time.time())
            with self._lock:
                self.arm.follow(checked.times, checked.positions)
                job.serial, job.tolerances, job.times = self.arm.desired().serial, checked.tolerances, checked.times
                if self._active_arm is not None:
                    self._active_arm.preempted = True
                self._active_arm = job
        except GoalError as e:
            job.refused = e
        except RobokinError as e:  # limits, velocities, torques, collisions: the arm's own checks
            job.refused = GoalError(INVALID_GOAL, str(e))
        with self._lock:
            self._arm_jobs[key] = job

    def cancel_arm_goal(self, key: Hashable) -> None:
        """Mark the goal ``key`` to end canceled; the arm holds at once if the goal drives it."""
        with self._lock:
            job = self._arm_jobs.get(key)
            if job is None:
                return
            job.canceling = True
            if job is self._active_arm and self.arm.desired().serial == job.serial:
                self.arm.hold()  # at once, as the controller does; the goal's watch ends it

    def run_arm_goal(
        self,
        key: Hashable,
        feedback: Callable[[ArmProgress], None],
        cancel_requested: Callable[[], bool] = _never,
    ) -> ArmEnding:
        """Watch the goal ``key`` until it ends (and forget it): ``feedback`` receives its progress,
        ``cancel_requested`` says whether the middleware has a cancel of it that :meth:`cancel_arm_goal`
        was not told of."""
        with self._lock:
            job = self._arm_jobs.get(key) or _ArmJob(GoalError(INVALID_GOAL, "unknown goal"))
        try:
            return self._follow_arm(job, feedback, cancel_requested)
        finally:
            with self._lock:
                self._arm_jobs.pop(key, None)

    def _follow_arm(
        self, job: _ArmJob, feedback: Callable[[ArmProgress], None], cancel_requested: Callable[[], bool]
    ) -> ArmEnding:
        where = self.config.trajectory_action
        if job.refused is not None:
            self.log(f"refused a goal on {where}: {job.refused.text}")
            return ArmEnding(End.ABORTED, job.refused.code, job.refused.text)
        assert job.tolerances is not None and job.times is not None
        joints, times = tuple(self.config.joints), job.times
        period, shown = 1.0 / FEEDBACK_RATE, 0.0

        def report(desired: Desired, q: Array, qd: Array) -> None:
            t = desired.elapsed
            index = min(int(np.searchsorted(times, t, side="right")), len(times) - 1)
            feedback(ArmProgress(joints, t, np.asarray(desired.q), np.asarray(desired.qd), q, qd, index))

        while True:
            ticked = self.arm.wait_tick(TICK_TIMEOUT)
            requested = cancel_requested()  # outside the lock: the middleware's handle has its own
            with self._lock:
                preempted, canceling = job.preempted, job.canceling or requested
                desired, state = self.arm.sample()
                if desired.serial != job.serial and not preempted and job is self._active_arm:
                    self._active_arm = None
                if canceling and job is self._active_arm:
                    self._active_arm = None
                    if self.arm.desired().serial == job.serial:
                        self.arm.hold()
            if preempted:
                return ArmEnding(End.PREEMPTED, INVALID_GOAL, PREEMPTED_TEXT)
            if canceling:
                return ArmEnding(End.CANCELED, 0, "canceled: the arm holds where it is")
            if self._closed.is_set() or not ticked:
                return ArmEnding(End.ABORTED, INVALID_GOAL, STOPPED_TEXT)
            if desired.serial != job.serial:
                text = f"replaced by a trajectory on {self.config.trajectory_topic}; the arm follows that one"
                return ArmEnding(End.ABORTED, INVALID_GOAL, text)
            now = time.monotonic()
            if now - shown >= period:
                shown = now
                report(desired, state.q, state.qd)
            verdict = judge(joints, job.tolerances, desired, state.q, state.qd)
            if verdict is None:
                continue
            with self._lock:
                if job is self._active_arm:
                    self._active_arm = None
                    if not verdict.succeeded:
                        self.arm.hold()
            report(desired, state.q, state.qd)
            if verdict.succeeded:
                return ArmEnding(End.SUCCEEDED, verdict.code, verdict.text)
            self.log(f"aborted a goal on {where}: {verdict.text}")
            return ArmEnding(End.ABORTED, verdict.code, verdict.text)

    # ------------------------------------------------------------------ the gripper
    def take_gripper_goal(self, key: Hashable, command: Any) -> None:
        """Move the gripper as the GripperCommand goal's ``command`` (position, max_effort) says,
        preempting the running goal; keep it under ``key`` (refused when the gripper cannot)."""
        job = _GripperJob(goal=float(command.position))
        try:
            self.arm.gripper(float(command.position), max(0.0, float(command.max_effort)))
            with self._lock:
                if self._active_gripper is not None:
                    self._active_gripper.preempted = True
                self._active_gripper = job
        except RobokinError as e:
            job.refused = str(e)
        with self._lock:
            self._gripper_jobs[key] = job

    def cancel_gripper_goal(self, key: Hashable) -> None:
        """Mark the goal ``key`` to end canceled; the gripper holds at once if the goal drives it."""
        with self._lock:
            job = self._gripper_jobs.get(key)
            if job is None:
                return
            job.canceling = True
            if job is self._active_gripper:
                self.arm.gripper_hold()

    def run_gripper_goal(self, key: Hashable, cancel_requested: Callable[[], bool] = _never) -> GripperEnding:
        """Watch the goal ``key`` until it ends (and forget it), as :meth:`run_arm_goal`."""
        with self._lock:
            job = self._gripper_jobs.get(key) or _GripperJob("unknown goal")
        try:
            end, text, stalled, reached = self._follow_gripper(job, cancel_requested)
        finally:
            with self._lock:
                self._gripper_jobs.pop(key, None)
        s = self.arm.gripper_state()
        return GripperEnding(end, text, s.position, s.effort, stalled, reached)

    def _follow_gripper(self, job: _GripperJob, cancel_requested: Callable[[], bool]) -> tuple[End, str, bool, bool]:
        """How the goal ends: (its end, the status text, stalled, reached_goal)."""
        if job.refused is not None:
            self.log(f"refused a goal on {self.config.gripper_action}: {job.refused}")
            return End.ABORTED, job.refused, False, False
        watch = GripperWatch(job.goal, time.monotonic())
        while True:
            ticked = self.arm.wait_tick(TICK_TIMEOUT)
            requested = cancel_requested()
            with self._lock:
                preempted, canceling = job.preempted, job.canceling or requested
                if (preempted or canceling) and job is self._active_gripper:
                    self._active_gripper = None
            if preempted:
                return End.PREEMPTED, PREEMPTED_TEXT, False, False
            if canceling:
                return End.CANCELED, "canceled: the gripper holds where it is", False, False
            if self._closed.is_set() or not ticked:
                return End.ABORTED, STOPPED_TEXT, False, False
            s = self.arm.gripper_state()
            ended = watch.update(time.monotonic(), s.position, s.velocity, s.moving)
            if ended is not None:
                with self._lock:
                    if job is self._active_gripper:
                        self._active_gripper = None
                reached, stalled = ended
                return End.SUCCEEDED, "stalled" if stalled else "reached its goal", stalled, reached
