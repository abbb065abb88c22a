"""Checks at the public boundary: turn what a user passed into finite floats or raise InputError.

Numbers written as text (:func:`text_number`) and :func:`shown` live in :mod:`robokin.numtext`,
which needs no NumPy; they are re-exported here."""

from __future__ import annotations

import math
import numbers
from collections.abc import Sequence
from typing import Any

import numpy as np

from robokin.errors import InputError
from robokin.geometry import Array
from robokin.numtext import NUMBER_TEXT as NUMBER_TEXT  # re-exported: numbers in text, without NumPy
from robokin.numtext import shown as shown
from robokin.numtext import text_number as text_number


def _numbers(x: object, what: str) -> Array:
    """``x`` as a float array; text, objects and ragged lists raise InputError."""
    if isinstance(x, str | bytes) or (isinstance(x, list | tuple) and any(isinstance(v, str | bytes) for v in x)):
        raise InputError(f"{what} must be numbers, got text {shown(x)}")
    if isinstance(x, np.ndarray) and x.dtype.kind == "c":
        raise InputError(f"{what} must be real numbers, got complex values {shown(x)}")
    try:
        return np.asarray(x, dtype=float)
    except OverflowError:  # an int beyond float range, e.g. 10**400
        raise InputError(f"{what} must be finite numbers, got a number too large for a float") from None
    except (TypeError, ValueError):
        raise InputError(f"{what} must be numbers, got {shown(x)}") from None


def finite_array(x: object, what: str) -> Array:
    """``x`` as a float array of finite numbers, or InputError saying which value is not."""
    a = _numbers(x, what)
    if not np.all(np.isfinite(a)):
        bad = a[~np.isfinite(a)].ravel()[0]
        raise InputError(f"{what} must be finite numbers, got {bad}")
    return a


def joint_values(q: object, names: Sequence[str]) -> list[float] | Array:
    """One configuration as a list of numbers, or a batch as a ``(..., n)`` float array.

    A list, tuple or 1-D array of n numbers is one configuration (returned as a list: the fast
    path for single calls); anything else must be an array whose last axis has n entries.
    Raises :class:`InputError` naming the joint, the value and what would be valid.
    """
    n = len(names)
    v: Any = q
    t = type(v)
    if t is np.ndarray and v.shape == (n,) and v.dtype.kind == "f":
        v, t = v.tolist(), list
    if (t is list or t is tuple) and len(v) == n:
        try:
            if math.isfinite(math.fsum(v)):  # a finite sum <=> every value is a finite number
                return v if t is list else list(v)
        except (TypeError, ValueError, OverflowError):
            pass  # the general path below says what is wrong
    a = _numbers(q, "joint values")
    if a.ndim == 0 or a.shape[-1] != n:
        got = "a single number" if a.ndim == 0 else f"{a.shape[-1]} values (shape {a.shape})"
        raise InputError(f"expected {n} joint values ({', '.join(names)}), got {got}")
    finite = np.isfinite(a)
    if not np.all(finite):
        k = int(np.argwhere(~finite)[0][-1])
        bad = a[~finite].ravel()[0]
        raise InputError(f"{names[k]} = {bad} is not a finite number; joint values must be finite (radians)")
    if a.ndim == 1:
        values: list[float] = a.tolist()
        return values
    return a


def position(p: object) -> tuple[float, float, float]:
    """A target position: exactly three finite numbers (metres)."""
    if (type(p) is list or type(p) is tuple) and len(p) == 3:
        try:
            if math.isfinite(math.fsum(p)):
                return float(p[0]), float(p[1]), float(p[2])
        except (TypeError, ValueError, OverflowError):
            pass
    a = finite_array(p, "a target position")
    if a.shape != (3,):
        raise InputError(f"a target position is 3 numbers (x, y, z in metres), got shape {a.shape}")
    return float(a[0]), float(a[1]), float(a[2])


def finite_scalar(v: object, what: str) -> float:
    """One finite number."""
    if isinstance(v, float) and math.isfinite(v):
        return v
    a = finite_array(v, what)
    if a.shape != ():
        raise InputError(f"{what} must be one number, got shape {a.shape}")
    return float(a)


def positive(v: object, what: str, unit: str = "") -> float:
    """One finite real number > 0 (not a bool, not text), as a float; InputError saying
    "``what`` must be a positive number``unit``, got ..." otherwise."""
    if not isinstance(v, bool) and isinstance(v, numbers.Real):
        x = float(v)
        if math.isfinite(x) and x > 0.0:
            return x
    raise InputError(f"{what} must be a positive number{unit}, got {shown(v)}")


def angle(v: object, what: str) -> float:
    """One finite angle (rad), reduced to (-pi, pi] when it is outside: ``atan2(sin, cos)`` keeps
    the exact direction of a huge angle, which plain subtraction of 2 pi would lose."""
    a = finite_scalar(v, what)
    return a if -math.pi < a <= math.pi else math.atan2(math.sin(a), math.cos(a))


def angles(v: Array) -> Array:
    """:func:`angle` on an array."""
    out = v.copy()
    wide = np.abs(v) > math.pi
    if np.any(wide):
        out[wide] = np.arctan2(np.sin(v[wide]), np.cos(v[wide]))
    return out


def keywords(fn: Any, options: dict[str, Any], what: str, given: Sequence[str] = ()) -> None:
    """Refuse keyword ``options`` that ``fn`` does not take, in one sentence naming the ones it
    does (instead of Python's TypeError). ``given`` are parameters the caller fills itself; a
    ``fn`` with ``**kwargs`` checks its own."""
    import inspect

    params = inspect.signature(fn).parameters.values()
    if any(p.kind is p.VAR_KEYWORD for p in params):
        return
    valid = [
        p.name
        for p in params
        if p.kind in (p.KEYWORD_ONLY, p.POSITIONAL_OR_KEYWORD) and p.name not in given and p.name != "self"
    ]
    unknown = [k for k in options if k not in valid]
    if unknown:
        known = ", ".join(valid) if valid else "none"
        raise InputError(f"{what} has no option {shown(unknown[0], 40)}; its options: {known}")
