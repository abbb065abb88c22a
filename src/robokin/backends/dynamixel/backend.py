"""The real arm: :class:`DynamixelBackend` drives DYNAMIXEL X-series servos through ``dynamixel-sdk``.

Everything about the servos (IDs, baud rate, model, operating modes) comes from the robot file's
``[hardware.dynamixel]`` table (:mod:`~robokin.backends.dynamixel.config`). The backend composes
the package's parts:

Connecting (:mod:`~robokin.backends.dynamixel.connect`)
    Opens the port, pings every ID (a missing one is named), checks the model numbers, refuses a
    servo whose Hardware Error Status is set (naming the bit) and reads every servo's own limits
    (Velocity, Acceleration, Current, PWM and position limits): the backend's :attr:`robot` is the
    robot file's within them, so that what is planned for it never asks a servo for more than it
    allows (:mod:`~robokin.backends.dynamixel.servo_limits`). Connecting only reads. Before the
    first move (or gripper command, or :meth:`DynamixelBackend.torque_on`) the setup writes the
    operating modes and the joint limits into the servos' limit registers, sets the profiles and
    makes the arm hold where it is; so a command refused after reading where the arm is has sent
    nothing to the servos, not even Torque Enable.

Moving (:mod:`~robokin.backends.dynamixel.stream`)
    A trajectory is streamed, a position every cycle (``rate`` Hz), with the servos' profiles as a
    safety cap, and watched every cycle.

Ticks (:mod:`~robokin.backends.dynamixel.ticks`)
    Every conversion between rad, m and register units, and each joint's limit ticks.

Safety
    Nothing outside the joint limits is written: trajectories are validated before they run
    (:meth:`robokin.backends.base.Backend.execute`), every goal is converted to the nearest tick
    and clipped into the limits' tick range (rounded inward), and the servos' own limit registers
    hold the same range. A move stops, with the arm holding, when a joint lags more than
    ``max_lag`` behind the trajectory without catching up, when a servo reports a hardware error,
    when a servo stops answering (the others hold and the lost ones are named) and on Ctrl-C
    (KeyboardInterrupt is re-raised after the hold). Ctrl-C or SIGTERM while the servos are being
    set up takes effect once the setup is done (:func:`~robokin.backends.dynamixel.connect.signals_held`),
    so that no servo is left limp half-way. :meth:`DynamixelBackend.torque_off` turns the torque
    off on request.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from typing import ClassVar, NamedTuple

import numpy as np

from robokin import gripper as gripper_range
from robokin import validate
from robokin.backends.base import Backend, Progress
from robokin.backends.dynamixel import control_table as ct
from robokin.backends.dynamixel import ticks
from robokin.backends.dynamixel.bus import Bus, check_baudrate, check_port, check_retries, port_text
from robokin.backends.dynamixel.config import DynamixelConfig, from_robot
from robokin.backends.dynamixel.connect import (
    check_resting,
    check_servos,
    hardware_error,
    hardware_errors,
    setup_servos,
    signals_held,
)
from robokin.backends.dynamixel.servo_limits import (
    BOUND_FRACTION,
    Bound,
    EffectiveLimits,
    ServoLimits,
    bound_text,
    plan_limits,
    read_limits,
)
from robokin.backends.dynamixel.stream import MoveReport, Streamer, read_state
from robokin.backends.dynamixel.ticks import TickMap
from robokin.errors import BackendError, InputError
from robokin.geometry import Array
from robokin.locking import ResourceLock, serial_lock
from robokin.model import Robot
from robokin.motion.trajectory import Trajectory

#: the streaming rates (cycles per second) the backend accepts
MIN_RATE, MAX_RATE = 1.0, 1000.0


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
    raise_limits : bool
        Raise the servos' Velocity, Acceleration and Current Limits (EEPROM, written with the
        torque off) to what the robot file's limits need, and write the robot file's position
        limits even where they are wider than the servos'. By default the servos' own limits are
        read and kept, and the backend's :attr:`robot` is the robot file's within them
        (:mod:`~robokin.backends.dynamixel.servo_limits`).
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
        raise_limits: bool = False,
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
        if not isinstance(raise_limits, bool):
            raise InputError(f"the dynamixel backend's raise_limits is True or False, got {raise_limits!r}")
        self.raise_limits = raise_limits
        self.reboot_on_error = reboot_on_error
        self.torque_off_on_close = torque_off_on_close
        self.retries = retries
        self.last_report: MoveReport | None = None
        self._bus: Bus | None = None
        self._streamer: Streamer | None = None
        #: the robot as its robot file describes it; :attr:`robot` is it within the servos' limits once connected
        self.file_robot = robot
        self.tick_map = TickMap(robot, self.config)
        #: what the servos' own limits leave of the robot file's (read at connect)
        self.limits: EffectiveLimits | None = None
        #: every servo's limit registers as read at connect, ``{id: ServoLimits}``
        self.servo_limits: dict[int, ServoLimits] = {}
        self._ready = False  # the servos are set up and hold (the first move or gripper command does it)

    # ------------------------------------------------------------------ ticks (TickMap)
    def joints_to_ticks(self, q: Array) -> Array:
        """``(n,)`` goal ticks of joint values ``q`` (rad), clipped into the limit ticks.

        Raises JointLimitError when ``q`` is outside the joint limits (beyond rounding): the clip
        only ever moves a goal inward, never past a limit.
        """
        return self.tick_map.joints_to_ticks(q)

    def ticks_to_joints(self, values: Sequence[int] | Array) -> Array:
        """Joint values (rad) of present positions in ticks."""
        return self.tick_map.ticks_to_joints(values)

    @property
    def limit_ticks(self) -> dict[int, tuple[int, int]]:
        """``{id: (min, max)}``: the position-limit registers robokin writes into each servo."""
        return self.tick_map.limit_ticks

    # ------------------------------------------------------------------ connection
    @property
    def bus(self) -> Bus:
        """The open :class:`~robokin.backends.dynamixel.bus.Bus`."""
        if self._bus is None:
            raise BackendError("the dynamixel backend is not connected: call connect() first")
        return self._bus

    @property
    def streamer(self) -> Streamer:
        """The :class:`~robokin.backends.dynamixel.stream.Streamer` on the open bus."""
        if self._streamer is None:
            raise BackendError("the dynamixel backend is not connected: call connect() first")
        return self._streamer

    def _resource_lock(self) -> ResourceLock:
        """One process at a time per serial port (every name of the device shares the lock)."""
        lock = serial_lock(self.port)
        lock.resource = f"the serial port {port_text(self.port)}"  # one line in "in use by ..." messages
        return lock

    def _connect(self) -> None:
        """Check the servos and read their limits: reads only (the first move sets them up)."""
        cfg = self.config
        bus = Bus(self.port, self.baudrate, names=cfg.names, retries=self.retries)
        bus.open()
        self._bus = bus
        try:
            check_servos(bus, cfg, baudrate=self.baudrate, retries=self.retries, reboot_on_error=self.reboot_on_error)
            self.servo_limits = read_limits(bus, cfg.ids)
            self.limits = plan_limits(
                self.file_robot,
                cfg,
                self.servo_limits,
                raise_limits=self.raise_limits,
                profile_velocity_factor=self.profile_velocity_factor,
                profile_acceleration_factor=self.profile_acceleration_factor,
            )
            self.robot = self.limits.robot
            self.tick_map = TickMap(self.robot, cfg)
            check_resting(bus, self.robot, cfg, self.tick_map)
        except BaseException:
            bus.close()
            self._bus = None
            raise
        self._streamer = Streamer(
            bus,
            self.robot,
            cfg,
            self.tick_map,
            rate=self.rate,
            tolerance=self.tolerance,
            settle_timeout=self.settle_timeout,
            max_lag=self.max_lag,
            retries=self.retries,
        )
        self._ready = False

    def _setup(self) -> None:
        assert self.limits is not None  # connected
        with signals_held():  # never leave a servo limp half-way (see signals_held)
            setup_servos(self.bus, self.robot, self.config, self.tick_map, self.limits)
        self._ready = True

    def _ensure_ready(self) -> None:
        """Set the servos up and make them hold, once, before the first command that moves."""
        if not self._ready:
            self._setup()

    @property
    def ready(self) -> bool:
        """The servos are set up and hold (after the first move, gripper command or :meth:`torque_on`)."""
        return self._ready

    # ------------------------------------------------------------------ the servos' limits
    @property
    def bounds(self) -> tuple[Bound, ...]:
        """Where a servo's own limit register is below the robot file's limit (read at connect)."""
        return () if self.limits is None else self.limits.bounds

    def bound_note(self, trajectory: Trajectory) -> str | None:
        """One sentence when a servo's Velocity Limit is what bounds ``trajectory`` (a joint at that
        speed somewhere in it), else None."""
        if self.limits is None:
            return None
        qd = np.abs(np.asarray(trajectory.qd, dtype=float))
        if qd.size == 0:
            return None
        peak = qd.max(axis=0)
        for i, j in enumerate(self.robot.chain.joints):
            b = self.limits.bound(j.name, "velocity")
            if b is not None and peak[i] >= b.value * (1.0 - BOUND_FRACTION):
                return bound_text(b)
        return None

    def limit_note(self, text: str) -> str | None:
        """For a refusal ``text`` naming a joint whose range its servo narrows: one sentence saying so."""
        if self.limits is None:
            return None
        for b in self.limits.bounds:
            if b.kind == "position" and b.name != "gripper" and b.name in text:
                return bound_text(b)
        return None

    def _close(self) -> None:
        bus = self._bus
        if bus is None:
            return
        try:
            if self.torque_off_on_close and bus.is_open:
                self.torque_off()
        finally:
            bus.close()
            self._bus = self._streamer = None

    # ------------------------------------------------------------------ reading
    def _read_joints(self) -> Array:
        return self.streamer.read_joints()

    def _commanded_joints(self) -> Array:
        """Each joint servo's Goal Position while its torque is on (where it holds; under load it
        rests short of it by its sag), its present position while it is limp."""
        bus = self.bus
        ticks = [
            bus.read(i, ct.GOAL_POSITION) if bus.read(i, ct.TORQUE_ENABLE) else bus.read(i, ct.PRESENT_POSITION)
            for i in self.config.joint_ids
        ]
        return self.ticks_to_joints(ticks)

    def status(self) -> list[ServoStatus]:
        """Every servo's position, velocity, current, temperature, hardware error and torque."""
        self._require_open()
        bus, cfg = self.bus, self.config
        state = read_state(bus, cfg.ids)
        out = []
        for dxl_id in cfg.ids:
            pos, vel, cur, _, _ = state[dxl_id]
            if dxl_id == cfg.gripper_id:
                position = self.tick_map.ticks_to_gripper(pos)
            else:
                position = self.tick_map.joint_rad(cfg.joint_ids.index(dxl_id), pos)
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
        self._ready = False  # the next move sets the servos up and holds first
        for dxl_id in self.config.ids:
            self.bus.write(dxl_id, ct.TORQUE_ENABLE, 0)

    def torque_on(self) -> None:
        """Make every goal the present position, then turn the torque on: the arm holds."""
        self._require_bus()
        self._setup()

    def reboot(self, ids: Sequence[int] | None = None) -> None:
        """Reboot servos (default: those with a hardware error) and set them up again."""
        self._require_bus()
        targets = list(ids) if ids is not None else list(hardware_errors(self.bus, self.config.ids))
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

    def _halt(self) -> None:
        self.streamer.hold()

    # ------------------------------------------------------------------ the gripper
    def _gripper_id(self) -> int:
        """The gripper's servo ID, or BackendError when the robot file's table has none."""
        gid = self.config.gripper_id
        if gid is None:
            raise BackendError(f"{self.robot.name}'s [hardware.dynamixel].ids has no gripper servo")
        return gid

    def _read_gripper(self) -> float:
        return self.tick_map.ticks_to_gripper(self.bus.read(self._gripper_id(), ct.PRESENT_POSITION))

    def _gripper(self, position: float) -> float:
        gid = self._gripper_id()
        g = gripper_range.of(self.robot)
        errors = hardware_errors(self.bus, [gid])
        if errors:
            raise hardware_error(self.bus, errors, "; the gripper will not move until it is rebooted")
        self._ensure_ready()
        goal = self.tick_map.gripper_to_ticks(position)
        self.bus.write(gid, ct.GOAL_POSITION, goal)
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
        return self.tick_map.ticks_to_gripper(self.bus.read(gid, ct.PRESENT_POSITION))

    # ------------------------------------------------------------------ streaming a trajectory
    def _execute(
        self, trajectory: Trajectory, progress: Progress | None, cancelled: Callable[[], bool]
    ) -> tuple[bool, float]:
        errors = hardware_errors(self.bus, self.config.ids)
        if errors:
            raise hardware_error(self.bus, errors, "; refusing to move until it is rebooted (power-cycle it)")
        self._ensure_ready()
        completed, t, self.last_report = self.streamer.run(trajectory, progress, cancelled)
        return completed, t
