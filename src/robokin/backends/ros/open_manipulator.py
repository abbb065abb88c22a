"""ROBOTIS's ``open_manipulator_msgs/SetJointPosition`` service (ROS 1 Noetic), built at run time.

No Debian package ships ``open_manipulator_msgs``, so robokin writes the definition from its
published fields and has ``genmsg`` and ``genpy`` (which come with ``rospy``) make the Python
classes when the ROS 1 transport first needs them. The MD5 sum that ROS 1 compares when a client
connects follows from the text, and equals ROBOTIS's (:data:`SET_JOINT_POSITION_MD5`), so
robokin's client talks to ROBOTIS's controller and ROBOTIS's tools talk to ``sim serve``.
"""

from __future__ import annotations

import functools
from typing import Any

from robokin import extras

PACKAGE = "open_manipulator_msgs"

#: ``open_manipulator_msgs/msg/JointPosition.msg``
JOINT_POSITION_MSG = """\
string[]   joint_name
float64[]  position
float64    max_accelerations_scaling_factor
float64    max_velocity_scaling_factor
"""

#: ``open_manipulator_msgs/srv/SetJointPosition.srv``: request, ``---``, response
SET_JOINT_POSITION_REQUEST = """\
string planning_group
JointPosition joint_position
float64 path_time
"""
SET_JOINT_POSITION_RESPONSE = """\
bool is_planned
"""

#: the service's MD5 sum as ROBOTIS's generated code states it
SET_JOINT_POSITION_MD5 = "a524a493b17854dbb5e253d2e23c3001"

_SEPARATOR = "\n" + "=" * 80 + "\n"


@functools.cache
def set_joint_position() -> Any:
    """The ``open_manipulator_msgs/SetJointPosition`` service class for ``rospy`` (built once).

    It has what ``rospy.Service`` and ``rospy.ServiceProxy`` need: ``_type``, ``_md5sum``,
    ``_request_class`` and ``_response_class``.
    """
    genmsg = extras.require("genmsg", "ROBOTIS's services", "ros1")
    extras.require("genmsg.gentools", "ROBOTIS's services", "ros1")
    extras.require("genmsg.msg_loader", "ROBOTIS's services", "ros1")
    generate_dynamic = extras.require("genpy.dynamic", "ROBOTIS's services", "ros1").generate_dynamic
    service = f"{PACKAGE}/SetJointPosition"
    joint_position = f"{PACKAGE}/JointPosition"
    context = genmsg.msg_loader.MsgContext.create_default()
    context.register(
        joint_position, genmsg.msg_loader.load_msg_from_string(context, JOINT_POSITION_MSG, joint_position)
    )
    spec = genmsg.msg_loader.load_srv_from_string(
        context, SET_JOINT_POSITION_REQUEST + "---\n" + SET_JOINT_POSITION_RESPONSE, service
    )
    md5 = genmsg.gentools.compute_md5(context, spec)
    request_type, response_type = service + "Request", service + "Response"
    request = generate_dynamic(
        request_type, SET_JOINT_POSITION_REQUEST + _SEPARATOR + f"MSG: {joint_position}\n" + JOINT_POSITION_MSG
    )[request_type]
    response = generate_dynamic(response_type, SET_JOINT_POSITION_RESPONSE)[response_type]
    return type(
        "SetJointPosition",
        (),
        {"_type": service, "_md5sum": md5, "_request_class": request, "_response_class": response},
    )
