"""Conversions between SI values and DYNAMIXEL X-series register units. Only this module knows ticks.

* Position: 4096 ticks per turn, ``ticks = zero + q * 4096 / (2 pi)``; ``zero = 2048`` puts 0 rad
  at the middle of the range (0.088 degrees per tick).
* Velocity: 0.229 rpm per unit (Present Velocity, Profile Velocity, Velocity Limit).
* Acceleration: 214.577 rev/min^2 per unit (Profile Acceleration).
* Current: 2.69 mA per unit (XM430 Present Current, Goal Current).
"""

from __future__ import annotations

import math

TICKS_PER_TURN = 4096
CENTER_TICKS = 2048
MAX_TICKS = 4095
TICKS_PER_RAD = TICKS_PER_TURN / (2.0 * math.pi)
VELOCITY_UNIT = 0.229 * 2.0 * math.pi / 60.0  # rad/s per unit
ACCELERATION_UNIT = 214.577 * 2.0 * math.pi / 3600.0  # rad/s^2 per unit
CURRENT_UNIT = 2.69e-3  # A per unit (XM430)


def rad_to_ticks(q: float, zero: int = CENTER_TICKS) -> int:
    """The nearest position in ticks of ``q`` radians."""
    return zero + round(q * TICKS_PER_RAD)


def ticks_to_rad(ticks: int, zero: int = CENTER_TICKS) -> float:
    """Radians of a position in ticks."""
    return (ticks - zero) / TICKS_PER_RAD


#: the Goal Position range in extended position mode (operating mode 4): +-256 turns
EXTENDED_RANGE = 1_048_575


def limit_ticks(lower: float, upper: float, zero: int = CENTER_TICKS, *, one_turn: bool = True) -> tuple[int, int]:
    """The tick range that lies within ``[lower, upper]`` radians.

    Rounded inward, so that no tick in the range is outside the joint limits, and clipped to one
    turn (0..4095, position mode) or to +-256 turns (``one_turn=False``, extended position mode).
    """
    lo = zero + math.ceil(lower * TICKS_PER_RAD - 1e-9)
    hi = zero + math.floor(upper * TICKS_PER_RAD + 1e-9)
    if one_turn:
        return max(0, lo), min(MAX_TICKS, hi)
    return max(-EXTENDED_RANGE, lo), min(EXTENDED_RANGE, hi)


def velocity_to_units(v: float) -> int:
    """A speed (rad/s) in 0.229 rpm units, rounded up so that a cap is never below ``v``."""
    return math.ceil(abs(v) / VELOCITY_UNIT - 1e-9)


def units_to_velocity(units: int) -> float:
    """Present Velocity units -> rad/s."""
    return units * VELOCITY_UNIT


def acceleration_to_units(a: float) -> int:
    """An acceleration (rad/s^2) in 214.577 rev/min^2 units, rounded up."""
    return math.ceil(abs(a) / ACCELERATION_UNIT - 1e-9)


def units_to_current(units: int) -> float:
    """Present Current units -> amperes."""
    return units * CURRENT_UNIT


def current_to_units(amperes: float) -> int:
    """Amperes -> Goal Current units (nearest)."""
    return round(amperes / CURRENT_UNIT)
