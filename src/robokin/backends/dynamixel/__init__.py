"""DYNAMIXEL servos (the OpenMANIPULATOR-X's XM430s) through ROBOTIS's ``dynamixel-sdk``.

``pip install "robokin[hw]"`` installs the SDK. Nothing here imports it until a port is opened,
so importing this package is cheap and works without it.

* :class:`DynamixelBackend`: the backend (``open_backend("dynamixel", robot, port=...)``).
* :func:`scan`: find servos on a port across baud rates (``robokin scan``).
* :class:`Bus`: Protocol 2.0 on one port, with one-sentence errors.

Inside, by concept: ``connect`` (checking and setting up the servos), ``servo_limits`` (the
servos' own Velocity, Acceleration, Current, PWM and position limits, read at connect, and the
robot within them that the planners use), ``stream`` (streaming a trajectory, holding), ``ticks``
(every conversion to register units), ``control_table``, ``config`` (the robot file's
``[hardware.dynamixel]``) and ``errors``.
"""

from __future__ import annotations

from robokin.backends.dynamixel.backend import DynamixelBackend, ServoStatus
from robokin.backends.dynamixel.bus import Bus
from robokin.backends.dynamixel.config import DynamixelConfig, from_robot
from robokin.backends.dynamixel.errors import (
    CorruptReplyError,
    DynamixelError,
    HardwareErrorStatusError,
    NoReplyError,
    PortError,
    ServoLostError,
    ServoRefusedError,
    TrackingError,
    WrongModelError,
)
from robokin.backends.dynamixel.scan import DEFAULT_BAUDRATES, FoundServo, scan
from robokin.backends.dynamixel.servo_limits import Bound, ServoLimits
from robokin.backends.dynamixel.stream import MoveReport

__all__ = [
    "DEFAULT_BAUDRATES",
    "Bound",
    "Bus",
    "CorruptReplyError",
    "DynamixelBackend",
    "DynamixelConfig",
    "DynamixelError",
    "FoundServo",
    "HardwareErrorStatusError",
    "MoveReport",
    "NoReplyError",
    "PortError",
    "ServoLimits",
    "ServoLostError",
    "ServoRefusedError",
    "ServoStatus",
    "TrackingError",
    "WrongModelError",
    "from_robot",
    "scan",
]
