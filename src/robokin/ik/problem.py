"""What the numeric IK solver needs to know about a robot and a target, prepared once.

A :class:`NumericModel` holds a robot's compiled kernels, its joint box, which joints are
*circular* (revolute with a range of a whole turn or more, so that every angle has a representative
within the limits: the solver lets them run free and wraps them at the end), the length that makes
position errors comparable with angles, and the generated code of each task, built on first use:
the evaluator and solve of :mod:`robokin.ik.lm_codegen` (the batch runs them on arrays) and the
whole Levenberg-Marquardt loop of :mod:`robokin.ik.lm_loop_codegen` (one target, on floats).

The tasks (``mask``, :data:`robokin.ik.targets.MASKS`) have 6 residuals (``"pose"``), 3
(``"position"``) or 4 (``"position+pitch"``).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np

from robokin.chain import Chain, Joint
from robokin.errors import UnsupportedError
from robokin.ik.analytic import PlanarArm
from robokin.ik.lm_codegen import evaluator, ldl_solver
from robokin.ik.lm_loop_codegen import looper
from robokin.ik.targets import Mask


@dataclass(frozen=True, eq=False)
class NumericModel:
    """A robot prepared for the numeric solver (build with :meth:`from_chain`).

    Attributes
    ----------
    chain : Chain
    n : int
        Degrees of freedom.
    lower, upper : tuple of float
        Joint limits (rad or m).
    circular : tuple of bool
        Revolute joints whose range spans a whole turn: not boxed during the iteration.
    scale : float
        Metres per radian of residual: position rows are divided by it (the chain's total length).
    fk : callable
        The compiled ``fk`` kernel of :mod:`robokin.chain_codegen` (what ``robot.fk`` runs), used to
        measure answers.
    pitch0 : float
        Pitch at q = 0 (yaw + three-pitch arms; 0 otherwise).
    pitch_row : tuple of float or None
        ``d pitch / d q`` (``(0, s2, s3, s4)``) for the family, None for other arms.
    solve : callable
        The generated LDL^T solve ``(ag, lam) -> dq`` (:func:`robokin.ik.lm_codegen.ldl_solver`).
    """

    chain: Chain
    n: int
    lower: tuple[float, ...]
    upper: tuple[float, ...]
    circular: tuple[bool, ...]
    scale: float
    fk: Callable[..., tuple[Any, ...]]
    pitch0: float
    pitch_row: tuple[float, ...] | None
    solve: Callable[..., tuple[Any, ...]]
    _cache: dict[tuple[str, bool], Callable[..., tuple[Any, ...]]] = field(default_factory=dict)
    _loops: dict[str, tuple[Callable[..., tuple[Any, ...]], Callable[..., tuple[Any, ...]]]] = field(
        default_factory=dict
    )
    #: per task, the source of the compiled start and the numba function once made
    #: (:mod:`robokin.ik.lm_compiled`)
    compiled: dict[str, tuple[str, Callable[..., tuple[Any, ...]] | None]] = field(default_factory=dict)

    @classmethod
    def from_chain(cls, chain: Chain, fk: Callable[..., tuple[Any, ...]], planar: PlanarArm | None) -> NumericModel:
        n = chain.dof
        circular = tuple(j.kind == "revolute" and j.upper - j.lower >= 2.0 * math.pi - 1e-12 for j in chain.joints)
        length = sum(float(np.linalg.norm(j.origin[:3, 3])) for j in chain.joints)
        length += float(np.linalg.norm(chain.tool[:3, 3]))
        length += sum(max(abs(j.lower), abs(j.upper)) for j in chain.joints if j.kind == "prismatic")
        return cls(
            chain,
            n,
            tuple(float(j.lower) for j in chain.joints),
            tuple(float(j.upper) for j in chain.joints),
            circular,
            length if length > 1e-9 else 1.0,
            fk,
            0.0 if planar is None else planar.pitch0,
            None if planar is None else (0.0, *planar.sigma[1:]),
            ldl_solver(n),
        )

    @property
    def joints(self) -> tuple[Joint, ...]:
        return self.chain.joints

    @property
    def centre(self) -> tuple[float, float, float]:
        """Where joint 1's frame is (world, m): :attr:`robokin.chain.Chain.centre`."""
        return self.chain.centre

    @property
    def reach(self) -> float:
        """An upper bound of the tool point's distance from :attr:`centre` (m):
        :attr:`robokin.chain.Chain.reach`."""
        return self.chain.reach

    def beyond_reach(self, x: float, y: float, z: float, tol: float) -> float | None:
        """How far (m, a lower bound) the point ``(x, y, z)`` is beyond :attr:`reach` when no
        configuration can bring the tool point within ``tol`` of it; None when one might."""
        cx, cy, cz = self.centre
        d = math.hypot(x - cx, y - cy, z - cz)
        miss = d - self.reach
        if not math.isfinite(miss):  # farther than a float can say: surely beyond reach
            return miss
        return miss if miss > tol + 1e-12 * (d + self.reach) else None

    @cached_property
    def zero_ag(self) -> tuple[float, ...]:
        """``A`` and ``g`` of a start not yet evaluated (zeros; what the compiled start takes)."""
        return (0.0,) * (self.n * (self.n + 1) // 2 + self.n)

    @cached_property
    def circular_index(self) -> tuple[int, ...]:
        """Indices of the circular joints."""
        return tuple(i for i, c in enumerate(self.circular) if c)

    def evaluator(self, mask: Mask, vector: bool = False) -> Callable[..., tuple[Any, ...]]:
        """The generated ``(q, t) -> (E, ep, eo, A..., g...)`` of ``mask`` (built on first use);
        ``vector`` for the batched form."""
        key = (mask, vector)
        fn = self._cache.get(key)
        if fn is None:
            row = self.require_pitch() if mask == "position+pitch" else None
            fn = evaluator(self.chain, mask, 1.0 / self.scale, self.pitch0, row, vector)
            self._cache[key] = fn
        return fn

    def looper(self, mask: Mask) -> tuple[Callable[..., tuple[Any, ...]], Callable[..., tuple[Any, ...]]]:
        """The generated Levenberg-Marquardt ``(run, start)`` of ``mask`` on floats
        (:func:`robokin.ik.lm_loop_codegen.looper`)."""
        fn = self._loops.get(mask)
        if fn is None:
            row = self.require_pitch() if mask == "position+pitch" else None
            fn = looper(self.chain, mask, 1.0 / self.scale, self.pitch0, row, self.lower, self.upper, self.circular)
            self._loops[mask] = fn
        return fn

    def require_pitch(self) -> tuple[float, ...]:
        """``pitch_row``, or RobokinError when the arm has no pitch (not a yaw + three-pitch arm)."""
        if self.pitch_row is None:
            raise UnsupportedError(
                "position + pitch targets need an arm with one yaw joint followed by three parallel pitch "
                "joints; give a 4x4 pose or a position only"
            )
        return self.pitch_row
