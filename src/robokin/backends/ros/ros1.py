"""The ``ros1`` backend: an arm behind ROS 1 (rospy), e.g. ROBOTIS's Noetic controller or a
ros_control ``joint_trajectory_controller`` (Gazebo, MoveIt).

With ``command="auto"`` (the default) it asks the master what the arm offers and uses the best:
``control_msgs/FollowJointTrajectoryAction`` goals to ``/arm_controller/follow_joint_trajectory``
(and ``control_msgs/GripperCommandAction`` goals to ``/gripper_controller/gripper_cmd`` where that
is offered) through actionlib; else ROBOTIS's ``/goal_joint_space_path`` and ``/goal_tool_control``
services, as the original project did; else ``trajectory_msgs/JointTrajectory`` messages to
``trajectory_topic`` (default ``/arm_controller/command``). ``command="action"``, ``"service"`` or
``"topic"`` chooses (:attr:`~robokin.backends.ros.base.RosBackend.via` says what is used).

``rospy`` and ``actionlib`` come from Debian's packages (``python3-rospy``, ``python3-sensor-msgs``,
``python3-trajectory-msgs``, ``python3-genpy``, ``python3-genmsg``, ``python3-actionlib``,
``python3-actionlib-msgs``), built for ``/usr/bin/python3``: use a venv made from it with
``--system-site-packages``; ``control_msgs`` is built at run time
(:mod:`~robokin.backends.ros.control_msgs1`). One process has one
ROS 1 node, on one master (``ROS_MASTER_URI``); it listens on 127.0.0.1 unless ``ROS_HOSTNAME``
or ``ROS_IP`` says otherwise.

One process at a time drives a controller of a master: the lock is keyed by the master's URI
(``localhost`` counts as ``127.0.0.1``, the port defaults to 11311) and the controller's name
(the ``joint_path_service`` with ``command="service"``, else the ``trajectory_topic``).
"""

from __future__ import annotations

from urllib.parse import urlsplit

from robokin.backends.ros.base import RosBackend

#: the port of a ROS_MASTER_URI that gives none
DEFAULT_MASTER_PORT = 11311


def master_key(uri: str) -> str:
    """``uri`` in one spelling per master: ``http://localhost:11311/`` -> ``http://127.0.0.1:11311``
    (anything that is not an ``http://host:port`` address is kept as it is)."""
    try:
        parts = urlsplit(uri.strip())
        host, port = (parts.hostname or "").lower(), parts.port or DEFAULT_MASTER_PORT
    except ValueError:
        return uri
    if parts.scheme != "http" or not host:
        return uri
    host = "127.0.0.1" if host == "localhost" else host
    return f"http://[{host}]:{port}" if ":" in host else f"http://{host}:{port}"


class Ros1Backend(RosBackend):
    """An arm behind ROS 1; options as :class:`~robokin.backends.ros.base.RosBackend`."""

    name = "ros1"
    version = 1

    def graph(self) -> str:
        """``"the master http://HOST:PORT"``: the master this process's node uses (ROS_MASTER_URI)."""
        from robokin.backends.ros.rospy_io import master_uri  # no rospy: that is imported when the node starts

        return f"the master {master_key(master_uri())}"
