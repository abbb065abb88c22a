"""What robokin serves on ROS, above the backends (servers import backends, never the reverse):

- :mod:`robokin.servers.simarm`: the MuJoCo arm stepped in real time, as a ROS controller drives one;
- :mod:`robokin.servers.simulator`: that arm served as a ROS robot, with ROBOTIS's topics and (ROS 1)
  its controller's services (``robokin sim serve``, ``python -m robokin.servers.simulator``);
- :mod:`robokin.servers.kinematics`: robokin's solvers as the original project's ROS 1 kinematics
  services (``robokin ros kinematics --ros1``).
- :mod:`robokin.servers.serving`: what both do to serve until stopped (an event, or SIGINT/SIGTERM).

They talk ROS through the backends' plumbing (:mod:`robokin.backends.ros`: transports, messages,
names). Nothing here imports ``rospy``, ``rclpy`` or ``mujoco`` at import time.
"""
