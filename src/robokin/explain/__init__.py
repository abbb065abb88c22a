"""Explain a robot's kinematics step by step, derived symbolically from its own model.

:func:`render` writes what a student would derive by hand: the DH table (or, for a robot without
one, each joint's transform), every link transform ``T[i-1→i]`` in terms of ``q_i``, the simplified
forward kinematics, the closed-form inverse kinematics of a yaw + three-pitch arm written with the
arm's own numbers, and, given ``q``, every matrix evaluated and checked against
:meth:`robokin.Robot.fk`.

Everything is derived with sympy from ``robot.dh``, ``robot.chain`` and ``robot.planar``; nothing
here knows a particular robot. sympy is imported inside the functions (``pip install
'robokin[explain]'``), so ``import robokin`` does not need it.

Notation: ``T[a→b]`` is the pose of frame ``b`` in frame ``a``, so ``T[a→c] = T[a→b]·T[b→c]``.

The package, by concept: :mod:`~robokin.explain.derive` (the sympy derivation),
:mod:`~robokin.explain.sections` (what is said, as :mod:`~robokin.explain.document` blocks),
:mod:`~robokin.explain.text` and :mod:`~robokin.explain.latex` (the two renderers);
:mod:`~robokin.explain.numbers` shows numbers exactly or rounded.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from robokin.errors import InputError
from robokin.explain.derive import (
    MAX_SIMPLIFY_DOF,
    ClosedForm,
    SymbolicChain,
    closed_form,
    dh_matrix,
    named_offsets,
    symbolic_chain,
)
from robokin.explain.document import Label
from robokin.explain.latex import render_latex
from robokin.explain.numbers import DECIMALS, DIGITS, EXACT
from robokin.explain.sections import CONVENTIONS, document
from robokin.explain.text import WIDTH, render_text

if TYPE_CHECKING:
    from robokin.model import Robot

__all__ = [
    "CONVENTIONS",
    "DECIMALS",
    "DIGITS",
    "EXACT",
    "MAX_SIMPLIFY_DOF",
    "WIDTH",
    "ClosedForm",
    "Label",
    "SymbolicChain",
    "closed_form",
    "dh_matrix",
    "named_offsets",
    "render",
    "symbolic_chain",
]


def render(robot: Robot, q: Sequence[float] | None = None, latex: bool = False) -> str:
    """Explain ``robot``'s kinematics, derived from its model: plain Unicode text, or LaTeX.

    Parameters
    ----------
    robot : Robot
    q : sequence of float, optional
        Joint values (rad, or m for prismatic joints); when given, every matrix is also evaluated
        at ``q`` and checked against ``robot.fk(q)``.
    latex : bool
        Return a LaTeX fragment (sections, tables and matrices) instead of terminal text.

    Returns
    -------
    str
    """
    qv = None
    if q is not None:
        qv = np.asarray(q, dtype=float).reshape(-1)
        if qv.shape != (robot.dof,) or not np.all(np.isfinite(qv)):
            raise InputError(f"q must be {robot.dof} finite joint values ({', '.join(robot.joint_names)}), got {q!r}")
    blocks = document(robot, qv)
    return render_latex(blocks) if latex else render_text(blocks)
