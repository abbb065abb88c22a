"""Whether the collision check uses its compiled accelerator: numba kernels (the ``fast`` extra).

The NumPy code is the reference and what a default install runs; with numba installed the check
of a motion runs its bounds and refinement compiled (:mod:`robokin.collision._numba`), with the
same answers (tested to 1e-12). On by default when numba is installed; off with the environment
variable ``ROBOKIN_ACCEL=0`` or :func:`use` ``(False)``. ``ROBOKIN_ACCEL=1`` asks for it (an
error naming the extra when numba is missing). A program that checks only a few motions may turn
the default off with :func:`set_default` ``(False)``: importing numba and loading the cached
kernels takes longer (about half a second) than the NumPy check of one move.
"""

from __future__ import annotations

import os
from types import ModuleType

from robokin import extras

#: the environment variable that turns the accelerator off ("0") or asks for it ("1")
ENV = "ROBOKIN_ACCEL"
_OFF = ("0", "off", "false", "no")
_ON = ("1", "on", "true", "yes")

_forced: bool | None = None
_default = True
_installed: bool | None = None


def use(flag: bool | None) -> None:
    """Turn the accelerator on or off for this process (None: back to the environment and default)."""
    global _forced
    _forced = flag


def set_default(flag: bool) -> None:
    """Whether the accelerator is on when neither :func:`use` nor ``ROBOKIN_ACCEL`` says."""
    global _default
    _default = flag


def enabled() -> bool:
    """Whether the check runs the compiled kernels (without importing numba)."""
    global _installed
    want = _forced
    if want is None:
        env = os.environ.get(ENV, "").strip().lower()
        if env in _ON:
            extras.require_installed("numba", f"{ENV}={env}", "fast")
            return True
        want = _default and env not in _OFF
    if not want:
        return False
    if _installed is None:
        _installed = extras.installed("numba")
    return _installed


def kernels() -> ModuleType:
    """The compiled kernels (imports numba; loads them from the cache, compiling them once)."""
    from robokin.collision import _numba

    return _numba


def boxes() -> ModuleType:
    """The compiled box-box distances (:mod:`robokin.collision._numba_boxes`; imports numba)."""
    from robokin.collision import _numba_boxes

    return _numba_boxes
