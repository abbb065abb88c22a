"""The served simulator's controllers as ROS 1 actions (rospy and actionlib imported here only,
when they open): ``control_msgs/FollowJointTrajectoryAction`` on the arm's action
(``/arm_controller/follow_joint_trajectory``) and ``control_msgs/GripperCommandAction`` on the
gripper's (``/gripper_controller/gripper_cmd``), following the rules of
:mod:`robokin.servers.trajectory_goals` on a :class:`~robokin.servers.simarm.SimArm`, as
:mod:`robokin.servers.rclpy_actions` does on ROS 2 (both through
:class:`~robokin.servers.action_jobs.ActionJobs`, which keeps and watches the goals).

They are Debian's ``actionlib`` servers (``python3-actionlib``) with the message classes of
:mod:`robokin.backends.ros.control_msgs1`, on the node of the process (rospy has one). A goal is
checked when it arrives (on actionlib's thread) and, when the arm takes it, watched by a thread
of its own at every tick of the arm; its feedback is published at
:data:`~robokin.servers.action_jobs.FEEDBACK_RATE` Hz.

As ROS 1's ``joint_trajectory_controller`` does, a new goal preempts the running one, which ends
PREEMPTED ("preempted by a new goal"), and a cancel ends the goal PREEMPTED with the arm holding
where it is; a refused goal is accepted and then aborted with its code and one sentence (upstream
rejects some of them with the sentence in the status text only), leaving the running goal alone.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Any

from robokin import extras
from robokin.backends.ros import control_msgs1
from robokin.backends.ros.config import RosConfig
from robokin.backends.ros.messages import TrajectoryGoal
from robokin.backends.ros.rospy_io import ACTIONLIB_HINT
from robokin.servers.action_jobs import ActionJobs, ArmProgress, End, plain_goal
from robokin.servers.simarm import SimArm
from robokin.servers.trajectory_goals import Tolerances

#: what the actions need, as the error says
WHAT = "the served simulator's ROS 1 actions"

#: the goal handle's method that ends a goal as it ended (a preempted or canceled goal is PREEMPTED)
ENDS = {
    End.SUCCEEDED: "set_succeeded",
    End.ABORTED: "set_aborted",
    End.CANCELED: "set_canceled",
    End.PREEMPTED: "set_canceled",
}


def trajectory_goal(goal: Any) -> TrajectoryGoal:
    """A ``control_msgs/FollowJointTrajectoryGoal`` as robokin's plain :class:`TrajectoryGoal`."""
    return plain_goal(goal, lambda d: float(d.to_sec()))


def _key(handle: Any) -> str:
    return str(handle.get_goal_id().id)


class SimActions1:
    """The FollowJointTrajectory and GripperCommand action servers of one served arm, on ROS 1:
    ``arm``, ``config``, ``defaults`` and ``log`` are :class:`~robokin.servers.action_jobs.ActionJobs`'s.

    The process's ROS 1 node must be running (the server's transport starts it).
    """

    def __init__(self, arm: SimArm, config: RosConfig, defaults: Tolerances, log: Callable[[str], None]) -> None:
        self.arm, self.config, self.defaults, self.log = arm, config, defaults, log
        actionlib = extras.require("actionlib", WHAT, "ros1", hint=ACTIONLIB_HINT)
        self._rospy = extras.require("rospy", WHAT, "ros1")
        self._fjt, self._gripper = control_msgs1.follow_joint_trajectory(), control_msgs1.gripper_command()
        self._jobs = ActionJobs(arm, config, defaults, log, trajectory_goal)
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
        self._jobs.close()
        for server in self._servers:
            server.stop()

    # ------------------------------------------------------------------ the arm
    def _goal_arm(self, handle: Any) -> None:
        """Check the goal (on actionlib's thread, so goals are taken in the order they come), let
        the arm take it, preempting the running one, and watch it from a thread of its own."""
        handle.set_accepted("")
        self._jobs.take_arm_goal(_key(handle), handle.get_goal())
        threading.Thread(target=self._watch_arm, args=(handle,), name="robokin arm goal", daemon=True).start()

    def _cancel_arm(self, handle: Any) -> None:
        self._jobs.cancel_arm_goal(_key(handle))

    def _watch_arm(self, handle: Any) -> None:
        rospy = self._rospy

        def feedback(progress: ArmProgress) -> None:
            fb = self._fjt.feedback()
            fb.header.stamp = rospy.Time.now()
            handle.publish_feedback(progress.fill(fb, self._fjt.point, rospy.Duration.from_sec))

        ending = self._jobs.run_arm_goal(_key(handle), feedback)
        result = self._fjt.result()
        result.error_code, result.error_string = ending.code, ending.text
        # outside any lock of ours: actionlib takes its own (its callbacks hold it while taking ours)
        getattr(handle, ENDS[ending.end])(result, ending.text)

    # ------------------------------------------------------------------ the gripper
    def _goal_gripper(self, handle: Any) -> None:
        handle.set_accepted("")
        self._jobs.take_gripper_goal(_key(handle), handle.get_goal().command)
        threading.Thread(target=self._watch_gripper, args=(handle,), name="robokin gripper goal", daemon=True).start()

    def _cancel_gripper(self, handle: Any) -> None:
        self._jobs.cancel_gripper_goal(_key(handle))

    def _watch_gripper(self, handle: Any) -> None:
        ending = self._jobs.run_gripper_goal(_key(handle))
        result = self._gripper.result()
        result.position, result.effort = ending.position, ending.effort
        result.stalled, result.reached_goal = ending.stalled, ending.reached
        getattr(handle, ENDS[ending.end])(result, ending.text)
