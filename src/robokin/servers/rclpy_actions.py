"""The served simulator's controllers as ROS 2 actions (rclpy and control_msgs imported here only,
when they open): ``control_msgs/action/FollowJointTrajectory`` on the arm's action
(``/arm_controller/follow_joint_trajectory``) and ``control_msgs/action/GripperCommand`` on the
gripper's (``/gripper_controller/gripper_cmd``), following the rules of
:mod:`robokin.servers.trajectory_goals` on a :class:`~robokin.servers.simarm.SimArm`.

The goals are kept and watched by :class:`~robokin.servers.action_jobs.ActionJobs`, as on ROS 1;
this module is rclpy's side of it: the action servers, on a node of their own
(:class:`~robokin.servers.rclpy_node.RclpyNode`) whose executor runs each goal's watch, the goal
handles and the messages. A running goal's feedback is published at
:data:`~robokin.servers.action_jobs.FEEDBACK_RATE` Hz; a preempted goal ends aborted
(INVALID_GOAL, "preempted by a new goal"), as ros2_control's does. Needs the interfaces of
``robokin ros build-interfaces``.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

from robokin.backends.ros.config import RosConfig
from robokin.backends.ros.messages import INVALID_GOAL, TrajectoryGoal
from robokin.servers.action_jobs import ActionJobs, ArmProgress, End, plain_goal
from robokin.servers.rclpy_node import RclpyNode, interfaces
from robokin.servers.simarm import SimArm
from robokin.servers.trajectory_goals import GoalError, Tolerances

#: what the actions need, as the error says
WHAT = "the served simulator's ROS 2 actions"


def _seconds(duration: Any) -> float:
    return float(duration.sec) + float(duration.nanosec) * 1e-9


def _duration(cls: Any, seconds: float) -> Any:
    ns = max(0, round(seconds * 1e9))
    return cls(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def trajectory_goal(goal: Any) -> TrajectoryGoal:
    """A ``FollowJointTrajectory.Goal`` as robokin's plain :class:`TrajectoryGoal`."""
    if len(goal.multi_dof_trajectory.points) or len(goal.multi_dof_trajectory.joint_names):
        raise GoalError(INVALID_GOAL, "the goal has a multi-DOF trajectory; this arm follows joint trajectories only")
    return plain_goal(goal, _seconds)


def _await_cancel(handle: Any, timeout: float = 2.0) -> None:
    """Wait until rclpy has moved a goal whose cancel was accepted to CANCELING (it does so once
    the cancel callback has returned), so that it may be marked canceled."""
    deadline = time.monotonic() + timeout
    while not handle.is_cancel_requested and time.monotonic() < deadline:
        time.sleep(0.005)  # a few ms: rclpy's state change after the callback returns


def _end(handle: Any, end: End) -> None:
    """End the goal of ``handle`` as ``end`` says (a preempted goal is aborted, as upstream's)."""
    if end is End.CANCELED:
        _await_cancel(handle)
        handle.canceled()
    elif end is End.SUCCEEDED:
        handle.succeed()
    else:
        handle.abort()


def _key(handle: Any) -> bytes:
    return bytes(handle.goal_id.uuid)


class SimActions:
    """The FollowJointTrajectory and GripperCommand action servers of one served arm.

    ``arm``, ``config``, ``defaults`` and ``log`` are :class:`~robokin.servers.action_jobs.ActionJobs`'s.

    Parameters
    ----------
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
        self._jobs = ActionJobs(arm, config, defaults, log, trajectory_goal)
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
        self._jobs.take_arm_goal(_key(handle), handle.request)
        handle.execute()

    def _cancel_arm(self, handle: Any) -> Any:
        self._jobs.cancel_arm_goal(_key(handle))
        return self._CancelResponse.ACCEPT

    def _execute_arm(self, handle: Any) -> Any:
        def feedback(progress: ArmProgress) -> None:
            fb = progress.fill(self._FJT.Feedback(), self._Point, lambda t: _duration(self._Duration, t))
            fb.index = progress.index
            handle.publish_feedback(fb)

        ending = self._jobs.run_arm_goal(_key(handle), feedback, lambda: bool(handle.is_cancel_requested))
        _end(handle, ending.end)
        result = self._FJT.Result()
        result.error_code, result.error_string = ending.code, ending.text
        return result

    # ------------------------------------------------------------------ the gripper
    def _accept_gripper(self, handle: Any) -> None:
        self._jobs.take_gripper_goal(_key(handle), handle.request.command)
        handle.execute()

    def _cancel_gripper(self, handle: Any) -> Any:
        self._jobs.cancel_gripper_goal(_key(handle))
        return self._CancelResponse.ACCEPT

    def _execute_gripper(self, handle: Any) -> Any:
        ending = self._jobs.run_gripper_goal(_key(handle), lambda: bool(handle.is_cancel_requested))
        result = self._Gripper.Result()
        result.position, result.effort = ending.position, ending.effort
        result.stalled, result.reached_goal = ending.stalled, ending.reached
        _end(handle, ending.end)
        return result
