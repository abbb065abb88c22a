"""Replay taught waypoints: a smooth motion through them within every joint's limits.

The waypoints are split into runs at every change of the gripper. A run is one trajectory: a
C2 cubic spline through its waypoints in joint space, at rest at both ends, with segment times
first estimated from each joint's velocity and acceleration limits and then scaled evenly so that
the fastest joint just meets its limits (:data:`LIMIT_SHARE` of them): a few passes first fit
each segment's time to its own joints' limits, then one even scaling makes the whole spline meet
them. Where the C2 spline would overshoot a joint's position limit between two waypoints, a
shape-preserving (PCHIP, C1) cubic is used instead, which never passes beyond its waypoints;
``stop=True`` stops at every waypoint instead (straight joint moves). Between runs the arm rests
and the gripper moves.

Every trajectory is planned and validated before the first moves. :func:`run_replay` runs a plan
with the moves and gripper commands it is given (:meth:`robokin.Arm.replay` gives its own).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import NamedTuple, Protocol, TypeVar

import numpy as np

from robokin.errors import JointLimitError
from robokin.geometry import Array
from robokin.model import Robot
from robokin.motion.limits import start_configuration, validate_trajectory
from robokin.motion.plan import MotionPlan, plan_joints
from robokin.motion.trajectory import DEFAULT_RATE, Trajectory, check_rate
from robokin.tasks.teachfile import TeachFile

#: the share of each joint's velocity and acceleration limits a replay uses at most
LIMIT_SHARE = 0.95
#: waypoints closer than this (rad or m, every joint) to the previous one are skipped
SAME = 1e-5
#: the shortest time (s) between two waypoints
MIN_SEGMENT = 0.02
#: passes that fit each segment's time to its own joints' limits, before the final even scaling
SWEEPS = 8
#: points per segment on which the limits are checked while timing
SEGMENT_SAMPLES = 24
#: passes of Jacobi's iteration for the spline's knot velocities (each at least halves the error)
JACOBI_PASSES = 64
#: segments evaluated at a time while timing (bounds the memory of a long recording)
CHUNK = 4096


class Step(NamedTuple):
    """One step of a replay: a move (``plan``) or a gripper command (``gripper``, m)."""

    plan: MotionPlan | None
    gripper: float | None


class ReplayPlan(NamedTuple):
    """Every step of a replay, validated.

    Attributes
    ----------
    steps : list of Step
    smooth : bool
        True when every run is one smooth spline; False when some stop at each waypoint.
    waypoints : int
    duration : float
        Seconds of arm motion in all.
    """

    steps: list[Step]
    smooth: bool
    waypoints: int
    duration: float


def _distinct(points: list[Array]) -> Array:
    rows = [np.asarray(p, dtype=float).tolist() for p in points]
    out = [rows[0]]
    for p in rows[1:]:
        last = out[-1]
        if max(abs(a - b) for a, b in zip(p, last, strict=True)) > SAME:
            out.append(p)
    return np.array(out, dtype=float)


def _knot_velocities(Q: Array, h: Array) -> Array:
    """``(N, n)`` the C2 cubic spline's velocities at the knots ``Q`` ``(N, n)`` with segment
    times ``h`` ``(N-1,)``, at rest at both ends.

    The interior velocities solve a tridiagonal system whose off-diagonal entries sum to exactly
    half its diagonal, row by row; Jacobi's iteration therefore gains at least a factor 2 per pass,
    and :data:`JACOBI_PASSES` passes reach the solution to rounding, in O(N) time and memory for
    any number of waypoints (a dense solve of a long recording would need O(N^2) memory).
    """
    N = len(Q)
    m = np.zeros_like(Q)
    if N <= 2:
        return m
    h0, h1 = h[:-1, None], h[1:, None]  # the segment before and after each interior knot
    diag = 2.0 * (h0 + h1)
    rhs = 3.0 * (h1 * (Q[1:-1] - Q[:-2]) / h0 + h0 * (Q[2:] - Q[1:-1]) / h1)
    x = rhs / diag
    for _ in range(JACOBI_PASSES):
        near = np.zeros_like(x)
        near[1:] += h1[1:] * x[:-1]  # the knot before: coefficient h[i]
        near[:-1] += h0[:-1] * x[1:]  # the knot after: coefficient h[i-1]
        x = (rhs - near) / diag
    m[1:-1] = x
    return m


def _monotone_velocities(Q: Array, h: Array) -> Array:
    """``(N, n)`` knot velocities of a shape-preserving (PCHIP) cubic through ``Q``: zero where
    a joint turns back, so that it never overshoots its waypoints (C1, not C2)."""
    m = np.zeros_like(Q)
    if len(Q) <= 2:
        return m
    d = np.diff(Q, axis=0) / h[:, None]
    h0, h1 = h[:-1, None], h[1:, None]
    w1, w2 = 2.0 * h1 + h0, h1 + 2.0 * h0
    d0, d1 = d[:-1], d[1:]
    same = d0 * d1 > 0.0
    with np.errstate(divide="ignore", invalid="ignore"):
        mean = (w1 + w2) / (w1 / d0 + w2 / d1)
    m[1:-1] = np.where(same, mean, 0.0)
    return m


def _evaluate(Q: Array, m: Array, h: Array, t: Array) -> tuple[Array, Array, Array]:
    """Positions, velocities and accelerations of the Hermite spline at times ``t``."""
    knots = np.concatenate([[0.0], np.cumsum(h)])
    i = np.clip(np.searchsorted(knots, t, side="right") - 1, 0, len(h) - 1)
    hh = h[i][:, None]
    u = np.clip((t - knots[i])[:, None] / hh, 0.0, 1.0)
    p0, p1, m0, m1 = Q[i], Q[i + 1], m[i] * hh, m[i + 1] * hh
    h00, h10, h01, h11 = 2 * u**3 - 3 * u**2 + 1, u**3 - 2 * u**2 + u, -2 * u**3 + 3 * u**2, u**3 - u**2
    q = h00 * p0 + h10 * m0 + h01 * p1 + h11 * m1
    d00, d10, d01, d11 = 6 * u**2 - 6 * u, 3 * u**2 - 4 * u + 1, -6 * u**2 + 6 * u, 3 * u**2 - 2 * u
    qd = (d00 * p0 + d10 * m0 + d01 * p1 + d11 * m1) / hh
    e00, e10, e01, e11 = 12 * u - 6, 6 * u - 4, -12 * u + 6, 6 * u - 2
    qdd = (e00 * p0 + e10 * m0 + e01 * p1 + e11 * m1) / hh**2
    return q, qd, qdd


def _segment_need(Q: Array, m: Array, h: Array, v: Array, a: Array) -> Array:
    """``(N-1,)`` for each segment of the Hermite spline, the largest share of a joint's velocity
    ``v`` or (square root of) acceleration ``a`` limit it needs, on :data:`SEGMENT_SAMPLES` points."""
    u = np.linspace(0.0, 1.0, SEGMENT_SAMPLES)[None, :, None]
    d10, d11 = 3 * u**2 - 4 * u + 1, 3 * u**2 - 2 * u
    d01 = -6 * u**2 + 6 * u
    e01, e10, e11 = -12 * u + 6, 6 * u - 4, 6 * u - 2
    out = np.empty(len(h))
    for lo in range(0, len(h), CHUNK):
        hi = min(lo + CHUNK, len(h))
        hh = h[lo:hi, None, None]
        dp = (Q[lo + 1 : hi + 1] - Q[lo:hi])[:, None, :]  # p1 - p0 (d00 = -d01, e00 = -e01)
        m0, m1 = m[lo:hi, None, :] * hh, m[lo + 1 : hi + 1, None, :] * hh
        qd = (d01 * dp + d10 * m0 + d11 * m1) / hh
        qdd = (e01 * dp + e10 * m0 + e11 * m1) / hh**2
        out[lo:hi] = np.maximum(np.abs(qd) / v, np.sqrt(np.abs(qdd) / a)).max(axis=(1, 2))
    return out


def smooth_through(robot: Robot, points: list[Array], *, rate: float = DEFAULT_RATE) -> Trajectory | None:
    """A validated spline trajectory through ``points`` (the first is where the arm is): the C2
    cubic spline, or where it would leave a joint's position limits between two waypoints the
    shape-preserving (C1) one; None only when neither stays within them."""
    for knots in (_knot_velocities, _monotone_velocities):
        traj = _spline(robot, points, knots, check_rate(rate))
        if traj is not None:
            return traj
    return None


def _spline(
    robot: Robot, points: list[Array], knot_velocities: Callable[[Array, Array], Array], hz: float
) -> Trajectory | None:
    Q = _distinct(points)
    if len(Q) == 1:
        return Trajectory(np.zeros(1), Q[:1].copy(), np.zeros((1, Q.shape[1])))
    v = robot.velocity_limits * LIMIT_SHARE
    a = robot.acceleration_limits * LIMIT_SHARE
    span = np.abs(np.diff(Q, axis=0))
    h = np.maximum(np.max(np.maximum(1.5 * span / v, np.sqrt(6.0 * span / a)), axis=1), MIN_SEGMENT)
    for sweep in range(SWEEPS + 3):
        m = knot_velocities(Q, h)
        need = _segment_need(Q, m, h, v, a)
        if sweep < SWEEPS:  # each segment towards its own limit (this changes the spline: repeat)
            h = np.maximum(h * np.clip(need, 0.5, 2.0) ** 0.8, MIN_SEGMENT)
        else:  # then evenly, which keeps the path: velocity ~ 1/k, acceleration ~ 1/k^2
            h = h * float(np.max(need)) * 1.005
    m = knot_velocities(Q, h)
    T = float(np.sum(h))
    t = np.linspace(0.0, T, max(2, math.ceil(T * hz - 1e-9) + 1))
    # every waypoint is a sample, however low the rate: the motion passes through each of them
    knots = np.cumsum(h)[:-1]
    i = np.searchsorted(t, knots)  # t[i - 1] < knot <= t[i]
    gap = np.minimum(t[np.minimum(i, len(t) - 1)] - knots, knots - t[np.maximum(i - 1, 0)])
    t = np.sort(np.concatenate([t, knots[np.abs(gap) > 1e-6]]))
    q, qd, _ = _evaluate(Q, m, h, t)
    q[0], q[-1] = Q[0], Q[-1]
    qd[0] = qd[-1] = 0.0
    if np.any(q < robot.lower - 1e-9) or np.any(q > robot.upper + 1e-9):
        return None
    traj = Trajectory(t, q, qd)
    validate_trajectory(robot, traj, start=Q[0])
    return traj


def plan_replay(
    robot: Robot, start: object, taught: TeachFile, *, stop: bool = False, rate: float = DEFAULT_RATE
) -> ReplayPlan:
    """Plan the replay of ``taught`` (in rad and m) from the arm's joints ``start``.

    Parameters
    ----------
    robot : Robot
    start : (n,) array_like
        The joints now; the replay first goes to the first waypoint.
    taught : TeachFile
        As :func:`robokin.tasks.teachfile.read_teach_file` returns it (SI, checked).
    stop : bool
        Stop at every waypoint (straight joint moves) instead of one smooth motion.
    rate : float
        Samples per second.
    """
    q0 = start_configuration(robot, start)
    if not taught.waypoints:
        raise JointLimitError("the teach file has no waypoints to replay")
    runs: list[tuple[float | None, list[Array]]] = []
    gripper: float | None = None
    for wp in taught.waypoints:
        if wp.gripper is not None and (gripper is None or abs(wp.gripper - gripper) > 1e-6) and runs:
            runs.append((wp.gripper, [runs[-1][1][-1]]))
        elif not runs:
            runs.append((wp.gripper, []))
        if wp.gripper is not None:
            gripper = wp.gripper
        runs[-1][1].append(np.asarray(wp.q, dtype=float))
    steps: list[Step] = []
    smooth = True
    here = q0
    for i, (grip, points) in enumerate(runs):
        if grip is not None:
            steps.append(Step(None, grip))
        path = [here, *points] if i == 0 else points
        traj = None if stop else smooth_through(robot, path, rate=rate)
        if traj is not None:
            steps.append(Step(MotionPlan(traj, traj.goal, robot.fk(traj.goal), "joint", None), None))
        else:
            smooth = smooth and stop
            prev = path[0]
            for p in path[1:]:
                plan = plan_joints(robot, prev, p, rate=rate)
                steps.append(Step(plan, None))
                prev = plan.goal
        here = points[-1]
    duration = sum(s.plan.trajectory.duration for s in steps if s.plan is not None)
    return ReplayPlan(steps, smooth and not stop, len(taught.waypoints), duration)


class Completed(Protocol):
    """What a move reports: at least whether it ran to its end (a backend's
    :class:`~robokin.backends.base.Execution`, the API's :class:`~robokin.api.MoveResult`)."""

    @property
    def completed(self) -> bool: ...


Result = TypeVar("Result", bound=Completed)


def run_replay(
    plan: ReplayPlan, move: Callable[[MotionPlan], Result], gripper: Callable[[float], object]
) -> list[Result]:
    """Execute a planned replay step by step: ``move(plan)`` runs each move and reports it,
    ``gripper(value)`` moves the gripper *joint* (m: a teach file holds joint values, not widths),
    e.g. :meth:`robokin.backends.base.Backend.gripper`. Stops early when a move does not complete;
    returns the reports of the moves that ran."""
    done = []
    for step in plan.steps:
        if step.gripper is not None:
            gripper(step.gripper)
        if step.plan is not None:
            result = move(step.plan)
            done.append(result)
            if not result.completed:
                break
    return done
