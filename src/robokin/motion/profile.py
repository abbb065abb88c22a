"""Time scalings: how a path parameter ``s`` goes from 0 to 1 over a move's duration.

Every move in robokin is a geometric path ``q(s)`` (a straight joint-space segment or the IK of a
straight Cartesian line) followed at the pace of one :class:`TimeScaling`. Two shapes exist:

* ``"quintic"``: minimum jerk, ``s = 10 u^3 - 15 u^4 + 6 u^5`` with ``u = t / T``; velocity and
  acceleration are zero at both ends. Peaks: ``ds/dt = 15 / (8 T)``, ``d2s/dt2 = 10 / (sqrt(3) T^2)``.
* ``"trapezoid"``: constant acceleration for ``ramp`` seconds, cruise, constant deceleration for
  ``ramp`` seconds (a triangle when ``ramp = T / 2``). Peaks: ``1 / (T - ramp)`` and
  ``1 / (ramp (T - ramp))``.
"""

from __future__ import annotations

import math
from typing import Literal, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from robokin.errors import InputError
from robokin.geometry import Array

Profile = Literal["quintic", "trapezoid"]
PROFILES: tuple[Profile, ...] = ("quintic", "trapezoid")

_QUINTIC_PEAK_VELOCITY = 15.0 / 8.0
_QUINTIC_PEAK_ACCELERATION = 10.0 / math.sqrt(3.0)


class TimeScaling(NamedTuple):
    """``s(t)`` from 0 at ``t = 0`` to 1 at ``t = duration``, at rest at both ends.

    Attributes
    ----------
    profile : "quintic" or "trapezoid"
    duration : float
        Seconds; 0 for a move that does not move.
    ramp : float
        Trapezoid only: the time spent accelerating (and decelerating), ``0 < ramp <= duration / 2``.
    """

    profile: Profile
    duration: float
    ramp: float = 0.0

    @property
    def peak_velocity(self) -> float:
        """The largest ``ds/dt`` (1/s)."""
        T = self.duration
        if T == 0.0:
            return 0.0
        if self.profile == "quintic":
            return _QUINTIC_PEAK_VELOCITY / T
        return 1.0 / (T - self.ramp)

    @property
    def peak_acceleration(self) -> float:
        """The largest ``|d2s/dt2|`` (1/s^2)."""
        T = self.duration
        if T == 0.0:
            return 0.0
        if self.profile == "quintic":
            return _QUINTIC_PEAK_ACCELERATION / T**2
        return 1.0 / (self.ramp * (T - self.ramp))

    def evaluate(self, t: ArrayLike) -> tuple[Array, Array, Array]:
        """``s``, ``ds/dt`` and ``d2s/dt2`` at times ``t`` (any shape; clipped to [0, duration])."""
        T = self.duration
        tt = np.clip(np.asarray(t, dtype=float), 0.0, T)
        if T == 0.0:
            return np.ones_like(tt), np.zeros_like(tt), np.zeros_like(tt)
        if self.profile == "quintic":
            u = tt / T
            s = u**3 * (10.0 + u * (-15.0 + 6.0 * u))
            sd = 30.0 * u**2 * (1.0 - u) ** 2 / T
            sdd = 60.0 * u * (1.0 - u) * (1.0 - 2.0 * u) / T**2
            return s, sd, sdd
        tr = self.ramp
        v = 1.0 / (T - tr)  # cruise speed
        a = v / tr
        rising, falling = tt < tr, tt > T - tr
        left = T - tt
        s = np.where(rising, 0.5 * a * tt**2, np.where(falling, 1.0 - 0.5 * a * left**2, v * (tt - 0.5 * tr)))
        sd = np.where(rising, a * tt, np.where(falling, a * left, v))
        sdd = np.where(rising, a, np.where(falling, -a, 0.0))
        return s, sd, sdd


def check_profile(profile: str) -> Profile:
    """``profile`` if it is a known name, else InputError listing the valid ones."""
    for p in PROFILES:
        if profile == p:
            return p
    raise InputError(f"unknown motion profile {profile!r}; use one of: {', '.join(PROFILES)}")


#: the range of durations a move may be given (s): shorter is a typo, longer is not a move
MIN_DURATION = 0.001
MAX_DURATION = 3600.0


def check_duration(duration: float | None) -> float | None:
    """``duration`` if None or a number of seconds in (0, MAX_DURATION], else InputError."""
    if duration is None:
        return None
    try:
        d = float(duration)
    except (TypeError, ValueError, OverflowError):
        raise InputError(f"a move's duration must be a positive number of seconds, got {duration!r}") from None
    if not (math.isfinite(d) and MIN_DURATION <= d <= MAX_DURATION):
        raise InputError(
            f"a move's duration must be a positive number of seconds, from {MIN_DURATION} to {MAX_DURATION:g}, "
            f"got {duration!r}"
        )
    return d


def fastest(profile: Profile, velocity: float, acceleration: float) -> TimeScaling:
    """The shortest scaling of shape ``profile`` with ``ds/dt <= velocity`` and
    ``|d2s/dt2| <= acceleration`` (both > 0, in 1/s and 1/s^2)."""
    if profile == "quintic":
        T = max(_QUINTIC_PEAK_VELOCITY / velocity, math.sqrt(_QUINTIC_PEAK_ACCELERATION / acceleration))
        return TimeScaling("quintic", T)
    if velocity**2 / acceleration >= 1.0:  # never reaches cruise speed: a triangle
        T = 2.0 / math.sqrt(acceleration)
        return TimeScaling("trapezoid", T, T / 2.0)
    return TimeScaling("trapezoid", 1.0 / velocity + velocity / acceleration, velocity / acceleration)


def with_duration(profile: Profile, duration: float, acceleration: float) -> TimeScaling:
    """The scaling of shape ``profile`` that lasts ``duration`` s.

    A trapezoid accelerates at ``acceleration`` (1/s^2) and cruises at the speed that makes it
    arrive on time; when even a triangle at that acceleration is too slow it becomes the triangle
    of that duration (whose acceleration is then above ``acceleration``: callers check peaks).
    """
    if profile == "quintic":
        return TimeScaling("quintic", duration)
    a, T = acceleration, duration
    disc = a * a * T * T - 4.0 * a
    if disc <= 0.0:
        return TimeScaling("trapezoid", T, T / 2.0)
    cruise = (a * T - math.sqrt(disc)) / 2.0
    return TimeScaling("trapezoid", T, min(cruise / a, T / 2.0))


def sample_times(duration: float, rate: float) -> Array:
    """``(K,)`` times from 0 to ``duration`` inclusive, at most ``1 / rate`` s apart (K = 1 when
    the duration is 0)."""
    if duration == 0.0:
        return np.zeros(1)
    return np.linspace(0.0, duration, max(2, math.ceil(duration * rate - 1e-9) + 1))
