"""Closed-form IK of a full 4x4 pose for the yaw + three-pitch family (the OMX).

Such an arm turns its tool as ``R(q) = Rot(z1, q1) Rot(u, beta) R0``: ``z1`` is joint 1's axis,
``u`` joint 2's axis at q = 0, ``beta = s2 q2 + s3 q3 + s4 q4`` and ``R0`` the tool rotation at
q = 0. A target rotation ``R_t`` therefore fixes ``q1`` (the yaw that turns ``u`` onto
``R_t R0^T u``) and ``beta``, hence the pitch ``pitch0 + beta``; the position + pitch closed form
(:mod:`robokin.ik.analytic`) then gives the candidates, and each one is measured against the whole
pose with ``fk``. A rotation the arm cannot take (its pitch axis not horizontal, or a yaw that
disagrees with the position) leaves no candidate within the tolerance, and the result says by how
much the closest one misses.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from robokin.chain import Chain
from robokin.ik import numeric
from robokin.ik.analytic import PlanarArm
from robokin.ik.numeric_result import NumericIKResult
from robokin.ik.problem import NumericModel
from robokin.ik.settings import NumericOptions

Vec = tuple[float, float, float]


def _cross(a: Sequence[float], b: Sequence[float]) -> Vec:
    return a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]


def _dot(a: Sequence[float], b: Sequence[float]) -> float:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@dataclass(frozen=True)
class PoseClosedForm:
    """The rotation geometry of a yaw + three-pitch arm at q = 0 (see the module docstring):
    ``z1`` and ``u`` (world), ``y = u x z1``, ``zy = z1 x y``, and ``a = R0^T u``,
    ``b = R0^T z1`` (so that ``M u = R_t a`` and ``M z1 = R_t b`` for ``M = R_t R0^T``)."""

    z1: Vec
    u: Vec
    y: Vec
    zy: Vec
    a: Vec
    b: Vec

    @classmethod
    def from_chain(cls, chain: Chain) -> PoseClosedForm:
        T = chain.base
        axes = []
        for j in chain.joints:
            T = T @ j.origin
            axes.append(T[:3, :3] @ j.axis)
        R0 = (T @ chain.tool)[:3, :3]
        z1, u = axes[0], axes[1]
        y = np.cross(u, z1)

        def vec(x: np.ndarray) -> Vec:
            return float(x[0]), float(x[1]), float(x[2])

        return cls(vec(z1), vec(u), vec(y), vec(np.cross(z1, y)), vec(R0.T @ u), vec(R0.T @ z1))

    def yaw_pitch_turn(self, r: Sequence[float]) -> tuple[float, float]:
        """``(q1, beta)`` of a target rotation ``r`` (9, row-major).

        ``q1`` turns ``u`` onto ``v = M u`` about ``z1``; then ``Rot(u, beta)`` takes ``z1`` to
        ``Rot(z1, -q1) M z1 = cos(beta) z1 + sin(beta) (u x z1)``.
        """
        a, b = self.a, self.b
        v = (_dot(r[0:3], a), _dot(r[3:6], a), _dot(r[6:9], a))
        mw = (_dot(r[0:3], b), _dot(r[3:6], b), _dot(r[6:9], b))
        sx, sy = _dot(v, self.u), -_dot(v, self.y)  # v . (z1 x u) = -v . y
        q1 = math.atan2(sy, sx)
        h = math.hypot(sx, sy)
        c, s = (sx / h, sy / h) if h > 0.0 else (1.0, 0.0)
        y, zy = self.y, self.zy
        turned = (c * y[0] + s * zy[0], c * y[1] + s * zy[1], c * y[2] + s * zy[2])  # Rot(z1, q1) y
        return q1, math.atan2(_dot(mw, turned), _dot(mw, self.z1))


def solve(
    shape: PoseClosedForm,
    arm: PlanarArm,
    model: NumericModel,
    target: Sequence[float],
    near: Sequence[float],
    opts: NumericOptions,
) -> NumericIKResult:
    """Every closed-form candidate of the pose ``target`` (position, then rotation row-major),
    measured with ``fk``; the one within the tolerances and the limits nearest ``near``."""
    q1, beta = shape.yaw_pitch_turn(target[3:12])
    pitch = arm.pitch0 + beta
    res = arm.solve(model.chain, target[0], target[1], target[2], pitch, [q1, *near[1:]])
    # the candidates as the closed form made them, (q, within limits, branch): IKResult builds
    # `solutions` (arrays, violations) only when asked, which costs more than this
    allowed = [q for q, ok, _ in res.candidates if ok]
    allowed.sort(key=lambda q: sum((a - b) ** 2 for a, b in zip(q, near, strict=True)))
    best: tuple[list[float], float, float] | None = None
    closest: tuple[float, list[float], float, float] | None = None
    for q in allowed:  # nearest first: the first within the tolerances is the answer
        ep, eo = numeric.measure(model, "pose", target, q)
        if ep <= opts.tol and eo <= opts.tol_angle and numeric.within_limits(q, model):
            best = (q, ep, eo)
            break
        cost = (ep / model.scale) ** 2 + eo**2
        if closest is None or cost < closest[0]:
            closest = (cost, q, ep, eo)
    if best is not None:
        return NumericIKResult(np.array(best[0]), True, 0, best[1], best[2], None, 0, "pose", "closed-form")
    if closest is not None:
        _, qc, ep, eo = closest
        why = (
            f"no closed-form solution takes the whole pose to {opts.tol:.3g} m and {opts.tol_angle:.3g} rad: the "
            f"closest within the limits misses it by {ep * 1000:.3f} mm and {math.degrees(eo):.3f}° ({eo:.3g} rad); "
            "a yaw + three-pitch arm can only tilt its tool in the vertical plane through joint 1"
        )
        return NumericIKResult(np.array(qc), False, 0, ep, eo, why, 0, "pose", "closed-form")
    q = numeric.project([float(v) for v in near], model)
    ep, eo = numeric.measure(model, "pose", target, q)
    why = res.reason or "no closed-form solution"
    return NumericIKResult(np.array(q), False, 0, ep, eo, why, 0, "pose", "closed-form")
