"""ROS for robokin: the plumbing shared by the ``ros1`` and ``ros2`` backends and by ``sim serve``.

Nothing here imports ``rospy`` or ``rclpy`` at import time: :mod:`robokin.ros.ros1` and
:mod:`robokin.ros.ros2` do, inside their functions, and only when a backend or the server opens
them. The rest is plain Python:

- :mod:`robokin.ros.messages`: the few message shapes robokin uses, as plain tuples, so that the
  backends and the server are written once for both ROS versions;
- :mod:`robokin.ros.config`: which ROS names (joints, topics, services) a robot answers to, from
  its robot file's ``[hardware.ros]`` table and the caller's options;
- :mod:`robokin.ros.transport`: the small interface each ROS version implements;
- :mod:`robokin.ros.simarm`: the MuJoCo arm stepped in real time, as a ROS controller drives one;
- :mod:`robokin.ros.serve`: that arm served as a ROS robot (``python -m robokin.ros.serve``).
"""
