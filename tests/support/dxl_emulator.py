"""A DYNAMIXEL Protocol 2.0 bus of emulated XM430 servos on a pseudo-terminal, with faults.

The emulator owns the master side of a pty (``os.openpty()``); the code under test opens the slave
path (:attr:`DxlEmulator.port`) with the real ``dynamixel-sdk``, exactly as it would open
``/dev/ttyUSB0``. It speaks the wire format byte for byte: header ``FF FF FD 00``, ID, little-endian
length, instruction, parameters with byte stuffing (``FF FF FD`` -> ``FF FF FD FD``) and the
CRC-16 (polynomial 0x8005, no reflection, initial value 0, as the SDK computes it) over the stuffed
packet. It answers PING, READ, WRITE, SYNC_READ, SYNC_WRITE and REBOOT with status packets
(instruction 0x55) and Protocol 2.0 error bytes.

Each servo has its own XM430 control table, starting from the XM430-W350's factory values
(:data:`FACTORY_DEFAULTS`; the Velocity Limit is a post-v42 firmware's lower one,
:data:`FACTORY_VELOCITY_LIMIT`, configurable): EEPROM (addresses below 64) is refused with an
access error while torque is on, read-only fields refuse writes, out-of-range values get a data
range or data limit error, and a goal position outside the position-limit registers is refused.
With ``strict`` a servo follows the older manual's rule too: a Profile Velocity above its Velocity
Limit (and a Profile Acceleration above its Acceleration Limit, a Goal PWM above its PWM Limit)
gets a data range error. A thread moves every servo toward its goal under its profile velocity
and acceleration, never faster than its Velocity Limit.

A servo answers only when the pty's line speed (read with termios from the emulator's side, so it
is whatever the SDK configured) equals its own baud rate register, as a real servo ignores traffic
at another baud. Faults (:class:`Faults`): a servo that never answers, replies with a broken CRC,
slow replies, a hardware error bit, a servo that goes silent after N goal-position writes, and the
whole adapter unplugged (:meth:`DxlEmulator.unplug`).

Every write that reaches a servo (WRITE or its part of a SYNC_WRITE) is recorded in
:attr:`DxlEmulator.writes`, accepted or not, so tests can assert that nothing outside the limits
was ever sent; each names its packet and the present positions the servo had reported since its
previous goal, so a "hold" (goal = a position just read back) tells itself apart from a streamed
setpoint. Every status
packet sent is in :attr:`DxlEmulator.replies`, every packet a silent servo ignored in
:attr:`DxlEmulator.ignored`. :meth:`DxlEmulator.interject` runs an action at a chosen packet,
before it is answered (to signal or kill the process under test at a known point of its cycle).

This module is independent of robokin: its control table and CRC are written from the protocol
description, not imported from the code it tests.
"""

from __future__ import annotations

import contextlib
import fcntl
import math
import os
import select
import struct
import termios
import threading
import time
import tty
from collections import deque
from collections.abc import Callable, Iterable
from dataclasses import dataclass

HEADER = b"\xff\xff\xfd\x00"
BROADCAST_ID = 0xFE

PING, READ, WRITE, REBOOT, STATUS, SYNC_READ, SYNC_WRITE = 0x01, 0x02, 0x03, 0x08, 0x55, 0x82, 0x83

# Protocol 2.0 status error numbers (bits 0-6 of the error byte) and the alert bit
ERR_RESULT_FAIL, ERR_INSTRUCTION, ERR_CRC, ERR_DATA_RANGE, ERR_DATA_LENGTH, ERR_DATA_LIMIT, ERR_ACCESS = range(1, 8)
ALERT = 0x80

XM430_W350_MODEL = 1020
FIRMWARE_VERSION = 48
#: the Velocity Limit (address 44, 0.229 rpm units) a servo starts with. ROBOTIS's XM430-W350 page
#: gives 350 as the initial value and notes that the default dropped with firmware v42; this
#: emulator's firmware (v48) takes 200 (45.8 rpm, 4.80 rad/s), below the 251 units robokin once
#: wrote as its Profile Velocity cap without reading the limit. Pass ``velocity_limit`` to
#: :class:`DxlEmulator` (or ``servo.set("velocity_limit", n)``) for another firmware's value.
FACTORY_VELOCITY_LIMIT = 200

#: baud rate register (address 8) value -> bits per second
BAUD_CODES = {0: 9600, 1: 57600, 2: 115200, 3: 1_000_000, 4: 2_000_000, 5: 3_000_000, 6: 4_000_000, 7: 4_500_000}

VELOCITY_UNIT_TICKS_S = 0.229 / 60.0 * 4096.0  # 0.229 rpm in ticks/s
ACCELERATION_UNIT_TICKS_S2 = 214.577 / 3600.0 * 4096.0  # 214.577 rev/min^2 in ticks/s^2


# ------------------------------------------------------------------------------------- wire format
def crc16(data: bytes | bytearray) -> int:
    """The DYNAMIXEL Protocol 2.0 CRC: CRC-16, polynomial 0x8005, MSB first, init 0, no final xor."""
    crc = 0
    for byte in data:
        crc ^= byte << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x8005) if crc & 0x8000 else (crc << 1)
            crc &= 0xFFFF
    return crc


def stuff(payload: bytes) -> bytes:
    """Insert ``FD`` after every ``FF FF FD`` in ``payload`` (instruction/error and parameters)."""
    out = bytearray()
    for b in payload:
        out.append(b)
        if b == 0xFD and len(out) >= 3 and out[-3] == 0xFF and out[-2] == 0xFF:
            out.append(0xFD)
    return bytes(out)


def unstuff(payload: bytes) -> bytes:
    """Remove the ``FD`` that stuffing inserted after ``FF FF FD``."""
    out = bytearray()
    i = 0
    while i < len(payload):
        b = payload[i]
        out.append(b)
        stuffed = b == 0xFD and len(out) >= 3 and out[-3] == 0xFF and out[-2] == 0xFF
        if stuffed and i + 1 < len(payload) and payload[i + 1] == 0xFD:
            i += 1  # skip the stuffed byte
        i += 1
    return bytes(out)


def encode(dxl_id: int, body: bytes) -> bytes:
    """A whole packet for ``dxl_id`` with ``body`` = instruction (or 0x55 + error) + parameters."""
    stuffed = stuff(body)
    head = HEADER + bytes([dxl_id]) + struct.pack("<H", len(stuffed) + 2)
    packet = head + stuffed
    return packet + struct.pack("<H", crc16(packet))


def status_packet(dxl_id: int, error: int, params: bytes = b"", *, corrupt: bool = False) -> bytes:
    """A status packet; with ``corrupt`` its CRC is wrong."""
    packet = bytearray(encode(dxl_id, bytes([STATUS, error]) + params))
    if corrupt:
        packet[-1] ^= 0xA5
    return bytes(packet)


@dataclass(frozen=True)
class Packet:
    """A received instruction packet, unstuffed. ``crc_ok`` is False when its CRC did not match."""

    dxl_id: int
    instruction: int
    params: bytes
    crc_ok: bool


def parse(buffer: bytearray) -> Packet | None:
    """Take the first whole packet out of ``buffer`` (dropping garbage before it), or None."""
    while True:
        start = buffer.find(HEADER)
        if start < 0:
            del buffer[: max(0, len(buffer) - 3)]  # the tail may be the start of a header
            return None
        del buffer[:start]
        if len(buffer) < 7:
            return None
        length = buffer[5] | (buffer[6] << 8)
        if length < 3 or length > 1024:
            del buffer[:1]  # not a packet: look for the next header
            continue
        total = 7 + length
        if len(buffer) < total:
            return None
        raw = bytes(buffer[:total])
        del buffer[:total]
        crc_ok = crc16(raw[:-2]) == struct.unpack("<H", raw[-2:])[0]
        body = unstuff(raw[7:-2])
        return Packet(raw[4], body[0] if body else 0, body[1:], crc_ok)


# ------------------------------------------------------------------------------------- control table
@dataclass(frozen=True)
class Field:
    """One control-table item: address, size in bytes, writable or not, signedness, default."""

    name: str
    address: int
    size: int
    writable: bool
    signed: bool = False
    default: int = 0
    lo: int | None = None
    hi: int | None = None


_FIELDS = (
    Field("model_number", 0, 2, False, default=XM430_W350_MODEL),
    Field("model_information", 2, 4, False),
    Field("firmware_version", 6, 1, False, default=FIRMWARE_VERSION),
    Field("id", 7, 1, True, default=1, lo=0, hi=252),
    Field("baud_rate", 8, 1, True, default=1, lo=0, hi=7),
    Field("return_delay_time", 9, 1, True, default=250, lo=0, hi=254),
    Field("drive_mode", 10, 1, True, lo=0, hi=13),
    Field("operating_mode", 11, 1, True, default=3, lo=0, hi=16),
    Field("secondary_id", 12, 1, True, default=255, lo=0, hi=255),
    Field("protocol_type", 13, 1, True, default=2, lo=1, hi=2),
    Field("homing_offset", 20, 4, True, True, lo=-1_044_479, hi=1_044_479),
    Field("moving_threshold", 24, 4, True, default=10, lo=0, hi=1023),
    Field("temperature_limit", 31, 1, True, default=80, lo=0, hi=100),
    Field("max_voltage_limit", 32, 2, True, default=160, lo=60, hi=160),
    Field("min_voltage_limit", 34, 2, True, default=95, lo=60, hi=160),
    Field("pwm_limit", 36, 2, True, default=885, lo=0, hi=885),
    Field("current_limit", 38, 2, True, default=1193, lo=0, hi=1193),
    Field("acceleration_limit", 40, 4, True, default=32767, lo=0, hi=32767),
    Field("velocity_limit", 44, 4, True, default=FACTORY_VELOCITY_LIMIT, lo=0, hi=1023),
    Field("max_position_limit", 48, 4, True, default=4095, lo=0, hi=4095),
    Field("min_position_limit", 52, 4, True, default=0, lo=0, hi=4095),
    Field("shutdown", 63, 1, True, default=52, lo=0, hi=255),
    Field("torque_enable", 64, 1, True, lo=0, hi=1),
    Field("led", 65, 1, True, lo=0, hi=1),
    Field("status_return_level", 68, 1, True, default=2, lo=0, hi=2),
    Field("registered_instruction", 69, 1, False),
    Field("hardware_error_status", 70, 1, False),
    Field("velocity_i_gain", 76, 2, True, default=1920, lo=0, hi=16383),
    Field("velocity_p_gain", 78, 2, True, default=100, lo=0, hi=16383),
    Field("position_d_gain", 80, 2, True, lo=0, hi=16383),
    Field("position_i_gain", 82, 2, True, lo=0, hi=16383),
    Field("position_p_gain", 84, 2, True, default=800, lo=0, hi=16383),
    Field("feedforward_2nd_gain", 88, 2, True, lo=0, hi=16383),
    Field("feedforward_1st_gain", 90, 2, True, lo=0, hi=16383),
    Field("bus_watchdog", 98, 1, True, lo=0, hi=127),
    Field("goal_pwm", 100, 2, True, True, lo=-885, hi=885),
    Field("goal_current", 102, 2, True, True, lo=-1193, hi=1193),
    Field("goal_velocity", 104, 4, True, True, lo=-1023, hi=1023),
    Field("profile_acceleration", 108, 4, True, lo=0, hi=32767),
    Field("profile_velocity", 112, 4, True, lo=0, hi=32767),
    Field("goal_position", 116, 4, True, True, default=2048),
    Field("realtime_tick", 120, 2, False),
    Field("moving", 122, 1, False),
    Field("moving_status", 123, 1, False),
    Field("present_pwm", 124, 2, False, True),
    Field("present_current", 126, 2, False, True),
    Field("present_velocity", 128, 4, False, True),
    Field("present_position", 132, 4, False, True, default=2048),
    Field("velocity_trajectory", 136, 4, False, True),
    Field("position_trajectory", 140, 4, False, True, default=2048),
    Field("present_input_voltage", 144, 2, False, default=120),
    Field("present_temperature", 146, 1, False, default=35),
    Field("backup_ready", 147, 1, False),
)
FIELDS = {f.name: f for f in _FIELDS}
#: the factory value of every writable item, ``{name: value}`` (from ROBOTIS's XM430-W350
#: control table; the ID is 1 and the baud rate code 1, 57600 bps, before the OMX's are set)
FACTORY_DEFAULTS = {f.name: f.default for f in _FIELDS if f.writable}
_BY_ADDRESS = {f.address: f for f in _FIELDS}
TABLE_SIZE = 148
EEPROM_END = 64
OPERATING_MODES = {0, 1, 3, 4, 5, 16}


@dataclass
class Faults:
    """What can go wrong with one servo. Change the attributes at any time from a test.

    Attributes
    ----------
    silent : bool
        The servo never answers (unpowered, wrong ID, broken cable): it also ignores writes.
    corrupt_replies : int
        How many of its next status packets get a wrong CRC; -1 for all of them.
    reply_delay : float
        Seconds it waits before answering (the SDK gives up after about 34 ms).
    vanish_after_goal_writes : int or None
        Goes silent after receiving this many more goal-position writes (a cable coming loose mid-move).
    """

    silent: bool = False
    corrupt_replies: int = 0
    reply_delay: float = 0.0
    vanish_after_goal_writes: int | None = None


@dataclass(frozen=True)
class Reply:
    """One status packet a servo sent."""

    time: float
    packet: int  # the number of the instruction packet it answered
    dxl_id: int
    error: int  # the error byte as sent (bit 7: a hardware error is set)


@dataclass(frozen=True)
class Write:
    """One write that reached a servo (a WRITE packet, or its part of a SYNC_WRITE)."""

    time: float
    dxl_id: int
    address: int
    data: bytes
    via: str  # "write" or "sync_write"
    error: int  # the error number the servo answered (or would have): 0 = accepted
    packet: int = 0  # the number of the instruction packet it came in (DxlEmulator.packets, from 1)
    reported: int | None = None  # the present position this servo had last reported, if any
    #: every present position it reported since the goal before this write (the last one included)
    recent: frozenset[int] = frozenset()

    @property
    def goal(self) -> int | None:
        """The goal position this write carries, or None."""
        f = FIELDS["goal_position"]
        return self.value(f.address, f.size, signed=True)

    @property
    def is_hold(self) -> bool:
        """A goal position the servo reported being at since it was last given a goal: "stay (about)
        here". (After an interrupted exchange a program may read a reply a millisecond stale.)"""
        return self.goal is not None and (self.goal == self.reported or self.goal in self.recent)

    @property
    def accepted(self) -> bool:
        return self.error == 0

    def value(self, address: int, size: int, signed: bool = True) -> int | None:
        """The value this write put at ``address`` (``size`` bytes), or None if it does not cover it."""
        start = address - self.address
        if start < 0 or start + size > len(self.data):
            return None
        return int.from_bytes(self.data[start : start + size], "little", signed=signed)


class Servo:
    """One emulated XM430: its control table, its motion state and its faults."""

    def __init__(
        self,
        dxl_id: int,
        baudrate: int,
        model_number: int = XM430_W350_MODEL,
        position: int = 2048,
        *,
        velocity_limit: int = FACTORY_VELOCITY_LIMIT,
        strict: bool = False,
    ) -> None:
        self.table = bytearray(TABLE_SIZE)
        for f in _FIELDS:
            self._put(f, f.default)
        self._put(FIELDS["velocity_limit"], velocity_limit)
        #: the older manual's rule: a Profile Velocity above the Velocity Limit (and a Profile
        #: Acceleration above the Acceleration Limit, a Goal PWM above the PWM Limit) is refused
        #: with a data range error, instead of the current manual's 0..32767
        self.strict = strict
        self._put(FIELDS["model_number"], model_number)
        self._put(FIELDS["id"], dxl_id)
        self._put(FIELDS["baud_rate"], _baud_code(baudrate))
        self.faults = Faults()
        #: a frozen servo's present values never change (a blocked joint; or a test setting them by hand)
        self.frozen = False
        self.pos = float(position)
        self.vel = 0.0
        self.goal_writes = 0
        #: the present position (ticks) in this servo's last reply that carried it, if any
        self.reported: int | None = None
        #: the present positions it reported since its last goal-position write
        self.recent: set[int] = set()
        self._sync_present()
        self._put(FIELDS["goal_position"], position)

    # -- raw table access
    def _put(self, f: Field, value: int) -> None:
        self.table[f.address : f.address + f.size] = int(value).to_bytes(f.size, "little", signed=f.signed)

    def get(self, name: str) -> int:
        """A control-table value by field name, e.g. ``servo.get("goal_position")``."""
        f = FIELDS[name]
        return int.from_bytes(self.table[f.address : f.address + f.size], "little", signed=f.signed)

    def set(self, name: str, value: int) -> None:
        """Set any field directly (bypassing access rules): for tests setting up a situation."""
        f = FIELDS[name]
        self._put(f, value)
        if name == "present_position":
            self.pos = float(value)
        elif name == "present_velocity":
            self.vel = value * VELOCITY_UNIT_TICKS_S

    @property
    def dxl_id(self) -> int:
        return self.get("id")

    @property
    def baudrate(self) -> int:
        return BAUD_CODES[self.get("baud_rate")]

    @property
    def torque(self) -> bool:
        return self.get("torque_enable") == 1

    # -- protocol operations; each returns an error number (0 = fine)
    def read(self, address: int, length: int) -> tuple[int, bytes]:
        if length == 0 or address + length > TABLE_SIZE:
            return ERR_ACCESS, b""
        return 0, bytes(self.table[address : address + length])

    def check_write(self, address: int, data: bytes) -> int:
        """The error number a write of ``data`` at ``address`` gets, without applying it."""
        end = address + len(data)
        if not data or end > TABLE_SIZE:
            return ERR_ACCESS
        a = address
        while a < end:
            f = _BY_ADDRESS.get(a)
            if f is None or not f.writable or a + f.size > end:
                return ERR_ACCESS
            if a < EEPROM_END and self.torque:
                return ERR_ACCESS
            value = int.from_bytes(data[a - address : a - address + f.size], "little", signed=f.signed)
            error = self._check_value(f, value, address, data)
            if error:
                return error
            a += f.size
        return 0

    def _check_value(self, f: Field, value: int, address: int, data: bytes) -> int:
        if f.name == "operating_mode" and value not in OPERATING_MODES:
            return ERR_DATA_RANGE
        if f.name == "baud_rate" and value not in BAUD_CODES:
            return ERR_DATA_RANGE
        if f.name == "torque_enable" and value == 1 and self.get("hardware_error_status"):
            return ERR_RESULT_FAIL
        if f.name == "goal_position":
            if self.get("operating_mode") in (3, 5):
                if not self.get("min_position_limit") <= value <= self.get("max_position_limit"):
                    return ERR_DATA_LIMIT
            elif not -1_048_575 <= value <= 1_048_575:
                return ERR_DATA_RANGE
            return 0
        if f.name == "goal_current" and abs(value) > self.get("current_limit"):
            return ERR_DATA_LIMIT
        if self.strict:
            # the limit as this same write leaves it, when it writes the limit too
            limit_of = {"profile_velocity": "velocity_limit", "profile_acceleration": "acceleration_limit"}
            if f.name in limit_of and value > self._pending(limit_of[f.name], address, data):
                return ERR_DATA_RANGE
            if f.name == "goal_pwm" and abs(value) > self.get("pwm_limit"):
                return ERR_DATA_RANGE
        if f.lo is not None and f.hi is not None and not f.lo <= value <= f.hi:
            return ERR_DATA_RANGE
        return 0

    def _pending(self, name: str, address: int, data: bytes) -> int:
        """The value of field ``name`` once a write of ``data`` at ``address`` is applied."""
        f = FIELDS[name]
        start = f.address - address
        if start >= 0 and start + f.size <= len(data):
            return int.from_bytes(data[start : start + f.size], "little", signed=f.signed)
        return self.get(name)

    def apply_write(self, address: int, data: bytes) -> None:
        """Apply a write already accepted by :meth:`check_write`."""
        end = address + len(data)
        a = address
        while a < end:
            f = _BY_ADDRESS[a]
            value = int.from_bytes(data[a - address : a - address + f.size], "little", signed=f.signed)
            if f.name == "torque_enable" and value == 1 and not self.torque:
                self._put(FIELDS["goal_position"], round(self.pos))  # hold where it stands
            if f.name == "goal_position":
                self.goal_writes += 1
                left = self.faults.vanish_after_goal_writes
                if left is not None:
                    self.faults.vanish_after_goal_writes = left - 1
                    if left - 1 <= 0:
                        self.faults.silent = True
            self._put(f, value)
            a += f.size

    def reboot(self) -> None:
        """Clear the hardware error, torque off, RAM back to defaults, the goal where it stands."""
        for f in _FIELDS:
            if f.address >= EEPROM_END and f.writable:
                self._put(f, f.default)
        self._put(FIELDS["hardware_error_status"], 0)
        self._put(FIELDS["goal_position"], round(self.pos))
        self.vel = 0.0
        self._sync_present()

    def fail(self, bits: int) -> None:
        """A hardware error: set Hardware Error Status; the bits enabled in Shutdown turn the torque off."""
        self._put(FIELDS["hardware_error_status"], bits)
        if bits & self.get("shutdown"):
            self._put(FIELDS["torque_enable"], 0)

    def alert(self) -> int:
        return ALERT if self.get("hardware_error_status") else 0

    # -- motion
    def step(self, dt: float) -> None:
        """Move toward the goal for ``dt`` seconds under the profile (velocity-based profile)."""
        if self.frozen:
            return
        if not self.torque or self.get("operating_mode") not in (3, 4, 5):
            self.vel = 0.0
            self._sync_present(moving=False)
            return
        goal = float(self.get("goal_position"))
        err = goal - self.pos
        # a servo never turns faster than its Velocity Limit, whatever its Profile Velocity
        vl = self.get("velocity_limit")
        pv = min(self.get("profile_velocity") or vl, vl)
        vmax = max(pv, 1) * VELOCITY_UNIT_TICKS_S
        al = self.get("acceleration_limit")
        pa = min(self.get("profile_acceleration") or al, al) if al else self.get("profile_acceleration")
        amax = pa * ACCELERATION_UNIT_TICKS_S2 if pa else math.inf
        # the fastest speed that can still stop at the goal, capped by the profile velocity
        brake = math.sqrt(2.0 * amax * abs(err)) if math.isfinite(amax) else math.inf
        target = math.copysign(min(vmax, brake), err)
        dv = max(-amax * dt, min(amax * dt, target - self.vel)) if math.isfinite(amax) else target - self.vel
        accel = dv / dt if dt > 0 else 0.0
        self.vel += dv
        new = self.pos + self.vel * dt
        if (goal - new) * err <= 0.0:  # reached or passed the goal in this step
            new, self.vel = goal, 0.0
        self.pos = new
        self._sync_present(moving=abs(self.vel) > 1e-9, accel=accel)

    def _sync_present(self, moving: bool = False, accel: float = 0.0) -> None:
        self._put(FIELDS["present_position"], round(self.pos))
        self._put(FIELDS["present_velocity"], round(self.vel / VELOCITY_UNIT_TICKS_S))
        limit = self.get("current_limit")
        self._put(FIELDS["present_current"], max(-limit, min(limit, round(accel * 0.01))))
        self._put(FIELDS["moving"], 1 if moving else 0)
        in_position = abs(self.get("goal_position") - self.pos) <= self.get("moving_threshold")
        self._put(FIELDS["moving_status"], 1 if in_position else 0)


def _baud_code(baudrate: int) -> int:
    for code, bps in BAUD_CODES.items():
        if bps == baudrate:
            return code
    raise ValueError(f"no DYNAMIXEL baud rate code for {baudrate}")


_TCGETS2 = 0x802C542A  # Linux ioctl reading struct termios2 (for speeds set with BOTHER)
_SPEEDS = {getattr(termios, n): int(n[1:]) for n in dir(termios) if n.startswith("B") and n[1:].isdigit()}


def line_speed(fd: int) -> int:
    """The baud rate the tty of ``fd`` is set to (as the program on the slave side set it)."""
    speed = termios.tcgetattr(fd)[5]
    if speed in _SPEEDS:
        return _SPEEDS[speed]
    buf = fcntl.ioctl(fd, _TCGETS2, bytes(44))
    return int(struct.unpack_from("I", buf, 40)[0])  # c_ospeed


# ------------------------------------------------------------------------------------- the bus
class DxlEmulator:
    """A bus of emulated XM430 servos on a pseudo-terminal. Use it as a context manager.

    Parameters
    ----------
    ids : iterable of int
        The servo IDs on the bus.
    baudrate : int
        Every servo's baud rate register at start (a test may change one with ``servo.set``).
    positions : dict, optional
        Start position (ticks) per ID; 2048 (0 rad) by default.
    step : float
        Period of the motion thread (s).
    velocity_limit : int or dict
        Every servo's Velocity Limit (address 44) at start, or one per ID (the others keep
        :data:`FACTORY_VELOCITY_LIMIT`).
    strict : bool, optional
        Follow the older manual: a Profile Velocity above the Velocity Limit is refused with a
        data range error (see :class:`Servo`). Default: on when the environment variable
        ``DXL_EMULATOR_STRICT`` is set (and not ``0``).

    Every servo starts with the XM430-W350's factory control table (:data:`FACTORY_DEFAULTS`),
    except its ID and baud rate (11-15 at 1 Mbps: how ROBOTIS ships the OpenMANIPULATOR-X's).
    """

    def __init__(
        self,
        ids: Iterable[int] = (11, 12, 13, 14, 15),
        baudrate: int = 1_000_000,
        positions: dict[int, int] | None = None,
        step: float = 0.002,
        *,
        velocity_limit: int | dict[int, int] = FACTORY_VELOCITY_LIMIT,
        strict: bool | None = None,
    ) -> None:
        if strict is None:  # DXL_EMULATOR_STRICT=1 runs a whole test suite under the older manual's rule
            strict = os.environ.get("DXL_EMULATOR_STRICT", "") not in ("", "0")
        positions = positions or {}
        limits = velocity_limit if isinstance(velocity_limit, dict) else {}
        default_limit = FACTORY_VELOCITY_LIMIT if isinstance(velocity_limit, dict) else velocity_limit
        self.servos: dict[int, Servo] = {
            i: Servo(
                i,
                baudrate,
                position=positions.get(i, 2048),
                velocity_limit=limits.get(i, default_limit),
                strict=strict,
            )
            for i in ids
        }
        self.writes: list[Write] = []
        #: the last raw status packets sent, as they went on the wire
        self.sent: deque[bytes] = deque(maxlen=64)
        #: instruction packets handled so far (each Write and Reply names the one it belongs to)
        self.packets = 0
        #: every status packet sent, in order
        self.replies: list[Reply] = []
        #: (packet, id) each time a silent servo ignored a packet addressed to it
        self.ignored: list[tuple[int, int]] = []
        self._interjections: list[tuple[Callable[[Packet], bool], Callable[[], None]]] = []
        self.ignored_wrong_baud = 0
        self.crc_errors = 0
        self.last_line_speed = 0
        self._step = step
        self._master, self._slave = os.openpty()
        tty.setraw(self._slave)
        self.port = os.ttyname(self._slave)
        self._lock = threading.RLock()
        self._changed = threading.Condition(self._lock)
        self._stop = threading.Event()
        self._unplugged = False
        self._last_step = time.monotonic()
        self._threads = [
            threading.Thread(target=self._serve, name="dxl-emulator-bus", daemon=True),
            threading.Thread(target=self._move, name="dxl-emulator-motion", daemon=True),
        ]
        for t in self._threads:
            t.start()

    # -- life cycle
    def __enter__(self) -> DxlEmulator:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Stop the threads and close the pty."""
        self._stop.set()
        for t in self._threads:
            t.join(timeout=5.0)
        if not self._unplugged:
            self._unplugged = True
            os.close(self._master)
            os.close(self._slave)

    def unplug(self) -> None:
        """The USB adapter disappears: the pty closes under the program using it."""
        with self._lock:
            self._stop.set()
        for t in self._threads:
            t.join(timeout=5.0)
        if not self._unplugged:
            self._unplugged = True
            os.close(self._master)
            os.close(self._slave)

    # -- test helpers
    def __getitem__(self, dxl_id: int) -> Servo:
        return self.servos[dxl_id]

    @property
    def lock(self) -> threading.RLock:
        """Hold it to read or change several servo values consistently."""
        return self._lock

    def wait_until(self, predicate: Callable[[], bool], timeout: float = 10.0) -> bool:
        """Wait (event-based) until ``predicate()`` holds; it is evaluated with the lock held."""
        with self._changed:
            return self._changed.wait_for(predicate, timeout)

    def goal_writes(self, dxl_id: int) -> list[int]:
        """Every goal position value written to ``dxl_id``, accepted or not, in order."""
        f = FIELDS["goal_position"]
        out = []
        with self._lock:
            for w in self.writes:
                if w.dxl_id == dxl_id:
                    v = w.value(f.address, f.size, signed=True)
                    if v is not None:
                        out.append(v)
        return out

    def goal_write_log(self, ids: Iterable[int] | None = None, after_packet: int = 0) -> list[Write]:
        """Every write carrying a goal position to ``ids`` (default: all) in packets after ``after_packet``."""
        wanted = set(self.servos if ids is None else ids)
        with self._lock:
            return [w for w in self.writes if w.dxl_id in wanted and w.packet > after_packet and w.goal is not None]

    def interject(self, when: Callable[[Packet], bool], action: Callable[[], None]) -> None:
        """Once, when a packet arrives for which ``when(packet)`` holds (evaluated with the lock
        held), run ``action()`` (without the lock) before that packet is handled and answered:
        e.g. signal the process under test while it waits for the reply of a SYNC_READ."""
        with self._lock:
            self._interjections.append((when, action))

    def writes_to(self, dxl_id: int, address: int) -> list[Write]:
        """Every recorded write to ``dxl_id`` that covers ``address``."""
        with self._lock:
            return [w for w in self.writes if w.dxl_id == dxl_id and w.address <= address < w.address + len(w.data)]

    # -- threads
    def _advance(self) -> None:
        """Move every servo up to now (called with the lock held): by the motion thread, and before
        each packet is handled, so that a reply is current even when the motion thread was late."""
        now = time.monotonic()
        dt, self._last_step = now - self._last_step, now
        if dt > 0:
            for servo in self.servos.values():
                servo.step(dt)

    def _move(self) -> None:
        while not self._stop.wait(self._step):
            with self._changed:
                self._advance()
                self._changed.notify_all()

    def _serve(self) -> None:
        buffer = bytearray()
        while not self._stop.is_set():
            try:
                ready, _, _ = select.select([self._master], [], [], 0.05)
            except (OSError, ValueError):
                return
            if not ready:
                continue
            try:
                chunk = os.read(self._master, 4096)
            except OSError:
                # EIO: nobody holds the slave open right now (between close and reopen of the port)
                time.sleep(0.001)
                continue
            buffer.extend(chunk)
            while (packet := parse(buffer)) is not None:
                self._handle(packet)

    def _send(self, data: bytes) -> None:
        self.sent.append(data)
        with contextlib.suppress(OSError):
            os.write(self._master, data)

    def _targets(self, dxl_id: int, speed: int) -> list[Servo]:
        servos = [s for s in self.servos.values() if dxl_id in (BROADCAST_ID, s.dxl_id)]
        heard = [s for s in servos if s.baudrate == speed and not s.faults.silent]
        self.ignored += [(self.packets, s.dxl_id) for s in servos if s.baudrate == speed and s.faults.silent]
        self.ignored_wrong_baud += sum(1 for s in servos if s.baudrate != speed)
        return heard

    def _reply(self, servo: Servo, error: int, params: bytes = b"", start: int | None = None) -> None:
        """Send ``servo``'s status packet, with its delay and CRC faults (the lock is released).
        ``start``: the address ``params`` were read from (to remember a reported position)."""
        f = servo.faults
        corrupt = f.corrupt_replies != 0
        if f.corrupt_replies > 0:
            f.corrupt_replies -= 1
        sent_error = error | servo.alert()
        packet = status_packet(servo.dxl_id, sent_error, params, corrupt=corrupt)
        self.replies.append(Reply(time.monotonic(), self.packets, servo.dxl_id, sent_error))
        pos = FIELDS["present_position"]
        if start is not None and not corrupt and start <= pos.address and pos.address + pos.size <= start + len(params):
            i = pos.address - start
            servo.reported = int.from_bytes(params[i : i + pos.size], "little", signed=True)
            servo.recent.add(servo.reported)
        delay = f.reply_delay
        self._lock.release()
        try:
            if delay > 0:
                time.sleep(delay)
            self._send(packet)
        finally:
            self._lock.acquire()

    def _handle(self, p: Packet) -> None:
        with self._lock:
            due = [k for k, (when, _) in enumerate(self._interjections) if when(p)]
            actions = [self._interjections[k][1] for k in due]
            self._interjections = [x for k, x in enumerate(self._interjections) if k not in due]
        for action in actions:
            action()
        speed = line_speed(self._slave)
        with self._changed:
            self._advance()
            self.packets += 1
            self.last_line_speed = speed
            targets = self._targets(p.dxl_id, speed)
            if not p.crc_ok:
                self.crc_errors += 1
                if p.dxl_id != BROADCAST_ID:
                    for s in targets:
                        self._reply(s, ERR_CRC)
            elif p.instruction == PING:
                for s in targets:
                    self._reply(s, 0, struct.pack("<HB", s.get("model_number"), s.get("firmware_version")))
            elif p.instruction == READ and p.dxl_id != BROADCAST_ID:
                self._read(p, targets)
            elif p.instruction == WRITE:
                self._write(p, targets)
            elif p.instruction == SYNC_READ and p.dxl_id == BROADCAST_ID:
                self._sync_read(p, speed)
            elif p.instruction == SYNC_WRITE and p.dxl_id == BROADCAST_ID:
                self._sync_write(p, speed)
            elif p.instruction == REBOOT:
                for s in targets:
                    if p.dxl_id != BROADCAST_ID:
                        self._reply(s, 0)
                    s.reboot()
            else:
                for s in targets:
                    if p.dxl_id != BROADCAST_ID:
                        self._reply(s, ERR_INSTRUCTION)
            self._changed.notify_all()

    def _read(self, p: Packet, targets: list[Servo]) -> None:
        if len(p.params) != 4:
            for s in targets:
                self._reply(s, ERR_DATA_LENGTH)
            return
        address, length = struct.unpack("<HH", p.params)
        for s in targets:
            error, data = s.read(address, length)
            self._reply(s, error, data, address)

    def _write(self, p: Packet, targets: list[Servo]) -> None:
        if len(p.params) < 3:
            for s in targets:
                self._reply(s, ERR_DATA_LENGTH)
            return
        address = p.params[0] | (p.params[1] << 8)
        data = p.params[2:]
        for s in targets:
            error = s.check_write(address, data)
            self.writes.append(self._record(s, address, data, "write", error))
            answer = p.dxl_id != BROADCAST_ID and s.get("status_return_level") == 2
            # a servo answers with its old ID and baud rate, then applies a change of them
            later = address <= FIELDS["baud_rate"].address < address + len(data) or address <= FIELDS["id"].address < (
                address + len(data)
            )
            if not error and not later:
                s.apply_write(address, data)
            if answer:
                self._reply(s, error)
            if not error and later:
                s.apply_write(address, data)

    def _record(self, s: Servo, address: int, data: bytes, via: str, error: int) -> Write:
        w = Write(time.monotonic(), s.dxl_id, address, data, via, error, self.packets, s.reported, frozenset(s.recent))
        if w.goal is not None:
            s.recent.clear()
        return w

    def _sync_read(self, p: Packet, speed: int) -> None:
        if len(p.params) < 5:
            return
        address, length = struct.unpack("<HH", p.params[:4])
        for dxl_id in p.params[4:]:
            for s in self._targets(dxl_id, speed):
                error, data = s.read(address, length)
                self._reply(s, error, data, address)

    def _sync_write(self, p: Packet, speed: int) -> None:
        if len(p.params) < 5:
            return
        address, length = struct.unpack("<HH", p.params[:4])
        rest = p.params[4:]
        step = length + 1
        if length == 0 or len(rest) % step:
            return
        for k in range(0, len(rest), step):
            dxl_id, data = rest[k], rest[k + 1 : k + step]
            for s in self._targets(dxl_id, speed):
                error = s.check_write(address, data)
                self.writes.append(self._record(s, address, data, "sync_write", error))
                if not error:
                    s.apply_write(address, data)


__all__ = [
    "BAUD_CODES",
    "FIELDS",
    "DxlEmulator",
    "Faults",
    "Packet",
    "Reply",
    "Servo",
    "Write",
    "crc16",
    "encode",
    "line_speed",
    "parse",
    "status_packet",
    "stuff",
    "unstuff",
]
