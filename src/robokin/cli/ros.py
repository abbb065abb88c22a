"""``robokin ros``: robokin's solvers offered as ROS services (``robokin ros kinematics --ros1``).

ROS is imported only when a subcommand runs, so this module loads without it.
"""

from __future__ import annotations

import argparse
from typing import Any

from robokin.cli import parse
from robokin.errors import BackendError, InputError


def register(sub: Any) -> None:
    p = sub.add_parser("ros", help="robokin's solvers as ROS services: kinematics")
    ros = p.add_subparsers(dest="ros_command", metavar="kinematics", parser_class=type(p))
    ros.required = True
    k = ros.add_parser(
        "kinematics",
        help="offer /kinematics/inverse_transformation and /kinematics/forward_transformation "
        "(robot_kinematics/Transform, as the original project did)",
    )
    which = k.add_mutually_exclusive_group(required=True)
    which.add_argument("--ros1", dest="ros", action="store_const", const=1, help="on ROS 1 (rospy; needs a master)")
    which.add_argument(
        "--ros2", dest="ros", action="store_const", const=2, help="on ROS 2: not available (no interface package)"
    )
    k.add_argument("--inverse-service", default=None, help="default: /kinematics/inverse_transformation")
    k.add_argument("--forward-service", default=None, help="default: /kinematics/forward_transformation")
    k.add_argument("--timeout", default="5", help="seconds to wait for the ROS master (default: 5)")
    k.set_defaults(run=cmd_ros_kinematics)


def cmd_ros_kinematics(args: argparse.Namespace) -> int:
    from robokin.servers import kinematics

    if args.ros != 1:
        raise BackendError(
            "the kinematics services are ROS 1 only: their robot_kinematics/Transform type has no ROS 2 "
            "interface package on PyPI; use --ros1"
        )
    timeout = parse.number(args.timeout, "--timeout")
    if timeout <= 0:
        raise InputError(f"--timeout must be a positive number of seconds, got {parse.shown(args.timeout)}")
    options: dict[str, Any] = {"timeout": timeout}
    for key in ("inverse_service", "forward_service"):
        value = getattr(args, key)
        if value is not None:
            if not value.strip():
                raise InputError(f"--{key.replace('_', '-')} must be a ROS service name, got {parse.shown(value)}")
            options[key] = value
    return kinematics.serve_kinematics_until_signal(parse.robot_from(args), **options)
