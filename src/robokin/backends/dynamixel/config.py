"""The ``[hardware.dynamixel]`` table of a robot file, checked.

Example (the OMX)::

    [hardware.dynamixel]
    protocol = 2.0
    baudrate = 1000000
    ids = { joint1 = 11, joint2 = 12, joint3 = 13, joint4 = 14, gripper = 15 }
    model = "XM430-W350-T"
    joint_operating_mode = 3          # position control
    gripper_operating_mode = 5        # current-based position control
    gripper_current = 200

Optional keys: ``port`` (default ``/dev/ttyUSB0``), ``gripper_m_per_rad`` (metres of gripper
travel per radian of its servo; default -0.015, ROBOTIS's OMX value), ``zero_ticks`` (a table of
ticks at 0 rad per joint; default 2048 for every joint).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from robokin.backends.dynamixel import control_table as ct
from robokin.backends.dynamixel import ticks
from robokin.errors import RobotFileError
from robokin.model import Robot

DEFAULT_PORT = "/dev/ttyUSB0"
#: ROBOTIS's OMX gripper: 0.015 m of finger travel per radian of servo, opening as the servo turns negative
DEFAULT_GRIPPER_M_PER_RAD = -0.015
GRIPPER_KEY = "gripper"


@dataclass(frozen=True)
class DynamixelConfig:
    """The servos of one robot, from its robot file.

    Attributes
    ----------
    joint_ids : tuple of int
        The servo ID of each joint, in the robot's joint order.
    gripper_id : int or None
    baudrate : int
    model_number : int or None
        The model every servo must report (None: not checked).
    model : str
    joint_operating_mode, gripper_operating_mode : int
    gripper_current : int
        Goal Current of the gripper (register units, 2.69 mA each).
    gripper_m_per_rad : float
    zero_ticks : tuple of int
        Ticks at 0 rad, per joint.
    port : str
    """

    joint_ids: tuple[int, ...]
    gripper_id: int | None
    baudrate: int
    model_number: int | None
    model: str
    joint_operating_mode: int = ct.POSITION_MODE
    gripper_operating_mode: int = ct.CURRENT_BASED_POSITION_MODE
    gripper_current: int = 200
    gripper_m_per_rad: float = DEFAULT_GRIPPER_M_PER_RAD
    zero_ticks: tuple[int, ...] = ()
    port: str = DEFAULT_PORT
    names: Mapping[int, str] = field(default_factory=dict)

    @property
    def ids(self) -> tuple[int, ...]:
        """Every servo ID: the joints, then the gripper."""
        return self.joint_ids + (() if self.gripper_id is None else (self.gripper_id,))


def _int(table: Mapping[str, Any], key: str, default: int | None, where: str) -> int:
    value = table.get(key, default)
    if isinstance(value, bool) or not isinstance(value, int):
        raise RobotFileError(f"{where}.{key} must be an integer, got {value!r}")
    return value


def from_robot(robot: Robot) -> DynamixelConfig:
    """The checked ``[hardware.dynamixel]`` table of ``robot``; RobotFileError says what is wrong."""
    where = f"{robot.name}'s [hardware.dynamixel]"
    table = robot.hardware.get("dynamixel")
    if not isinstance(table, Mapping):
        raise RobotFileError(
            f"{robot.name}'s robot file has no [hardware.dynamixel] table; add one with the servo ids and baudrate "
            "(see robokin's omx robot file)"
        )
    protocol = table.get("protocol", 2.0)
    if protocol != 2.0:
        raise RobotFileError(f"{where}.protocol is {protocol!r}; robokin speaks DYNAMIXEL Protocol 2.0 only")
    ids = table.get("ids")
    if not isinstance(ids, Mapping):
        raise RobotFileError(f"{where}.ids must be a table of joint name = servo ID")
    joint_ids: list[int] = []
    for name in robot.joint_names:
        if name not in ids:
            raise RobotFileError(f"{where}.ids has no servo ID for joint {name!r}")
        joint_ids.append(_int(ids, name, None, f"{where}.ids"))
    gripper_id: int | None = None
    if robot.gripper is not None:
        key = GRIPPER_KEY if GRIPPER_KEY in ids else robot.gripper.joint
        if key in ids:
            gripper_id = _int(ids, key, None, f"{where}.ids")
    known = set(robot.joint_names) | {GRIPPER_KEY} | ({robot.gripper.joint} if robot.gripper else set())
    for key in ids:
        if key not in known:
            raise RobotFileError(f"{where}.ids names {key!r}, which is neither a joint of {robot.name} nor the gripper")
    all_ids = joint_ids + ([] if gripper_id is None else [gripper_id])
    for i in all_ids:
        if not 0 <= i <= 252:
            raise RobotFileError(f"{where}.ids has servo ID {i}; DYNAMIXEL IDs are 0 to 252")
    if len(set(all_ids)) != len(all_ids):
        raise RobotFileError(f"{where}.ids gives two parts the same servo ID: {all_ids}")
    baudrate = _int(table, "baudrate", 1_000_000, where)
    if baudrate not in ct.BAUD_CODES.values():
        raise RobotFileError(
            f"{where}.baudrate is {baudrate}; X-series servos use one of "
            + ", ".join(str(b) for b in sorted(ct.BAUD_CODES.values()))
        )
    model = str(table.get("model", ""))
    number = ct.model_number(model) if model else None
    if model and number is None:
        raise RobotFileError(
            f"{where}.model {model!r} is not a DYNAMIXEL model robokin knows; use one of "
            + ", ".join(sorted(ct.MODEL_NAMES.values()))
        )
    modes = {}
    for key, default in (("joint_operating_mode", ct.POSITION_MODE), ("gripper_operating_mode", 5)):
        mode = _int(table, key, default, where)
        if mode not in (ct.POSITION_MODE, ct.EXTENDED_POSITION_MODE, ct.CURRENT_BASED_POSITION_MODE):
            raise RobotFileError(
                f"{where}.{key} is {mode}; robokin drives positions: use 3 (position), 4 (extended position) "
                "or 5 (current-based position)"
            )
        modes[key] = mode
    gripper_current = _int(table, "gripper_current", 200, where)
    if not 0 <= gripper_current <= 2047:
        raise RobotFileError(f"{where}.gripper_current is {gripper_current}; use 0 to the servo's Current Limit")
    m_per_rad = table.get("gripper_m_per_rad", DEFAULT_GRIPPER_M_PER_RAD)
    if not isinstance(m_per_rad, int | float) or not math.isfinite(m_per_rad) or m_per_rad == 0:
        raise RobotFileError(f"{where}.gripper_m_per_rad must be a non-zero number, got {m_per_rad!r}")
    zeros_table = table.get("zero_ticks", {})
    if not isinstance(zeros_table, Mapping):
        raise RobotFileError(f"{where}.zero_ticks must be a table of joint name = ticks at 0 rad")
    zero = tuple(_int(zeros_table, n, ticks.CENTER_TICKS, f"{where}.zero_ticks") for n in robot.joint_names)
    port = table.get("port", DEFAULT_PORT)
    if not isinstance(port, str) or not port:
        raise RobotFileError(f"{where}.port must be a device path such as /dev/ttyUSB0, got {port!r}")
    names = {i: n for i, n in zip(joint_ids, robot.joint_names, strict=True)}
    if gripper_id is not None:
        names[gripper_id] = GRIPPER_KEY
    return DynamixelConfig(
        joint_ids=tuple(joint_ids),
        gripper_id=gripper_id,
        baudrate=baudrate,
        model_number=number,
        model=model,
        joint_operating_mode=modes["joint_operating_mode"],
        gripper_operating_mode=modes["gripper_operating_mode"],
        gripper_current=gripper_current,
        gripper_m_per_rad=float(m_per_rad),
        zero_ticks=zero,
        port=port,
        names=names,
    )
