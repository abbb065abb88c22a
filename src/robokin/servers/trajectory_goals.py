"""The rules of a ``joint_trajectory_controller``'s FollowJointTrajectory action and a
``GripperActionController``'s GripperCommand action, written once, without ROS: which goals are
refused and why (with control_msgs' result codes), which tolerances apply, and when a running
goal has succeeded or failed. :mod:`robokin.servers.rclpy_actions` offers them on ROS 2.

As ros2_control's controllers (ros-controls/ros2_controllers) behave:

- a goal must name every joint of the arm, and no other (INVALID_JOINTS); it needs points, each
  with one position per joint (and one velocity per joint, if it gives any), at strictly
  increasing times, at rest at its end (INVALID_GOAL); a start stamp other than 0 (now) whose
  trajectory has ended already is OLD_HEADER_TIMESTAMP. Here, unlike upstream, a refused goal is
  accepted and then aborted with that code and one sentence, so that the client learns why
  (upstream rejects it with no reason); the arm's running goal is not disturbed by it;
- tolerances: a goal's ``path_tolerance`` and ``goal_tolerance`` per joint and its
  ``goal_time_tolerance`` override the controller's defaults: a positive value is the tolerance,
  0 keeps the default, -1 lifts it (no check), any other negative value refuses the goal
  (INVALID_GOAL; upstream falls back to the defaults, silently for the client);
- while the trajectory runs, a joint farther from it than its path tolerance (position, or
  velocity) aborts the goal with PATH_TOLERANCE_VIOLATED and the arm holds where it is; after
  its last point the goal succeeds once every joint is within its goal tolerance (position, and
  speed below the stopped-velocity tolerance), and fails with GOAL_TOLERANCE_VIOLATED (the arm
  holds) when that has not happened within the goal-time tolerance (0: wait for ever);
- a new goal preempts the running one, which ends aborted with INVALID_GOAL ("preempted"); a
  cancel stops the arm where it is.

The gripper: the goal's position must be within the gripper's range; the goal succeeds with
``reached_goal`` once the gripper is within :data:`GRIPPER_GOAL_TOLERANCE` of it, or (the fingers
held by an object) with ``stalled`` once it has moved slower than
:data:`STALL_VELOCITY` for :data:`STALL_TIMEOUT` s, as ROBOTIS's configuration of the
controller (``allow_stalling: true``) does.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from robokin.backends.ros.messages import (
    GOAL_TOLERANCE_VIOLATED,
    INVALID_GOAL,
    INVALID_JOINTS,
    OLD_HEADER_TIMESTAMP,
    PATH_TOLERANCE_VIOLATED,
    SUCCESSFUL,
    JointToleranceMsg,
    TrajectoryGoal,
)
from robokin.geometry import Array
from robokin.servers.simarm import Desired

#: the served simulator's default goal tolerance per joint (rad or m): with the servo model, above
#: the sag of the OMX's P-only servos (up to 0.045 rad on joint2 over its range) and their friction band
SERVO_GOAL_TOLERANCE = 0.06
#: ... and with ideal servos, which rest on their goal
IDEAL_GOAL_TOLERANCE = 0.01
#: the default path tolerance (0: not checked, as the controller's default)
PATH_TOLERANCE = 0.0
#: a joint has stopped below this speed (rad/s or m/s; the controller's default)
STOPPED_VELOCITY = 0.01
#: the default goal-time tolerance (s): how long after its last point a goal may take to arrive
GOAL_TIME_TOLERANCE = 1.0
#: a start stamp within this of now (s) is now
NOW = 0.05

#: the gripper is at its goal within this (m)
GRIPPER_GOAL_TOLERANCE = 5e-4
#: the gripper has stalled when it moved slower than this (m/s) ...
STALL_VELOCITY = 1e-3
#: ... for this long (s)
STALL_TIMEOUT = 0.5

#: the tolerance values of control_msgs/JointTolerance with a meaning of their own
ERASE = -1.0


class GoalError(Exception):
    """A goal the controller does not follow: ``code`` (control_msgs' result code) and one
    sentence saying what is wrong and what would be valid."""

    def __init__(self, code: int, text: str) -> None:
        super().__init__(text)
        self.code = code
        self.text = text


@dataclass(frozen=True)
class Tolerances:
    """Per joint (n,): path position and velocity, goal position and velocity (0: not checked);
    and the goal time (s; 0: wait for ever)."""

    path: Array
    path_velocity: Array
    goal: Array
    goal_velocity: Array
    goal_time: float

    @classmethod
    def defaults(cls, n: int, *, goal: float, path: float = PATH_TOLERANCE) -> Tolerances:
        return cls(np.full(n, path), np.zeros(n), np.full(n, goal), np.full(n, STOPPED_VELOCITY), GOAL_TIME_TOLERANCE)


def resolve(default: float, value: float, what: str) -> float:
    """A goal's tolerance ``value`` over the ``default``: positive is it, 0 the default, -1 none (0)."""
    v = float(value)
    if not math.isfinite(v):
        raise GoalError(INVALID_GOAL, f"{what} is {v}; a tolerance is positive, 0 (the default) or -1 (none)")
    if v > 0.0:
        return v
    if abs(v - ERASE) < 1e-6:
        return 0.0
    if v < 0.0:
        raise GoalError(INVALID_GOAL, f"{what} is {v:g}; a tolerance is positive, 0 (the default) or -1 (none)")
    return default


def goal_tolerances(joints: Sequence[str], defaults: Tolerances, goal: TrajectoryGoal) -> Tolerances:
    """The tolerances of ``goal`` for the arm's ``joints`` (ROS names, in the arm's order)."""
    index = {n: i for i, n in enumerate(joints)}
    path, path_v = defaults.path.copy(), defaults.path_velocity.copy()
    end, end_v = defaults.goal.copy(), defaults.goal_velocity.copy()
    for kind, entries, position, velocity in (
        ("path_tolerance", goal.path_tolerance, path, path_v),
        ("goal_tolerance", goal.goal_tolerance, end, end_v),
    ):
        for tol in entries:
            _tolerance_joint(index, joints, tol, kind)
            i = index[tol.name]
            position[i] = resolve(position[i], tol.position, f"the {kind} position of {tol.name}")
            velocity[i] = resolve(velocity[i], tol.velocity, f"the {kind} velocity of {tol.name}")
            resolve(0.0, tol.acceleration, f"the {kind} acceleration of {tol.name}")  # checked, not used
    goal_time = resolve(defaults.goal_time, goal.goal_time_tolerance, "goal_time_tolerance")
    return Tolerances(path, path_v, end, end_v, goal_time)


def _tolerance_joint(index: dict[str, int], joints: Sequence[str], tol: JointToleranceMsg, kind: str) -> None:
    if tol.name not in index:
        raise GoalError(
            INVALID_JOINTS, f"{kind} names the joint {tol.name!r}, but this arm's joints are {', '.join(joints)}"
        )


@dataclass(frozen=True)
class CheckedGoal:
    """A goal that passed the controller's own checks: ``times`` (K,) s from its start and
    ``positions`` (K, n) in the arm's joint order, and its tolerances."""

    times: Array
    positions: Array
    tolerances: Tolerances


def check_goal(joints: Sequence[str], defaults: Tolerances, goal: TrajectoryGoal, now: float) -> CheckedGoal:
    """``goal`` checked as a joint trajectory controller of ``joints`` (ROS names) checks it, at
    wall-clock ``now`` (s since the epoch). Raises :class:`GoalError`. The limits, velocities,
    torques and collisions are the arm's to check (:meth:`robokin.servers.simarm.SimArm.follow`)."""
    traj = goal.trajectory
    names = list(traj.joint_names)
    arm = ", ".join(joints)
    if not names:
        raise GoalError(INVALID_JOINTS, f"the trajectory names no joints; this arm's are {arm}")
    if len(set(names)) != len(names):
        twice = ", ".join(names)
        raise GoalError(INVALID_JOINTS, f"the trajectory names a joint twice ({twice}); this arm's are {arm}")
    unknown = [n for n in names if n not in joints]
    missing = [n for n in joints if n not in names]
    if unknown or missing:
        what = f"unknown joints {', '.join(unknown)}" if unknown else f"no {', '.join(missing)}"
        raise GoalError(INVALID_JOINTS, f"the trajectory names {what}; it must name exactly this arm's joints {arm}")
    if not traj.points:
        raise GoalError(INVALID_GOAL, "the trajectory has no points; send at least one")
    n = len(names)
    for k, p in enumerate(traj.points):
        if len(p.positions) != n:
            raise GoalError(
                INVALID_GOAL, f"point {k} has {len(p.positions)} positions; it needs one per joint named ({n})"
            )
        if p.velocities and len(p.velocities) != n:
            raise GoalError(
                INVALID_GOAL,
                f"point {k} has {len(p.velocities)} velocities; it needs none or one per joint named ({n})",
            )
    times = np.array([p.time_from_start for p in traj.points], dtype=float)
    P = np.array([p.positions for p in traj.points], dtype=float)
    if not (np.all(np.isfinite(times)) and np.all(np.isfinite(P))):
        raise GoalError(INVALID_GOAL, "the trajectory holds a time or position that is not a finite number")
    if times[0] < 0.0 or np.any(np.diff(times) <= 0.0):
        k = 0 if times[0] < 0.0 else int(np.argmax(np.diff(times) <= 0.0)) + 1
        raise GoalError(
            INVALID_GOAL,
            f"point {k}'s time_from_start {times[k]:.3f} s does not come after the one before; "
            "the times must be 0 or more and strictly increase",
        )
    last = traj.points[-1].velocities
    if last and max(abs(v) for v in last) > 1e-6:
        raise GoalError(INVALID_GOAL, "the trajectory does not end at rest; give its last point zero velocities")
    if goal.start != 0.0:
        if goal.start + times[-1] < now:
            raise GoalError(
                OLD_HEADER_TIMESTAMP,
                f"the trajectory's start stamp is {now - goal.start:.2f} s old and it ended "
                f"{now - goal.start - times[-1]:.2f} s ago; send stamp 0 to start now",
            )
        if abs(goal.start - now) > NOW:
            raise GoalError(
                INVALID_GOAL,
                f"the trajectory starts {goal.start - now:+.2f} s from now; this controller starts trajectories "
                "when they arrive: send header stamp 0",
            )
    order = [names.index(j) for j in joints]
    return CheckedGoal(times, P[:, order], goal_tolerances(joints, defaults, goal))


@dataclass(frozen=True)
class Verdict:
    """A running goal's end: ``code`` (SUCCESSFUL, PATH_ or GOAL_TOLERANCE_VIOLATED) and one sentence."""

    code: int
    text: str

    @property
    def succeeded(self) -> bool:
        return self.code == SUCCESSFUL


def judge(joints: Sequence[str], tol: Tolerances, desired: Desired, q: Array, qd: Array) -> Verdict | None:
    """The verdict on a goal at one instant: the arm at ``q``, ``qd``, the controller wanting
    ``desired`` (``desired.late`` s after the trajectory's last point); None: go on."""
    late = desired.late
    error, error_v = desired.q - q, desired.qd - qd
    if desired.moving:
        for values, limits, unit in ((error, tol.path, ""), (error_v, tol.path_velocity, "/s")):
            over = (limits > 0.0) & (np.abs(values) > limits)
            if np.any(over):
                i = int(np.argmax(over))
                return Verdict(
                    PATH_TOLERANCE_VIOLATED,
                    f"{joints[i]} was {abs(values[i]):.4f}{unit} off the trajectory at {desired.elapsed:.2f} s, "
                    f"beyond its path tolerance {limits[i]:g}{unit}; the arm holds where it is",
                )
        return None
    far = (tol.goal > 0.0) & (np.abs(error) > tol.goal)
    moving = (tol.goal_velocity > 0.0) & (np.abs(qd) > tol.goal_velocity)
    if not (np.any(far) or np.any(moving)):
        worst = int(np.argmax(np.abs(error)))
        return Verdict(SUCCESSFUL, f"goal reached: the largest error is {joints[worst]}'s {abs(error[worst]):.4f}")
    if tol.goal_time > 0.0 and late > tol.goal_time:
        if np.any(far):
            i = int(np.argmax(np.where(far, np.abs(error), -1.0)))
            why = f"{joints[i]} is {abs(error[i]):.4f} from its goal (goal tolerance {tol.goal[i]:g})"
        else:
            i = int(np.argmax(np.where(moving, np.abs(qd), -1.0)))
            why = f"{joints[i]} still moves at {abs(qd[i]):.4f}/s (stopped below {tol.goal_velocity[i]:g}/s)"
        return Verdict(
            GOAL_TOLERANCE_VIOLATED,
            f"{why} {late:.2f} s after the trajectory's end, beyond the goal time tolerance {tol.goal_time:g} s; "
            "the arm holds where it is",
        )
    return None


class GripperWatch:
    """When a GripperCommand goal to ``goal`` (m) ends: :meth:`update` with the gripper's state at
    wall-clock ``now`` returns ``(reached_goal, stalled)`` once it is within
    :data:`GRIPPER_GOAL_TOLERANCE` of the goal with its command done, or once it has moved slower
    than :data:`STALL_VELOCITY` for :data:`STALL_TIMEOUT` s (its command done or not: an object
    holds the fingers); None until then."""

    def __init__(self, goal: float, now: float) -> None:
        self.goal = float(goal)
        self._moved = now

    def update(self, now: float, position: float, velocity: float, commanding: bool) -> tuple[bool, bool] | None:
        reached = abs(position - self.goal) < GRIPPER_GOAL_TOLERANCE
        if reached and not commanding:
            return True, False
        if abs(velocity) > STALL_VELOCITY:
            self._moved = now
        elif now - self._moved > STALL_TIMEOUT:
            return False, True
        return None
