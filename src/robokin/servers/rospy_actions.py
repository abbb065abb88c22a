"""The served simulator's controllers as ROS 1 actions (rospy and actionlib imported here only,
when they open): ``control_msgs/FollowJointTrajectoryAction`` on the arm's action
(``/arm_controller/follow_joint_trajectory``) and ``control_msgs/GripperCommandAction`` on the
gripper's (``/gripper_controller/gripper_cmd``), following the rules of
:mod:`robokin.servers.trajectory_goals` on a :class:`~robokin.servers.simarm.SimArm`, as
:mod:`robokin.servers.rclpy_actions` does on ROS 2.

They are Debian's ``actionlib`` servers (``python3-actionlib``) with the message classes of
:mod:`robokin.backends.ros.control_msgs1`, on the node of the process (rospy has one). A goal is
checked when it arrives (on actionlib's thread) and, when the arm takes it, watched by a thread
of its own at every tick of the arm; its feedback is published at :data:`FEEDBACK_RATE` Hz.

As ROS 1's ``joint_trajectory_controller`` does, a new goal preempts the running one, which ends
PREEMPTED ("preempted by a new goal"), and a cancel ends the goal PREEMPTED with the arm holding
where it is; a refused goal is accepted and then aborted with its code and one sentence (upstream
rejects some of them with the sentence in the status text only), leaving the running goal alone.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from robokin import extras
from robokin.backends.ros import control_msgs1
from robokin.backends.ros.config import RosConfig
from robokin.backends.ros.messages import (
    INVALID_GOAL,
    JointToleranceMsg,
    TrajectoryGoal,
    TrajectoryMsg,
    TrajectoryPoint,
)
from robokin.backends.ros.rospy_io import ACTIONLIB_HINT
from robokin.errors import RobokinError
from robokin.geometry import Array
from robokin.servers.simarm import Desired, SimArm
from robokin.servers.trajectory_goals import GoalError, GripperWatch, Tolerances, check_goal, judge

#: feedback messages per second of a running goal
FEEDBACK_RATE = 25.0
#: seconds a goal's watch waits for the arm's next tick before giving up (the arm stopped)
TICK_TIMEOUT = 5.0
#: what the actions need, as the error says
WHAT = "the served simulator's ROS 1 actions"


def trajectory_goal(goal: Any) -> TrajectoryGoal:
    """A ``control_msgs/FollowJointTrajectoryGoal`` as robokin's plain :class:`TrajectoryGoal`."""
    traj = goal.trajectory
    points = tuple(
        TrajectoryPoint(tuple(p.positions), tuple(p.velocities), p.time_from_start.to_sec()) for p in traj.points
    )

    def tolerances(entries: Any) -> tuple[JointToleranceMsg, ...]:
        return tuple(JointToleranceMsg(t.name, t.position, t.velocity, t.acceleration) for t in entries)

    return TrajectoryGoal(
        TrajectoryMsg(tuple(traj.joint_names), points),
        tolerances(goal.path_tolerance),
        tolerances(goal.goal_tolerance),
        goal.goal_time_tolerance.to_sec(),
        traj.header.stamp.to_sec(),
    )


@dataclass
class _ArmJob:
    """One accepted goal: refused (``refused``), or followed as ``serial``."""

    handle: Any
    refused: GoalError | None = None
    serial: int = -1
    tolerances: Tolerances | None = None
    preempted: bool = False
    canceling: bool = False


@dataclass
class _GripperJob:
    handle: Any
    refused: str | None = None
    goal: float = 0.0
    preempted: bool = False
    canceling: bool = False


def _key(handle: Any) -> str:
    return str(handle.get_goal_id().id)


class SimActions1:
    """The FollowJointTrajectory and GripperCommand action servers of one served arm, on ROS 1.

    Parameters
    ----------
    arm : SimArm
    config : RosConfig
        The ROS names (``trajectory_action``, ``gripper_action``, the joints).
    defaults : Tolerances
        The arm controller's default tolerances.
    log : callable
        Receives one line per refused or failed goal.

    The process's ROS 1 node must be running (the server's transport starts it).
    """

    def __init__(self, arm: SimArm, config: RosConfig, defaults: Tolerances, log: Callable[[str], None]) -> None:
        self.arm, self.config, self.defaults, self.log = arm, config, defaults, log
        actionlib = extras.require("actionlib", WHAT, "ros1", hint=ACTIONLIB_HINT)
        self._rospy = extras.require("rospy", WHAT, "ros1")
        self._fjt, self._gripper = control_msgs1.follow_joint_trajectory(), control_msgs1.gripper_command()
        self._lock = threading.Lock()
        self._arm_jobs: dict[str, _ArmJob] = {}
        self._active_arm: _ArmJob | None = None
        self._gripper_jobs: dict[str, _GripperJob] = {}
        self._active_gripper: _GripperJob | None = None
        self._closed = threading.Event()
        self._servers = [
            actionlib.ActionServer(
                config.trajectory_action, self._fjt.action, self._goal_arm, self._cancel_arm, auto_start=False
            )
        ]
        if config.gripper_joint is not None:
            self._servers.append(
                actionlib.ActionServer(
                    config.gripper_action,
                    self._gripper.action,
                    self._goal_gripper,
                    self._cancel_gripper,
                    auto_start=False,
                )
            )
        for server in self._servers:
            server.start()

    def close(self) -> None:
        """End the watches (their goals are aborted) and stop serving."""
        self._closed.set()
        for server in self._servers:
            server.stop()

    # ------------------------------------------------------------------ the arm
    def _goal_arm(self, handle: Any) -> None:
        """Check the goal (on actionlib's thread, so goals are taken in the order they come), let
        the arm take it, preempting the running one, and watch it from a thread of its own."""
        handle.set_accepted("")
        job = _ArmJob(handle)
        try:
            checked = check_goal(self.config.joints, self.defaults, trajectory_goal(handle.get_goal()), time.time())
            with self._lock:
                self.arm.follow(checked.times, checked.positions)
                job.serial, job.tolerances = self.arm.desired().serial, checked.tolerances
                if self._active_arm is not None:
                    self._active_arm.preempted = True
                self._active_arm = job
        except GoalError as e:
            job.refused = e
        except RobokinError as e:  # limits, velocities, torques, collisions: the arm's own checks
            job.refused = GoalError(INVALID_GOAL, str(e))
        with self._lock:
            self._arm_jobs[_key(handle)] = job
        threading.Thread(target=self._watch_arm, args=(job,), name="robokin arm goal", daemon=True).start()

    def _cancel_arm(self, handle: Any) -> None:
        with self._lock:
            job = self._arm_jobs.get(_key(handle))
            if job is None:
                return
            job.canceling = True
            if job is self._active_arm and self.arm.desired().serial == job.serial:
                self.arm.hold()  # at once, as the controller does; the goal's watch ends it

    def _result(self, code: int, text: str) -> Any:
        result = self._fjt.result()
        result.error_code, result.error_string = code, text
        return result

    def _watch_arm(self, job: _ArmJob) -> None:
        try:
            how, code, text = self._follow_arm(job)
        finally:
            with self._lock:
                self._arm_jobs.pop(_key(job.handle), None)
        # outside the lock: actionlib takes its own (its callbacks hold it while taking ours)
        getattr(job.handle, how)(self._result(code, text), text)

    def _follow_arm(self, job: _ArmJob) -> tuple[str, int, str]:
        """How the goal ends: (the goal handle's method, error_code, error_string)."""
        where = self.config.trajectory_action
        if job.refused is not None:
            self.log(f"refused a goal on {where}: {job.refused.text}")
            return "set_aborted", job.refused.code, job.refused.text
        assert job.tolerances is not None
        joints = self.config.joints
        period, shown = 1.0 / FEEDBACK_RATE, 0.0
        while True:
            ticked = self.arm.wait_tick(TICK_TIMEOUT)
            with self._lock:
                preempted, canceling = job.preempted, job.canceling
                desired, state = self.arm.sample()
                if desired.serial != job.serial and not preempted and job is self._active_arm:
                    self._active_arm = None
                if canceling and job is self._active_arm:
                    self._active_arm = None
                    if self.arm.desired().serial == job.serial:
                        self.arm.hold()
            if preempted:
                return "set_canceled", INVALID_GOAL, "preempted by a new goal"
            if canceling:
                return "set_canceled", 0, "canceled: the arm holds where it is"
            if self._closed.is_set() or not ticked:
                return "set_aborted", INVALID_GOAL, "the simulator stopped stepping the arm"
            if desired.serial != job.serial:
                text = f"replaced by a trajectory on {self.config.trajectory_topic}; the arm follows that one"
                return "set_aborted", INVALID_GOAL, text
            now = time.monotonic()
            if now - shown >= period:
                shown = now
                self._arm_feedback(job.handle, joints, desired, state.q, state.qd)
            verdict = judge(joints, job.tolerances, desired, state.q, state.qd)
            if verdict is None:
                continue
            with self._lock:
                if job is self._active_arm:
                    self._active_arm = None
                    if not verdict.succeeded:
                        self.arm.hold()
            self._arm_feedback(job.handle, joints, desired, state.q, state.qd)
            if verdict.succeeded:
                return "set_succeeded", verdict.code, verdict.text
            self.log(f"aborted a goal on {where}: {verdict.text}")
            return "set_aborted", verdict.code, verdict.text

    def _point(self, q: Array, qd: Array, t: float) -> Any:
        return self._fjt.point(
            positions=q.tolist(), velocities=qd.tolist(), time_from_start=self._rospy.Duration.from_sec(t)
        )

    def _arm_feedback(self, handle: Any, joints: Any, desired: Desired, q: Array, qd: Array) -> None:
        fb = self._fjt.feedback()
        fb.header.stamp = self._rospy.Time.now()
        fb.joint_names = list(joints)
        t = desired.elapsed
        fb.desired = self._point(desired.q, desired.qd, t)
        fb.actual = self._point(q, qd, t)
        fb.error = self._point(desired.q - q, np.asarray(desired.qd) - qd, t)
        handle.publish_feedback(fb)

    # ------------------------------------------------------------------ the gripper
    def _goal_gripper(self, handle: Any) -> None:
        handle.set_accepted("")
        command = handle.get_goal().command
        job = _GripperJob(handle, goal=float(command.position))
        try:
            self.arm.gripper(float(command.position), max(0.0, float(command.max_effort)))
            with self._lock:
                if self._active_gripper is not None:
                    self._active_gripper.preempted = True
                self._active_gripper = job
        except RobokinError as e:
            job.refused = str(e)
        with self._lock:
            self._gripper_jobs[_key(handle)] = job
        threading.Thread(target=self._watch_gripper, args=(job,), name="robokin gripper goal", daemon=True).start()

    def _cancel_gripper(self, handle: Any) -> None:
        with self._lock:
            job = self._gripper_jobs.get(_key(handle))
            if job is None:
                return
            job.canceling = True
            if job is self._active_gripper:
                self.arm.gripper_hold()

    def _watch_gripper(self, job: _GripperJob) -> None:
        try:
            how, stalled, reached, text = self._follow_gripper(job)
        finally:
            with self._lock:
                self._gripper_jobs.pop(_key(job.handle), None)
        s = self.arm.gripper_state()
        result = self._gripper.result()
        result.position, result.effort = s.position, s.effort
        result.stalled, result.reached_goal = stalled, reached
        getattr(job.handle, how)(result, text)

    def _follow_gripper(self, job: _GripperJob) -> tuple[str, bool, bool, str]:
        """How the goal ends: (the goal handle's method, stalled, reached_goal, the status text)."""
        if job.refused is not None:
            self.log(f"refused a goal on {self.config.gripper_action}: {job.refused}")
            return "set_aborted", False, False, job.refused
        watch = GripperWatch(job.goal, time.monotonic())
        while True:
            ticked = self.arm.wait_tick(TICK_TIMEOUT)
            with self._lock:
                preempted, canceling = job.preempted, job.canceling
                if (preempted or canceling) and job is self._active_gripper:
                    self._active_gripper = None
            if preempted:
                return "set_canceled", False, False, "preempted by a new goal"
            if canceling:
                return "set_canceled", False, False, "canceled: the gripper holds where it is"
            if self._closed.is_set() or not ticked:
                return "set_aborted", False, False, "the simulator stopped stepping the arm"
            s = self.arm.gripper_state()
            ended = watch.update(time.monotonic(), s.position, s.velocity, s.moving)
            if ended is not None:
                with self._lock:
                    if job is self._active_gripper:
                        self._active_gripper = None
                reached, stalled = ended
                return "set_succeeded", stalled, reached, "stalled" if stalled else "reached its goal"
