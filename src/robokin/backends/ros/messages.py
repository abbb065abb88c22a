"""The ROS messages robokin sends and receives, as plain immutable tuples.

Each ROS version's transport (:mod:`robokin.backends.ros.rospy_io`, :mod:`robokin.backends.ros.rclpy_io`)
converts between these and its own message classes, so that everything above it is written once:

============================  ======================================================
this                          ROS type
============================  ======================================================
:class:`JointStateMsg`        ``sensor_msgs/JointState``
:class:`TrajectoryMsg`        ``trajectory_msgs/JointTrajectory``
:class:`TrajectoryPoint`      ``trajectory_msgs/JointTrajectoryPoint``
:class:`JointPathRequest`     ``open_manipulator_msgs/SetJointPosition`` (request; ROS 1)
:class:`JointToleranceMsg`    ``control_msgs/JointTolerance``
:class:`TrajectoryGoal`       ``control_msgs/action/FollowJointTrajectory`` (goal)
:class:`TrajectoryFeedback`   its feedback
:class:`ActionResult`         its result, with the goal's final status
:class:`GripperGoal`          ``control_msgs/action/GripperCommand`` (goal)
:class:`GripperResult`        its result, with the goal's final status
============================  ======================================================

Values are SI: rad or m, rad/s or m/s, seconds.
"""

from __future__ import annotations

from typing import NamedTuple


class JointStateMsg(NamedTuple):
    """One ``sensor_msgs/JointState``.

    Attributes
    ----------
    names : tuple of str
    position : tuple of float
        One per name.
    velocity : tuple of float
        One per name, or empty when the publisher sends none.
    stamp : float
        The header's time (s since the epoch; 0 when the publisher leaves it unset).
    """

    names: tuple[str, ...]
    position: tuple[float, ...]
    velocity: tuple[float, ...] = ()
    stamp: float = 0.0


class TrajectoryPoint(NamedTuple):
    """One ``trajectory_msgs/JointTrajectoryPoint``: where the joints are ``time_from_start`` s
    after the trajectory starts (``velocities`` may be empty)."""

    positions: tuple[float, ...]
    velocities: tuple[float, ...]
    time_from_start: float


class TrajectoryMsg(NamedTuple):
    """One ``trajectory_msgs/JointTrajectory``, starting when it arrives (header stamp 0).

    A trajectory with no points tells a joint-trajectory controller to stop and hold where the
    arm is, as ROS 1's and ROS 2's ``joint_trajectory_controller`` do.
    """

    joint_names: tuple[str, ...]
    points: tuple[TrajectoryPoint, ...]


class JointPathRequest(NamedTuple):
    """The request of ROBOTIS's ``open_manipulator_msgs/SetJointPosition`` service (Noetic),
    used by ``/goal_joint_space_path`` (joints) and ``/goal_tool_control`` (the gripper).

    The response is one bool, ``is_planned``.
    """

    planning_group: str
    joint_names: tuple[str, ...]
    positions: tuple[float, ...]
    path_time: float
    max_accelerations_scaling_factor: float = 0.0
    max_velocity_scaling_factor: float = 0.0


# ---------------------------------------------------------------------- actions (control_msgs)
#: ``control_msgs/action/FollowJointTrajectory``'s result codes
SUCCESSFUL = 0
INVALID_GOAL = -1
INVALID_JOINTS = -2
OLD_HEADER_TIMESTAMP = -3
PATH_TOLERANCE_VIOLATED = -4
GOAL_TOLERANCE_VIOLATED = -5
#: each code's name, as control_msgs spells it
RESULT_CODES = {
    SUCCESSFUL: "SUCCESSFUL",
    INVALID_GOAL: "INVALID_GOAL",
    INVALID_JOINTS: "INVALID_JOINTS",
    OLD_HEADER_TIMESTAMP: "OLD_HEADER_TIMESTAMP",
    PATH_TOLERANCE_VIOLATED: "PATH_TOLERANCE_VIOLATED",
    GOAL_TOLERANCE_VIOLATED: "GOAL_TOLERANCE_VIOLATED",
}

#: the final states of an action goal (``action_msgs/GoalStatus``), and "rejected" for a goal the
#: server did not accept
STATUSES = ("succeeded", "aborted", "canceled", "rejected")


class JointToleranceMsg(NamedTuple):
    """One ``control_msgs/JointTolerance``: 0 keeps the controller's default, -1 lifts it, a
    positive value is the tolerance (rad or m, per second, per second squared)."""

    name: str
    position: float = 0.0
    velocity: float = 0.0
    acceleration: float = 0.0


class TrajectoryGoal(NamedTuple):
    """The goal of ``control_msgs/action/FollowJointTrajectory`` (joint trajectories only).

    ``start`` is the trajectory's header stamp (s since the epoch; 0: when it arrives);
    ``goal_time_tolerance`` is s (0: the controller's default)."""

    trajectory: TrajectoryMsg
    path_tolerance: tuple[JointToleranceMsg, ...] = ()
    goal_tolerance: tuple[JointToleranceMsg, ...] = ()
    goal_time_tolerance: float = 0.0
    start: float = 0.0


class TrajectoryFeedback(NamedTuple):
    """FollowJointTrajectory's feedback: where the controller wants the joints, where they are,
    and ``error`` = desired - actual, each a point whose ``time_from_start`` is the time into the
    trajectory."""

    joint_names: tuple[str, ...]
    desired: TrajectoryPoint
    actual: TrajectoryPoint
    error: TrajectoryPoint


class ActionResult(NamedTuple):
    """How a FollowJointTrajectory goal ended: ``status`` (one of :data:`STATUSES`), the result's
    ``error_code`` (:data:`RESULT_CODES`) and ``error_string``."""

    status: str
    error_code: int = SUCCESSFUL
    error_string: str = ""


class GripperGoal(NamedTuple):
    """The goal of ``control_msgs/action/GripperCommand``: ``position`` (m) and ``max_effort``
    (N; 0 or less: no limit)."""

    position: float
    max_effort: float = 0.0


class GripperResult(NamedTuple):
    """How a GripperCommand goal ended: ``status`` (one of :data:`STATUSES`) and the result's
    fields (``position`` m, ``effort`` N, ``stalled``, ``reached_goal``)."""

    status: str
    position: float = 0.0
    effort: float = 0.0
    stalled: bool = False
    reached_goal: bool = False
