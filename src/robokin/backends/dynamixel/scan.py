"""Find the DYNAMIXEL servos on a port, whatever their baud rate: the first thing to run on a silent arm."""

from __future__ import annotations

import glob
from collections.abc import Callable, Iterable
from typing import NamedTuple

from robokin.backends.dynamixel import control_table as ct
from robokin.backends.dynamixel.bus import Bus, check_baudrate, import_sdk, port_text
from robokin.backends.dynamixel.errors import PortError
from robokin.errors import InputError
from robokin.locking import serial_lock

#: the rates servos are usually found at: the OMX's 1 Mbps, the factory 57600, then the others
DEFAULT_BAUDRATES = (1_000_000, 57_600, 115_200, 2_000_000, 3_000_000, 4_000_000)

#: where USB serial adapters (U2D2, OpenCR) appear on Linux and macOS
PORT_PATTERNS = ("/dev/ttyUSB*", "/dev/ttyACM*", "/dev/tty.usbserial-*", "/dev/tty.usbmodem*")


class FoundServo(NamedTuple):
    """A servo that answered a ping.

    Attributes
    ----------
    dxl_id : int
    model_number : int
    model : str
        Its name (``"XM430-W350"``) when robokin knows the number.
    baudrate : int
    firmware : int
        Firmware version.
    """

    dxl_id: int
    model_number: int
    model: str
    baudrate: int
    firmware: int


def serial_ports() -> list[str]:
    """The USB serial devices present now (sorted)."""
    return sorted({p for pattern in PORT_PATTERNS for p in glob.glob(pattern)})


def default_port() -> str:
    """The only USB serial device present, or a :class:`PortError` saying which to choose."""
    import_sdk()  # no SDK, no talking to a port: say so before looking for one
    ports = serial_ports()
    if not ports:
        raise PortError(
            "no USB serial port found (no /dev/ttyUSB* or /dev/ttyACM*); plug in the U2D2 adapter or give --port"
        )
    if len(ports) > 1:
        raise PortError(f"several serial ports are present ({', '.join(ports)}); choose one with --port")
    return ports[0]


def scan(
    port: str,
    baudrates: Iterable[int] = DEFAULT_BAUDRATES,
    *,
    progress: Callable[[int], None] | None = None,
) -> list[FoundServo]:
    """Every servo that answers on ``port`` at any of ``baudrates``, by baud rate then ID.

    Each baud rate gets one broadcast ping (Protocol 2.0), which every servo at that rate answers
    with its model number and firmware version; a baud rate takes about 0.8 s at 1 Mbps (the
    SDK waits for the slowest possible bus). Every rate is checked before the port is opened, a
    rate given twice is tried once, and the port's lock (:func:`robokin.locking.serial_lock`) is
    held throughout: a scan changes the port's baud rate, which would break the traffic of a
    robokin process driving the arm on it, so it is refused while one does.

    Parameters
    ----------
    port : str
    baudrates : iterable of int
    progress : callable, optional
        Called with each baud rate before it is tried.

    Raises
    ------
    PortError
        When a rate is not one the SDK can set, or the port cannot be opened (missing, permission
        denied, busy).
    InputError
        When ``port`` cannot name a device (empty, a NUL character).
    robokin.locking.LockedError
        When another robokin process (or backend) uses the port.
    """
    if isinstance(baudrates, str | bytes) or not isinstance(baudrates, Iterable):
        raise InputError(f"scan takes a list of baud rates, got {type(baudrates).__name__}")
    rates = list(dict.fromkeys(check_baudrate(b) for b in baudrates))
    if not rates:
        raise PortError("scan needs at least one baud rate")
    bus = Bus(port, rates[0], retries=0)
    lock = serial_lock(port)
    lock.resource = f"the serial port {port_text(port)}"
    with lock:
        bus.open()
        found: list[FoundServo] = []
        try:
            for baud in rates:
                if progress is not None:
                    progress(baud)
                bus.set_baudrate(baud)
                for dxl_id, (number, firmware) in sorted(bus.broadcast_ping().items()):
                    found.append(FoundServo(dxl_id, number, ct.model_name(number), baud, firmware))
        finally:
            bus.close()
    return found
