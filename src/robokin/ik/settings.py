"""The numeric solver's settings (see :mod:`robokin.ik.numeric`): the options a user may pass,
:class:`NumericOptions` (their defaults and checks, in one place), and the constants of the
Levenberg-Marquardt iteration.

Damping is relative to ``A = J^T J`` of the weighted residual (position rows divided by the
chain's length, so entries are about 1).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields
from functools import lru_cache
from typing import TypedDict

import numpy as np

from robokin.errors import InputError


@dataclass(frozen=True)
class NumericOptions:
    """Tolerances and effort of the numeric solver; the one object the solvers take.

    Attributes
    ----------
    tol : float
        Position tolerance (m) on ``|p_target - p(q)|``.
    tol_angle : float
        Orientation tolerance (rad): the angle of ``R_target R(q)^T``, or the pitch error.
    max_iterations : int
        Steps per start.
    restarts : int
        Random starts tried after the first one fails.
    seed : int
        Seed of the restart table (the same seed gives the same starts, hence the same answers).
    """

    tol: float = 1e-9
    tol_angle: float = 1e-9
    max_iterations: int = 100
    restarts: int = 30
    seed: int = 0

    def __post_init__(self) -> None:
        for name in ("tol", "tol_angle"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and v > 0.0):
                raise InputError(f"{name} must be a positive number, got {v!r}")
        for name in ("max_iterations", "restarts", "seed"):
            v = getattr(self, name)
            if not isinstance(v, int | np.integer) or isinstance(v, bool) or v < 0:
                raise InputError(f"{name} must be a whole number >= 0, got {v!r}")


class NumericKeywords(TypedDict, total=False):
    """The fields of :class:`NumericOptions` as keyword arguments (``robot.ik(..., tol=1e-6)``)."""

    tol: float
    tol_angle: float
    max_iterations: int
    restarts: int
    seed: int


#: the options when none is given
DEFAULT_OPTIONS = NumericOptions()
_FIELDS = frozenset(f.name for f in fields(NumericOptions))


@lru_cache(maxsize=64)
def _cached(given: tuple[tuple[str, object], ...]) -> NumericOptions:
    return NumericOptions(**dict(given))  # type: ignore[arg-type]


def check_keywords(given: Mapping[str, object], caller: str) -> None:
    """TypeError naming a keyword in ``given`` that is no field of :class:`NumericOptions`, as
    Python's own for a function ``caller`` (e.g. ``"Robot.ik"``) that does not take it."""
    for name in given:
        if name not in _FIELDS:
            raise TypeError(f"{caller}() got an unexpected keyword argument {name!r}")


def numeric_options(given: Mapping[str, object]) -> NumericOptions:
    """The :class:`NumericOptions` of the keywords a user passed (:func:`check_keywords`), the
    defaults for the rest; InputError for a value out of range."""
    if not given:
        return DEFAULT_OPTIONS
    key = tuple(given.items())
    try:
        return _cached(key)
    except TypeError:  # an unhashable value: NumericOptions says what is wrong with it
        return NumericOptions(**given)  # type: ignore[arg-type]


#: initial damping, relative to the largest diagonal entry of J^T J
LAM_INIT = 1e-3
#: damping floor: keeps redundant (rank-deficient) problems from amplifying rounding
LAM_MIN = 1e-10
#: damping at which a start is abandoned (every step got rejected)
LAM_MAX = 1e10
#: the most the damping may fall in one accepted step
LAM_DOWN = 0.1
#: the largest joint motion (rad or m) of one step; longer steps are scaled down to it
MAX_STEP = 0.8
#: steps shorter than this (rad or m, largest joint) end a start: a stationary point
STEP_MIN = 1e-13
#: accepted steps lowering E by less than this fraction count as slow ...
SLOW = 1e-3
#: ... and this many in a row end a start
SLOW_STEPS = 6
#: steps whose model predicts a decrease below this fraction of E count as flat (the start is
#: near a stationary point that is not a solution) ...
FLAT = 1e-4
#: ... and this many in a row end a start
FLAT_STEPS = 2
