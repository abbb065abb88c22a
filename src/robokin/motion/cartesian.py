"""Straight Cartesian lines: the tool point moves along a segment while its pitch turns evenly.

Planning has two passes:

1. **Path.** The closed-form IK of dense points along the line (at most :data:`LINE_STEP` m and
   :data:`PITCH_STEP` rad apart), each time taking the solution nearest the previous one (branch
   continuity). The line is rejected, with the place, if a point is out of reach, breaks a joint
   limit, or can only be reached by a joint jump (:data:`JUMP` between neighbouring points).
2. **Timing.** The path's joint derivatives ``dq/ds`` and ``d2q/ds2`` give the shortest duration
   of the chosen time scaling that keeps every joint within its velocity and acceleration limits
   (plus :data:`TIMING_MARGIN`). The trajectory is then the IK at each sample time, on the branch
   of the path.
"""

from __future__ import annotations

import math

import numpy as np

from robokin import validate
from robokin.chain import LIMIT_TOLERANCE
from robokin.errors import JointLimitError, UnreachableError
from robokin.geometry import Array
from robokin.model import Robot
from robokin.motion import profile as prof
from robokin.motion.limits import limit_text, start_configuration, validate_trajectory, value_text
from robokin.motion.trajectory import DEFAULT_RATE, Trajectory, check_rate, still, too_fast, too_slow

#: largest distance (m) between neighbouring points of the dense path
LINE_STEP = 1e-3
#: largest pitch change (rad) between neighbouring points of the dense path
PITCH_STEP = math.radians(0.5)
#: the fewest points of a dense path
MIN_POINTS = 20
#: a joint change (rad or m) this large between neighbouring dense points is a jump
JUMP = 0.2
#: the duration found from the limits is lengthened by this fraction (finite-difference slack)
TIMING_MARGIN = 0.02
#: the share of a trapezoidal line spent accelerating (and decelerating)
LINE_RAMP = 0.25
#: points of the unit-time grid on which joint velocities and accelerations are bounded
TIMING_POINTS = 1000


def _line_point(p0: Array, p1: Array, w0: float, w1: float, s: Array) -> tuple[Array, Array]:
    return p0 + s[:, None] * (p1 - p0), w0 + s * (w1 - w0)


def _where(P: Array, W: Array, s: Array, i: int) -> str:
    x, y, z = (float(v) for v in P[i])
    return f"{s[i] * 100:.0f}% along it, at ({x:.4f}, {y:.4f}, {z:.4f}) m, pitch {math.degrees(W[i]):.1f}°"


def _unwrapped(robot: Robot, candidates: Array, near: Array) -> Array:
    """``candidates`` ``(..., n)`` with revolute joints moved by whole turns to lie nearest ``near``
    (broadcast against them)."""
    revolute = np.array([j.kind == "revolute" for j in robot.chain.joints])
    turns = np.round((near - candidates) / (2.0 * math.pi))
    out: Array = candidates + np.where(revolute, turns, 0.0) * 2.0 * math.pi
    return out


def _follow(robot: Robot, P: Array, W: Array, s: Array, q0: Array) -> Array:
    """``(N, n)``: the IK of points ``P`` ``(N, 3)`` at pitches ``W`` ``(N,)``, each nearest the
    previous one (the first nearest ``q0``); raises at the first point where the line cannot be
    followed."""
    batch = robot.ik_batch(P, W, near=q0)
    fast = _follow_one_branch(robot, batch.q, batch.reachable, q0)
    path = (
        fast if fast is not None else _follow_point_by_point(robot, P, W, s, q0, batch.q, batch.reachable, batch.miss)
    )
    bad = (path < robot.lower - LIMIT_TOLERANCE) | (path > robot.upper + LIMIT_TOLERANCE)
    if np.any(bad):
        i, j = (int(x) for x in np.argwhere(bad)[0])
        why = limit_text(robot.chain.joints[j], float(path[i, j]))
        raise JointLimitError(f"the line breaks a joint limit {_where(P, W, s, i)}: {why}")
    return path


def _follow_one_branch(robot: Robot, cand: Array, reach: Array, q0: Array) -> Array | None:
    """The common case, vectorised: one IK branch is reachable all along, never further than
    :data:`JUMP` from one point to the next, and always the nearest; None when it is not."""
    first = _unwrapped(robot, cand[0], q0)
    d0 = np.where(reach[0], np.max(np.abs(first - q0), axis=-1), np.inf)
    k = int(np.argmin(d0))
    if not (np.all(reach[:, k]) and d0[k] <= JUMP):
        return None
    seq = cand[:, k].copy()
    revolute = np.array([j.kind == "revolute" for j in robot.chain.joints])
    seq[:, revolute] = np.unwrap(np.vstack([q0[revolute], seq[:, revolute]]), axis=0)[1:]
    if len(seq) > 1 and np.max(np.abs(np.diff(seq, axis=0))) > JUMP:
        return None
    prev = np.vstack([q0, seq[:-1]])
    others = _unwrapped(robot, cand, prev[:, None, :])
    dist = np.where(reach, np.max(np.abs(others - prev[:, None, :]), axis=-1), np.inf)
    if np.any(dist.min(axis=1) < dist[:, k]):
        return None
    return seq


def _follow_point_by_point(
    robot: Robot, P: Array, W: Array, s: Array, q0: Array, cand: Array, reach: Array, miss: Array
) -> Array:
    """The general case: a plain loop over plain floats, since each choice depends on the last."""
    joints = robot.chain.joints
    revolute = [j.kind == "revolute" for j in joints]
    lower, upper = (robot.lower - LIMIT_TOLERANCE).tolist(), (robot.upper + LIMIT_TOLERANCE).tolist()
    tau = 2.0 * math.pi
    path: list[list[float]] = []
    prev: list[float] = q0.tolist()
    for i, (cands, oks) in enumerate(zip(cand.tolist(), reach.tolist(), strict=True)):
        best: list[float] | None = None
        best_dist = math.inf
        for c, ok in zip(cands, oks, strict=True):
            if not ok:
                continue
            c = [v + tau * round((p - v) / tau) if rev else v for v, p, rev in zip(c, prev, revolute, strict=True)]
            dist = max(abs(v - p) for v, p in zip(c, prev, strict=True))
            if dist < best_dist:
                best, best_dist = c, dist
        if best is None:
            raise UnreachableError(
                f"the line leaves the workspace {_where(P, W, s, i)}, {miss[i] * 1000:.1f} mm beyond reach"
            )
        if best_dist > JUMP:
            j = max(range(len(best)), key=lambda m: abs(best[m] - prev[m]))
            raise JointLimitError(
                f"the line needs {joints[j].name} to jump by {value_text(joints[j], abs(best[j] - prev[j]))} "
                f"{_where(P, W, s, i)}, so no continuous straight line exists there; a joint-space move can go instead"
            )
        for joint, v, lo, hi in zip(joints, best, lower, upper, strict=True):
            if not lo <= v <= hi:
                raise JointLimitError(f"the line breaks a joint limit {_where(P, W, s, i)}: {limit_text(joint, v)}")
        path.append(best)
        prev = best
    return np.array(path)


def _pick(robot: Robot, P: Array, W: Array, guide: Array) -> Array:
    """``(M, n)``: the IK of each point on the branch of ``guide`` ``(M, n)`` (the dense path)."""
    batch = robot.ik_batch(P, W, near=guide)
    c = _unwrapped(robot, batch.q, guide[:, None, :])
    dist = np.where(batch.reachable, np.max(np.abs(c - guide[:, None, :]), axis=-1), np.inf)
    k = np.argmin(dist, axis=1)
    out: Array = c[np.arange(len(P)), k]
    return out


def _interp(x: Array, xp: Array, fp: Array) -> Array:
    """Per-column linear interpolation of ``fp`` ``(N, n)`` at ``x`` ``(M,)``."""
    return np.stack([np.interp(x, xp, col) for col in fp.T], axis=-1)


def plan_line(
    robot: Robot,
    start: object,
    position: object,
    pitch: object,
    *,
    duration: float | None = None,
    profile: str = "quintic",
    rate: float = DEFAULT_RATE,
    opening: float | None = None,
) -> Trajectory:
    """A validated straight-line move of the tool from where ``start`` puts it to ``position``.

    Parameters
    ----------
    robot : Robot
        An arm with closed-form IK (a yaw joint and three parallel pitch joints).
    start : (n,) array_like
        The joints now (rad); the line starts at ``robot.fk(start)`` with ``robot.pitch(start)``.
    position : (3,) array_like
        The end of the line (m, world frame).
    pitch : float
        The tool pitch at the end (rad, +pi/2 = pointing down); it changes linearly along the line.
    duration : float, optional
        Seconds; default the shortest within every joint's velocity and acceleration limits.
    profile : "quintic" or "trapezoid"
        How the tool's progress along the line is timed (a trapezoidal line accelerates for the
        first quarter, cruises, and decelerates for the last quarter).
    rate : float
        Samples per second.
    opening : float, optional
        The gripper's opening (m) the collision check places the fingers at: the arm's, when it
        is known (:class:`robokin.Arm` passes it); default fully open.

    Returns
    -------
    Trajectory
        Every sample puts the tool exactly on the line (the IK of that point).

    Raises
    ------
    UnreachableError, JointLimitError
        Where the line leaves the workspace, breaks a limit or needs a joint jump; or when
        ``duration`` is too short for the limits.
    CollisionError
        Where the line would bring the arm within the clearance margin of something (the path
        follows the branch of ``start``: another branch would need a jump).
    """
    shape = prof.check_profile(profile)
    wanted = prof.check_duration(duration)
    hz = check_rate(rate)
    q0 = start_configuration(robot, start)
    p1 = np.array(validate.position(position))
    w1 = validate.finite_scalar(pitch, "pitch")
    p0 = robot.fk(q0)[:3, 3]
    w0 = float(robot.pitch(q0))
    length, turn = float(np.linalg.norm(p1 - p0)), abs(w1 - w0)
    if length < 1e-9 and turn < 1e-9:
        return still(q0)

    # 1. the dense path and its derivatives along s
    count = max(MIN_POINTS, math.ceil(length / LINE_STEP), math.ceil(turn / PITCH_STEP)) + 1
    s = np.linspace(0.0, 1.0, count)
    P, W = _line_point(p0, p1, w0, w1, s)
    path = _follow(robot, P, W, s, q0)
    from robokin.collision.check import blocked_line_error, first_contact

    blocked = first_contact(robot, s, path)  # s stands for time: the contact's "time" is the fraction along
    if blocked is not None:
        raise blocked_line_error(blocked)
    dq = np.gradient(path, s, axis=0, edge_order=2)
    ddq = np.gradient(dq, s, axis=0, edge_order=2)

    # 2. the shortest duration: for a fixed shape, velocities scale as 1/T and accelerations as 1/T^2
    unit = prof.TimeScaling(shape, 1.0, LINE_RAMP if shape == "trapezoid" else 0.0)
    su, sdu, sddu = unit.evaluate(np.linspace(0.0, 1.0, TIMING_POINTS))
    d1, d2 = _interp(su, s, dq), _interp(su, s, ddq)
    need_v = np.max(np.abs(d1 * sdu[:, None]), axis=0) / robot.velocity_limits
    need_a = np.max(np.abs(d2 * sdu[:, None] ** 2 + d1 * sddu[:, None]), axis=0) / robot.acceleration_limits
    need = np.maximum(need_v, np.sqrt(need_a)) * (1.0 + TIMING_MARGIN)  # per joint: the shortest T
    shortest = float(np.max(need))
    if not shortest <= prof.MAX_DURATION:
        raise too_slow(robot, shortest, need)
    if wanted is not None and wanted < shortest:
        k = 1.0 + TIMING_MARGIN
        raise too_fast(robot, wanted, need_v * k / wanted, need_a * k * k / wanted**2, shortest)
    T = shortest if wanted is None else wanted
    scaling = prof.TimeScaling(shape, T, LINE_RAMP * T if shape == "trapezoid" else 0.0)

    # 3. the IK at each sample time, on the path's branch
    t = prof.sample_times(T, hz)
    st, sdt, _ = scaling.evaluate(t)
    Pt, Wt = _line_point(p0, p1, w0, w1, st)
    q = _pick(robot, Pt, Wt, _interp(st, s, path))
    q[0] = q0
    qd = _interp(st, s, dq) * sdt[:, None]
    qd[0] = qd[-1] = 0.0
    traj = Trajectory(t, q, qd)
    validate_trajectory(robot, traj, start=q0, opening=opening)
    return traj
