"""Optional dependencies, imported only where they are used, with one message when one is missing.

``require("matplotlib.pyplot", "drawing a picture")`` returns the module, or raises
:class:`~robokin.errors.MissingExtraError` saying "drawing a picture needs matplotlib, which is not
installed: pip install 'robokin[viz]'". Every optional import in robokin goes through here, so the
hint and the exit code (7) are the same everywhere. ROS 1 is not on PyPI: its extra, ``ros1``, gets
the Debian packages to install and the venv to use as its hint instead (:data:`ROS1_HINT`).
"""

from __future__ import annotations

import importlib
import importlib.util
from types import ModuleType

from robokin.errors import MissingExtraError

#: which extra installs each optional top-level module
EXTRA_OF = {
    "mujoco": "sim",
    "prompt_toolkit": "sim",
    "matplotlib": "viz",
    "PIL": "viz",  # Pillow, which matplotlib brings
    "viser": "viz",
    "sympy": "explain",
    "dynamixel_sdk": "hw",
    "serial": "hw",
    "rclpy": "ros2",
    "builtin_interfaces": "ros2",
    **dict.fromkeys(("rospy", "rosgraph", "rosmaster", "roslib", "rospkg", "genpy", "genmsg"), "ros1"),
}

#: how to get ROS 1's Python modules: not from pip, but Debian's packages, seen from a venv that
#: sees them (README, "ROS 1 and ROS 2")
ROS1_HINT = (
    "apt-get install python3-rospy python3-rosmaster python3-sensor-msgs python3-trajectory-msgs "
    "python3-genpy python3-genmsg python3-actionlib python3-actionlib-msgs, then run robokin in a venv made with "
    "/usr/bin/python3 -m venv --system-site-packages (see the README's ROS section)"
)

#: extras whose modules pip cannot install, and what to do instead
HINT_OF_EXTRA = {"ros1": ROS1_HINT}


def _top(module: str) -> str:
    return module.split(".", 1)[0]


def missing(what: str, module: str, extra: str | None = None, *, hint: str | None = None) -> MissingExtraError:
    """The error for ``what`` needing ``module`` (a top-level name such as "matplotlib").

    The hint is ``hint`` when given, else how to get the extra (``extra``, or the module's own from
    :data:`EXTRA_OF`): ``pip install 'robokin[EXTRA]'``, or for ROS 1 the Debian packages and the
    venv (:data:`HINT_OF_EXTRA`); else ``pip install MODULE``.
    """
    top = _top(module)
    extra = extra or EXTRA_OF.get(top)
    if hint is None:
        hint = HINT_OF_EXTRA.get(extra or "") or (f"pip install 'robokin[{extra}]'" if extra else f"pip install {top}")
    return MissingExtraError(f"{what} needs {top}, which is not installed: {hint}")


def require(module: str, what: str, extra: str | None = None, *, hint: str | None = None) -> ModuleType:
    """Import ``module`` or raise :class:`MissingExtraError` naming what needed it and how to install it.

    When ``module`` is there but one of its own dependencies is not, the error names that one
    (with ``extra``, or the requested module's extra, as the hint).
    """
    try:
        return importlib.import_module(module)
    except ImportError as e:
        name = (e.name or module) if isinstance(e, ModuleNotFoundError) else module
        extra = extra or EXTRA_OF.get(_top(name)) or EXTRA_OF.get(_top(module))
        raise missing(what, name, extra, hint=hint) from None


def installed(module: str) -> bool:
    """Whether the top-level ``module`` can be imported, without importing it."""
    try:
        return importlib.util.find_spec(_top(module)) is not None
    except (ImportError, ValueError):  # a module in sys.modules without a spec, or refused
        return False


def require_installed(module: str, what: str, extra: str | None = None, *, hint: str | None = None) -> None:
    """:func:`require`'s error when ``module`` is not installed, without importing it (a cheap check
    before work that will need it)."""
    if not installed(module):
        raise missing(what, module, extra, hint=hint)


__all__ = ["EXTRA_OF", "HINT_OF_EXTRA", "ROS1_HINT", "installed", "missing", "require", "require_installed"]
