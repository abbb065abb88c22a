"""What goes wrong on a DYNAMIXEL bus, each as one sentence that says what to check.

Every class derives from :class:`robokin.errors.BackendError` (exit code 6 at the command line).
"""

from __future__ import annotations

from collections.abc import Sequence

from robokin.errors import BackendError


class DynamixelError(BackendError):
    """A failure on the DYNAMIXEL bus or of one of its servos."""


class PortError(DynamixelError):
    """The serial port is missing, not accessible, busy, or stopped working."""


class NoReplyError(DynamixelError):
    """A servo sent no status packet (or one too late).

    Attributes
    ----------
    dxl_id : int
    late : bool
        True when bytes arrived after the SDK had given up waiting.
    """

    def __init__(self, message: str, dxl_id: int, late: bool = False) -> None:
        super().__init__(message)
        self.dxl_id = dxl_id
        self.late = late


class CorruptReplyError(DynamixelError):
    """A servo's status packet arrived damaged (bad CRC or truncated)."""

    def __init__(self, message: str, dxl_id: int) -> None:
        super().__init__(message)
        self.dxl_id = dxl_id


class ServoRefusedError(DynamixelError):
    """A servo answered with an error number in its status packet."""

    def __init__(self, message: str, dxl_id: int, error: int) -> None:
        super().__init__(message)
        self.dxl_id = dxl_id
        self.error = error


class HardwareErrorStatusError(DynamixelError):
    """A servo reports a Hardware Error Status bit; it will not move until rebooted."""

    def __init__(self, message: str, errors: dict[int, int]) -> None:
        super().__init__(message)
        #: servo ID -> Hardware Error Status value
        self.errors = errors


class WrongModelError(DynamixelError):
    """A servo at a configured ID is not the model the robot file names."""


class ServoLostError(DynamixelError):
    """A servo stopped answering in the middle of a move; the others were told to hold."""

    def __init__(self, message: str, lost: Sequence[int]) -> None:
        super().__init__(message)
        self.lost = tuple(lost)


class TrackingError(DynamixelError):
    """A joint fell too far behind the trajectory (blocked, overloaded, or its torque went off)."""
