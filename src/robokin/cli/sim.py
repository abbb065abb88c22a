"""``robokin sim``: the simulator's own commands: ``reset`` (the arm back home), ``mjcf`` (print
the MuJoCo model it runs) and ``serve`` (the simulator as a ROS robot, :mod:`robokin.servers.simulator`)."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from robokin.cli import parse
from robokin.cli.reports import shown_q
from robokin.cli.session import Session
from robokin.errors import InputError


def register(sub: Any) -> None:
    p = sub.add_parser("sim", help="the simulator: reset it, print its MuJoCo model, or serve it on ROS")
    sim = p.add_subparsers(dest="sim_command", metavar="reset|mjcf|serve", parser_class=type(p))
    sim.required = True
    r = sim.add_parser(
        "reset", help="start over: the arm back at its home pose (deletes $ROBOKIN_STATE_DIR/sim-ROBOT.json)"
    )
    r.set_defaults(run=cmd_sim_reset)
    r = sim.add_parser(
        "mjcf", help="print the MJCF model the simulator runs (for MuJoCo's viewer: python -m mujoco.viewer --mjcf=F)"
    )
    r.set_defaults(run=cmd_sim_mjcf)
    r = sim.add_parser(
        "serve",
        help="serve the simulator as a ROS robot: joint states, trajectory topics, gripper (ROS 2: the "
        "FollowJointTrajectory and GripperCommand actions too)",
    )
    ros = r.add_mutually_exclusive_group(required=True)
    ros.add_argument("--ros1", dest="ros", action="store_const", const=1, help="on ROS 1 (rospy; needs a master)")
    ros.add_argument("--ros2", dest="ros", action="store_const", const=2, help="on ROS 2 (rclpy)")
    r.add_argument("--rate", default="100", help="joint states per second (default: 100)")
    r.add_argument(
        "--sim",
        dest="serve_sim",
        choices=("servo", "ideal"),
        help="the servos' model: 'servo' (default: the robot file's servos; the arm sags) or 'ideal'",
    )
    r.add_argument(
        "--scene",
        dest="serve_scene",
        metavar="NAME",
        help="serve the arm in a simulator scene: 'pick-place' (a 36 mm cube on the table for the gripper to "
        "close on; GripperCommand reports stalled on it). A scene file of obstacles is the global --scene, "
        "before the command",
    )
    r.set_defaults(run=cmd_sim_serve)


def cmd_sim_reset(args: argparse.Namespace) -> int:
    shared: Session | None = getattr(args, "session", None)
    if shared is not None and shared.is_open and shared.backend_name == "sim":
        from robokin.backends.sim import SimBackend

        backend = shared.backend()
        if isinstance(backend, SimBackend):
            backend.reset()
        robot = shared.robot
    else:
        from robokin.backends.state import clear_state
        from robokin.locking import sim_lock
        from robokin.paths import state_path

        robot = shared.robot if shared is not None else parse.robot_from(args)
        path = state_path(robot.name)
        lock = sim_lock(path, robot.name)
        lock.acquire()  # not while another process drives the simulated arm ("in use by PID n")
        try:
            clear_state(path)
        finally:
            lock.release()
    from robokin.backends.sim import initial_configuration

    print(f"simulator reset: {robot.name} stands at {shown_q(initial_configuration(robot), False)}")
    return 0


def cmd_sim_serve(args: argparse.Namespace) -> int:
    from robokin.servers.simulator import serve_until_signal
    from robokin.tasks.scene import SCENES

    rate = parse.number(args.rate, "--rate")
    if rate <= 0:
        raise InputError(f"--rate must be a positive number of joint states per second, got {parse.shown(args.rate)}")
    name: str | None = getattr(args, "serve_scene", None)
    if name is not None and name not in SCENES:
        where = " (a scene file of obstacles goes before the command: robokin --scene FILE sim serve)"
        raise InputError(
            f"sim serve --scene takes the name of a simulator scene ({', '.join(SCENES)}), got {parse.shown(name)}"
            + (where if name.strip().lower().endswith(".toml") else "")
        )
    mode = getattr(args, "serve_sim", None)
    return serve_until_signal(parse.robot_from(args), args.ros, rate=rate, mode=mode, scene=name)


def cmd_sim_mjcf(args: argparse.Namespace) -> int:
    from robokin.backends.sim import tuned_mjcf

    robot = args.session.robot if getattr(args, "session", None) is not None else parse.robot_from(args)
    sys.stdout.write(tuned_mjcf(robot))
    return 0
