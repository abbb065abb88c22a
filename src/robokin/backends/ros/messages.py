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
