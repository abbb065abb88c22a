"""The ``ros1`` backend: an arm behind ROS 1 (rospy), e.g. ROBOTIS's Noetic controller.

By default it commands the arm through ROBOTIS's ``/goal_joint_space_path`` and
``/goal_tool_control`` services (``command="service"``), as the original project did; with
``command="topic"`` it sends ``trajectory_msgs/JointTrajectory`` messages to
``trajectory_topic`` (default ``/arm_controller/command``, a ``joint_trajectory_controller``'s).

``rospy`` comes from Debian's packages (``python3-rospy``, ``python3-sensor-msgs``,
``python3-trajectory-msgs``, ``python3-genpy``, ``python3-genmsg``), built for
``/usr/bin/python3``: use a venv made from it with ``--system-site-packages``. One process has one
ROS 1 node, on one master (``ROS_MASTER_URI``); it listens on 127.0.0.1 unless ``ROS_HOSTNAME``
or ``ROS_IP`` says otherwise.
"""

from __future__ import annotations

from robokin.backends.ros.base import RosBackend


class Ros1Backend(RosBackend):
    """An arm behind ROS 1; options as :class:`~robokin.backends.ros.base.RosBackend`."""

    name = "ros1"
    version = 1
