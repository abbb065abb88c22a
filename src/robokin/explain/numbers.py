"""The numbers explain shows, as sympy objects: exact where they are exact, else rounded for display.

sympy is imported on first use (:func:`load_sympy`), never when this module is imported.
"""

from __future__ import annotations

import math
from typing import Any

from robokin import extras

#: values closer than this to an integer, or to a multiple of pi/12, are shown exactly
EXACT = 1e-12
#: significant digits of the numbers shown in formulas
DIGITS = 4
#: decimals of the numbers shown in evaluated matrices
DECIMALS = 6


def load_sympy() -> Any:
    """sympy, imported on first use (:class:`~robokin.errors.MissingExtraError` without it)."""
    return extras.require("sympy", "explaining a robot", "explain")


def exact(v: float) -> Any:
    """``v`` as a sympy number: an Integer when it is one (to EXACT), else a full-precision Float."""
    sp = load_sympy()
    return sp.Integer(round(v)) if abs(v - round(v)) < EXACT else sp.Float(v)


def exact_angle(v: float) -> Any | None:
    """``v`` as an exact multiple of pi/12 (``-pi/2``, ``pi``, ...), or None when it is not one."""
    sp = load_sympy()
    k = v * 12.0 / math.pi
    return sp.Rational(round(k), 12) * sp.pi if abs(k - round(k)) < EXACT else None


def short(v: float, digits: int = DIGITS) -> Any:
    """``v`` rounded to ``digits`` significant digits, as a sympy number that prints compactly."""
    sp = load_sympy()
    text = f"{v:.{digits}g}"
    if float(text) == round(float(text)):
        return sp.Integer(round(float(text)))
    mantissa = text.split("e")[0].lstrip("-").replace(".", "").lstrip("0")
    return sp.Float(text, max(len(mantissa), 1))


def rounded(expr: Any, digits: int = DIGITS) -> Any:
    """``expr`` (or a matrix) with every Float rounded for display."""
    sp = load_sympy()
    if isinstance(expr, sp.MatrixBase):
        return expr.applyfunc(lambda e: rounded(e, digits))
    return expr.xreplace({f: short(float(f), digits) for f in expr.atoms(sp.Float)})


def angle(v: float, named: dict[float, Any]) -> Any:
    """An angle as shown: an exact multiple of pi/12, a named symbol (or its negative), or a number."""
    exact = exact_angle(v)
    if exact is not None:
        return exact
    for value, sym in named.items():
        if abs(abs(v) - value) < EXACT:
            return sym if v > 0 else -sym
    return short(v)
