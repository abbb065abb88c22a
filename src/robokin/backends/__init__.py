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

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from robokin.backends.base import Backend
    from robokin.model import Robot

#: backend name -> "module:class", imported on first use; the first is the default
REGISTRY: dict[str, str] = {
    "sim": "robokin.backends.sim:SimBackend",
    "dynamixel": "robokin.backends.dynamixel:DynamixelBackend",
    "ros1": "robokin.backends.ros.ros1:Ros1Backend",
    "ros2": "robokin.backends.ros.ros2:Ros2Backend",
}


def backend_names() -> tuple[str, ...]:
    """Every backend :func:`open_backend` knows, the default first."""
    return tuple(REGISTRY)


def open_backend(name: str, robot: Robot, **options: Any) -> Backend:
    """The backend ``name`` for ``robot``, connected; see :func:`robokin.backends.base.open_backend`."""
    from robokin.backends.base import open_backend as open_

    return open_(name, robot, **options)


__all__ = ["REGISTRY", "backend_names", "open_backend"]
