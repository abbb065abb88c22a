"""robokin: make a robot arm go where you point.

>>> import robokin
>>> arm = robokin.load("omx")
>>> T = arm.fk([0, -1, 1, 0])                               # (4, 4) tool pose, metres
>>> res = arm.ik([0.2, 0.0, 0.1], pitch=1.5707963, near=[0, -1, 1, 0])
>>> res.best is not None
True

``import robokin`` is light: the errors are imported at once, everything else (and NumPy) on first
use of the name (``robokin.load``, ``robokin.Robot``, ...; :data:`_LAZY` says where each one lives),
so that a command such as ``robokin models --json`` or a program that only catches robokin's
errors pays for no module it does not use.
"""

from __future__ import annotations

import importlib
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

if TYPE_CHECKING:  # the names __getattr__ gives, for type checkers
    from robokin.api import Arm
    from robokin.ik.result import IKBatch, IKResult, IKSolution, Violation
    from robokin.loader import builtin_models, load
    from robokin.model import Robot
    from robokin.scene import Scene, load_scene
    from robokin.shapes import Shape

__version__ = "0.1.0"

#: public name -> the module it is imported from on first use
_LAZY = {
    "IKBatch": "robokin.ik.result",
    "IKResult": "robokin.ik.result",
    "IKSolution": "robokin.ik.result",
    "Violation": "robokin.ik.result",
    "builtin_models": "robokin.loader",
    "load": "robokin.loader",
    "Robot": "robokin.model",
    "Scene": "robokin.scene",
    "load_scene": "robokin.scene",
    "Shape": "robokin.shapes",
}
#: the submodules an ``import robokin`` used to import (and so make attributes): still attributes
_SUBMODULES = frozenset(("chain", "chain_codegen", "geometry", "ik", "loader", "model", "scene", "shapes", "validate"))


def __getattr__(name: str) -> Any:
    """A public name of :data:`_LAZY`, imported now (and kept: the next access is a plain lookup),
    or one of :data:`_SUBMODULES`."""
    where = _LAZY.get(name)
    if where is not None:
        value = getattr(importlib.import_module(where), name)
        globals()[name] = value
        return value
    if name in _SUBMODULES:
        return importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))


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
