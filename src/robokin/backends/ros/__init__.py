"""The ROS backends: ``ros1`` (:class:`~robokin.backends.ros.ros1.Ros1Backend`, on rospy) and
``ros2`` (:class:`~robokin.backends.ros.ros2.Ros2Backend`, on rclpy).

Importing this package imports neither ROS: each backend's ROS library is imported when it
connects. See :mod:`robokin.backends.ros.base` for how they command and read the arm.
"""
