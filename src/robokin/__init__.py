"""robokin: make a robot arm go where you point.

>>> import robokin
>>> arm = robokin.load("omx")
>>> T = arm.fk([0, -1, 1, 0])                               # (4, 4) tool pose, metres
>>> res = arm.ik([0.2, 0.0, 0.1], pitch=1.5707963, near=[0, -1, 1, 0])
>>> res.best is not None
True
"""

from __future__ import annotations

from robokin.errors import (
    BackendError,
    InputError,
    JointLimitError,
    RobokinError,
    RobotFileError,
    UnknownRobotError,
    UnreachableError,
)
from robokin.ik.result import IKBatch, IKResult, IKSolution, Violation
from robokin.loader import builtin_models, load
from robokin.model import Robot

__version__ = "0.1.0"

__all__ = [
    "BackendError",
    "IKBatch",
    "IKResult",
    "IKSolution",
    "InputError",
    "JointLimitError",
    "RobokinError",
    "Robot",
    "RobotFileError",
    "UnknownRobotError",
    "UnreachableError",
    "Violation",
    "builtin_models",
    "load",
]
