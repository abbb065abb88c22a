"""What robokin serves on ROS, above the backends (servers import backends, never the reverse):

- :mod:`robokin.servers.simarm`: the MuJoCo arm stepped in real time, as a ROS controller drives one;
- :mod:`robokin.servers.simulator`: that arm served as a ROS robot, with ROBOTIS's topics, (ROS 1)
  its controller's services and (ROS 2) ros2_control's trajectory and gripper actions
  (``robokin sim serve``, ``python -m robokin.servers.simulator``);
- :mod:`robokin.servers.trajectory_goals`: the rules of those actions (which goals are refused,
  tolerances, when a goal has succeeded or failed), without ROS; :mod:`robokin.servers.action_jobs`
  keeps and watches the goals of both actions once, without ROS; :mod:`robokin.servers.rclpy_actions`
  offers them on ROS 2 and :mod:`robokin.servers.rospy_actions` through actionlib on ROS 1;
- :mod:`robokin.servers.kinematics`: robokin's solvers as the original project's kinematics
  services (``robokin ros kinematics --ros1|--ros2``).
- :mod:`robokin.servers.serving`: what both do to serve until stopped (an event, or SIGINT/SIGTERM).
- :mod:`robokin.servers.ros2_interfaces`: the ROS 2 interface packages no wheel ships
  (``control_msgs``' trajectory and gripper actions, ``robot_kinematics/srv/Transform``), built
  into the venv with the rosidl wheels (``robokin ros build-interfaces``);
- :mod:`robokin.servers.rclpy_node`: a ROS 2 node of a server's own, for its services and actions.

They talk ROS through the backends' plumbing (:mod:`robokin.backends.ros`: transports, messages,
names), and ROS 2 services through a node of their own. Nothing here imports ``rospy``, ``rclpy``
or ``mujoco`` at import time.
"""
