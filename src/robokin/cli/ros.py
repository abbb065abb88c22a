"""``robokin ros``: robokin's solvers offered as ROS services (``robokin ros kinematics --ros1|--ros2``),
and the ROS 2 interface packages they and the served simulator need (``robokin ros build-interfaces``).

ROS is imported only when a subcommand runs, so this module loads without it.
"""

from __future__ import annotations

import argparse
from typing import Any

from robokin.cli import parse
from robokin.errors import InputError


def register(sub: Any) -> None:
    p = sub.add_parser("ros", help="robokin's solvers as ROS services: kinematics; build-interfaces for ROS 2")
    ros = p.add_subparsers(dest="ros_command", metavar="{kinematics,build-interfaces}", parser_class=type(p))
    ros.required = True
    k = ros.add_parser(
        "kinematics",
        help="offer /kinematics/inverse_transformation and /kinematics/forward_transformation "
        "(robot_kinematics/Transform, as the original project did)",
    )
    which = k.add_mutually_exclusive_group(required=True)
    which.add_argument("--ros1", dest="ros", action="store_const", const=1, help="on ROS 1 (rospy; needs a master)")
    which.add_argument(
        "--ros2",
        dest="ros",
        action="store_const",
        const=2,
        help="on ROS 2 (rclpy; needs `robokin ros build-interfaces` once in the venv)",
    )
    k.add_argument("--inverse-service", default=None, help="default: /kinematics/inverse_transformation")
    k.add_argument("--forward-service", default=None, help="default: /kinematics/forward_transformation")
    k.add_argument("--timeout", default="5", help="seconds to wait for the ROS 1 master (default: 5)")
    k.set_defaults(run=cmd_ros_kinematics)
    b = ros.add_parser(
        "build-interfaces",
        help="build the ROS 2 interfaces robokin needs (control_msgs' trajectory and gripper actions, "
        "robot_kinematics/srv/Transform) into this venv with the rosidl wheels (once per venv)",
    )
    b.add_argument("--force", action="store_true", help="build even when they are up to date")
    b.add_argument("--jobs", default=None, help="parallel compile jobs (default: the number of CPUs)")
    b.add_argument("--prefix", default=None, help="the ROS prefix to install into (default: this venv)")
    b.set_defaults(run=cmd_ros_build_interfaces)


def cmd_ros_kinematics(args: argparse.Namespace) -> int:
    from robokin.servers import kinematics

    timeout = parse.number(args.timeout, "--timeout")
    if timeout <= 0:
        raise InputError(f"--timeout must be a positive number of seconds, got {parse.shown(args.timeout)}")
    options: dict[str, Any] = {"timeout": timeout, "version": args.ros}
    for key in ("inverse_service", "forward_service"):
        value = getattr(args, key)
        if value is not None:
            if not value.strip():
                raise InputError(f"--{key.replace('_', '-')} must be a ROS service name, got {parse.shown(value)}")
            options[key] = value
    return kinematics.serve_kinematics_until_signal(parse.robot_from(args), **options)


def cmd_ros_build_interfaces(args: argparse.Namespace) -> int:
    from robokin.servers import ros2_interfaces

    jobs = None
    if args.jobs is not None:
        value = parse.number(args.jobs, "--jobs")
        if value != int(value) or value < 1:
            raise InputError(f"--jobs must be a whole number of jobs, 1 or more, got {parse.shown(args.jobs)}")
        jobs = int(value)
    report = ros2_interfaces.build(
        args.prefix, force=args.force, jobs=jobs, progress=lambda line: print(line, flush=True)
    )
    print(report.describe())
    return 0
