"""Checks a whole motion before anything moves: positions, velocities, continuity, start and end.

Every planner calls :func:`validate_trajectory` on what it returns, and every backend calls it
again before it executes (:meth:`robokin.backends.base.Backend.execute`), so that nothing outside
the joint limits can reach an arm even when a caller builds a trajectory by hand.
"""

from __future__ import annotations

import hashlib
import math
import threading
import weakref
from collections import deque
from typing import TYPE_CHECKING

import numpy as np

from robokin import validate
from robokin.chain import LIMIT_TOLERANCE, Joint
from robokin.errors import InputError, JointLimitError
from robokin.geometry import Array
from robokin.model import Robot

if TYPE_CHECKING:
    from robokin.motion.trajectory import Trajectory

#: a start this close (rad or m) beyond a limit is moved onto it (a measured arm resting on a limit)
SNAP = 1e-3
#: a trajectory must start this close (rad or m) to where the arm is
START_TOLERANCE = 0.01
#: relative slack on velocity limits, for rounding
VELOCITY_TOLERANCE = 1e-6
#: a trajectory ends at rest: its last velocities are below this (rad/s or m/s)
REST = 1e-6
#: how many passed trajectories :func:`validate_trajectory` remembers (see :func:`_passed`)
REMEMBERED = 8

_passed_lock = threading.Lock()
_passed_log: deque[tuple[weakref.ref[Robot], float | None, bytes]] = deque(maxlen=REMEMBERED)


def _digest(t: Array, q: Array, qd: Array) -> bytes:
    """A fingerprint of a trajectory's exact numbers (its shapes and every bit of its values)."""
    h = hashlib.blake2b(digest_size=20)
    for a in (t, q, qd):
        c = np.ascontiguousarray(a, dtype=np.float64)
        h.update(repr(c.shape).encode())
        h.update(c.tobytes())
    return h.digest()


def _opening_key(robot: Robot, opening: float | None) -> float | None:
    """The gripper opening a check uses, with None (fully open) made explicit."""
    if robot.gripper is None:
        return None
    return robot.collision.default_opening() if opening is None else float(opening)


def _passed(robot: Robot, opening: float | None, digest: bytes) -> bool:
    """Whether this very trajectory (the same numbers) already passed every check of
    :func:`validate_trajectory` but the start's, for this very robot (the same object: a robot
    is immutable, and a new scene or payload makes a new one) and gripper opening. A planner
    validates what it returns and the backend again before it sends it: the second time, only
    the start (where the arm is now) is checked again."""
    with _passed_lock:
        return any(r() is robot and o == opening and d == digest for r, o, d in _passed_log)


def _remember(robot: Robot, opening: float | None, digest: bytes) -> None:
    with _passed_lock:
        _passed_log.append((weakref.ref(robot), opening, digest))


def value_text(joint: Joint, value: float) -> str:
    """``value`` of ``joint`` for a message: radians and degrees, or metres (a huge value in
    4 significant digits, not 300)."""
    if not abs(value) < 1e9:
        return f"{value:.4g} rad" if joint.kind == "revolute" else f"{value:.4g} m"
    if joint.kind == "revolute":
        return f"{value:.4f} rad ({math.degrees(value):.1f}°)"
    return f"{value:.4f} m"


def speed_unit(joint: Joint) -> str:
    return "rad/s" if joint.kind == "revolute" else "m/s"


def limit_text(joint: Joint, value: float) -> str | None:
    """Why ``value`` breaks ``joint``'s position limits, or None when it does not."""
    if joint.lower - LIMIT_TOLERANCE <= value <= joint.upper + LIMIT_TOLERANCE:
        return None
    side = "below" if value < joint.lower else "above"
    if joint.kind == "revolute":
        allowed = (
            f"{joint.lower:.4f} to {joint.upper:.4f} rad "
            f"({math.degrees(joint.lower):.1f}° to {math.degrees(joint.upper):.1f}°)"
        )
    else:
        allowed = f"{joint.lower:.4f} to {joint.upper:.4f} m"
    return f"{joint.name} = {value_text(joint, value)} is {side} its range {allowed}"


def _configuration(robot: Robot, q: object, what: str) -> Array:
    v = np.asarray(validate.joint_values(q, robot.joint_names), dtype=float)
    if v.ndim != 1:
        raise InputError(f"{what} is one configuration of {robot.dof} joint values, got shape {v.shape}")
    return v


def goal_configuration(robot: Robot, q: object) -> Array:
    """``(n,)`` joint values that a move may go to, or JointLimitError naming the joint."""
    v = _configuration(robot, q, "a goal")
    for joint, x in zip(robot.chain.joints, v, strict=True):
        why = limit_text(joint, float(x))
        if why is not None:
            raise JointLimitError(f"the goal breaks a joint limit: {why}")
    return v


def start_configuration(robot: Robot, q: object) -> Array:
    """``(n,)`` joint values a move may start from: within the limits, or beyond one by at most
    :data:`SNAP` (then moved onto it); otherwise JointLimitError."""
    v = _configuration(robot, q, "a start")
    clipped = np.clip(v, robot.lower, robot.upper)
    far = np.abs(clipped - v) > SNAP
    if np.any(far):
        i = int(np.argmax(far))
        why = limit_text(robot.chain.joints[i], float(v[i]))
        raise JointLimitError(f"the arm starts outside its limits ({why}); bring it back within them first")
    return clipped


def _check_shapes(robot: Robot, traj: Trajectory) -> tuple[Array, Array, Array]:
    if not all(hasattr(traj, name) for name in ("t", "q", "qd")):
        raise InputError(f"expected a Trajectory (t, q, qd), got {type(traj).__name__}")
    try:
        t, q, qd = (np.asarray(a, dtype=float) for a in (traj.t, traj.q, traj.qd))
    except (TypeError, ValueError):
        raise InputError("a trajectory's t, q and qd must be arrays of numbers") from None
    n = robot.dof
    if t.ndim != 1 or len(t) < 1 or q.shape != (len(t), n) or qd.shape != (len(t), n):
        raise InputError(
            f"a trajectory is t (K,), q (K, {n}) and qd (K, {n}) for {robot.name}, got shapes "
            f"{t.shape}, {q.shape} and {qd.shape}"
        )
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(q)) and np.all(np.isfinite(qd))):
        raise InputError("a trajectory must hold only finite numbers")
    if t[0] != 0.0 or np.any(np.diff(t) <= 0.0):
        raise InputError("a trajectory's times must start at 0 and strictly increase")
    return t, q, qd


def validate_trajectory(
    robot: Robot, traj: Trajectory, *, start: object | None = None, opening: float | None = None
) -> None:
    """Raise unless every sample of ``traj`` may be sent to ``robot``.

    Checks, in order: shapes and finite values (:class:`InputError`); the first sample is within
    :data:`START_TOLERANCE` of ``start`` (the arm's joints, when given; :class:`InputError`);
    every position within its limits, every velocity within its limit, no step between samples
    faster than the velocity limit, and rest at both ends (:class:`JointLimitError`); then, for
    joints with a known servo, the torque each needs within what its servo has at that speed, with
    ``robot.payload`` (:class:`~robokin.errors.TorqueError`, :mod:`robokin.motion.torque`); then clear of
    the table, the obstacles of ``robot.world`` and the arm itself by the scene's margin all along,
    with the gripper ``opening`` (m; default fully open) (:class:`~robokin.errors.CollisionError`,
    :mod:`robokin.collision.check`), both the plan and, for P-only servos, the path they would carry
    the arm along (:func:`robokin.motion.torque.predicted_path`). Messages name the joint or the two
    bodies, the time and the value.

    A trajectory that passed for this robot and opening (the same numbers, bit for bit) is not
    checked again but for its start: the backend's check of what a planner just validated costs
    a fingerprint (:func:`_passed`).
    """
    t, q, qd = _check_shapes(robot, traj)
    joints = robot.chain.joints
    digest, key = _digest(t, q, qd), _opening_key(robot, opening)
    if start is not None:
        s = _configuration(robot, start, "the arm's position")
        gap = np.abs(q[0] - s)
        if np.max(gap) > START_TOLERANCE:
            i = int(np.argmax(gap))
            raise InputError(
                f"the trajectory starts {gap[i]:.4f} from where {joints[i].name} is "
                f"({value_text(joints[i], float(s[i]))}); it must start within {START_TOLERANCE} of it"
            )
    if _passed(robot, key, digest):
        return
    lo, hi = robot.lower - LIMIT_TOLERANCE, robot.upper + LIMIT_TOLERANCE
    bad = (q < lo) | (q > hi)
    if np.any(bad):
        k, i = (int(x) for x in np.argwhere(bad)[0])
        raise JointLimitError(f"the trajectory breaks a joint limit at {t[k]:.2f} s: {limit_text(joints[i], q[k, i])}")
    vmax = robot.velocity_limits * (1.0 + VELOCITY_TOLERANCE)
    fast = np.abs(qd) > vmax
    if np.any(fast):
        k, i = (int(x) for x in np.argwhere(fast)[0])
        raise JointLimitError(
            f"the trajectory moves {joints[i].name} at {abs(qd[k, i]):.3f} {speed_unit(joints[i])} at {t[k]:.2f} s, "
            f"above its velocity limit {robot.velocity_limits[i]:.3f} {speed_unit(joints[i])}"
        )
    if len(t) > 1:
        step = np.abs(np.diff(q, axis=0))
        jump = step > vmax * np.diff(t)[:, None] + LIMIT_TOLERANCE
        if np.any(jump):
            k, i = (int(x) for x in np.argwhere(jump)[0])
            raise JointLimitError(
                f"the trajectory jumps {joints[i].name} by {step[k, i]:.4f} between {t[k]:.3f} s and {t[k + 1]:.3f} s, "
                f"faster than its velocity limit {robot.velocity_limits[i]:.3f} {speed_unit(joints[i])}"
            )
    for k, where in ((0, "start"), (-1, "end")):
        if np.max(np.abs(qd[k])) > REST:
            raise JointLimitError(f"a trajectory must {where} at rest, but its velocities there are {qd[k].tolist()}")
    from robokin.motion.torque import check_torque

    check_torque(robot, traj)
    from robokin.collision.check import check_trajectory
    from robokin.motion.torque import predicted_path

    check_trajectory(robot, traj, opening=opening)
    path = predicted_path(robot, traj)
    if path is not None:  # and where P-only servos carry the arm: behind the plan, sagging
        check_trajectory(robot, traj._replace(q=path), opening=opening, predicted=True)
    _remember(robot, key, digest)
