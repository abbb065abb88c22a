"""robokin: make a robot arm go where you point.

>>> import robokin
>>> arm = robokin.load("omx")
>>> T = arm.fk([0, -1, 1, 0])                               # (4, 4) tool pose, metres
>>> res = arm.ik([0.2, 0.0, 0.1], pitch=1.5707963, near=[0, -1, 1, 0])
>>> res.best is not None
True
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from robokin.errors import (
    BackendError,
    CollisionError,
    InputError,
    JointLimitError,
    RobokinError,
    RobotFileError,
    TorqueError,
    UnknownRobotError,
    UnreachableError,
)
from robokin.ik.result import IKBatch, IKResult, IKSolution, Violation
from robokin.loader import builtin_models, load
from robokin.model import Robot
from robokin.scene import Scene, load_scene
from robokin.shapes import Shape

if TYPE_CHECKING:
    from robokin.api import Arm

__version__ = "0.1.0"


def connect(backend: str = "sim", robot: Robot | str = "omx", **options: Any) -> Arm:
    """Connect to an arm: ``with robokin.connect("sim") as arm: arm.move_to(...)``; see
    :func:`robokin.api.connect` (imported only when called, with the backend's dependencies)."""
    from robokin.api import connect as connect_

    return connect_(backend, robot, **options)


__all__ = [
    "BackendError",
    "CollisionError",
    "IKBatch",
    "IKResult",
    "IKSolution",
    "InputError",
    "JointLimitError",
    "RobokinError",
    "Robot",
    "RobotFileError",
    "Scene",
    "Shape",
    "TorqueError",
    "UnknownRobotError",
    "UnreachableError",
    "Violation",
    "builtin_models",
    "connect",
    "load",
    "load_scene",
]
