"""robokin: make a robot arm go where you point.

>>> import robokin
>>> arm = robokin.load("omx")
>>> T = arm.fk([0, -1, 1, 0])                               # (4, 4) tool pose, metres
>>> res = arm.ik([0.2, 0.0, 0.1], pitch=1.5707963, near=[0, -1, 1, 0])
>>> res.best is not None
True

``import robokin`` is light: the errors are imported at once, everything else (and NumPy) on first
use of the name (``robokin.load``, ``robokin.Robot``, ...: :func:`__getattr__`),
so that a command such as ``robokin models --json`` or a program that only catches robokin's
errors pays for no module it does not use.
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

if TYPE_CHECKING:  # the names __getattr__ gives, for type checkers
    from robokin.api import Arm
    from robokin.ik.result import IKBatch, IKResult, IKSolution, Violation
    from robokin.loader import builtin_models, load
    from robokin.model import Robot
    from robokin.scene import Scene, load_scene
    from robokin.shapes import Shape

__version__ = "0.1.0"

#: the public names imported on first use, by the module they come from
_RESULT = frozenset(("IKBatch", "IKResult", "IKSolution", "Violation"))
_LOADER = frozenset(("builtin_models", "load"))
_SCENE = frozenset(("Scene", "load_scene"))
_LAZY = _RESULT | _LOADER | _SCENE | {"Robot", "Shape"}
#: the submodules an ``import robokin`` used to import (and so make attributes): still attributes
_SUBMODULES = frozenset(("chain", "chain_codegen", "geometry", "ik", "loader", "model", "scene", "shapes", "validate"))


def __getattr__(name: str) -> Any:
    """A public name of :data:`_LAZY`, imported now (and kept: the next access is a plain lookup),
    or one of :data:`_SUBMODULES`. (``import robokin.x as m``, not ``from robokin import x``: the
    latter asks this function for ``x`` again.)"""
    if name in _RESULT:
        import robokin.ik.result as result_module

        return _keep(name, result_module)
    if name in _LOADER:
        import robokin.loader as loader_module

        return _keep(name, loader_module)
    if name in _SCENE:
        import robokin.scene as scene_module

        return _keep(name, scene_module)
    if name == "Robot":
        import robokin.model as model_module

        return _keep(name, model_module)
    if name == "Shape":
        import robokin.shapes as shapes_module

        return _keep(name, shapes_module)
    if name in _SUBMODULES:
        return _submodule(name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def _keep(name: str, module: Any) -> Any:
    value = getattr(module, name)
    globals()[name] = value
    return value


def _submodule(name: str) -> Any:
    """One of :data:`_SUBMODULES`, imported (that one alone: a submodule being imported may ask for another)."""
    if name == "chain":
        import robokin.chain as chain_module

        return chain_module
    elif name == "chain_codegen":
        import robokin.chain_codegen as chain_codegen_module

        return chain_codegen_module
    elif name == "geometry":
        import robokin.geometry as geometry_module

        return geometry_module
    elif name == "ik":
        import robokin.ik as ik_module

        return ik_module
    elif name == "loader":
        import robokin.loader as loader_module

        return loader_module
    elif name == "model":
        import robokin.model as model_module

        return model_module
    elif name == "scene":
        import robokin.scene as scene_module

        return scene_module
    elif name == "shapes":
        import robokin.shapes as shapes_module

        return shapes_module
    else:
        import robokin.validate as validate_module

        return validate_module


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
