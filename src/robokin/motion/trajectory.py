"""Sampled joint trajectories and joint-space moves.

A joint move follows the straight segment from ``start`` to ``goal`` in joint space,
``q(t) = start + s(t) (goal - start)``, at the pace of one time scaling (see
:mod:`robokin.motion.profile`). Unless a duration is given it is the shortest one that keeps every
joint within its velocity and acceleration limits; all joints start and arrive together.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from robokin.errors import InputError, JointLimitError
from robokin.geometry import Array
from robokin.model import Robot
from robokin.motion import profile as prof
from robokin.motion.limits import goal_configuration, start_configuration, validate_trajectory
from robokin.motion.torque import torque_problem

#: samples per second of a planned trajectory, unless the caller asks for another rate
DEFAULT_RATE = 100.0
#: joint displacements below this (rad or m) do not move
STILL = 1e-12
#: a move planned at its fastest that needs more torque than a servo has (a long sweep cruising near
#: the servos' no-load speed) is slowed down by this factor at a time, at most RETIME_STEPS times
RETIME_FACTOR = 1.15
RETIME_STEPS = 25


class Trajectory(NamedTuple):
    """A joint trajectory sampled in time, at rest at both ends.

    Attributes
    ----------
    t : (K,) array
        Sample times (s), from 0, strictly increasing. ``K = 1`` for a move that does not move.
    q : (K, n) array
        Joint positions (rad or m) at each sample.
    qd : (K, n) array
        Joint velocities (rad/s or m/s) at each sample.
    """

    t: Array
    q: Array
    qd: Array

    @property
    def duration(self) -> float:
        return float(self.t[-1])

    @property
    def start(self) -> Array:
        """``(n,)`` the first sample."""
        out: Array = self.q[0].copy()
        return out

    @property
    def goal(self) -> Array:
        """``(n,)`` the last sample."""
        out: Array = self.q[-1].copy()
        return out

    def interpolate(self, times: ArrayLike) -> tuple[Array, Array]:
        """Positions and velocities ``(M, n)`` at ``(M,)`` times, linear between samples and held
        at the ends outside ``[0, duration]``."""
        tt = np.asarray(times, dtype=float).reshape(-1)
        if len(self.t) == 1:
            return np.repeat(self.q, len(tt), axis=0), np.zeros((len(tt), self.q.shape[1]))
        q = np.stack([np.interp(tt, self.t, col) for col in self.q.T], axis=-1)
        qd = np.stack([np.interp(tt, self.t, col) for col in self.qd.T], axis=-1)
        return q, qd


def check_rate(rate: float) -> float:
    """``rate`` (samples per second) if within (0, MAX_RATE], else InputError."""
    try:
        r = float(rate)
    except (TypeError, ValueError, OverflowError):
        raise InputError(f"a trajectory's sample rate must be a number of samples per second, got {rate!r}") from None
    if not (np.isfinite(r) and 0.0 < r <= MAX_RATE):
        raise InputError(
            f"a trajectory's sample rate must be a positive number of samples per second up to {MAX_RATE:g}, "
            f"got {rate!r}"
        )
    return r


#: the highest sample rate a trajectory may have (Hz)
MAX_RATE = 10_000.0


def still(q: Array) -> Trajectory:
    """The one-sample trajectory that stays at ``q`` ``(n,)``."""
    return Trajectory(np.zeros(1), q.reshape(1, -1).copy(), np.zeros((1, q.shape[-1])))


def too_fast(robot: Robot, duration: float, velocity: Array, acceleration: Array, shortest: float) -> JointLimitError:
    """The error for a requested duration that would break a joint's limits.

    ``velocity`` and ``acceleration`` ``(n,)`` are, per joint, the multiple of its limit that the
    move would need (> 1 breaks it).
    """
    worst = np.maximum(velocity, acceleration)
    i = int(np.argmax(worst))
    what = "velocity" if velocity[i] >= acceleration[i] else "acceleration"
    return JointLimitError(
        f"a {duration:.3g} s move is too fast: {robot.joint_names[i]} would need {worst[i]:.1f} times its {what} "
        f"limit; the shortest allowed duration is {shortest:.3g} s"
    )


def too_slow(robot: Robot, shortest: float, need: Array) -> JointLimitError:
    """The error for a move whose shortest duration within the limits is above
    :data:`~robokin.motion.profile.MAX_DURATION`; ``need (n,)`` is each joint's shortest duration (s)."""
    i = int(np.argmax(need))
    j = robot.chain.joints[i]
    unit = "rad" if j.kind == "revolute" else "m"
    return JointLimitError(
        f"the move would take {shortest:.4g} s within {j.name}'s limits ({j.velocity:.3g} {unit}/s, "
        f"{j.acceleration:.3g} {unit}/s^2); a move takes at most {prof.MAX_DURATION:g} s: move a shorter way "
        "or raise that joint's limits in the robot file"
    )


def plan_joint_move(
    robot: Robot,
    start: object,
    goal: object,
    *,
    duration: float | None = None,
    profile: str = "quintic",
    rate: float = DEFAULT_RATE,
    opening: float | None = None,
) -> Trajectory:
    """A validated straight joint-space move from ``start`` to ``goal``.

    Parameters
    ----------
    robot : Robot
    start, goal : (n,) array_like
        Joint values (rad or m). ``goal`` must be within the joint limits; ``start`` too, up to
        :data:`robokin.motion.limits.SNAP` (it is then moved onto the limit).
    duration : float, optional
        Seconds. Default: the shortest that keeps every joint within its velocity and
        acceleration limits. A shorter one raises :class:`JointLimitError` naming the minimum.
    profile : "quintic" or "trapezoid"
    rate : float
        Samples per second.
    opening : float, optional
        The gripper's opening (m) the collision check places the fingers at: the arm's, when it
        is known (:class:`robokin.Arm` passes it); default fully open.

    Without a ``duration``, a move whose fastest timing needs more torque than a joint's servo has
    (:mod:`robokin.motion.torque`: a long sweep near the servos' no-load speed) is slowed down,
    :data:`RETIME_FACTOR` at a time, until it does not; one that still does (a payload too heavy to
    hold) is refused by the check.

    Returns
    -------
    Trajectory
        ``K = ceil(duration * rate) + 1`` samples, exactly ``start`` first and ``goal`` last.
    """
    shape = prof.check_profile(profile)
    wanted = prof.check_duration(duration)
    hz = check_rate(rate)
    q0 = start_configuration(robot, start)
    q1 = goal_configuration(robot, goal)
    delta = q1 - q0
    span = np.abs(delta)
    if np.all(span <= STILL):
        return still(q0)
    moving = span > STILL
    # the limits of ds/dt and d2s/dt2 that keep every joint within its own
    v = float(np.min(robot.velocity_limits[moving] / span[moving]))
    a = float(np.min(robot.acceleration_limits[moving] / span[moving]))
    fastest = prof.fastest(shape, v, a)
    if not fastest.duration <= prof.MAX_DURATION:
        vs, accs = robot.velocity_limits / np.maximum(span, STILL), robot.acceleration_limits / np.maximum(span, STILL)
        each = np.array([prof.fastest(shape, float(x), float(y)).duration for x, y in zip(vs, accs, strict=True)])
        raise too_slow(robot, fastest.duration, np.where(moving, each, 0.0))
    if wanted is None:
        scaling = fastest
    else:
        scaling = prof.with_duration(shape, wanted, a)
        need_v = scaling.peak_velocity * span / robot.velocity_limits
        need_a = scaling.peak_acceleration * span / robot.acceleration_limits
        if max(np.max(need_v), np.max(need_a)) > 1.0 + 1e-9:
            raise too_fast(robot, wanted, need_v, need_a, fastest.duration)
    traj = _sampled(scaling, hz, q0, q1)
    holding = torque_problem(robot, traj, holding=True)
    if holding is not None:  # a servo cannot even hold the arm somewhere along the way: no timing helps
        raise holding
    if wanted is None:  # the fastest move within the limits, slowed down until the servos can drive it
        for _ in range(RETIME_STEPS):
            longer = traj.duration * RETIME_FACTOR
            if torque_problem(robot, traj) is None or longer > prof.MAX_DURATION:
                break
            traj = _sampled(prof.with_duration(shape, longer, a), hz, q0, q1)
    validate_trajectory(robot, traj, start=q0, opening=opening)
    return traj


def _sampled(scaling: prof.TimeScaling, rate: float, q0: Array, q1: Array) -> Trajectory:
    t = prof.sample_times(scaling.duration, rate)
    s, sd, _ = scaling.evaluate(t)
    delta = q1 - q0
    q = q0 + s[:, None] * delta
    q[-1] = q1
    return Trajectory(t, q, sd[:, None] * delta)
