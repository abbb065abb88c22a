"""The MuJoCo simulator served as a ROS robot: ``python -m robokin.servers.simulator --ros1|--ros2``.

It offers what ROBOTIS's stacks offer for the OpenMANIPULATOR-X, under the names of
:mod:`robokin.backends.ros.config` (from the robot file's ``[hardware.ros]`` table, or ROBOTIS's defaults):

- ``sensor_msgs/JointState`` on ``/joint_states`` at ``rate`` Hz (100 by default): the arm's
  joints, the gripper and its mimic joints, positions and velocities;
- ``trajectory_msgs/JointTrajectory`` on the arm's trajectory topic (ROS 1
  ``/arm_controller/command``, ROS 2 ``/arm_controller/joint_trajectory``), followed as a
  ``joint_trajectory_controller`` follows it: a new trajectory replaces the one running, one
  with no points stops the arm where it is;
- the gripper as a ``JointTrajectory`` on the gripper's topic (the gripper joint's last point);
- the controllers' actions: ``control_msgs`` FollowJointTrajectory on
  ``/arm_controller/follow_joint_trajectory`` (a ``joint_trajectory_controller``'s: feedback,
  path and goal tolerances, result codes, cancel, preemption) and GripperCommand on
  ``/gripper_controller/gripper_cmd`` (a ``GripperActionController``'s: position and max effort;
  reached or stalled), with the rules of :mod:`robokin.servers.trajectory_goals`: on ROS 2
  ros2_control's (:mod:`robokin.servers.rclpy_actions`; needs ``robokin ros build-interfaces``),
  on ROS 1 actionlib's (:mod:`robokin.servers.rospy_actions`; Debian's ``python3-actionlib``);
- ROS 1 only, ROBOTIS's Noetic controller's services ``/goal_joint_space_path`` and
  ``/goal_tool_control`` (``open_manipulator_msgs/SetJointPosition``); a ``path_time`` shorter
  than the joints' velocity and acceleration limits allow is stretched to the shortest allowed.

Every command is validated against the robot's limits first; a refused one is reported on
stderr, one line each, and nothing moves. The arm starts where the ``sim`` backend left it and is
saved there when the server stops.

The arm stands in its world (``robot.world``: the table, the obstacles), or in one of the
simulator scenes robokin's tasks bring, by name (``scene="pick-place"``, ``--scene pick-place``:
:func:`robokin.tasks.scene.pick_place_mjcf`'s free 36 mm cube on the table, which the fingers
close on by contact, so that a GripperCommand closing on it ends stalled, short of its goal).

The arm runs the ``sim`` backend's servo model by default (``mode="servo"``, ``--sim servo``: the
robot file's P-only servos, which sag and lag behind a trajectory as the real ones do) or ideal
servos (``--sim ideal``: stiff, gravity compensated). The arm controller's default goal tolerance
per joint follows: :data:`~robokin.servers.trajectory_goals.SERVO_GOAL_TOLERANCE` with the servo
model, :data:`~robokin.servers.trajectory_goals.IDEAL_GOAL_TOLERANCE` with ideal servos.
"""

from __future__ import annotations

import argparse
import sys
import threading
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from robokin import validate
from robokin.backends.ros.config import RosConfig, ros_config
from robokin.backends.ros.messages import JointPathRequest, JointStateMsg, TrajectoryMsg
from robokin.backends.ros.transport import Publisher, Transport, open_transport
from robokin.backends.sim import MODES, Scene
from robokin.errors import InputError, RobokinError
from robokin.geometry import Array
from robokin.loader import load
from robokin.model import Robot
from robokin.motion.profile import MIN_DURATION
from robokin.motion.trajectory import Trajectory, plan_joint_move
from robokin.servers.serving import serve_until_stopped, until_signal
from robokin.servers.simarm import DEFAULT_RATE, ArmState, SimArm
from robokin.servers.trajectory_goals import IDEAL_GOAL_TOLERANCE, SERVO_GOAL_TOLERANCE, Tolerances
from robokin.tasks.scene import SCENES

#: the simulator's node name
NODE_NAME = "robokin_sim"


def _stderr(line: str) -> None:
    print(f"robokin sim serve: {line}", file=sys.stderr, flush=True)


def scene_named(name: str) -> Scene:
    """The simulator scene called ``name`` (:data:`robokin.tasks.scene.SCENES`), or InputError, one
    sentence naming the scenes there are."""
    scene = SCENES.get(name)
    if scene is None:
        raise InputError(f"unknown simulator scene {validate.shown(name)}; the scenes are {', '.join(SCENES)}")
    return scene


class RosServer:
    """One simulated arm offered on ROS (see the module's notes). Use :meth:`start` and
    :meth:`close`, or :func:`serve`.

    Parameters
    ----------
    robot : Robot
    version : int
        1 or 2.
    rate : float
        Joint states per second.
    state_dir : str or Path, optional
        Where the simulator keeps the arm between processes.
    log : callable
        Receives one line per refused command.
    mode : {"servo", "ideal"}, optional
        The servos' model (default: the simulator's, the servo model where the robot file has one).
    goal_tolerance : float, optional
        The arm controller's default goal tolerance per joint (rad or m; default by ``mode``).
    scene : str or Scene, optional
        A simulator scene around the arm, by name (:func:`scene_named`: ``"pick-place"``, a cube
        to grip) or as the ``sim`` backend takes it (default: the arm in ``robot.world`` alone).
    **names
        ROS names, as :func:`robokin.backends.ros.config.ros_config` takes them.
    """

    def __init__(
        self,
        robot: Robot,
        version: int,
        *,
        rate: float = DEFAULT_RATE,
        state_dir: str | Path | None = None,
        log: Callable[[str], None] = _stderr,
        mode: str | None = None,
        goal_tolerance: float | None = None,
        scene: str | Scene | None = None,
        **names: Any,
    ) -> None:
        builder = scene_named(scene) if isinstance(scene, str) else scene  # refused before anything opens
        #: the scene's name, where it has one (:data:`robokin.tasks.scene.SCENES`)
        self.scene_name: str | None = next((n for n, s in SCENES.items() if s is builder), None)
        self.robot = robot
        self.config: RosConfig = ros_config(robot, version, **names)
        self.rate = rate
        self.log = log
        self._columns = {ros: i for i, ros in enumerate(self.config.joints)}
        self._state_names = self.config.joints + (
            () if self.config.gripper_joint is None else (self.config.gripper_joint, *self.config.gripper_mimic)
        )
        self._publisher: Publisher[JointStateMsg] | None = None
        self._transport: Transport | None = None
        self._actions: Any = None
        self.arm = SimArm(robot, on_state=self._publish, rate=rate, state_dir=state_dir, mode=mode, scene=builder)
        servo = self.arm.mode == "servo"
        tol = (SERVO_GOAL_TOLERANCE if servo else IDEAL_GOAL_TOLERANCE) if goal_tolerance is None else goal_tolerance
        self.tolerances = Tolerances.defaults(robot.dof, goal=validate.positive(tol, "goal_tolerance"))

    # ------------------------------------------------------------------ lifecycle
    def start(self) -> None:
        """Open the ROS node, offer the topics and services, and start the arm."""
        c = self.config
        self._transport = t = open_transport(c.version, NODE_NAME, c.timeout)
        try:
            self._publisher = t.joint_state_publisher(c.joint_states)
            if c.version == 1:
                from robokin.servers.rospy_actions import SimActions1  # actionlib, now

                # first: a client that finds the topic or the services finds the actions already there
                self._actions = SimActions1(self.arm, c, self.tolerances, self.log)
            t.subscribe_trajectory(c.trajectory_topic, self._on_trajectory)
            if c.gripper_joint is not None:
                t.subscribe_trajectory(c.gripper_topic, self._on_gripper_trajectory)
            if c.version == 1:
                t.serve_joint_path(c.joint_path_service, self._on_joint_path)
                if c.gripper_joint is not None:
                    t.serve_joint_path(c.tool_control_service, self._on_tool_control)
            else:
                from robokin.servers.rclpy_actions import SimActions  # rclpy and control_msgs, now

                # on the topics' context (one DDS participant): a client finds the topics and actions together
                self._actions = SimActions(self.arm, c, self.tolerances, self.log, context=getattr(t, "context", None))
        except BaseException:
            if self._actions is not None:
                self._actions.close()
                self._actions = None
            t.close()
            raise
        self.arm.start()

    def close(self) -> None:
        """Stop the arm (saving where it is) and leave ROS."""
        self.arm.close()
        if self._actions is not None:
            self._actions.close()
            self._actions = None
        if self._transport is not None:
            self._transport.close()
            self._transport = None

    def describe(self) -> str:
        """One line saying what is offered where."""
        c = self.config
        servos = "servo model" if self.arm.mode == "servo" else "ideal servos"
        if self.scene_name is not None:
            servos += f", {self.scene_name} scene"
        elif self.arm.scene is not None:
            servos += ", a scene of its own"
        parts = [
            f"serving {self.robot.name} ({servos}) as a ROS {c.version} robot: joint states on {c.joint_states} "
            f"at {1.0 / self.arm.tick:g} Hz",
            f"arm trajectories on {c.trajectory_topic}",
        ]
        if c.gripper_joint is not None:
            parts.append(f"gripper trajectories on {c.gripper_topic}")
        if self._actions is not None:
            actions = [c.trajectory_action] + ([c.gripper_action] if c.gripper_joint is not None else [])
            parts.append(f"actions {', '.join(actions)}")
        if c.version == 1:
            services = [c.joint_path_service] + ([c.tool_control_service] if c.gripper_joint is not None else [])
            parts.append(f"services {', '.join(services)}")
        return "; ".join(parts)

    # ------------------------------------------------------------------ out
    def _publish(self, s: ArmState) -> None:
        if self._publisher is None:
            return
        position, velocity = s.q.tolist(), s.qd.tolist()
        if s.gripper is not None and s.gripper_velocity is not None:
            extra = 1 + len(self.config.gripper_mimic)
            position += [s.gripper] * extra
            velocity += [s.gripper_velocity] * extra
        self._publisher.publish(JointStateMsg(self._state_names, tuple(position), tuple(velocity), s.stamp))

    # ------------------------------------------------------------------ in
    def _refuse(self, where: str, why: str) -> bool:
        self.log(f"refused a command on {where}: {why}")
        return False

    def _on_trajectory(self, msg: TrajectoryMsg) -> None:
        where = self.config.trajectory_topic
        if not msg.points:
            self.arm.hold()
            return
        names = list(msg.joint_names)
        missing = [n for n in self.config.joints if n not in names]
        unknown = [n for n in names if n not in self._columns and n != self.config.gripper_joint]
        if missing or unknown:
            self._refuse(
                where,
                f"it names the joints {', '.join(names) or 'none'}, but this arm's are {', '.join(self.config.joints)}",
            )
            return
        if any(len(p.positions) != len(names) for p in msg.points):
            self._refuse(where, "a point has not one position per joint name")
            return
        P = np.array([p.positions for p in msg.points], dtype=float)
        order = [names.index(n) for n in self.config.joints]
        try:
            self.arm.follow([p.time_from_start for p in msg.points], P[:, order])
            if self.config.gripper_joint in names:
                self.arm.gripper(float(P[-1, names.index(self.config.gripper_joint)]))
        except RobokinError as e:
            self._refuse(where, str(e))

    def _on_gripper_trajectory(self, msg: TrajectoryMsg) -> None:
        where, name = self.config.gripper_topic, self.config.gripper_joint
        if not msg.points:
            return
        if name not in msg.joint_names or len(msg.points[-1].positions) != len(msg.joint_names):
            self._refuse(where, f"it does not give a position of the gripper joint {name}")
            return
        try:
            self.arm.gripper(msg.points[-1].positions[msg.joint_names.index(name)])
        except RobokinError as e:
            self._refuse(where, str(e))

    def _on_joint_path(self, req: JointPathRequest) -> bool:
        where = self.config.joint_path_service
        if len(req.joint_names) != len(req.positions):
            return self._refuse(where, "joint_name and position have different lengths")
        unknown = [n for n in req.joint_names if n not in self._columns]
        if unknown:
            return self._refuse(
                where, f"unknown joints {', '.join(unknown)}; this arm's are {', '.join(self.config.joints)}"
            )
        given = {self._columns[n]: x for n, x in zip(req.joint_names, req.positions, strict=True)}

        def plan(start: Array) -> Trajectory:
            goal = start.copy()
            for i, x in given.items():
                goal[i] = x
            fastest = plan_joint_move(self.robot, start, goal)
            # a path_time below the shortest duration a plan may be given (a nearly null move): the fastest plan
            if req.path_time > max(fastest.duration, MIN_DURATION):
                return plan_joint_move(self.robot, start, goal, duration=req.path_time)
            return fastest

        try:
            self.arm.run_from_held(plan)  # from where the servos are at this instant, even mid-move
        except RobokinError as e:
            return self._refuse(where, str(e))
        return True

    def _on_tool_control(self, req: JointPathRequest) -> bool:
        where, name = self.config.tool_control_service, self.config.gripper_joint
        if name not in req.joint_names or len(req.joint_names) != len(req.positions):
            return self._refuse(where, f"it does not give a position of the gripper joint {name}")
        try:
            self.arm.gripper(req.positions[req.joint_names.index(name)])
        except RobokinError as e:
            return self._refuse(where, str(e))
        return True


def serve(
    robot: Robot,
    version: int,
    *,
    stop: threading.Event | None = None,
    ready: Callable[[RosServer], None] | None = None,
    **options: Any,
) -> None:
    """Serve ``robot``'s simulator as a ROS ``version`` (1 or 2) robot until ``stop`` is set.

    Parameters
    ----------
    robot : Robot
    version : int
    stop : threading.Event, optional
        Set it to end serving (default: serve until the process ends).
    ready : callable, optional
        Called with the :class:`RosServer` once everything is offered.
    **options
        ``rate``, ``state_dir``, ``log``, ``mode``, ``goal_tolerance``, ``scene`` and ROS names, as
        :class:`RosServer` takes them.
    """
    serve_until_stopped(RosServer(robot, version, **options), stop, ready)


def serve_until_signal(robot: Robot, version: int, **options: Any) -> int:
    """Serve ``robot``'s simulator on ROS ``version`` until SIGINT (Ctrl-C) or SIGTERM; print one
    line saying what is offered once it is ready. Returns 0 (the exit code) when stopped.

    ``options`` are :func:`serve`'s. Call it from the main thread (it sets signal handlers for its
    duration). Raises :class:`~robokin.errors.RobokinError` when serving cannot start.
    """
    return until_signal(lambda stop, ready: serve(robot, version, stop=stop, ready=ready, **options))


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m robokin.servers.simulator --ros1|--ros2 [--robot omx] [--rate HZ] [--state-dir DIR]
    [--sim servo|ideal] [--scene pick-place]``."""
    p = argparse.ArgumentParser(prog="python -m robokin.servers.simulator", description=__doc__.split("\n")[0])
    which = p.add_mutually_exclusive_group(required=True)
    which.add_argument("--ros1", dest="version", action="store_const", const=1, help="serve on ROS 1 (rospy)")
    which.add_argument("--ros2", dest="version", action="store_const", const=2, help="serve on ROS 2 (rclpy)")
    p.add_argument("--robot", default="omx", help="built-in robot name or robot file (default: omx)")
    p.add_argument("--rate", type=float, default=DEFAULT_RATE, help="joint states per second (default: 100)")
    p.add_argument("--state-dir", help="where the simulator keeps the arm between processes")
    p.add_argument("--sim", choices=MODES, help="the servos' model (default: servo where the robot file has one)")
    p.add_argument("--scene", help=f"a simulator scene around the arm: {', '.join(SCENES)} (default: none)")
    args = p.parse_args(argv)
    try:
        scene = None if args.scene is None else scene_named(args.scene)
        robot = load(args.robot)
        return serve_until_signal(
            robot, args.version, rate=args.rate, state_dir=args.state_dir, mode=args.sim, scene=scene
        )
    except RobokinError as e:
        print(f"robokin: error: {e}", file=sys.stderr)
        return e.exit_code


if __name__ == "__main__":
    sys.exit(main())
