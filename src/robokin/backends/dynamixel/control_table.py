"""The DYNAMIXEL X-series (XM430) control table items robokin uses, and what their values mean.

Addresses and sizes are those of Protocol 2.0 X-series servos (XM430-W350-T on the
OpenMANIPULATOR-X). Items below address 64 live in EEPROM: a servo refuses to write them while its
torque is on.
"""

from __future__ import annotations

from typing import NamedTuple


class Item(NamedTuple):
    """One control-table item.

    Attributes
    ----------
    name : str
        Its name in ROBOTIS's e-Manual.
    address : int
    size : int
        Bytes (1, 2 or 4), little-endian.
    signed : bool
        Whether the value is a two's-complement signed integer.
    """

    name: str
    address: int
    size: int
    signed: bool = False

    @property
    def eeprom(self) -> bool:
        """True for EEPROM items (written only with torque off)."""
        return self.address < EEPROM_END

    def describe(self) -> str:
        return f"{self.name} (address {self.address})"


EEPROM_END = 64

MODEL_NUMBER = Item("Model Number", 0, 2)
FIRMWARE_VERSION = Item("Firmware Version", 6, 1)
ID = Item("ID", 7, 1)
BAUD_RATE = Item("Baud Rate", 8, 1)
RETURN_DELAY_TIME = Item("Return Delay Time", 9, 1)
DRIVE_MODE = Item("Drive Mode", 10, 1)
OPERATING_MODE = Item("Operating Mode", 11, 1)
PWM_LIMIT = Item("PWM Limit", 36, 2)
CURRENT_LIMIT = Item("Current Limit", 38, 2)
ACCELERATION_LIMIT = Item("Acceleration Limit", 40, 4)
VELOCITY_LIMIT = Item("Velocity Limit", 44, 4)
MAX_POSITION_LIMIT = Item("Max Position Limit", 48, 4)
MIN_POSITION_LIMIT = Item("Min Position Limit", 52, 4)
TORQUE_ENABLE = Item("Torque Enable", 64, 1)
HARDWARE_ERROR_STATUS = Item("Hardware Error Status", 70, 1)
GOAL_CURRENT = Item("Goal Current", 102, 2, signed=True)
PROFILE_ACCELERATION = Item("Profile Acceleration", 108, 4)
PROFILE_VELOCITY = Item("Profile Velocity", 112, 4)
GOAL_POSITION = Item("Goal Position", 116, 4, signed=True)
MOVING = Item("Moving", 122, 1)
PRESENT_CURRENT = Item("Present Current", 126, 2, signed=True)
PRESENT_VELOCITY = Item("Present Velocity", 128, 4, signed=True)
PRESENT_POSITION = Item("Present Position", 132, 4, signed=True)
PRESENT_TEMPERATURE = Item("Present Temperature", 146, 1)

#: Moving (122) to Present Position (132..135) are contiguous: one sync read of 14 bytes gets them
STATE_START = MOVING.address
STATE_LENGTH = PRESENT_POSITION.address + PRESENT_POSITION.size - STATE_START

#: PWM Limit (36) to Min Position Limit (52..55) are contiguous: one sync read of 20 bytes gets
#: every limit register of a servo
LIMITS_START = PWM_LIMIT.address
LIMITS_LENGTH = MIN_POSITION_LIMIT.address + MIN_POSITION_LIMIT.size - LIMITS_START
#: the largest value each limit register takes (XM430-W350): what a raised limit is capped at
LIMIT_REGISTER_MAX = {PWM_LIMIT: 885, CURRENT_LIMIT: 1193, ACCELERATION_LIMIT: 32767, VELOCITY_LIMIT: 1023}

#: Drive Mode bit 2: profile values are times (ms) instead of velocity/acceleration units
DRIVE_MODE_TIME_BASED = 0x04

POSITION_MODE = 3
EXTENDED_POSITION_MODE = 4
CURRENT_BASED_POSITION_MODE = 5
OPERATING_MODE_NAMES = {
    0: "current control",
    1: "velocity control",
    POSITION_MODE: "position control",
    EXTENDED_POSITION_MODE: "extended position control",
    CURRENT_BASED_POSITION_MODE: "current-based position control",
    16: "PWM control",
}

#: Hardware Error Status bits: (bit, name, what to check)
HARDWARE_ERROR_BITS = (
    (0, "input voltage error", "check that the power supply gives 12 V and holds it under load"),
    (2, "overheating error", "let the servo cool down and reduce its load or duty cycle"),
    (3, "motor encoder error", "the servo's encoder failed: power-cycle it and replace it if the error comes back"),
    (4, "electrical shock error", "check the wiring and the power supply for shorts"),
    (5, "overload error", "remove what blocks or overloads the joint"),
)

#: Baud Rate register value -> bits per second (X series)
BAUD_CODES = {0: 9600, 1: 57600, 2: 115200, 3: 1_000_000, 4: 2_000_000, 5: 3_000_000, 6: 4_000_000, 7: 4_500_000}

#: Model Number -> model name, for the servos people put on arms like the OMX
MODEL_NAMES = {
    12: "AX-12A",
    30: "MX-28(2.0)",
    311: "MX-64(2.0)",
    321: "MX-106(2.0)",
    350: "XL-320",
    1000: "XH430-W210",
    1010: "XH430-W350",
    1020: "XM430-W350",
    1030: "XM430-W210",
    1060: "XL430-W250",
    1070: "XC430-W150",
    1090: "2XL430-W250",
    1120: "XM540-W270",
    1130: "XM540-W150",
    1190: "XL330-M077",
    1200: "XL330-M288",
}


def model_name(number: int) -> str:
    """``"XM430-W350"`` for 1020; ``"unknown model 1234"`` for a number robokin does not know."""
    return MODEL_NAMES.get(number, f"unknown model {number}")


def model_number(name: str) -> int | None:
    """The model number of ``name`` (``"XM430-W350-T"`` and ``"XM430-W350"`` both give 1020)."""
    key = name.strip().upper()
    for number, known in MODEL_NAMES.items():
        if key == known.upper() or key.startswith(known.upper() + "-"):
            return number
    return None


def hardware_errors(status: int) -> list[tuple[int, str, str]]:
    """The ``(bit, name, what to check)`` of every bit set in a Hardware Error Status value."""
    out = [(bit, name, hint) for bit, name, hint in HARDWARE_ERROR_BITS if status & (1 << bit)]
    known = sum(1 << bit for bit, _, _ in HARDWARE_ERROR_BITS)
    for bit in range(8):
        if status & (1 << bit) and not known & (1 << bit):
            out.append((bit, f"unknown error bit {bit}", "see the servo's e-Manual"))
    return out


#: Protocol 2.0 status packet error numbers (bits 0-6 of the error byte)
STATUS_ERRORS = {
    1: "it could not process the instruction",
    2: "it does not know the instruction",
    3: "the instruction it received had a bad CRC (check the cable)",
    4: "the value is out of the item's range",
    5: "the data length is wrong",
    6: "the value is beyond the servo's limit (for a goal position: its position-limit registers)",
    7: "the item cannot be written now (EEPROM items need the torque off; some items are read-only)",
}
ALERT_BIT = 0x80
