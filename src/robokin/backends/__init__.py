"""Backends: where a planned motion runs (the MuJoCo simulator, DYNAMIXEL servos, ROS).

Every backend implements :class:`robokin.backends.base.Backend` and passes the same contract tests
(``tests/backends/contract.py``). Open one by name with :func:`open_backend`; a backend's module,
and its heavy dependencies, are imported only then, so importing this package costs nothing.

>>> import robokin
>>> from robokin.backends import open_backend
>>> with open_backend("sim", robokin.load("omx")) as arm:    # doctest: +SKIP
...     arm.read_joints()
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from robokin.backends.base import Backend
    from robokin.model import Robot


# one function per backend: its module (and its heavy imports) is imported when it is called
def _sim() -> type[Backend]:
    from robokin.backends.sim import SimBackend

    return SimBackend


def _dynamixel() -> type[Backend]:
    from robokin.backends.dynamixel import DynamixelBackend

    return DynamixelBackend


def _ros1() -> type[Backend]:
    from robokin.backends.ros.ros1 import Ros1Backend

    return Ros1Backend


def _ros2() -> type[Backend]:
    from robokin.backends.ros.ros2 import Ros2Backend

    return Ros2Backend


#: backend name -> a function that imports the backend's class and returns it; the first is the default
REGISTRY: dict[str, Callable[[], type[Backend]]] = {
    "sim": _sim,
    "dynamixel": _dynamixel,
    "ros1": _ros1,
    "ros2": _ros2,
}


def backend_names() -> tuple[str, ...]:
    """Every backend :func:`open_backend` knows, the default first."""
    return tuple(REGISTRY)


def open_backend(name: str, robot: Robot, **options: Any) -> Backend:
    """The backend ``name`` for ``robot``, connected; see :func:`robokin.backends.base.open_backend`."""
    from robokin.backends.base import open_backend as open_

    return open_(name, robot, **options)


__all__ = ["REGISTRY", "backend_names", "open_backend"]
