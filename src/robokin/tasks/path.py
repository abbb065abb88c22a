"""Cartesian paths of the tool: IK with branch continuity, then timing from a tool speed.

Planning a path of dense points ``P`` ``(N, 3)`` at pitches ``W`` ``(N,)`` has three passes:

1. **IK** (:func:`follow`): the closed-form IK of every point, each time the solution within the
   joint limits nearest the previous one (the first nearest the arm's joints). The path is
   refused, with the place, where a point is out of reach, breaks a limit or needs a joint jump
   (more than :data:`JUMP` between neighbouring points).
2. **Speed** (:func:`speed_profile`): the tool's speed along the path is at most the asked speed,
   at most what keeps every joint within its velocity limit, and at most ``sqrt(A r)`` on a
   bend of radius ``r`` (``A`` the tool acceleration); at a corner sharper than
   :data:`CORNER` the tool stops. A forward and a backward pass keep the tool's acceleration
   along the path within ``A``, from rest to rest.
3. **Samples** (:func:`time_path`): the tool's position at each sample time (``rate`` per
   second) and its IK on the path's branch. When the joints' velocity or acceleration limits are
   still exceeded between samples, the whole timing is slowed down evenly until they hold.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from robokin import validate
from robokin.chain import LIMIT_TOLERANCE
from robokin.errors import InputError, JointLimitError, UnreachableError
from robokin.geometry import Array
from robokin.model import Robot
from robokin.motion.limits import limit_text, start_configuration, validate_trajectory, value_text
from robokin.motion.profile import MAX_DURATION
from robokin.motion.trajectory import DEFAULT_RATE, Trajectory, check_rate

#: a joint change (rad or m) this large between neighbouring dense points is a jump
JUMP = 0.2
#: a turn of the path sharper than this (rad) at one point is a corner: the tool stops there
CORNER = math.radians(20.0)
#: the tool's default acceleration along and across the path (m/s^2)
DEFAULT_ACCELERATION = 0.5
#: the share of each joint's velocity and acceleration limit the timing aims at
LIMIT_SHARE = 0.9
#: how many times the timing may be slowed down to meet the joint limits
RETIMES = 6
#: how far (m) the tool may leave the path between two samples (checked halfway between them)
SAMPLE_TOLERANCE = 5e-4


def _where(P: Array, i: int) -> str:
    x, y, z = (float(v) for v in P[i])
    return f"at point {i + 1} of {len(P)}, ({x:.4f}, {y:.4f}, {z:.4f}) m"


def _nearest_turn(robot: Robot, c: list[float], prev: list[float]) -> list[float]:
    """``c`` with each revolute joint moved by whole turns towards ``prev`` when that stays within
    its limits."""
    out = []
    for v, p, j in zip(c, prev, robot.chain.joints, strict=True):
        if j.kind == "revolute":
            w = v + 2.0 * math.pi * round((p - v) / (2.0 * math.pi))
            if j.lower - LIMIT_TOLERANCE <= w <= j.upper + LIMIT_TOLERANCE:
                v = w
        out.append(v)
    return out


def follow(robot: Robot, P: Array, W: Array, q0: Array, what: str = "the path") -> Array:
    """``(N, n)`` the IK of points ``P`` ``(N, 3)`` at pitches ``W`` ``(N,)`` with branch
    continuity, starting nearest ``q0``; raises :class:`UnreachableError` or
    :class:`JointLimitError` at the first point that cannot be followed."""
    batch = robot.ik_batch(P, W, near=q0)
    joints = robot.chain.joints
    prev = [float(v) for v in q0]
    path: list[list[float]] = []
    for i, (cands, ok, reach) in enumerate(
        zip(batch.q.tolist(), batch.within_limits.tolist(), batch.reachable.tolist(), strict=True)
    ):
        best: list[float] | None = None
        best_dist = math.inf
        for c, good in zip(cands, ok, strict=True):
            if not good:
                continue
            c = _nearest_turn(robot, c, prev)
            dist = max(abs(a - b) for a, b in zip(c, prev, strict=True))
            if dist < best_dist:
                best, best_dist = c, dist
        if best is None:
            if not any(reach):
                miss = float(batch.miss[i]) * 1000.0
                by = f"{miss:.1f} mm" if miss >= 0.05 else "less than 0.1 mm"
                raise UnreachableError(f"{what} leaves the workspace {_where(P, i)}, {by} beyond reach")
            k = reach.index(True)
            why = next(
                (t for t in (limit_text(j, float(v)) for j, v in zip(joints, cands[k], strict=True)) if t), "a limit"
            )
            raise JointLimitError(f"{what} breaks a joint limit {_where(P, i)}: {why}")
        if path and best_dist > JUMP:
            j = max(range(len(best)), key=lambda m: abs(best[m] - prev[m]))
            raise JointLimitError(
                f"{what} needs {joints[j].name} to jump by {value_text(joints[j], abs(best[j] - prev[j]))} "
                f"{_where(P, i)}; make the shape smaller or move it away from the edge of the workspace"
            )
        path.append(best)
        prev = best
    return np.array(path)


def _turns(P: Array) -> Array:
    """``(N,)`` the turn (rad) of the path at each point; 0 at both ends."""
    d = np.diff(P, axis=0)
    d = d / np.linalg.norm(d, axis=1)[:, None]
    out = np.zeros(len(P))
    out[1:-1] = np.arccos(np.clip(np.sum(d[:-1] * d[1:], axis=1), -1.0, 1.0))
    return out


def split_corners(P: Array, W: Array) -> tuple[Array, Array]:
    """``P``, ``W`` with a midpoint added to every segment that joins two stops (corners or the
    ends), so that the tool can speed up and slow down on it."""
    stop = _turns(P) > CORNER
    stop[0] = stop[-1] = True
    both = np.flatnonzero(stop[:-1] & stop[1:])
    if len(both) == 0:
        return P, W
    mids = (P[both] + P[both + 1]) / 2.0
    wm = (W[both] + W[both + 1]) / 2.0
    return np.insert(P, both + 1, mids, axis=0), np.insert(W, both + 1, wm)


def speed_profile(
    robot: Robot, P: Array, path: Array, speed: float, acceleration: float = DEFAULT_ACCELERATION
) -> Array:
    """``(N,)`` the tool's speed (m/s) at each dense point, from rest to rest (see the module)."""
    seg = np.linalg.norm(np.diff(P, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    cap = np.full(len(P), speed)
    # joints: |dq/ds| v <= share of each velocity limit
    dq = np.gradient(path, s, axis=0)
    with np.errstate(divide="ignore"):
        per_joint: Array = LIMIT_SHARE * robot.velocity_limits / np.abs(dq)
    cap = np.minimum(cap, np.min(per_joint, axis=1))
    # bends: v <= sqrt(A r), corners: v = 0
    turn = _turns(P)[1:-1]
    mean_ds = (seg[:-1] + seg[1:]) / 2.0
    with np.errstate(divide="ignore"):
        bend = np.sqrt(acceleration * mean_ds / turn)
    bend[turn > CORNER] = 0.0
    cap[1:-1] = np.minimum(cap[1:-1], bend)
    cap[0] = cap[-1] = 0.0
    v = cap.copy()
    for i in range(1, len(v)):  # accelerate from rest
        v[i] = min(v[i], math.sqrt(v[i - 1] ** 2 + 2.0 * acceleration * seg[i - 1]))
    for i in range(len(v) - 2, -1, -1):  # and decelerate to rest
        v[i] = min(v[i], math.sqrt(v[i + 1] ** 2 + 2.0 * acceleration * seg[i]))
    out: Array = v
    return out


class PathPlan(NamedTuple):
    """A timed Cartesian path.

    Attributes
    ----------
    trajectory : Trajectory
        Validated; it starts at the first dense point.
    points : (N, 3) array
        The dense path of the tool point (m).
    pitches : (N,) array
        The tool pitch at each point (rad).
    path : (N, n) array
        The IK of each dense point on the chosen branch.
    length : float
        Metres along the path.
    slowdown : float
        How much the timing was slowed down to meet the joints' limits (1 = not at all).
    """

    trajectory: Trajectory
    points: Array
    pitches: Array
    path: Array
    length: float
    slowdown: float


def _times(seg: Array, v: Array) -> Array:
    """``(N,)`` the time at each dense point, at constant acceleration between neighbours."""
    mean = (v[:-1] + v[1:]) / 2.0
    if np.any(mean <= 0.0):
        raise InputError("the path stands still between two of its points; a tool speed must be positive")
    with np.errstate(over="ignore"):  # a tiny speed: an infinite time, refused by the caller
        out: Array = np.concatenate([[0.0], np.cumsum(seg / mean)])
    return out


def _progress(t: Array, t_dense: Array, s: Array, v: Array) -> Array:
    """``s(t)`` (m along the path) at times ``t``: constant acceleration between dense points, so
    that the tool's velocity is continuous."""
    i = np.clip(np.searchsorted(t_dense, t, side="right") - 1, 0, len(t_dense) - 2)
    dt = t_dense[i + 1] - t_dense[i]
    tau = np.clip(t - t_dense[i], 0.0, dt)
    a = (v[i + 1] - v[i]) / dt
    out: Array = np.minimum(s[i] + v[i] * tau + 0.5 * a * tau * tau, s[i + 1])
    return out


def time_path(
    robot: Robot,
    P: Array,
    W: Array,
    start: object,
    *,
    speed: float,
    acceleration: float = DEFAULT_ACCELERATION,
    rate: float = DEFAULT_RATE,
    what: str = "the path",
) -> PathPlan:
    """A validated trajectory of the tool along the dense path ``P`` ``(N, 3)`` at pitches ``W``.

    Parameters
    ----------
    robot : Robot
        An arm with closed-form IK.
    P : (N, 3) array
        Dense points (m), at most a few millimetres apart; the first is where the tool is at
        ``start``.
    W : (N,) array
        Tool pitch at each point (rad).
    start : (n,) array_like
        The joints at the first point (the IK branch the path keeps).
    speed : float
        The tool's cruise speed (m/s).
    acceleration : float
        The tool's largest acceleration (m/s^2), along the path and across it on bends.
    rate : float
        Samples per second.
    what : str
        How messages name the path.
    """
    speed = validate.finite_scalar(speed, "the tool speed")
    if not speed > 0.0:
        raise InputError(f"the tool speed must be a positive number of m/s, got {speed}")
    acceleration = validate.finite_scalar(acceleration, "the tool acceleration")
    if not acceleration > 0.0:
        raise InputError(f"the tool acceleration must be a positive number of m/s², got {acceleration}")
    hz = check_rate(rate)
    q0 = start_configuration(robot, start)
    P, W = split_corners(np.asarray(P, dtype=float), np.asarray(W, dtype=float))
    path = follow(robot, P, W, q0, what)
    seg = np.linalg.norm(np.diff(P, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    v = speed_profile(robot, P, path, speed, acceleration)
    if not np.all((v[:-1] + v[1:]) / 2.0 > 0.0):  # corners have moving neighbours: a speed that underflows
        raise InputError(
            f"{what} would take forever at {speed:.6g} m/s; a path takes at most {MAX_DURATION:g} s: "
            "make the tool faster"
        )
    t_dense = _times(seg, v)
    slow = 1.0
    for _ in range(RETIMES):
        T = float(t_dense[-1]) * slow
        if not T <= MAX_DURATION:
            raise InputError(
                f"{what} would take {T:.6g} s at {speed:.6g} m/s; a path takes at most {MAX_DURATION:g} s: "
                "make the tool faster or the path shorter"
            )
        t = np.linspace(0.0, T, max(2, math.ceil(T * hz - 1e-9) + 1))
        st = _progress(t, t_dense * slow, s, v / slow)
        guide = np.stack([np.interp(st, s, col) for col in path.T], axis=-1)
        Pt = np.stack([np.interp(st, s, col) for col in P.T], axis=-1)
        Wt = np.interp(st, s, W)
        q = _pick(robot, Pt, Wt, guide)
        q[0] = path[0]
        q[-1] = path[-1]
        qd = np.gradient(q, t, axis=0)
        qd[0] = qd[-1] = 0.0
        qdd = np.gradient(qd, t, axis=0)
        need = max(
            float(np.max(np.abs(qd) / robot.velocity_limits)),
            math.sqrt(float(np.max(np.abs(qdd) / robot.acceleration_limits))),
        )
        if need <= 1.0:
            break
        slow *= need * 1.05
    else:
        raise JointLimitError(f"{what} cannot be timed within the joints' velocity and acceleration limits")
    stray = _stray(robot, t, q, t_dense * slow, s, v / slow, P)
    if stray > SAMPLE_TOLERANCE:  # too few samples: the joints' straight steps between them leave the path
        raise InputError(
            f"{what} sampled {hz:g} times a second leaves the path by {stray * 1000:.1f} mm between samples "
            f"(at most {SAMPLE_TOLERANCE * 1000:g} mm): use a higher sample rate, like the default {DEFAULT_RATE:g}"
        )
    traj = Trajectory(t, q, qd)
    validate_trajectory(robot, traj, start=q0)
    return PathPlan(traj, P, W, path, float(s[-1]), slow)


def _stray(robot: Robot, t: Array, q: Array, t_dense: Array, s: Array, v: Array, P: Array) -> float:
    """The largest distance (m) between the tool halfway between two samples (a backend moves the
    joints on straight lines between them) and where the path puts the tool at that instant."""
    if len(t) < 2:
        return 0.0
    tm = (t[:-1] + t[1:]) / 2.0
    sm = _progress(tm, t_dense, s, v)
    Pm = np.stack([np.interp(sm, s, col) for col in P.T], axis=-1)
    tool = robot.fk((q[:-1] + q[1:]) / 2.0)[:, :3, 3]
    return float(np.max(np.linalg.norm(tool - Pm, axis=1)))


def _pick(robot: Robot, P: Array, W: Array, guide: Array) -> Array:
    """``(M, n)`` the IK of each point nearest ``guide`` ``(M, n)`` (the dense path between points)."""
    batch = robot.ik_batch(P, W, near=guide)
    c = batch.q
    revolute = np.array([j.kind == "revolute" for j in robot.chain.joints])
    turns = np.round((guide[:, None, :] - c) / (2.0 * math.pi))
    c = c + np.where(revolute, turns, 0.0) * 2.0 * math.pi
    dist = np.where(batch.reachable, np.max(np.abs(c - guide[:, None, :]), axis=-1), np.inf)
    k = np.argmin(dist, axis=1)
    out: Array = c[np.arange(len(P)), k]
    bad = ~np.isfinite(out).all(axis=1) | (np.max(np.abs(out - guide), axis=1) > JUMP)
    out[bad] = guide[bad]
    return out
