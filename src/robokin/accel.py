"""Whether robokin runs its compiled accelerator: numba kernels (the ``fast`` extra).

The NumPy code is the reference and what a default install runs. With numba installed, one switch
runs every compiled kernel of a process, each next to the NumPy code it compiles and giving the
same answers (tested to 1e-12):

- the check of a motion, its bounds and refinement (:mod:`robokin.collision._numba`), box-box
  distances (:mod:`robokin.collision._numba_boxes`), cylinder-box and cylinder-cylinder ones
  (:mod:`robokin.collision._numba_cyl`): :func:`kernels`, :func:`boxes`, :func:`cylinders`;
- the inverse dynamics of :func:`robokin.dynamics.inverse_dynamics`, hence the torque check and the
  predicted path of every move (:mod:`robokin._numba_dynamics`): :func:`dynamics`;
- the batched kinematics, ``Robot.fk`` of many configurations and ``Robot.ik_batch``
  (:mod:`robokin.ik._numba_kin`): :func:`kinematics`; and the numeric solver's starts, compiled
  per robot and task and cached on disk (:mod:`robokin.ik.lm_compiled`).

Single closed-form calls (``fk`` of one configuration, ``ik`` of one position + pitch target) stay on
their generated pure-Python paths whatever the switch says: calling a numba function from Python
costs more than they take.

Starting the compiled code costs a process about 1.5-2 s once (importing numba, loading the
cached kernels), while the NumPy check of a planned move takes 20-40 ms and the compiled one
2-5 ms: one command, or a script that checks a few moves, is faster without it. So by default
(``auto``) a process runs NumPy until it has spent :data:`SWITCH_AFTER` seconds in the NumPy
versions of these kernels (:func:`spent`), then switches (the rent-or-buy rule: never more than
about twice the better choice's time). The environment variable ``ROBOKIN_ACCEL=1`` or :func:`use`
``(True)`` switches at once (``=1``: an error naming the extra when numba is missing);
``ROBOKIN_ACCEL=0`` or :func:`use` ``(False)`` never. Nothing here imports numba until a kernel
module is asked for.
"""

from __future__ import annotations

import os
from types import ModuleType

from robokin import extras

#: the environment variable that turns the accelerator on ("1") or off ("0")
ENV = "ROBOKIN_ACCEL"
_OFF = ("0", "off", "false", "no")
_ON = ("1", "on", "true", "yes")
#: seconds of NumPy work after which a process switches to the compiled kernels (auto)
SWITCH_AFTER = 1.0

_forced: bool | None = None
_spent = 0.0
_installed: bool | None = None


def use(flag: bool | None) -> None:
    """Turn the accelerator on (where numba is installed) or off for this process; None: back to
    the environment variable and the automatic switch."""
    global _forced
    _forced = flag


def spent(seconds: float) -> None:
    """Count ``seconds`` of NumPy work (a check, a batch) towards the automatic switch."""
    global _spent
    _spent += seconds


def enabled() -> bool:
    """Whether the compiled kernels run now (without importing numba)."""
    global _installed
    want = _forced
    if want is None:
        env = os.environ.get(ENV, "").strip().lower()
        if env in _ON:
            extras.require_installed("numba", f"{ENV}={env}", "fast")
            return True
        want = env not in _OFF and _spent >= SWITCH_AFTER
    if not want:
        return False
    if _installed is None:
        _installed = extras.installed("numba")
    return _installed


def kernels() -> ModuleType:
    """The compiled check (:mod:`robokin.collision._numba`; imports numba, loads the cached code)."""
    from robokin.collision import _numba

    return _numba


def boxes() -> ModuleType:
    """The compiled box-box distances (:mod:`robokin.collision._numba_boxes`; imports numba)."""
    from robokin.collision import _numba_boxes

    return _numba_boxes


def cylinders() -> ModuleType:
    """The compiled cylinder-box and cylinder-cylinder distances (:mod:`robokin.collision._numba_cyl`;
    imports numba)."""
    from robokin.collision import _numba_cyl

    return _numba_cyl


def dynamics() -> ModuleType:
    """The compiled inverse dynamics (:mod:`robokin._numba_dynamics`, used by
    :func:`robokin.dynamics.inverse_dynamics`; imports numba)."""
    from robokin import _numba_dynamics

    return _numba_dynamics


def kinematics() -> ModuleType:
    """The compiled batched kinematics (:mod:`robokin.ik._numba_kin`; imports numba, loads the cached
    code)."""
    from robokin.ik import _numba_kin

    return _numba_kin
