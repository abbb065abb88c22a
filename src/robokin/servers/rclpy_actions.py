"""The served simulator's controllers as ROS 2 actions (rclpy and control_msgs imported here only,
when they open): ``control_msgs/action/FollowJointTrajectory`` on the arm's action
(``/arm_controller/follow_joint_trajectory``) and ``control_msgs/action/GripperCommand`` on the
gripper's (``/gripper_controller/gripper_cmd``), following the rules of
:mod:`robokin.servers.trajectory_goals` on a :class:`~robokin.servers.simarm.SimArm`.

The action servers live on a node of their own (:class:`~robokin.servers.rclpy_node.RclpyNode`);
each running goal is watched at every tick of the arm, and its feedback is published at
:data:`FEEDBACK_RATE` Hz. Needs the interfaces of ``robokin ros build-interfaces``.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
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
from robokin.servers.rclpy_node import RclpyNode, interfaces
from robokin.servers.simarm import SimArm
from robokin.servers.trajectory_goals import (
    GoalError,
    GripperWatch,
    Tolerances,
    check_goal,
    judge,
)

#: feedback messages per second of a running goal
FEEDBACK_RATE = 25.0
#: seconds a goal's watch waits for the arm's next tick before giving up (the arm stopped)
TICK_TIMEOUT = 5.0
#: what the actions need, as the error says
WHAT = "the served simulator's ROS 2 actions"


def _seconds(duration: Any) -> float:
    return float(duration.sec) + float(duration.nanosec) * 1e-9


def _duration(cls: Any, seconds: float) -> Any:
    ns = max(0, round(seconds * 1e9))
    return cls(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def trajectory_goal(goal: Any) -> TrajectoryGoal:
    """A ``FollowJointTrajectory.Goal`` as robokin's plain :class:`TrajectoryGoal`."""
    traj = goal.trajectory
    if len(goal.multi_dof_trajectory.points) or len(goal.multi_dof_trajectory.joint_names):
        raise GoalError(INVALID_GOAL, "the goal has a multi-DOF trajectory; this arm follows joint trajectories only")
    points = tuple(
        TrajectoryPoint(tuple(p.positions), tuple(p.velocities), _seconds(p.time_from_start)) for p in traj.points
    )

    def tolerances(entries: Any) -> tuple[JointToleranceMsg, ...]:
        return tuple(JointToleranceMsg(t.name, t.position, t.velocity, t.acceleration) for t in entries)

    return TrajectoryGoal(
        TrajectoryMsg(tuple(traj.joint_names), points),
        tolerances(goal.path_tolerance),
        tolerances(goal.goal_tolerance),
        _seconds(goal.goal_time_tolerance),
        _seconds(traj.header.stamp),
    )


def _await_cancel(handle: Any, timeout: float = 2.0) -> None:
    """Wait until rclpy has moved a goal whose cancel was accepted to CANCELING (it does so once
    the cancel callback has returned), so that it may be marked canceled."""
    deadline = time.monotonic() + timeout
    while not handle.is_cancel_requested and time.monotonic() < deadline:
        time.sleep(0.005)  # a few ms: rclpy's state change after the callback returns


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


class SimActions:
    """The FollowJointTrajectory and GripperCommand action servers of one served arm.

    Parameters
    ----------
    arm : SimArm
    config : RosConfig
        The ROS names (``trajectory_action``, ``gripper_action``, the joints).
    defaults : Tolerances
        The arm controller's default tolerances.
    log : callable
        Receives one line per refused or failed goal.
    context : rclpy Context, optional
        The rclpy context (DDS participant) to join: the one of the server's topics, so that a
        client discovers the topics and the actions together.
    """

    def __init__(
        self,
        arm: SimArm,
        config: RosConfig,
        defaults: Tolerances,
        log: Callable[[str], None],
        *,
        context: Any = None,
    ) -> None:
        self.arm, self.config, self.defaults, self.log = arm, config, defaults, log
        control = interfaces("control_msgs.action", WHAT)
        action = interfaces("rclpy.action", WHAT)
        groups = interfaces("rclpy.callback_groups", WHAT)
        self._FJT, self._Gripper = control.FollowJointTrajectory, control.GripperCommand
        self._Duration = interfaces("builtin_interfaces.msg", WHAT).Duration
        self._Point = interfaces("trajectory_msgs.msg", WHAT).JointTrajectoryPoint
        self._GoalResponse, self._CancelResponse = action.GoalResponse, action.CancelResponse
        self._lock = threading.Lock()
        self._arm_jobs: dict[bytes, _ArmJob] = {}
        self._active_arm: _ArmJob | None = None
        self._gripper_jobs: dict[bytes, _GripperJob] = {}
        self._active_gripper: _GripperJob | None = None
        self._node = RclpyNode("robokin_sim_controllers", what=WHAT, threads=8, context=context)
        group = groups.ReentrantCallbackGroup()
        try:
            node = self._node.node
            self._servers = [
                action.ActionServer(
                    node,
                    self._FJT,
                    config.trajectory_action,
                    self._execute_arm,
                    callback_group=group,
                    goal_callback=lambda goal: self._GoalResponse.ACCEPT,
                    handle_accepted_callback=self._accept_arm,
                    cancel_callback=self._cancel_arm,
                )
            ]
            if config.gripper_joint is not None:
                self._servers.append(
                    action.ActionServer(
                        node,
                        self._Gripper,
                        config.gripper_action,
                        self._execute_gripper,
                        callback_group=group,
                        goal_callback=lambda goal: self._GoalResponse.ACCEPT,
                        handle_accepted_callback=self._accept_gripper,
                        cancel_callback=self._cancel_gripper,
                    )
                )
        except BaseException:
            self._node.close()
            raise

    def close(self) -> None:
        for server in self._servers:
            server.destroy()
        self._node.close()

    # ------------------------------------------------------------------ the arm
    def _accept_arm(self, handle: Any) -> None:
        """Check the goal and, when the arm takes it, preempt the running one (in the executor)."""
        job = _ArmJob()
        try:
            checked = check_goal(self.config.joints, self.defaults, trajectory_goal(handle.request), time.time())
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
            self._arm_jobs[bytes(handle.goal_id.uuid)] = job
        handle.execute()

    def _cancel_arm(self, handle: Any) -> Any:
        with self._lock:
            job = self._arm_jobs.get(bytes(handle.goal_id.uuid))
            if job is not None and job is self._active_arm:
                job.canceling = True
                if self.arm.desired().serial == job.serial:
                    self.arm.hold()  # at once, as the controller does; the goal's watch ends it
        return self._CancelResponse.ACCEPT

    def _point(self, q: Array, qd: Array, t: float) -> Any:
        return self._Point(positions=q.tolist(), velocities=qd.tolist(), time_from_start=_duration(self._Duration, t))

    def _execute_arm(self, handle: Any) -> Any:
        result = self._FJT.Result()
        key = bytes(handle.goal_id.uuid)
        with self._lock:
            job = self._arm_jobs.get(key) or _ArmJob(GoalError(INVALID_GOAL, "unknown goal"))
        try:
            return self._watch_arm(handle, job, result)
        finally:
            with self._lock:
                self._arm_jobs.pop(key, None)

    def _watch_arm(self, handle: Any, job: _ArmJob, result: Any) -> Any:
        where = self.config.trajectory_action

        def end(code: int, text: str, how: Callable[[], None]) -> Any:
            how()
            result.error_code, result.error_string = code, text
            return result

        if job.refused is not None:
            self.log(f"refused a goal on {where}: {job.refused.text}")
            return end(job.refused.code, job.refused.text, handle.abort)
        assert job.tolerances is not None and job.times is not None
        joints = self.config.joints
        period, shown = 1.0 / FEEDBACK_RATE, 0.0
        while True:
            ticked = self.arm.wait_tick(TICK_TIMEOUT)
            with self._lock:
                preempted = job.preempted
                desired, state = self.arm.sample()
                if desired.serial != job.serial and not preempted and job is self._active_arm:
                    self._active_arm = None
            if preempted:
                return end(INVALID_GOAL, "preempted by a new goal", handle.abort)
            if job.canceling or handle.is_cancel_requested:
                with self._lock:
                    if job is self._active_arm:
                        self._active_arm = None
                        if self.arm.desired().serial == job.serial:
                            self.arm.hold()
                _await_cancel(handle)
                return end(0, "canceled: the arm holds where it is", handle.canceled)
            if not ticked:
                return end(INVALID_GOAL, "the simulator stopped stepping the arm", handle.abort)
            if desired.serial != job.serial:
                text = f"replaced by a trajectory on {self.config.trajectory_topic}; the arm follows that one"
                return end(INVALID_GOAL, text, handle.abort)
            now = time.monotonic()
            if now - shown >= period:
                shown = now
                self._arm_feedback(handle, joints, desired, state.q, state.qd, job.times)
            verdict = judge(joints, job.tolerances, desired, state.q, state.qd)
            if verdict is None:
                continue
            with self._lock:
                if job is self._active_arm:
                    self._active_arm = None
                    if not verdict.succeeded:
                        self.arm.hold()
            self._arm_feedback(handle, joints, desired, state.q, state.qd, job.times)
            if verdict.succeeded:
                return end(verdict.code, verdict.text, handle.succeed)
            self.log(f"aborted a goal on {where}: {verdict.text}")
            return end(verdict.code, verdict.text, handle.abort)

    def _arm_feedback(self, handle: Any, joints: Any, desired: Any, q: Array, qd: Array, times: Array) -> None:
        fb = self._FJT.Feedback()
        fb.joint_names = list(joints)
        t = desired.elapsed
        fb.desired = self._point(desired.q, desired.qd, t)
        fb.actual = self._point(q, qd, t)
        fb.error = self._point(desired.q - q, desired.qd - qd, t)
        fb.index = int(min(np.searchsorted(times, t, side="right"), len(times) - 1))
        handle.publish_feedback(fb)

    # ------------------------------------------------------------------ the gripper
    def _accept_gripper(self, handle: Any) -> None:
        command = handle.request.command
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
            self._gripper_jobs[bytes(handle.goal_id.uuid)] = job
        handle.execute()

    def _cancel_gripper(self, handle: Any) -> Any:
        with self._lock:
            job = self._gripper_jobs.get(bytes(handle.goal_id.uuid))
            if job is not None and job is self._active_gripper:
                job.canceling = True
                self.arm.gripper_hold()
        return self._CancelResponse.ACCEPT

    def _execute_gripper(self, handle: Any) -> Any:
        result = self._Gripper.Result()
        key = bytes(handle.goal_id.uuid)
        with self._lock:
            job = self._gripper_jobs.get(key) or _GripperJob("unknown goal")
        try:
            return self._watch_gripper(handle, job, result)
        finally:
            with self._lock:
                self._gripper_jobs.pop(key, None)

    def _watch_gripper(self, handle: Any, job: _GripperJob, result: Any) -> Any:
        where = self.config.gripper_action

        def end(how: Callable[[], None], *, stalled: bool = False, reached: bool = False) -> Any:
            s = self.arm.gripper_state()
            result.position, result.effort = s.position, s.effort
            result.stalled, result.reached_goal = stalled, reached
            how()
            return result

        if job.refused is not None:
            self.log(f"refused a goal on {where}: {job.refused}")
            return end(handle.abort)
        watch = GripperWatch(job.goal, time.monotonic())
        while True:
            ticked = self.arm.wait_tick(TICK_TIMEOUT)
            with self._lock:
                preempted = job.preempted
            if preempted or not ticked:
                return end(handle.abort)
            if job.canceling or handle.is_cancel_requested:
                with self._lock:
                    if job is self._active_gripper:
                        self._active_gripper = None
                _await_cancel(handle)
                return end(handle.canceled)
            s = self.arm.gripper_state()
            ended = watch.update(time.monotonic(), s.position, s.velocity, s.moving)
            if ended is not None:
                with self._lock:
                    if job is self._active_gripper:
                        self._active_gripper = None
                reached, stalled = ended
                return end(handle.succeed, stalled=stalled, reached=reached)
