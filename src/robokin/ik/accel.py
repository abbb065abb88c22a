"""Whether the kinematics kernels run compiled: the batched FK of ``Robot.fk`` and ``Robot.ik_batch``.

One switch serves every compiled kernel of a process: this module asks
:func:`robokin.collision.accel.enabled` (the ``ROBOKIN_ACCEL`` environment variable, ``use()``, and
the automatic rent-or-buy switch after :data:`robokin.collision.accel.SWITCH_AFTER` seconds of
NumPy work), and counts the time the NumPy batches take towards that switch (:func:`spent`). The
kernels themselves are :mod:`robokin.ik._numba_kin` (numba, the ``fast`` extra), loaded by
:func:`kinematics` on first use; nothing here imports numba.

Single closed-form calls (``fk`` of one configuration, ``ik`` of one position + pitch target) stay on
their generated pure-Python paths whatever the switch says: calling a numba function from Python
costs more than they take. A numeric solve (``ik_numeric``) takes 50-300 µs, and with the switch on
its starts run compiled (:mod:`robokin.ik.lm_compiled`, per robot and task, cached on disk).
"""

from __future__ import annotations

from types import ModuleType

from robokin.collision import accel as _switch


def enabled() -> bool:
    """Whether the compiled kinematics run now (without importing numba)."""
    return _switch.enabled()


def spent(seconds: float) -> None:
    """Count ``seconds`` of NumPy kinematics towards the automatic switch."""
    _switch.spent(seconds)


def kinematics() -> ModuleType:
    """The compiled kernels (:mod:`robokin.ik._numba_kin`; imports numba, loads the cached code)."""
    from robokin.ik import _numba_kin

    return _numba_kin
