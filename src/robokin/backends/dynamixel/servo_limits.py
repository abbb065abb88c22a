"""The servos' own limits: read from each servo at connect, and what they leave of the robot file's.

A DYNAMIXEL X-series servo keeps its limits in EEPROM: PWM Limit (36), Current Limit (38),
Acceleration Limit (40), Velocity Limit (44) and Max/Min Position Limit (48/52). A servo straight
from the factory keeps the values its firmware ships with, and those differ between firmware
versions (the XM430-W350's Velocity Limit dropped in firmware v42, below what robokin's 1.25 x
4.8 rad/s profile cap needs; firmware that follows the older manual refuses a Profile Velocity
above the Velocity Limit). So robokin never assumes them: :func:`read_limits` reads every servo's
in one SYNC_READ, and :func:`plan_limits` gives the robot the planners use on this arm:

* each joint's velocity and acceleration limit is the smaller of the robot file's and its
  servo's Velocity / Acceleration Limit (converted to rad/s and rad/s^2 here, and only here);
* each joint's position range is the intersection of the robot file's and the servo's Min/Max
  Position Limit registers (in position and current-based position mode; extended position mode
  ignores those registers);
* the gripper's speed and range likewise, and its Goal Current at most the Current Limit.

The Profile Velocity and Profile Acceleration written at setup are then never above the servo's
limits, and a plan is slower (or refused with the servo named) instead of refused by the servo.
Every place where a servo's register, not the robot file, is what bounds a joint is a
:class:`Bound`, which says so in one sentence.

EEPROM limits are raised only on request (``raise_limits``, ``robokin ... --raise-limits``): the
setup then writes, with the torque off, a Velocity / Acceleration / Current Limit high enough for
the robot file's limits (capped at the register's range) and the robot file's position limits.
Without it robokin only ever narrows the position-limit registers (to the intersection), never
widens a limit.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from typing import NamedTuple

from robokin.backends.dynamixel import control_table as ct
from robokin.backends.dynamixel import ticks
from robokin.backends.dynamixel.bus import Bus, decode
from robokin.backends.dynamixel.config import DynamixelConfig
from robokin.errors import BackendError
from robokin.model import Gripper, Robot

#: a joint whose peak speed in a plan is within this fraction of a servo-bound limit was bounded by it
BOUND_FRACTION = 1e-3

RAISE_HINT = "--raise-limits (raise_limits=True) writes the robot file's limits into the servo"


class ServoLimits(NamedTuple):
    """One servo's limit registers, in register units (ticks for the positions)."""

    pwm: int
    current: int
    acceleration: int
    velocity: int
    max_position: int
    min_position: int


class Bound(NamedTuple):
    """A joint (or the gripper) that a servo's register bounds below the robot file's limit.

    Attributes
    ----------
    name : str
        The joint, or ``"gripper"``.
    dxl_id : int
    kind : str
        ``"velocity"``, ``"acceleration"``, ``"position"`` or ``"current"``.
    value : float
        The servo's limit in SI (rad/s, rad/s^2, m/s for the gripper's speed; A for current).
    text : str
        What the servo allows and what the robot file asked, as the end of a sentence.
    """

    name: str
    dxl_id: int
    kind: str
    value: float
    text: str


@dataclasses.dataclass(frozen=True)
class EffectiveLimits:
    """What the servos leave of the robot file's limits (:func:`plan_limits`).

    Attributes
    ----------
    robot : Robot
        The robot the planners use on this arm (the robot file's itself when no servo bounds it).
    raised : dict
        ``{id: {item: value}}``: the EEPROM limits the setup raises (only with ``raise_limits``).
    bounds : tuple of Bound
    gripper_current : int or None
        The gripper's Goal Current (units): the robot file's, at most the Current Limit.
    profiles : dict
        ``{id: (Profile Velocity, Profile Acceleration)}`` the setup writes, each within the limits.
    """

    robot: Robot
    raised: Mapping[int, Mapping[ct.Item, int]]
    bounds: tuple[Bound, ...]
    gripper_current: int | None
    profiles: Mapping[int, tuple[int, int]]

    def bound(self, name: str, kind: str) -> Bound | None:
        """The :class:`Bound` of ``kind`` on joint ``name``, if a servo sets it."""
        for b in self.bounds:
            if b.name == name and b.kind == kind:
                return b
        return None


def read_limits(bus: Bus, ids: Sequence[int]) -> dict[int, ServoLimits]:
    """``{id: ServoLimits}`` of every servo of ``ids``, in one SYNC_READ (addresses 36 to 55)."""
    start = ct.LIMITS_START
    replies = bus.sync_read(start, ct.LIMITS_LENGTH, list(ids))
    out = {}
    for dxl_id, (data, _) in replies.items():
        out[dxl_id] = ServoLimits(
            decode(data, start, ct.PWM_LIMIT),
            decode(data, start, ct.CURRENT_LIMIT),
            decode(data, start, ct.ACCELERATION_LIMIT),
            decode(data, start, ct.VELOCITY_LIMIT),
            decode(data, start, ct.MAX_POSITION_LIMIT),
            decode(data, start, ct.MIN_POSITION_LIMIT),
        )
    return out


def _who(dxl_id: int, name: str) -> str:
    return f"ID {dxl_id} ({name})"


def _raise(current: int, needed: int, item: ct.Item) -> int:
    """A limit register raised to ``needed`` (never lowered), at most the register's range."""
    return max(current, min(needed, ct.LIMIT_REGISTER_MAX[item]))


def _cap(value: int, limit: int) -> int:
    """A profile value at most ``limit`` (a limit of 0 puts no cap: 0 reads on firmware without it)."""
    return min(value, limit) if limit > 0 else value


def plan_limits(
    robot: Robot,
    cfg: DynamixelConfig,
    limits: Mapping[int, ServoLimits],
    *,
    raise_limits: bool = False,
    profile_velocity_factor: float = 1.25,
    profile_acceleration_factor: float = 10.0,
) -> EffectiveLimits:
    """The limits robokin plans and drives within on servos whose registers are ``limits``.

    Raises BackendError, naming the servo and the register, when a servo cannot move at all within
    its limits (a Velocity Limit of 0, or position limits that leave none of the joint's range).
    """
    position_mode = cfg.joint_operating_mode != ct.EXTENDED_POSITION_MODE
    joints = []
    bounds: list[Bound] = []
    raised: dict[int, dict[ct.Item, int]] = {}
    profiles: dict[int, tuple[int, int]] = {}
    for i, (j, dxl_id) in enumerate(zip(robot.chain.joints, cfg.joint_ids, strict=True)):
        lim = limits[dxl_id]
        who = _who(dxl_id, j.name)
        vl, al = lim.velocity, lim.acceleration
        if raise_limits:
            want = {
                ct.VELOCITY_LIMIT: _raise(
                    vl, ticks.velocity_to_units(j.velocity * profile_velocity_factor), ct.VELOCITY_LIMIT
                ),
                ct.ACCELERATION_LIMIT: _raise(
                    al, ticks.acceleration_to_units(j.acceleration * profile_acceleration_factor), ct.ACCELERATION_LIMIT
                ),
            }
            changed = {item: v for item, v in want.items() if v != (vl if item is ct.VELOCITY_LIMIT else al)}
            if changed:
                raised[dxl_id] = changed
            vl, al = want[ct.VELOCITY_LIMIT], want[ct.ACCELERATION_LIMIT]
        if vl <= 0:
            raise BackendError(
                f"{who} has a Velocity Limit (address 44) of 0, so it cannot move; set it with Dynamixel Wizard or "
                f"run with {RAISE_HINT}"
            )
        velocity, acceleration = j.velocity, j.acceleration
        servo_v = ticks.units_to_velocity(vl)
        if servo_v < velocity:
            velocity = servo_v
            bounds.append(
                Bound(
                    j.name,
                    dxl_id,
                    "velocity",
                    servo_v,
                    f"its Velocity Limit (address 44) of {vl} units allows {servo_v:.3f} rad/s, below the robot "
                    f"file's {j.velocity:.3f} rad/s",
                )
            )
        if al > 0:
            servo_a = ticks.units_to_acceleration(al)
            if servo_a < acceleration:
                acceleration = servo_a
                bounds.append(
                    Bound(
                        j.name,
                        dxl_id,
                        "acceleration",
                        servo_a,
                        f"its Acceleration Limit (address 40) of {al} units allows {servo_a:.2f} rad/s², below the "
                        f"robot file's {j.acceleration:.2f} rad/s²",
                    )
                )
        lower, upper = j.lower, j.upper
        if position_mode and not raise_limits:
            zero = cfg.zero_ticks[i]
            s_lo, s_hi = ticks.ticks_to_rad(lim.min_position, zero), ticks.ticks_to_rad(lim.max_position, zero)
            # compared in ticks: the robot file's range as the servo can hold it (rounded inward, one turn)
            f_lo, f_hi = ticks.limit_ticks(j.lower, j.upper, zero)
            if lim.min_position > f_lo:
                lower = s_lo
            if lim.max_position < f_hi:
                upper = s_hi
            servo_range = f"[{s_lo:.4f}, {s_hi:.4f}] rad (ticks {lim.min_position} to {lim.max_position})"
            if lower > upper:
                raise BackendError(
                    f"{who}'s Min/Max Position Limit registers (addresses 52/48) allow {servo_range}, none of "
                    f"{j.name}'s range [{j.lower:.4f}, {j.upper:.4f}] rad in the robot file; set them with Dynamixel "
                    f"Wizard or run with {RAISE_HINT}"
                )
            if lower > j.lower or upper < j.upper:
                bounds.append(
                    Bound(
                        j.name,
                        dxl_id,
                        "position",
                        upper - lower,
                        f"its Min/Max Position Limit registers (addresses 52/48) allow {servo_range}, narrower than "
                        f"the robot file's [{j.lower:.4f}, {j.upper:.4f}] rad",
                    )
                )
        joints.append(dataclasses.replace(j, velocity=velocity, acceleration=acceleration, lower=lower, upper=upper))
        pv = _cap(ticks.velocity_to_units(velocity * profile_velocity_factor), vl)
        pa = _cap(ticks.acceleration_to_units(acceleration * profile_acceleration_factor), al)
        profiles[dxl_id] = (pv, pa)
    gripper, current = _gripper(robot, cfg, limits, raise_limits, bounds, raised, profiles)
    differs = bool(bounds) or any(
        (a.lower, a.upper, a.velocity, a.acceleration) != (b.lower, b.upper, b.velocity, b.acceleration)
        for a, b in zip(joints, robot.chain.joints, strict=True)
    )
    out = robot
    if differs or gripper != robot.gripper:
        chain = dataclasses.replace(robot.chain, joints=tuple(joints))
        out = dataclasses.replace(robot, chain=chain, gripper=gripper)
    return EffectiveLimits(out, raised, tuple(bounds), current, profiles)


def _gripper(
    robot: Robot,
    cfg: DynamixelConfig,
    limits: Mapping[int, ServoLimits],
    raise_limits: bool,
    bounds: list[Bound],
    raised: dict[int, dict[ct.Item, int]],
    profiles: dict[int, tuple[int, int]],
) -> tuple[Gripper | None, int | None]:
    """The gripper within its servo's limits (appending to ``bounds``, ``raised`` and ``profiles``)."""
    g, gid = robot.gripper, cfg.gripper_id
    if g is None or gid is None:
        return g, None
    lim = limits[gid]
    who = _who(gid, "gripper")
    per_rad = abs(cfg.gripper_m_per_rad)  # m of gripper travel per rad of its servo
    shaft = g.velocity / per_rad
    vl, al, cl = lim.velocity, lim.acceleration, lim.current
    current = cfg.gripper_current
    if raise_limits:
        want = {
            ct.VELOCITY_LIMIT: _raise(vl, ticks.velocity_to_units(shaft), ct.VELOCITY_LIMIT),
            ct.ACCELERATION_LIMIT: _raise(al, ticks.acceleration_to_units(4.0 * shaft), ct.ACCELERATION_LIMIT),
            ct.CURRENT_LIMIT: _raise(cl, current, ct.CURRENT_LIMIT),
        }
        old = {ct.VELOCITY_LIMIT: vl, ct.ACCELERATION_LIMIT: al, ct.CURRENT_LIMIT: cl}
        changed = {item: v for item, v in want.items() if v != old[item]}
        if changed:
            raised[gid] = changed
        vl, al, cl = want[ct.VELOCITY_LIMIT], want[ct.ACCELERATION_LIMIT], want[ct.CURRENT_LIMIT]
    if vl <= 0:
        raise BackendError(
            f"{who} has a Velocity Limit (address 44) of 0, so it cannot move; set it with Dynamixel Wizard or run "
            f"with {RAISE_HINT}"
        )
    velocity = g.velocity
    servo_v = ticks.units_to_velocity(vl) * per_rad
    if servo_v < velocity:
        velocity = servo_v
        bounds.append(
            Bound(
                "gripper",
                gid,
                "velocity",
                servo_v,
                f"its Velocity Limit (address 44) of {vl} units allows {servo_v * 1000:.1f} mm/s of finger travel, "
                f"below the robot file's {g.velocity * 1000:.1f} mm/s",
            )
        )
    if cfg.gripper_operating_mode == ct.CURRENT_BASED_POSITION_MODE and current > cl:
        bounds.append(
            Bound(
                "gripper",
                gid,
                "current",
                ticks.units_to_current(cl),
                f"its Current Limit (address 38) of {cl} units ({ticks.units_to_current(cl):.2f} A) is below the "
                f"robot file's gripper_current {current} ({ticks.units_to_current(current):.2f} A), so it grips with "
                "the Current Limit",
            )
        )
        current = cl
    lower, upper = g.lower, g.upper
    if cfg.gripper_operating_mode != ct.EXTENDED_POSITION_MODE and not raise_limits:
        ends = [ticks.ticks_to_rad(t) * cfg.gripper_m_per_rad for t in (lim.min_position, lim.max_position)]
        s_lo, s_hi = min(ends), max(ends)
        f_ticks = sorted(ticks.CENTER_TICKS + x / cfg.gripper_m_per_rad * ticks.TICKS_PER_RAD for x in (lower, upper))
        f_lo, f_hi = math.ceil(f_ticks[0] - 1e-9), math.floor(f_ticks[1] + 1e-9)
        if lim.min_position > f_lo or lim.max_position < f_hi:  # narrower than the robot file's (in ticks)
            lower, upper = max(lower, s_lo), min(upper, s_hi)
        servo_range = f"[{s_lo * 1000:.1f}, {s_hi * 1000:.1f}] mm (ticks {lim.min_position} to {lim.max_position})"
        if lower > upper:
            raise BackendError(
                f"{who}'s Min/Max Position Limit registers (addresses 52/48) allow {servo_range}, none of the "
                f"gripper's range [{g.lower * 1000:.1f}, {g.upper * 1000:.1f}] mm in the robot file; set them with "
                f"Dynamixel Wizard or run with {RAISE_HINT}"
            )
        if lower > g.lower or upper < g.upper:
            bounds.append(
                Bound(
                    "gripper",
                    gid,
                    "position",
                    upper - lower,
                    f"its Min/Max Position Limit registers (addresses 52/48) allow {servo_range}, narrower than the "
                    f"robot file's [{g.lower * 1000:.1f}, {g.upper * 1000:.1f}] mm",
                )
            )
    shaft = velocity / per_rad
    profiles[gid] = (_cap(ticks.velocity_to_units(shaft), vl), _cap(ticks.acceleration_to_units(4.0 * shaft), al))
    out = g if (lower, upper, velocity) == (g.lower, g.upper, g.velocity) else Gripper(g.joint, lower, upper, velocity)
    return out, current


def bound_text(b: Bound) -> str:
    """One sentence: ``"joint2's servo (ID 12) bounds it: its Velocity Limit ... (--raise-limits ...)"``."""
    name = "the gripper" if b.name == "gripper" else b.name
    return f"{name}'s servo (ID {b.dxl_id}) bounds it: {b.text} ({RAISE_HINT})"
