"""Conversions between SI values and DYNAMIXEL X-series register units. Only this module knows ticks.

The unit conversions are functions; :class:`TickMap` applies them to one robot's servos (each
joint's zero and limit ticks, the gripper's range).

* Position: 4096 ticks per turn, ``ticks = zero + q * 4096 / (2 pi)``; ``zero = 2048`` puts 0 rad
  at the middle of the range (0.088 degrees per tick).
* Velocity: 0.229 rpm per unit (Present Velocity, Profile Velocity, Velocity Limit).
* Acceleration: 214.577 rev/min^2 per unit (Profile Acceleration, Acceleration Limit).
* Current: 2.69 mA per unit (XM430 Present Current, Goal Current, Current Limit).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from robokin.backends.dynamixel import control_table as ct
from robokin.errors import JointLimitError
from robokin.geometry import Array

if TYPE_CHECKING:
    from robokin.backends.dynamixel.config import DynamixelConfig
    from robokin.model import Robot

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


def units_to_acceleration(units: int) -> float:
    """Profile Acceleration / Acceleration Limit units -> rad/s^2."""
    return units * ACCELERATION_UNIT


def acceleration_to_units(a: float) -> int:
    """An acceleration (rad/s^2) in 214.577 rev/min^2 units, rounded up."""
    return math.ceil(abs(a) / ACCELERATION_UNIT - 1e-9)


def units_to_current(units: int) -> float:
    """Present Current units -> amperes."""
    return units * CURRENT_UNIT


def current_to_units(amperes: float) -> int:
    """Amperes -> Goal Current units (nearest)."""
    return round(amperes / CURRENT_UNIT)


class TickMap:
    """One robot's joints and gripper in its servos' ticks, from its ``[hardware.dynamixel]`` table:
    each joint's zero and the tick range within its limits (rounded inward), and the gripper's."""

    def __init__(self, robot: Robot, config: DynamixelConfig) -> None:
        self.robot, self.config = robot, config
        self.zero = np.array(config.zero_ticks, dtype=int)
        one_turn = config.joint_operating_mode != ct.EXTENDED_POSITION_MODE
        limits = [
            limit_ticks(lo, hi, z, one_turn=one_turn)
            for lo, hi, z in zip(robot.lower, robot.upper, config.zero_ticks, strict=True)
        ]
        self.lo = np.array([lo for lo, _ in limits], dtype=int)
        self.hi = np.array([hi for _, hi in limits], dtype=int)
        self.gripper_limits: tuple[int, int] | None = None
        if config.gripper_id is not None and robot.gripper is not None:
            a = self._gripper_ticks_raw(robot.gripper.lower)
            b = self._gripper_ticks_raw(robot.gripper.upper)
            self.gripper_limits = (math.ceil(min(a, b) - 1e-9), math.floor(max(a, b) + 1e-9))

    def _gripper_ticks_raw(self, x: float) -> float:
        return CENTER_TICKS + x / self.config.gripper_m_per_rad * TICKS_PER_RAD

    def gripper_to_ticks(self, x: float) -> int:
        """The gripper's goal ticks for the gripper joint value ``x`` (m), clipped into its range."""
        assert self.gripper_limits is not None
        lo, hi = self.gripper_limits
        return int(min(hi, max(lo, round(self._gripper_ticks_raw(x)))))

    def ticks_to_gripper(self, value: int) -> float:
        """The gripper joint value (m) of its servo's position in ticks."""
        return (value - CENTER_TICKS) / TICKS_PER_RAD * self.config.gripper_m_per_rad

    def joints_to_ticks(self, q: Array) -> Array:
        """``(n,)`` goal ticks of joint values ``q`` (rad), clipped into the limit ticks.

        Raises JointLimitError when ``q`` is outside the joint limits (beyond rounding): the clip
        only ever moves a goal inward, never past a limit.
        """
        q = np.asarray(q, dtype=float)
        bad = (q < self.robot.lower - 1e-9) | (q > self.robot.upper + 1e-9) | ~np.isfinite(q)
        if np.any(bad):
            i = int(np.argmax(bad))
            j = self.robot.chain.joints[i]
            raise JointLimitError(
                f"refusing to send {j.name} = {q[i]:.4f} rad to its servo: outside its limits "
                f"[{j.lower:.4f}, {j.upper:.4f}] rad"
            )
        raw = self.zero + np.round(q * TICKS_PER_RAD).astype(int)
        beyond = (raw < self.lo - 1) | (raw > self.hi + 1)
        if np.any(beyond):
            i = int(np.argmax(beyond))
            j = self.robot.chain.joints[i]
            raise JointLimitError(
                f"refusing to send {j.name} = {q[i]:.4f} rad to its servo: in position mode a servo turns at most "
                f"from {ticks_to_rad(int(self.lo[i]), int(self.zero[i])):.4f} to "
                f"{ticks_to_rad(int(self.hi[i]), int(self.zero[i])):.4f} rad; narrow the joint's limits or use "
                "extended position mode (joint_operating_mode = 4)"
            )
        out: Array = np.clip(raw, self.lo, self.hi)  # moves a rounded goal inward, never past a limit
        return out

    def ticks_to_joints(self, values: Sequence[int] | Array) -> Array:
        """Joint values (rad) of present positions in ticks."""
        out: Array = (np.asarray(values, dtype=float) - self.zero) / TICKS_PER_RAD
        return out

    def joint_rad(self, i: int, value: int) -> float:
        """Joint ``i``'s value (rad) at ``value`` ticks."""
        return ticks_to_rad(value, int(self.zero[i]))

    def clip(self, i: int, value: int) -> int:
        """``value`` ticks moved into joint ``i``'s limit ticks."""
        return int(min(self.hi[i], max(self.lo[i], value)))

    @property
    def limit_ticks(self) -> dict[int, tuple[int, int]]:
        """``{id: (min, max)}``: the position-limit registers robokin writes into each servo."""
        cfg = self.config
        out = {i: (int(lo), int(hi)) for i, lo, hi in zip(cfg.joint_ids, self.lo, self.hi, strict=True)}
        if cfg.gripper_id is not None and self.gripper_limits is not None:
            out[cfg.gripper_id] = self.gripper_limits
        return out
