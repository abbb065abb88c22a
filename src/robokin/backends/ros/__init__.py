"""The ROS backends and their ROS plumbing.

The backends: ``ros1`` (:class:`~robokin.backends.ros.ros1.Ros1Backend`, on rospy) and ``ros2``
(:class:`~robokin.backends.ros.ros2.Ros2Backend`, on rclpy), both a
:class:`~robokin.backends.ros.base.RosBackend` (see it for how they command and read the arm).

The plumbing, shared with what serves ROS (:mod:`robokin.servers`), written once for both versions:

- :mod:`~robokin.backends.ros.messages`: the few message shapes robokin uses, as plain tuples;
- :mod:`~robokin.backends.ros.config`: which ROS names (joints, topics, services) a robot answers to,
  from its robot file's ``[hardware.ros]`` table and the caller's options;
- :mod:`~robokin.backends.ros.transport`: the small interface each ROS version implements, and
  :func:`~robokin.backends.ros.transport.open_transport`;
- :mod:`~robokin.backends.ros.rospy_io` and :mod:`~robokin.backends.ros.rclpy_io`: that interface on
  rospy (ROS 1) and on rclpy (ROS 2);
- :mod:`~robokin.backends.ros.open_manipulator`: ROBOTIS's ``SetJointPosition`` service type, built at
  run time (ROS 1);
- :mod:`~robokin.backends.ros.control_msgs1`: control_msgs' FollowJointTrajectory and GripperCommand
  actions, built at run time (ROS 1);
- :mod:`~robokin.backends.ros.states`: the joint states a backend watches.

Importing this package imports neither ROS: ``rospy`` or ``rclpy`` is imported when a transport opens.
"""
