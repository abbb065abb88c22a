"""Connecting to the servos: check that every one answers, is the expected model and reports no
hardware error; then, before the first command that moves, set them up and make them hold.

Checking (at connect: reads only)
    Every ID is pinged (a missing one is named; when nothing answers at all, one ping each says
    so quickly), the model numbers are compared with the robot file's, and a servo whose Hardware
    Error Status is set is refused (naming the bit), or rebooted when asked. The servos' own limits
    are read (:mod:`~robokin.backends.dynamixel.servo_limits`) and a limp servo resting outside its
    limits is refused (:func:`check_resting`). Nothing is written: a command can still be refused,
    after reading where the arm is, without anything having reached the servos.

Setting up (before the first move, gripper command or ``torque_on``)
    With the torque off and only where a value differs, the operating mode (position for the
    joints, current-based position for the gripper), a velocity-based Drive Mode and the joint
    limits (the robot file's within the servo's own) are written into the servos' Min/Max Position
    Limit registers (EEPROM), so that the firmware refuses any goal outside them too; the Velocity,
    Acceleration and Current Limits only when raising them was asked for. Then the profiles (a cap
    above the planners' limits, at most the servo's limits, see
    :mod:`~robokin.backends.dynamixel.stream`) and the gripper's Goal Current are set, every goal
    is made the present position and the torque is turned on: the arm holds where it is. Ctrl-C or
    SIGTERM in the middle takes effect once the setup is done (:func:`signals_held`), so that no
    servo is left limp half-way.
"""

from __future__ import annotations

import contextlib
import signal
import threading
import time
from collections.abc import Iterator, Mapping, Sequence
from types import FrameType
from typing import Any

from robokin.backends.dynamixel import control_table as ct
from robokin.backends.dynamixel.bus import Bus
from robokin.backends.dynamixel.config import DynamixelConfig
from robokin.backends.dynamixel.errors import HardwareErrorStatusError, NoReplyError, WrongModelError
from robokin.backends.dynamixel.servo_limits import EffectiveLimits
from robokin.backends.dynamixel.ticks import TickMap
from robokin.errors import JointLimitError
from robokin.model import Robot


@contextlib.contextmanager
def signals_held() -> Iterator[None]:
    """Hold Ctrl-C (SIGINT) and SIGTERM back while inside, then act on them as they would have.

    Setting the servos up turns a holding servo's torque off to write its EEPROM and back on at the
    end; a KeyboardInterrupt in between would leave it limp, and the arm falls. The section is
    short (a few tens of ms), so a signal arriving in it takes effect just after. Only the main
    thread has signal handlers: elsewhere this does nothing.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    pending: list[tuple[int, FrameType | None]] = []

    def later(signum: int, frame: FrameType | None) -> None:
        pending.append((signum, frame))

    previous: dict[int, Any] = {s: signal.signal(s, later) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
    for signum, frame in pending:  # only reached without an exception: one already propagates otherwise
        handler = previous[signum]
        if callable(handler):
            handler(signum, frame)
        elif handler == signal.SIG_DFL:
            signal.raise_signal(signum)


def hardware_error_text(who: str, status: int) -> str:
    """``"ID 12 (joint2) reports a hardware error: overload error (bit 5): remove ..."``."""
    parts = [f"{name} (bit {bit}): {hint}" for bit, name, hint in ct.hardware_errors(status)]
    return f"{who} reports a hardware error: " + "; ".join(parts)


def hardware_errors(bus: Bus, ids: Sequence[int]) -> dict[int, int]:
    """``{id: Hardware Error Status}`` of the servos among ``ids`` that have one set."""
    item = ct.HARDWARE_ERROR_STATUS
    replies = bus.sync_read(item.address, item.size, list(ids))
    return {i: data[0] for i, (data, _) in replies.items() if data[0]}


def hardware_error(bus: Bus, errors: Mapping[int, int], tail: str) -> HardwareErrorStatusError:
    """The error naming every servo of ``errors`` (``{id: status}``) and its bits, then ``tail``."""
    texts = [hardware_error_text(bus.who(i), status) for i, status in errors.items()]
    return HardwareErrorStatusError("; ".join(texts) + tail, dict(errors))


def check_servos(bus: Bus, cfg: DynamixelConfig, *, baudrate: int, retries: int, reboot_on_error: bool) -> None:
    """Every servo of ``cfg`` answers, is the expected model and has no hardware error (rebooted
    first with ``reboot_on_error``); else the error that names what to check."""
    models: dict[int, int] = {}
    missing: list[int] = []
    quick: list[int] = []  # silent after a single ping, while nothing had answered yet
    for dxl_id in cfg.ids:
        if models or not missing:
            try:
                models[dxl_id] = bus.ping(dxl_id)
            except NoReplyError as e:
                if e.late:
                    raise
                missing.append(dxl_id)
            continue
        number = bus.find(dxl_id, attempts=1)  # nothing answers so far: one ping each tells
        if number is None:
            missing.append(dxl_id)
            quick.append(dxl_id)
        else:
            models[dxl_id] = number
    if models:  # some answer: the quickly pinged silent ones get their full retries before being named
        for dxl_id in quick:
            number = bus.find(dxl_id, attempts=retries + 1)
            if number is not None:
                models[dxl_id] = number
                missing.remove(dxl_id)
    if missing:
        if len(missing) == len(cfg.ids):
            raise NoReplyError(
                f"no servo answers on {bus.shown} at {baudrate} baud (expected IDs "
                f"{', '.join(str(i) for i in cfg.ids)}); check that the arm is powered (12 V), the cable "
                "and the baud rate (robokin scan finds servos at any baud)",
                missing[0],
            )
        who = ", ".join(bus.who(i) for i in missing)
        raise NoReplyError(
            f"no status packet from {who} on {bus.shown} at {baudrate} baud while the others answer; "
            "check the cable to that servo, its ID and its baud rate (robokin scan lists what answers)",
            missing[0],
        )
    if cfg.model_number is not None:
        for dxl_id, number in models.items():
            if number != cfg.model_number:
                raise WrongModelError(
                    f"{bus.who(dxl_id)} reports model {number} ({ct.model_name(number)}), but the robot file "
                    f"expects {cfg.model} (model {cfg.model_number}); check the IDs and the model in "
                    "[hardware.dynamixel]"
                )
    errors = hardware_errors(bus, cfg.ids)
    if errors and reboot_on_error:
        for dxl_id in errors:
            bus.reboot(dxl_id)
        time.sleep(0.5)  # a rebooting servo is silent for a moment
        for dxl_id in errors:
            bus.ping(dxl_id)
        errors = hardware_errors(bus, cfg.ids)
    if errors:
        raise hardware_error(bus, errors, "; it refuses to move until rebooted (power-cycle it)")


def check_resting(bus: Bus, robot: Robot, cfg: DynamixelConfig, tick_map: TickMap) -> None:
    """JointLimitError when a limp servo rests outside its limits (it must not be powered there).

    Only reads: :meth:`~robokin.backends.dynamixel.DynamixelBackend.connect` calls it before any
    command is planned, and :func:`setup_servos` again before it turns a torque on."""
    limits = tick_map.limit_ticks
    for dxl_id in cfg.ids:
        if bus.read(dxl_id, ct.TORQUE_ENABLE):
            continue
        present = bus.read(dxl_id, ct.PRESENT_POSITION)
        lo, hi = limits[dxl_id]
        if not lo - 2 <= present <= hi + 2:
            raise JointLimitError(_outside_text(robot, cfg, tick_map, dxl_id, present))


def setup_servos(bus: Bus, robot: Robot, cfg: DynamixelConfig, tick_map: TickMap, limits: EffectiveLimits) -> None:
    """Write the modes, the limit registers, the profiles and the gripper's current, then make
    every goal the present position and turn the torque on (see the module docstring). Call it
    inside :func:`signals_held`.

    ``robot`` and ``tick_map`` are the backend's, within the servos' own limits, and ``limits``
    what :func:`~robokin.backends.dynamixel.servo_limits.plan_limits` made of them: the position
    limits written only ever narrow the servos' registers, and the Velocity, Acceleration and
    Current Limits change only when ``limits.raised`` says so (``raise_limits``).
    """
    modes = {i: cfg.joint_operating_mode for i in cfg.joint_ids}
    if cfg.gripper_id is not None:
        modes[cfg.gripper_id] = cfg.gripper_operating_mode
    position_limits = tick_map.limit_ticks
    for dxl_id in cfg.ids:
        lo, hi = position_limits[dxl_id]
        drive = bus.read(dxl_id, ct.DRIVE_MODE)
        wanted = {ct.OPERATING_MODE: modes[dxl_id], ct.DRIVE_MODE: drive & ~ct.DRIVE_MODE_TIME_BASED}
        if modes[dxl_id] != ct.EXTENDED_POSITION_MODE:  # extended position mode ignores these registers
            wanted[ct.MAX_POSITION_LIMIT] = hi
            wanted[ct.MIN_POSITION_LIMIT] = lo
        wanted.update(limits.raised.get(dxl_id, {}))
        changes = {item: v for item, v in wanted.items() if bus.read(dxl_id, item) != v}
        if changes:
            if bus.read(dxl_id, ct.TORQUE_ENABLE):
                bus.write(dxl_id, ct.TORQUE_ENABLE, 0)  # EEPROM is writable only with the torque off
            for item, v in changes.items():
                bus.write(dxl_id, item, v)
    # profiles: a cap above the planners' limits (see robokin.backends.dynamixel.stream), never above
    # the servo's Velocity and Acceleration Limits (firmware that follows the older manual refuses it)
    for dxl_id, (pv, pa) in limits.profiles.items():
        bus.write(dxl_id, ct.PROFILE_VELOCITY, pv)
        bus.write(dxl_id, ct.PROFILE_ACCELERATION, pa)
    if (
        cfg.gripper_id is not None
        and limits.gripper_current is not None
        and cfg.gripper_operating_mode == ct.CURRENT_BASED_POSITION_MODE
    ):
        bus.write(cfg.gripper_id, ct.GOAL_CURRENT, limits.gripper_current)
    # hold where the arm is: goal = present (inside the limits), then torque on; a part resting
    # outside its limits stops the whole setup before any torque comes on
    check_resting(bus, robot, cfg, tick_map)
    limp = {i: bus.read(i, ct.PRESENT_POSITION) for i in cfg.ids if not bus.read(i, ct.TORQUE_ENABLE)}
    for dxl_id, present in limp.items():
        lo, hi = position_limits[dxl_id]
        bus.write(dxl_id, ct.GOAL_POSITION, min(hi, max(lo, present)))
        bus.write(dxl_id, ct.TORQUE_ENABLE, 1)


def _outside_text(robot: Robot, cfg: DynamixelConfig, tick_map: TickMap, dxl_id: int, present: int) -> str:
    if dxl_id in cfg.joint_ids:
        i = cfg.joint_ids.index(dxl_id)
        j = robot.chain.joints[i]
        return (
            f"{j.name} is at {tick_map.joint_rad(i, present):.3f} rad, outside its limits [{j.lower:.3f}, "
            f"{j.upper:.3f}] rad; with the torque off, move it by hand into that range and connect again"
        )
    return (
        f"the gripper is at {tick_map.ticks_to_gripper(present):.4f} m, outside its range; with the torque off, "
        "move it by hand into its range and connect again"
    )
