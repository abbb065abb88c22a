"""The real arm: :class:`DynamixelBackend` drives DYNAMIXEL X-series servos through ``dynamixel-sdk``.

Everything about the servos (IDs, baud rate, model, operating modes) comes from the robot file's
``[hardware.dynamixel]`` table (:mod:`~robokin.backends.dynamixel.config`).

Connecting
    Opens the port, pings every ID (a missing one is named), checks the model numbers, refuses a
    servo whose Hardware Error Status is set (naming the bit), then, with the torque off and only
    where a value differs, writes the operating mode (position for the joints, current-based
    position for the gripper), a velocity-based Drive Mode and the joint limits into the servos'
    own Min/Max Position Limit registers (EEPROM), so that the firmware refuses any goal outside
    them too. Then it sets the profiles and the gripper's Goal Current, makes every goal the
    present position and turns the torque on: the arm holds where it is.

Moving: streaming, with the profiles as a safety cap
    A trajectory is executed by streaming it: every cycle (``rate`` Hz, 100 by default) one
    SYNC_WRITE sends the trajectory's position at the present time to every joint and one
    SYNC_READ brings back Moving, present current, velocity and position. robokin's planners
    already shape the motion within each joint's velocity and acceleration limits and keep the
    joints synchronised; streaming keeps that shape (separate per-servo profile moves would arrive
    at different times), lets every sample be checked against the limits before it is written,
    and lets the move be watched and stopped at any cycle. The servos' Profile Velocity and
    Profile Acceleration are set as a cap (by default 1.25 times each joint's velocity limit and
    10 times its acceleration limit), not as the shape: a wrong setpoint still cannot whip a joint
    around, and the cap is high enough that the servo follows the stream closely. When the bus is
    slower than ``rate``, each cycle sends the position for the time it is sent at, so the move
    keeps its timing with fewer setpoints; the trajectory's clock advances at most
    :data:`MAX_CLOCK_STEP` (or two periods) per cycle, so that a longer pause of the computer or
    the bus slows the move down instead of making the setpoint jump ahead.

Safety
    Nothing outside the joint limits is written: trajectories are validated before they run
    (:meth:`robokin.backends.base.Backend.execute`), every goal is converted to the nearest tick
    and clipped into the limits' tick range (rounded inward), and the servos' own limit registers
    hold the same range. A move stops, with the arm holding, when a joint lags more than
    ``max_lag`` behind the trajectory without catching up, when a servo reports a hardware error,
    when a servo stops answering (the
    others hold and the lost ones are named) and on Ctrl-C (KeyboardInterrupt is re-raised after
    the hold). Ctrl-C or SIGTERM while the servos are being set up takes effect once the setup is
    done (:func:`signals_held`), so that no servo is left limp half-way.
    :meth:`DynamixelBackend.torque_off` turns the torque off on request.
"""

from __future__ import annotations

import contextlib
import math
import signal
import threading
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from types import FrameType
from typing import Any, ClassVar, NamedTuple

import numpy as np

from robokin import validate
from robokin.backends.base import Backend, Progress
from robokin.backends.dynamixel import control_table as ct
from robokin.backends.dynamixel import ticks
from robokin.backends.dynamixel.bus import Bus, check_baudrate, check_port, check_retries, decode, port_text
from robokin.backends.dynamixel.config import DynamixelConfig, from_robot
from robokin.backends.dynamixel.errors import (
    CorruptReplyError,
    DynamixelError,
    HardwareErrorStatusError,
    NoReplyError,
    ServoLostError,
    TrackingError,
    WrongModelError,
)
from robokin.errors import BackendError, InputError, JointLimitError
from robokin.geometry import Array
from robokin.locking import ResourceLock, serial_lock
from robokin.model import Robot
from robokin.motion.trajectory import Trajectory

#: the most trajectory time (s) one streaming cycle may advance: after a longer pause of this
#: process or of the bus, the move slows down instead of jumping ahead
MAX_CLOCK_STEP = 0.05
#: the streaming rates (cycles per second) the backend accepts
MIN_RATE, MAX_RATE = 1.0, 1000.0


class Reading(NamedTuple):
    """One servo's reply to the streaming SYNC_READ, in register units."""

    position: int
    velocity: int
    current: int
    moving: bool
    error: int  # the status packet's error byte (bit 7: a hardware error is set)


class ServoStatus(NamedTuple):
    """One servo as it reports itself (:meth:`DynamixelBackend.status`).

    Attributes
    ----------
    dxl_id : int
    name : str
        The joint (or ``"gripper"``) it drives.
    position : float
        rad for a joint, m for the gripper.
    velocity : float
        rad/s of the servo shaft.
    current : float
        A.
    temperature : int
        °C.
    hardware_error : int
        The Hardware Error Status register (0 = fine).
    torque : bool
    """

    dxl_id: int
    name: str
    position: float
    velocity: float
    current: float
    temperature: int
    hardware_error: int
    torque: bool


class MoveReport(NamedTuple):
    """How the last :meth:`~robokin.backends.base.Backend.execute` went on the servos.

    Attributes
    ----------
    cycles : int
        Write + read cycles streamed.
    rate : float
        Cycles per second reached while streaming.
    max_lag : (n,) array
        The largest gap (rad) between a joint's measured position and its command, per joint.
    final_error : (n,) array
        Measured minus goal (rad) per joint when the move ended (after settling).
    settled : bool
        Every joint ended within ``tolerance`` of its goal.
    completed : bool
        The whole trajectory was streamed (False: cancelled or stopped).
    """

    cycles: int
    rate: float
    max_lag: Array
    final_error: Array
    settled: bool
    completed: bool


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


class DynamixelBackend(Backend):
    """A robot whose joints are DYNAMIXEL Protocol 2.0 servos (the OpenMANIPULATOR-X's XM430s).

    Parameters
    ----------
    robot : Robot
        Its robot file needs a ``[hardware.dynamixel]`` table.
    port : str, optional
        Serial device; default (None): the table's ``port``, else ``/dev/ttyUSB0``. An empty name
        is refused (InputError), never replaced by the default.
    baudrate : int, optional
        Default (None): the table's ``baudrate``; a rate the SDK cannot set is a PortError.
    rate : float
        Streaming cycles per second, 1 to 1000 (at most; the bus may be slower).
    tolerance : float
        A joint within this many rad of its goal counts as arrived.
    settle_timeout : float
        Seconds to wait after the last sample for the joints to arrive.
    max_lag : float
        A joint further than this (rad) from its command, and not catching up, stops the move.
    profile_velocity_factor, profile_acceleration_factor : float
        The servos' profile caps, as multiples of each joint's velocity and acceleration limits.
    reboot_on_error : bool
        At connect, reboot a servo whose Hardware Error Status is set instead of refusing (the
        cause must have been fixed; the error comes back otherwise).
    torque_off_on_close : bool
        Turn the torque off in :meth:`close` (the arm then falls under gravity); by default the
        arm keeps holding.
    retries : int
        Retries of a lost or damaged reply before it is an error.
    """

    name: ClassVar[str] = "dynamixel"
    tool_pose_source: ClassVar[str] = "robokin fk of the joint positions the servos report"

    def __init__(
        self,
        robot: Robot,
        *,
        port: str | None = None,
        baudrate: int | None = None,
        rate: float = 100.0,
        tolerance: float = 0.01,
        settle_timeout: float = 2.0,
        max_lag: float = 0.5,
        profile_velocity_factor: float = 1.25,
        profile_acceleration_factor: float = 10.0,
        reboot_on_error: bool = False,
        torque_off_on_close: bool = False,
        retries: int = 2,
    ) -> None:
        super().__init__(robot)
        self.config: DynamixelConfig = from_robot(robot)
        # an empty port or a baud rate of 0 is refused, never silently replaced by the robot file's
        self.port = check_port(self.config.port if port is None else port)
        self.baudrate = check_baudrate(self.config.baudrate if baudrate is None else baudrate)
        for what, value, unit in (
            ("rate", rate, ""),
            ("settle_timeout", settle_timeout, " of seconds"),
            ("tolerance", tolerance, " of radians"),
            ("max_lag", max_lag, " of radians"),
            ("profile_velocity_factor", profile_velocity_factor, ""),
            ("profile_acceleration_factor", profile_acceleration_factor, ""),
        ):
            validate.positive(value, f"the dynamixel backend's {what}", unit)
        if not MIN_RATE <= float(rate) <= MAX_RATE:
            raise InputError(
                f"the dynamixel backend's rate must be {MIN_RATE:g} to {MAX_RATE:g} cycles per second, got {rate!r}"
            )
        retries = check_retries(retries)
        self.rate = float(rate)
        self.tolerance = float(tolerance)
        self.settle_timeout = float(settle_timeout)
        self.max_lag = float(max_lag)
        self.profile_velocity_factor = float(profile_velocity_factor)
        self.profile_acceleration_factor = float(profile_acceleration_factor)
        self.reboot_on_error = reboot_on_error
        self.torque_off_on_close = torque_off_on_close
        self.retries = retries
        self.last_report: MoveReport | None = None
        self._bus: Bus | None = None
        cfg = self.config
        self._zero = np.array(cfg.zero_ticks, dtype=int)
        one_turn = cfg.joint_operating_mode != ct.EXTENDED_POSITION_MODE
        limits = [
            ticks.limit_ticks(lo, hi, z, one_turn=one_turn)
            for lo, hi, z in zip(robot.lower, robot.upper, cfg.zero_ticks, strict=True)
        ]
        self._lo = np.array([lo for lo, _ in limits], dtype=int)
        self._hi = np.array([hi for _, hi in limits], dtype=int)
        self._gripper_limits: tuple[int, int] | None = None
        if cfg.gripper_id is not None and robot.gripper is not None:
            a = self._gripper_ticks_raw(robot.gripper.lower)
            b = self._gripper_ticks_raw(robot.gripper.upper)
            self._gripper_limits = (math.ceil(min(a, b) - 1e-9), math.floor(max(a, b) + 1e-9))

    # ------------------------------------------------------------------ conversions (ticks live here)
    def _gripper_ticks_raw(self, x: float) -> float:
        return ticks.CENTER_TICKS + x / self.config.gripper_m_per_rad * ticks.TICKS_PER_RAD

    def _gripper_to_ticks(self, x: float) -> int:
        assert self._gripper_limits is not None
        lo, hi = self._gripper_limits
        return int(min(hi, max(lo, round(self._gripper_ticks_raw(x)))))

    def _ticks_to_gripper(self, value: int) -> float:
        return (value - ticks.CENTER_TICKS) / ticks.TICKS_PER_RAD * self.config.gripper_m_per_rad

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
        raw = self._zero + np.round(q * ticks.TICKS_PER_RAD).astype(int)
        beyond = (raw < self._lo - 1) | (raw > self._hi + 1)
        if np.any(beyond):
            i = int(np.argmax(beyond))
            j = self.robot.chain.joints[i]
            raise JointLimitError(
                f"refusing to send {j.name} = {q[i]:.4f} rad to its servo: in position mode a servo turns at most "
                f"from {ticks.ticks_to_rad(int(self._lo[i]), int(self._zero[i])):.4f} to "
                f"{ticks.ticks_to_rad(int(self._hi[i]), int(self._zero[i])):.4f} rad; narrow the joint's limits or use "
                "extended position mode (joint_operating_mode = 4)"
            )
        out: Array = np.clip(raw, self._lo, self._hi)  # moves a rounded goal inward, never past a limit
        return out

    def ticks_to_joints(self, values: Sequence[int] | Array) -> Array:
        """Joint values (rad) of present positions in ticks."""
        out: Array = (np.asarray(values, dtype=float) - self._zero) / ticks.TICKS_PER_RAD
        return out

    @property
    def limit_ticks(self) -> dict[int, tuple[int, int]]:
        """``{id: (min, max)}``: the position-limit registers robokin writes into each servo."""
        out = {i: (int(lo), int(hi)) for i, lo, hi in zip(self.config.joint_ids, self._lo, self._hi, strict=True)}
        if self.config.gripper_id is not None and self._gripper_limits is not None:
            out[self.config.gripper_id] = self._gripper_limits
        return out

    # ------------------------------------------------------------------ connection
    @property
    def bus(self) -> Bus:
        """The open :class:`~robokin.backends.dynamixel.bus.Bus`."""
        if self._bus is None:
            raise BackendError("the dynamixel backend is not connected: call connect() first")
        return self._bus

    def _who(self, dxl_id: int) -> str:
        return self.bus.who(dxl_id)

    def _resource_lock(self) -> ResourceLock:
        """One process at a time per serial port (every name of the device shares the lock)."""
        lock = serial_lock(self.port)
        lock.resource = f"the serial port {port_text(self.port)}"  # one line in "in use by ..." messages
        return lock

    def _connect(self) -> None:
        cfg = self.config
        bus = Bus(self.port, self.baudrate, names=cfg.names, retries=self.retries)
        bus.open()
        self._bus = bus
        try:
            self._check_servos()
            self._setup()
        except BaseException:
            bus.close()
            self._bus = None
            raise

    def _check_servos(self) -> None:
        bus, cfg = self.bus, self.config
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
                number = bus.find(dxl_id, attempts=self.retries + 1)
                if number is not None:
                    models[dxl_id] = number
                    missing.remove(dxl_id)
        if missing:
            if len(missing) == len(cfg.ids):
                raise NoReplyError(
                    f"no servo answers on {port_text(self.port)} at {self.baudrate} baud (expected IDs "
                    f"{', '.join(str(i) for i in cfg.ids)}); check that the arm is powered (12 V), the cable "
                    "and the baud rate (robokin scan finds servos at any baud)",
                    missing[0],
                )
            who = ", ".join(bus.who(i) for i in missing)
            raise NoReplyError(
                f"no status packet from {who} on {bus.shown} at {self.baudrate} baud while the others answer; "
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
        errors = self._hardware_errors(cfg.ids)
        if errors and self.reboot_on_error:
            for dxl_id in errors:
                bus.reboot(dxl_id)
            time.sleep(0.5)  # a rebooting servo is silent for a moment
            for dxl_id in errors:
                bus.ping(dxl_id)
            errors = self._hardware_errors(cfg.ids)
        if errors:
            raise self._hardware_error(errors, "; it refuses to move until rebooted (power-cycle it)")

    def _hardware_errors(self, ids: Sequence[int]) -> dict[int, int]:
        """``{id: Hardware Error Status}`` of the servos among ``ids`` that have one set."""
        item = ct.HARDWARE_ERROR_STATUS
        replies = self.bus.sync_read(item.address, item.size, list(ids))
        return {i: data[0] for i, (data, _) in replies.items() if data[0]}

    def _hardware_error(self, errors: Mapping[int, int], tail: str) -> HardwareErrorStatusError:
        texts = [hardware_error_text(self.bus.who(i), status) for i, status in errors.items()]
        return HardwareErrorStatusError("; ".join(texts) + tail, dict(errors))

    def _setup(self) -> None:
        with signals_held():  # never leave a servo limp half-way (see signals_held)
            self._setup_servos()

    def _setup_servos(self) -> None:
        bus, cfg, robot = self.bus, self.config, self.robot
        modes = {i: cfg.joint_operating_mode for i in cfg.joint_ids}
        if cfg.gripper_id is not None:
            modes[cfg.gripper_id] = cfg.gripper_operating_mode
        limits = self.limit_ticks
        for dxl_id in cfg.ids:
            lo, hi = limits[dxl_id]
            drive = bus.read(dxl_id, ct.DRIVE_MODE)
            wanted = {ct.OPERATING_MODE: modes[dxl_id], ct.DRIVE_MODE: drive & ~ct.DRIVE_MODE_TIME_BASED}
            if modes[dxl_id] != ct.EXTENDED_POSITION_MODE:  # extended position mode ignores these registers
                wanted[ct.MAX_POSITION_LIMIT] = hi
                wanted[ct.MIN_POSITION_LIMIT] = lo
            changes = {item: v for item, v in wanted.items() if bus.read(dxl_id, item) != v}
            if changes:
                if bus.read(dxl_id, ct.TORQUE_ENABLE):
                    bus.write(dxl_id, ct.TORQUE_ENABLE, 0)  # EEPROM is writable only with the torque off
                for item, v in changes.items():
                    bus.write(dxl_id, item, v)
        # profiles: a cap above the planners' limits (see the module docstring)
        for i, dxl_id in enumerate(cfg.joint_ids):
            pv = ticks.velocity_to_units(robot.velocity_limits[i] * self.profile_velocity_factor)
            pa = ticks.acceleration_to_units(robot.acceleration_limits[i] * self.profile_acceleration_factor)
            bus.write(dxl_id, ct.PROFILE_VELOCITY, pv)
            bus.write(dxl_id, ct.PROFILE_ACCELERATION, pa)
        if cfg.gripper_id is not None and robot.gripper is not None:
            servo_speed = robot.gripper.velocity / abs(cfg.gripper_m_per_rad)  # rad/s of its shaft
            bus.write(cfg.gripper_id, ct.PROFILE_VELOCITY, ticks.velocity_to_units(servo_speed))
            bus.write(cfg.gripper_id, ct.PROFILE_ACCELERATION, ticks.acceleration_to_units(4.0 * servo_speed))
            if cfg.gripper_operating_mode == ct.CURRENT_BASED_POSITION_MODE:
                bus.write(cfg.gripper_id, ct.GOAL_CURRENT, cfg.gripper_current)
        # hold where the arm is: goal = present (inside the limits), then torque on; a part resting
        # outside its limits stops the whole setup before any torque comes on
        limp = {i: bus.read(i, ct.PRESENT_POSITION) for i in cfg.ids if not bus.read(i, ct.TORQUE_ENABLE)}
        for dxl_id, present in limp.items():
            lo, hi = limits[dxl_id]
            if not lo - 2 <= present <= hi + 2:
                raise JointLimitError(self._outside_text(dxl_id, present, lo, hi))
        for dxl_id, present in limp.items():
            lo, hi = limits[dxl_id]
            bus.write(dxl_id, ct.GOAL_POSITION, min(hi, max(lo, present)))
            bus.write(dxl_id, ct.TORQUE_ENABLE, 1)

    def _outside_text(self, dxl_id: int, present: int, lo: int, hi: int) -> str:
        cfg = self.config
        if dxl_id in cfg.joint_ids:
            i = cfg.joint_ids.index(dxl_id)
            j = self.robot.chain.joints[i]
            z = int(self._zero[i])
            return (
                f"{j.name} is at {ticks.ticks_to_rad(present, z):.3f} rad, outside its limits [{j.lower:.3f}, "
                f"{j.upper:.3f}] rad; with the torque off, move it by hand into that range and connect again"
            )
        return (
            f"the gripper is at {self._ticks_to_gripper(present):.4f} m, outside its range; with the torque off, "
            "move it by hand into its range and connect again"
        )

    def _close(self) -> None:
        bus = self._bus
        if bus is None:
            return
        try:
            if self.torque_off_on_close and bus.is_open:
                self.torque_off()
        finally:
            bus.close()
            self._bus = None

    # ------------------------------------------------------------------ reading
    def _read_state(self, ids: Sequence[int]) -> dict[int, Reading]:
        """Every servo of ``ids`` in one SYNC_READ (Moving to Present Position)."""
        replies = self.bus.sync_read(ct.STATE_START, ct.STATE_LENGTH, list(ids))
        return {
            dxl_id: Reading(
                decode(data, ct.STATE_START, ct.PRESENT_POSITION),
                decode(data, ct.STATE_START, ct.PRESENT_VELOCITY),
                decode(data, ct.STATE_START, ct.PRESENT_CURRENT),
                bool(decode(data, ct.STATE_START, ct.MOVING)),
                error,
            )
            for dxl_id, (data, error) in replies.items()
        }

    def _read_joints(self) -> Array:
        state = self._read_state(self.config.joint_ids)
        return self.ticks_to_joints([state[i].position for i in self.config.joint_ids])

    def _read_gripper(self) -> float:
        gid = self.config.gripper_id
        if gid is None:
            raise BackendError(f"{self.robot.name}'s [hardware.dynamixel].ids has no gripper servo")
        return self._ticks_to_gripper(self.bus.read(gid, ct.PRESENT_POSITION))

    def status(self) -> list[ServoStatus]:
        """Every servo's position, velocity, current, temperature, hardware error and torque."""
        self._require_open()
        bus, cfg = self.bus, self.config
        state = self._read_state(cfg.ids)
        out = []
        for dxl_id in cfg.ids:
            pos, vel, cur, _, _ = state[dxl_id]
            if dxl_id == cfg.gripper_id:
                position = self._ticks_to_gripper(pos)
            else:
                i = cfg.joint_ids.index(dxl_id)
                position = ticks.ticks_to_rad(pos, int(self._zero[i]))
            out.append(
                ServoStatus(
                    dxl_id,
                    cfg.names.get(dxl_id, ""),
                    position,
                    ticks.units_to_velocity(vel),
                    ticks.units_to_current(cur),
                    bus.read(dxl_id, ct.PRESENT_TEMPERATURE),
                    bus.read(dxl_id, ct.HARDWARE_ERROR_STATUS),
                    bool(bus.read(dxl_id, ct.TORQUE_ENABLE)),
                )
            )
        return out

    # ------------------------------------------------------------------ commands
    def torque_off(self) -> None:
        """Turn every servo's torque off: the arm goes limp (support it first)."""
        self._require_bus()
        for dxl_id in self.config.ids:
            self.bus.write(dxl_id, ct.TORQUE_ENABLE, 0)

    def torque_on(self) -> None:
        """Make every goal the present position, then turn the torque on: the arm holds."""
        self._require_bus()
        self._setup()

    def reboot(self, ids: Sequence[int] | None = None) -> None:
        """Reboot servos (default: those with a hardware error) and set them up again."""
        self._require_bus()
        targets = list(ids) if ids is not None else list(self._hardware_errors(self.config.ids))
        for dxl_id in targets:
            self.bus.reboot(dxl_id)
        if targets:
            time.sleep(0.5)
            for dxl_id in targets:
                self.bus.ping(dxl_id)
            self._setup()

    def _require_bus(self) -> None:
        self._require_open()
        self.bus  # noqa: B018 (raises when not connected)

    def _hold(self, ids: Sequence[int] | None = None) -> dict[int, int]:
        """Make the present position the goal of the joints among ``ids`` (default: all joints);
        returns the goals written, ``{id: ticks}``."""
        cfg = self.config
        targets = list(cfg.joint_ids if ids is None else ids)
        if not targets:
            return {}
        state = self._read_state(targets)
        goals = {}
        for dxl_id in targets:
            i = cfg.joint_ids.index(dxl_id)
            goals[dxl_id] = int(min(self._hi[i], max(self._lo[i], state[dxl_id].position)))
        self.bus.sync_write(ct.GOAL_POSITION, goals)
        return goals

    def _wait_still(self, goals: Mapping[int, int], timeout: float) -> tuple[Array, bool]:
        """Wait until every joint of ``goals`` is within ``tolerance`` of its goal and not moving.

        Returns the last measured joints (all joints, rad) and whether they arrived in time.
        """
        ids = self.config.joint_ids
        tol = self.tolerance * ticks.TICKS_PER_RAD
        deadline = time.perf_counter() + timeout
        while True:
            state = self._read_state(ids)
            q = self.ticks_to_joints([state[i].position for i in ids])
            arrived = all(abs(state[i].position - g) <= tol and not state[i].moving for i, g in goals.items())
            if arrived or time.perf_counter() > deadline:
                return q, arrived
            time.sleep(0.005)

    def _halt(self) -> None:
        self._hold()

    def _gripper(self, position: float) -> float:
        gid = self.config.gripper_id
        if gid is None or self.robot.gripper is None:
            raise BackendError(f"{self.robot.name}'s [hardware.dynamixel].ids has no gripper servo")
        errors = self._hardware_errors([gid])
        if errors:
            raise self._hardware_error(errors, "; the gripper will not move until it is rebooted")
        goal = self._gripper_to_ticks(position)
        self.bus.write(gid, ct.GOAL_POSITION, goal)
        g = self.robot.gripper
        deadline = time.perf_counter() + (g.upper - g.lower) / g.velocity + self.settle_timeout
        still = 0
        while time.perf_counter() < deadline:
            present = self.bus.read(gid, ct.PRESENT_POSITION)
            moving = self.bus.read(gid, ct.MOVING)
            if abs(present - goal) <= 2 or not moving:
                still += 1
                if still >= 2 or abs(present - goal) <= 2:
                    break
            else:
                still = 0
            time.sleep(0.01)
        return self._ticks_to_gripper(self.bus.read(gid, ct.PRESENT_POSITION))

    # ------------------------------------------------------------------ streaming a trajectory
    def _execute(
        self, trajectory: Trajectory, progress: Progress | None, cancelled: Callable[[], bool]
    ) -> tuple[bool, float]:
        cfg = self.config
        ids = cfg.joint_ids
        errors = self._hardware_errors(cfg.ids)
        if errors:
            raise self._hardware_error(errors, "; refusing to move until it is rebooted (power-cycle it)")
        n = self.robot.dof
        duration = trajectory.duration
        goal_q = np.asarray(trajectory.q[-1], dtype=float)
        goal_ticks = self.joints_to_ticks(goal_q)
        period = 1.0 / self.rate
        max_lag = np.zeros(n)
        last_lag = np.zeros(n)
        cycles = 0
        t = 0.0  # the trajectory's clock: wall time, but at most max_step per cycle
        max_step = max(2.0 * period, MAX_CLOCK_STEP)
        previous = np.asarray(trajectory.q[0], dtype=float)  # the command the servos had a cycle to follow
        t0 = last = time.perf_counter()
        try:
            while True:
                now = time.perf_counter()
                if cancelled():
                    self._stop_and_report(ids, cycles, t0, max_lag, goal_q)
                    return False, t
                if cycles:
                    t = min(duration, t + min(now - last, max_step))
                last = now
                q_cmd, _ = trajectory.interpolate([t])
                self.bus.sync_write(
                    ct.GOAL_POSITION, dict(zip(ids, self.joints_to_ticks(q_cmd[0]).tolist(), strict=True))
                )
                self._watch(ids, previous, max_lag, last_lag, t, now - t0)
                previous = q_cmd[0]
                cycles += 1
                if progress is not None:
                    progress(t / duration if duration > 0 else 1.0)
                if t >= duration:
                    break
                wait = last + period - time.perf_counter()
                if wait > 0:
                    time.sleep(wait)
            stream_time = time.perf_counter() - t0
            final, settled = self._wait_still(dict(zip(ids, goal_ticks.tolist(), strict=True)), self.settle_timeout)
            self.last_report = MoveReport(
                cycles, cycles / stream_time if stream_time > 0 else 0.0, max_lag, final - goal_q, settled, True
            )
            return True, duration
        except DynamixelError:
            raise  # the arm was already told to hold (or cannot be told anything)
        except BaseException:  # Ctrl-C (KeyboardInterrupt), or an error in a progress callback
            self._safe_hold(ids)
            raise

    def _watch(
        self, ids: Sequence[int], q_cmd: Array, max_lag: Array, last_lag: Array, t: float, elapsed: float
    ) -> Array:
        """One SYNC_READ during a move: lost servos, hardware errors and lag stop it (holding).

        The lag is measured against ``q_cmd``, the command of the previous cycle: the one the
        servos have had a cycle to follow. A joint stops the move when it is more than
        ``max_lag`` behind on two readings in a row without closing the gap (``last_lag`` holds
        the previous reading's lags): a joint catching up after a late cycle on our side (the
        command then jumps ahead) closes the gap at the profile velocity; a blocked one does not.
        """
        try:
            state = self._read_state(ids)
        except (NoReplyError, CorruptReplyError) as e:
            raise self._lost(ids, e, elapsed) from None
        alerts = [i for i in ids if state[i].error & ct.ALERT_BIT]
        if alerts:
            self._safe_hold(ids)
            errors = {i: self.bus.read(i, ct.HARDWARE_ERROR_STATUS) for i in alerts}
            raise self._hardware_error(
                {i: s for i, s in errors.items() if s} or errors,
                f", {elapsed:.2f} s into the move, so the arm stopped and holds; reboot that servo once the cause "
                "is fixed",
            )
        q = self.ticks_to_joints([state[i].position for i in ids])
        lag = np.abs(q - q_cmd)
        np.maximum(max_lag, lag, out=max_lag)
        stuck = (lag > self.max_lag) & (last_lag > self.max_lag) & (lag >= last_lag - 1e-4)
        last_lag[:] = lag
        if np.any(stuck):
            self._safe_hold(ids)
            k = int(np.argmax(np.where(stuck, lag, -1.0)))
            j = self.robot.chain.joints[k]
            raise TrackingError(
                f"{j.name} is {lag[k]:.3f} rad away from where the trajectory puts it {t:.2f} s into the move and "
                f"not catching up (max_lag = {self.max_lag} rad), so the arm stopped and holds; check that nothing "
                "blocks it and that its servo is not overloaded"
            )
        return q

    def _lost(self, ids: Sequence[int], error: BackendError, elapsed: float) -> BackendError:
        """Find which servos stopped answering, hold the others, and say so."""
        lost = [i for i in ids if self.bus.find(i, attempts=self.retries + 1) is None]
        if not lost:
            self._safe_hold(ids)
            return error
        others = [i for i in ids if i not in lost]
        held = self._safe_hold(others)
        who = ", ".join(self._who(i) for i in lost)
        verb = "stopped" if len(lost) == 1 else "all stopped"
        rest = "the other servos hold where they are" if held else "the other servos could not be told to hold"
        return ServoLostError(
            f"{who} {verb} answering {elapsed:.2f} s into the move; {rest}; check that servo's cable and power, "
            "then run robokin scan",
            lost,
        )

    def _safe_hold(self, ids: Sequence[int]) -> bool:
        """Hold ``ids``; True when it worked (used while already handling another failure)."""
        try:
            self._hold(ids)
        except BackendError:
            return False
        return True

    def _stop_and_report(self, ids: Sequence[int], cycles: int, t0: float, max_lag: Array, goal_q: Array) -> None:
        """Hold after a cancel, wait for the arm to stand still and record how far the move got."""
        elapsed = time.perf_counter() - t0
        q, _ = self._wait_still(self._hold(ids), self.settle_timeout)
        rate = cycles / elapsed if elapsed > 0 else 0.0
        self.last_report = MoveReport(cycles, rate, max_lag, q - goal_q, False, False)
