"""A DYNAMIXEL Protocol 2.0 bus on a serial port, through ROBOTIS's ``dynamixel-sdk``.

:class:`Bus` wraps the SDK's ``PortHandler``, ``PacketHandler``, ``GroupSyncWrite`` and
``GroupSyncRead``: it retries what a noisy bus loses, and turns every SDK result code into a
:mod:`~robokin.backends.dynamixel.errors` exception whose message says what to check. Values are
raw register integers here; conversion to SI happens in the backend.

The SDK is imported when a :class:`Bus` is created, never when robokin is imported.
"""

from __future__ import annotations

import errno
import math
import numbers
import operator
import threading
import time
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager, suppress
from typing import Any

from robokin import extras
from robokin.backends.dynamixel import control_table as ct
from robokin.backends.dynamixel.errors import (
    CorruptReplyError,
    DynamixelError,
    NoReplyError,
    PortError,
    ServoRefusedError,
)
from robokin.errors import InputError

#: baud rates the SDK's PortHandler can set
SDK_BAUDRATES = (
    9600,
    19200,
    38400,
    57600,
    115200,
    230400,
    460800,
    500000,
    576000,
    921600,
    1_000_000,
    1_152_000,
    2_000_000,
    2_500_000,
    3_000_000,
    3_500_000,
    4_000_000,
)

# SDK result codes (dynamixel_sdk.robotis_def), repeated so that this module imports without it
COMM_SUCCESS = 0
COMM_PORT_BUSY = -1000
COMM_TX_FAIL = -1001
COMM_RX_FAIL = -1002
COMM_TX_ERROR = -2000
COMM_RX_TIMEOUT = -3001
COMM_RX_CORRUPT = -3002

#: the first bytes of every Protocol 2.0 packet (then the ID)
STATUS_HEADER = b"\xff\xff\xfd\x00"


#: what needs the DYNAMIXEL SDK, as its error says
NEEDS_SDK = "talking to DYNAMIXEL servos"


def import_sdk() -> Any:
    """The ``dynamixel_sdk`` module, or :class:`~robokin.errors.MissingExtraError` (exit code 7)
    saying how to install it (the ``hw`` extra; pyserial too, which the SDK imports)."""
    return extras.require("dynamixel_sdk", NEEDS_SDK, "hw")


#: the longest serial port name robokin accepts (Linux's PATH_MAX, less its terminating NUL)
MAX_PORT_NAME = 4095


def port_text(port: str) -> str:
    """``port`` as messages show it: as is, or quoted with escapes when it holds a line break or
    another unprintable character (so that an error stays one line); cut when very long."""
    text = port if port.isprintable() else ascii(port)
    return text if len(text) <= 120 else text[:100] + f"... ({len(port)} characters)"


def check_port(port: object) -> str:
    """``port`` when it can name a serial device, else an :class:`InputError` saying why."""
    if not isinstance(port, str):
        raise InputError(f"a serial port is named by text such as /dev/ttyUSB0, got {type(port).__name__}")
    if not port.strip():
        raise InputError("the serial port name is empty; give one such as /dev/ttyUSB0 (robokin scan lists them)")
    if "\x00" in port:
        raise InputError(f"the serial port name {port_text(port)} contains a NUL character; check the port name")
    if len(port) > MAX_PORT_NAME:
        raise InputError(f"the serial port name is {len(port)} characters long, longer than any path; check it")
    return port


def check_retries(retries: object) -> int:
    """``retries`` when it is a whole number >= 0, else an :class:`InputError`."""
    if isinstance(retries, bool) or not isinstance(retries, int) or retries < 0:
        raise InputError(f"retries must be a whole number >= 0, got {retries!r}")
    return retries


def check_baudrate(baudrate: object) -> int:
    """``baudrate`` when the SDK can set it, else a :class:`PortError` listing the rates it can."""
    value: int | None = None
    if isinstance(baudrate, float) and baudrate.is_integer():
        value = int(baudrate)
    elif not isinstance(baudrate, bool) and isinstance(baudrate, numbers.Integral):
        value = operator.index(baudrate)  # int, numpy integers
    if value not in SDK_BAUDRATES:
        rates = ", ".join(str(b) for b in SDK_BAUDRATES)
        text = " ".join(repr(baudrate).split())
        shown = text if len(text) <= 20 else text[:17] + "..."
        raise PortError(f"baud rate {shown} is not one the DYNAMIXEL SDK can set; use one of {rates}")
    return value


def _io_errors() -> tuple[type[BaseException], ...]:
    """Exceptions a serial port raises when the device goes away (pyserial's derive from OSError)."""
    try:
        import termios
    except ImportError:  # Windows
        return (OSError,)
    return (OSError, termios.error)


class Bus:
    """An open DYNAMIXEL bus: one serial port at one baud rate, Protocol 2.0.

    Parameters
    ----------
    port : str
        The serial device, e.g. ``/dev/ttyUSB0``.
    baudrate : int
        Bits per second; one of :data:`SDK_BAUDRATES`.
    names : mapping of int to str, optional
        A name per servo ID (``{11: "joint1"}``) used in messages.
    retries : int
        How many times a lost or damaged reply is retried before it becomes an error.
    late_grace : float
        Seconds to wait, after the SDK gave up on a reply, to tell "no reply" from "late reply".

    Notes
    -----
    Every method holds a lock for its whole transaction, so :meth:`sync_write` can be called from
    another thread (to hold the arm) while a move runs.
    """

    def __init__(
        self,
        port: str,
        baudrate: int,
        *,
        names: Mapping[int, str] | None = None,
        retries: int = 2,
        late_grace: float = 0.1,
    ) -> None:
        self.port_name = check_port(port)
        self.retries = check_retries(retries)
        if not (isinstance(late_grace, int | float) and math.isfinite(late_grace) and late_grace >= 0):
            raise InputError(f"late_grace must be a number of seconds >= 0, got {late_grace!r}")
        self.sdk = import_sdk()
        self.baudrate = baudrate
        self.names = dict(names or {})
        self.late_grace = float(late_grace)
        #: the port as messages show it (escaped when it holds unprintable characters)
        self.shown = port_text(port)
        self._port: Any = self.sdk.PortHandler(port)
        self._packet: Any = self.sdk.PacketHandler(2.0)
        self._lock = threading.RLock()
        self._sync_reads: dict[tuple[int, int, tuple[int, ...]], Any] = {}
        self._io = _io_errors()
        self.is_open = False

    # ------------------------------------------------------------------ port
    def open(self) -> None:
        """Open the port at :attr:`baudrate`; a :class:`PortError` says why when it cannot."""
        self.set_baudrate(self.baudrate)

    def set_baudrate(self, baudrate: int) -> None:
        """(Re)open the port at ``baudrate``."""
        baudrate = check_baudrate(baudrate)
        with self._lock:
            try:
                ok = self._port.setBaudRate(baudrate)
            except self._io as e:
                raise self._open_error(e) from None
            if not ok:
                raise PortError(f"could not set {self.shown} to {baudrate} baud; check that it is a serial port")
            self.baudrate = baudrate
            self.is_open = True

    def _open_error(self, e: BaseException) -> PortError:
        p = self.shown
        code = _errno_of(e)
        if code == errno.ENOENT:
            return PortError(
                f"serial port {p} does not exist; check that the USB adapter (U2D2) is plugged in and the port name "
                "(ls /dev/ttyUSB* /dev/ttyACM*, or robokin scan)"
            )
        if code in (errno.EACCES, errno.EPERM):
            return PortError(
                f"permission denied opening {p}; add your user to the dialout group "
                "(sudo usermod -aG dialout $USER), then log out and in again"
            )
        if code == errno.EBUSY:
            return PortError(
                f"serial port {p} is busy; close the other program using it (a ROS node, Dynamixel Wizard)"
            )
        if code in (errno.ENOTTY, errno.EINVAL):
            return PortError(f"{p} is not a serial port; check the port name (ls /dev/ttyUSB* /dev/ttyACM*)")
        if code == errno.EISDIR:
            return PortError(f"{p} is a directory, not a serial port; check the port name (ls /dev/ttyUSB*)")
        if code == errno.ENAMETOOLONG:
            return PortError("the serial port name is too long for a path; check the port name")
        why = " ".join(str(e).split()) or type(e).__name__
        return PortError(f"could not open serial port {p} ({why}); check the USB adapter and the port name")

    def close(self) -> None:
        """Close the port (safe to call twice, or after the device went away)."""
        with self._lock:
            if self.is_open:
                self.is_open = False
                with suppress(*self._io):
                    self._port.closePort()

    # ------------------------------------------------------------------ naming and errors
    def who(self, dxl_id: int) -> str:
        """``"ID 12 (joint2)"``, or ``"ID 12"`` for a servo without a name."""
        name = self.names.get(dxl_id)
        return f"ID {dxl_id} ({name})" if name else f"ID {dxl_id}"

    def no_reply(self, dxl_id: int, late: bool = False) -> NoReplyError:
        """The error for a servo that did not answer."""
        w = self.who(dxl_id)
        if late:
            return NoReplyError(
                f"{w} answered too late on {self.shown}; set its Return Delay Time (address 9) to 0 and the USB "
                "adapter's latency timer to 1 ms (/sys/bus/usb-serial/devices/<port>/latency_timer)",
                dxl_id,
                late=True,
            )
        return NoReplyError(
            f"no status packet from {w} on {self.shown} at {self.baudrate} baud; check that the arm is powered, "
            "the cable to that servo, the baud rate and the ID (robokin scan lists the servos that answer)",
            dxl_id,
        )

    def corrupt(self, dxl_id: int) -> CorruptReplyError:
        """The error for a damaged status packet."""
        return CorruptReplyError(
            f"corrupted status packet from {self.who(dxl_id)} on {self.shown}; check the cables and connectors "
            "for a loose contact or noise, that no two servos share an ID, and that all servos use the same baud rate",
            dxl_id,
        )

    def refused(self, dxl_id: int, error: int, what: str) -> ServoRefusedError:
        """The error for a status packet that carries an error number."""
        number = error & ~ct.ALERT_BIT
        why = ct.STATUS_ERRORS.get(number, f"it answered with unknown error {number}")
        return ServoRefusedError(f"{self.who(dxl_id)} refused {what}: {why}", dxl_id, number)

    def _port_gone(self, e: BaseException) -> PortError:
        self.is_open = False
        why = " ".join(str(e).split()) or type(e).__name__
        return PortError(
            f"serial port {self.shown} stopped working ({why}); check that the USB adapter is still plugged in "
            "and that no other program uses the port"
        )

    @contextmanager
    def _transaction(self) -> Iterator[None]:
        """Hold the bus; turn a vanished device into a PortError; never leave the SDK's port busy."""
        with self._lock:
            if not self.is_open:
                raise PortError(f"serial port {self.shown} is not open; connect first")
            try:
                yield
            except self._io as e:
                raise self._port_gone(e) from None
            finally:
                self._port.is_using = False  # a KeyboardInterrupt mid-packet would leave it set

    def _recover(self, result: int, dxl_id: int) -> bool:
        """After a failed exchange: drain the port; True when a status packet from ``dxl_id``
        arrived after the SDK had stopped waiting (a slow servo rather than a silent one)."""
        if result != COMM_RX_TIMEOUT:
            time.sleep(0.002)
            self._port.clearPort()
            return False
        time.sleep(self.late_grace)
        waiting = self._port.getBytesAvailable()
        arrived = bytes(self._port.readPort(waiting)) if waiting else b""
        self._port.clearPort()
        return STATUS_HEADER + bytes([dxl_id]) in arrived

    def _fail(self, dxl_id: int, result: int, late: bool, what: str) -> DynamixelError:
        if result == COMM_RX_TIMEOUT:
            return self.no_reply(dxl_id, late)
        if result == COMM_RX_CORRUPT:
            return self.corrupt(dxl_id)
        if result == COMM_PORT_BUSY:
            return DynamixelError(f"the DYNAMIXEL SDK reports {self.shown} busy while {what}; this is a bug")
        return PortError(
            f"could not send to {self.who(dxl_id)} on {self.shown} while {what} (SDK result {result}); "
            "check that the USB adapter is still plugged in"
        )

    # ------------------------------------------------------------------ single servos
    def ping(self, dxl_id: int) -> int:
        """The model number of ``dxl_id``; raises when it does not answer."""
        with self._transaction():
            failures = _Failures(self)
            for _ in range(self.retries + 1):
                model, result, _error = self._packet.ping(self._port, dxl_id)
                if result == COMM_SUCCESS:
                    return int(model)
                failures.add(dxl_id, result)
            raise failures.error("pinging it")

    def find(self, dxl_id: int, attempts: int = 2) -> int | None:
        """The model number of ``dxl_id``, or None when it does not answer ``attempts`` pings."""
        with self._transaction():
            for _ in range(attempts):
                model, result, _ = self._packet.ping(self._port, dxl_id)
                if result == COMM_SUCCESS:
                    return int(model)
                self._recover(result, dxl_id)
            return None

    def broadcast_ping(self) -> dict[int, tuple[int, int]]:
        """``{id: (model number, firmware version)}`` of every servo that answers a broadcast ping."""
        with self._transaction():
            found, result = self._packet.broadcastPing(self._port)
            if result not in (COMM_SUCCESS, COMM_RX_TIMEOUT, COMM_RX_CORRUPT):
                raise self._fail(ct.ID.address, result, False, "pinging every ID")
            return {int(i): (int(v[0]), int(v[1])) for i, v in found.items()}

    def read(self, dxl_id: int, item: ct.Item) -> int:
        """The value of ``item`` on ``dxl_id``."""
        with self._transaction():
            failures = _Failures(self)
            for _ in range(self.retries + 1):
                data, result, error = self._packet.readTxRx(self._port, dxl_id, item.address, item.size)
                if result == COMM_SUCCESS:
                    if error & ~ct.ALERT_BIT:
                        raise self.refused(dxl_id, error, f"a read of {item.describe()}")
                    return int.from_bytes(bytes(data[: item.size]), "little", signed=item.signed)
                failures.add(dxl_id, result)
            raise failures.error(f"reading {item.describe()}")

    def write(self, dxl_id: int, item: ct.Item, value: int) -> None:
        """Write ``value`` to ``item`` on ``dxl_id`` and check the servo accepted it."""
        data = _encode(item, value)
        with self._transaction():
            failures = _Failures(self)
            for _ in range(self.retries + 1):
                result, error = self._packet.writeTxRx(self._port, dxl_id, item.address, item.size, data)
                if result == COMM_SUCCESS:
                    if error & ~ct.ALERT_BIT:
                        raise self.refused(dxl_id, error, f"writing {value} to {item.describe()}")
                    return
                failures.add(dxl_id, result)
            raise failures.error(f"writing {item.describe()}")

    def reboot(self, dxl_id: int) -> None:
        """Reboot ``dxl_id`` (clears its Hardware Error Status; torque comes back off)."""
        with self._transaction():
            result, _error = self._packet.reboot(self._port, dxl_id)
            if result != COMM_SUCCESS:
                late = self._recover(result, dxl_id)
                raise self._fail(dxl_id, result, late, "rebooting it")

    # ------------------------------------------------------------------ many servos
    def sync_write(self, item: ct.Item, values: Mapping[int, int]) -> None:
        """One SYNC_WRITE packet setting ``item`` on every ID of ``values`` (no replies)."""
        if not values:
            return
        group = self.sdk.GroupSyncWrite(self._port, self._packet, item.address, item.size)
        for dxl_id, value in values.items():
            group.addParam(dxl_id, _encode(item, value))
        with self._transaction():
            result = group.txPacket()
            if result != COMM_SUCCESS:
                raise self._fail(next(iter(values)), result, False, f"sending {item.describe()} to every servo")

    def sync_read(self, start: int, length: int, ids: Sequence[int]) -> dict[int, tuple[bytes, int]]:
        """One SYNC_READ of ``length`` bytes from ``start`` on every ID: ``{id: (data, error byte)}``.

        The SDK's ``GroupSyncRead`` sends the request; each status packet is then received with
        the packet handler (as ``GroupSyncRead.rxPacket`` does) so that its error byte, whose
        alert bit flags a hardware error, is kept. A lost or damaged reply is retried
        :attr:`retries` times, then raised for the first ID that failed.
        """
        key = (start, length, tuple(ids))
        group = self._sync_reads.get(key)
        if group is None:
            group = self.sdk.GroupSyncRead(self._port, self._packet, start, length)
            for dxl_id in ids:
                group.addParam(dxl_id)
            self._sync_reads[key] = group
        with self._transaction():
            failures = _Failures(self)
            for _ in range(self.retries + 1):
                result = group.txPacket()
                if result != COMM_SUCCESS:
                    raise self._fail(ids[0], result, False, "sending a sync read")
                out: dict[int, tuple[bytes, int]] = {}
                for dxl_id in ids:
                    data, result, error = self._packet.readRx(self._port, dxl_id, length)
                    if result != COMM_SUCCESS:
                        failures.add(dxl_id, result)
                        break
                    out[dxl_id] = (bytes(data), int(error))
                else:
                    return out
            raise failures.error("reading every servo")


class _Failures:
    """The failed attempts of one exchange; the error to raise names the most telling one.

    A damaged reply says more than a missing one (a missing reply after a damaged one is the
    same fault, seen late), and a reply that arrived after the SDK's timeout says "too slow".
    """

    def __init__(self, bus: Bus) -> None:
        self.bus = bus
        self.seen: list[tuple[int, int]] = []
        self.late = False

    def add(self, dxl_id: int, result: int) -> None:
        """Record a failed attempt and drain the port before the next one."""
        self.seen.append((dxl_id, result))
        self.late = self.bus._recover(result, dxl_id) or self.late

    def error(self, what: str) -> DynamixelError:
        for dxl_id, result in self.seen:
            if result == COMM_RX_CORRUPT:
                return self.bus._fail(dxl_id, result, False, what)
        dxl_id, result = self.seen[-1]
        return self.bus._fail(dxl_id, result, self.late, what)


def _errno_of(e: BaseException) -> int | None:
    """The errno behind an exception from opening a port (pyserial wraps termios errors)."""
    seen: BaseException | None = e
    while seen is not None:
        code = getattr(seen, "errno", None)
        if isinstance(code, int):
            return code
        if seen.args and isinstance(seen.args[0], int):
            return seen.args[0]
        seen = seen.__cause__ or seen.__context__
    return None


def _encode(item: ct.Item, value: int) -> list[int]:
    """``value`` as the little-endian bytes of ``item``; InputError when it does not fit."""
    try:
        return list(int(value).to_bytes(item.size, "little", signed=item.signed))
    except OverflowError:
        raise InputError(f"{value} does not fit in {item.describe()} ({item.size} bytes)") from None


def decode(data: bytes, start: int, item: ct.Item) -> int:
    """The value of ``item`` inside ``data`` read from address ``start``."""
    i = item.address - start
    return int.from_bytes(data[i : i + item.size], "little", signed=item.signed)
