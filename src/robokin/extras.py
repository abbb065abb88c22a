"""Optional dependencies, imported only where they are used, with one message when one is missing.

``require("matplotlib.pyplot", "viz", "pictures")`` returns the module, or raises
:class:`~robokin.errors.MissingExtraError` saying "pictures need matplotlib, which is not installed:
pip install 'robokin[viz]'". Every optional import in robokin goes through here, so the hint and the
exit code (7) are the same everywhere.
"""

from __future__ import annotations

import importlib
from types import ModuleType

from robokin.errors import MissingExtraError

#: which extra installs each optional top-level module
EXTRA_OF = {
    "mujoco": "sim",
    "prompt_toolkit": "sim",
    "matplotlib": "viz",
    "viser": "viz",
    "sympy": "explain",
    "dynamixel_sdk": "hw",
    "serial": "hw",
    "rclpy": "ros2",
}


def missing(what: str, module: str, extra: str | None = None) -> MissingExtraError:
    """The error for ``what`` needing ``module`` (a top-level name such as "matplotlib")."""
    top = module.split(".", 1)[0]
    extra = extra or EXTRA_OF.get(top)
    hint = f"pip install 'robokin[{extra}]'" if extra else f"pip install {top}"
    return MissingExtraError(f"{what} needs {top}, which is not installed: {hint}")


def require(module: str, what: str, extra: str | None = None) -> ModuleType:
    """Import ``module`` or raise :class:`MissingExtraError` naming ``what`` needed it and the extra."""
    try:
        return importlib.import_module(module)
    except ImportError as e:
        name = (e.name or module) if isinstance(e, ModuleNotFoundError) else module
        raise missing(what, name, extra) from None


__all__ = ["EXTRA_OF", "missing", "require"]
