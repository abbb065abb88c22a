"""The symbolic derivation: a robot's forward kinematics (:func:`symbolic_chain`) and the closed-form
inverse kinematics of a yaw + three-pitch arm (:func:`closed_form`), as sympy matrices and assignments.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property, lru_cache
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np

from robokin.explain.numbers import EXACT, angle, exact, exact_angle, load_sympy
from robokin.geometry import Array

if TYPE_CHECKING:
    from robokin.ik.analytic import PlanarArm
    from robokin.model import Robot


#: beyond this many joints the forward kinematics is left unsimplified
MAX_SIMPLIFY_DOF = 8


# ---------------------------------------------------------------------------------------- the chain
@dataclass(frozen=True, eq=False)
class SymbolicChain:
    """A robot's forward kinematics as sympy matrices.

    Attributes
    ----------
    q : tuple of sympy.Symbol
        The joint variables ``q_1 .. q_n``.
    base : sympy.Matrix
        ``T[world→0]``: the robot's base pose and, for a DH model, the pose of DH frame 0 on it.
    links : tuple of sympy.Matrix
        ``T[i-1→i]`` of each joint, in terms of its ``q_i``.
    tool : sympy.Matrix
        ``T[n→tool]``.
    T : sympy.Matrix
        ``T[world→tool] = base · links... · tool``, simplified with the angle-sum identities
        (unless ``simplified`` is False).
    values : dict
        The named constants in the matrices (``d_1``, ``a_2``, ``phi`` ...) and their values.
    notes : dict
        For some constants, where the value comes from (``"atan2(0.128, 0.024)"``).
    source : str
        ``"dh"`` (from ``robot.dh``) or ``"joints"`` (from ``robot.chain.joints``).
    simplified : bool
    """

    q: tuple[Any, ...]
    base: Any
    links: tuple[Any, ...]
    tool: Any
    T: Any
    values: dict[Any, float] = field(default_factory=dict)
    notes: dict[Any, str] = field(default_factory=dict)
    source: str = "joints"
    simplified: bool = True

    def numeric(self, M: Any) -> Any:
        """``M`` with the named constants replaced by their values (full precision)."""
        return M.xreplace({s: exact(v) for s, v in self.values.items()})

    @cached_property
    def _function(self) -> Any:
        sp = load_sympy()
        return sp.lambdify(self.q, self.numeric(self.T).tolist(), "math")

    def evaluate(self, q: Sequence[float] | Array, M: Any = None) -> Array:
        """``T`` (or the matrix ``M`` of these symbols) at the joint values ``q``, as a float array."""
        if M is None:
            return np.array(self._function(*[float(v) for v in q]), dtype=float)
        sub = dict(zip(self.q, (exact(float(v)) for v in q), strict=True))
        return np.array(self.numeric(M).xreplace(sub).evalf(), dtype=float)


def _rotation_about(axis: Array, t: Any) -> Any:
    """The sympy 4x4 rotation by angle ``t`` about the unit ``axis`` (Rodrigues' formula)."""
    sp = load_sympy()
    ux, uy, uz = (exact(float(v)) for v in axis)
    K = sp.Matrix([[0, -uz, uy], [uz, 0, -ux], [-uy, ux, 0]])
    R = sp.eye(3) + sp.sin(t) * K + (1 - sp.cos(t)) * K * K
    return sp.diag(R, 1)


def _constant(T: Array) -> Any:
    """A numeric 4x4 transform as a sympy matrix (integers exact)."""
    sp = load_sympy()
    return sp.Matrix(4, 4, [exact(float(v)) for v in np.asarray(T).ravel()])


def dh_matrix(theta: Any, d: Any, a: Any, alpha: Any) -> Any:
    """The standard DH link transform ``Rz(theta) Tz(d) Tx(a) Rx(alpha)`` as a sympy matrix."""
    sp = load_sympy()
    ct, st, ca, sa = sp.cos(theta), sp.sin(theta), sp.cos(alpha), sp.sin(alpha)
    return sp.Matrix([[ct, -st * ca, st * sa, a * ct], [st, ct * ca, -ct * sa, a * st], [0, sa, ca, d], [0, 0, 0, 1]])


def named_offsets(robot: Robot) -> dict[float, tuple[Any, str]]:
    """Names for the DH joint offsets that are not multiples of pi/12: ``{|offset|: (symbol, note)}``.

    Offsets equal up to sign share one symbol (``phi``, or ``phi_1``, ``phi_2`` ...). The note
    says where the value comes from when it is the angle of a vector in the chain's geometry (a
    joint origin or the tool), e.g. ``"atan2(0.128, 0.024)"``; otherwise it is empty.
    """
    sp = load_sympy()
    if robot.dh is None:
        return {}
    found: list[float] = []
    for row in robot.dh.rows:
        v = abs(row.theta_offset)
        if exact_angle(v) is None and all(abs(v - w) >= EXACT for w in found):
            found.append(v)
    vectors = [j.origin[:3, 3] for j in robot.chain.joints] + [robot.chain.tool[:3, 3]]
    out = {}
    for k, v in enumerate(found, start=1):
        note = ""
        for p in vectors:
            for i, j in ((0, 2), (2, 0), (0, 1), (1, 0), (1, 2), (2, 1)):
                a, b = abs(float(p[i])), abs(float(p[j]))
                if a > 0 and b > 0 and abs(math.atan2(b, a) - v) < 1e-9 and not note:
                    note = f"atan2({b:g}, {a:g})"
        out[v] = (sp.Symbol("phi" if len(found) == 1 else f"phi_{k}"), note)
    return out


def _dh_links(robot: Robot, q: tuple[Any, ...]) -> tuple[list[Any], dict[Any, float], dict[Any, str]]:
    """The links of ``robot.dh`` with its lengths as symbols ``d_i``, ``a_i``; and their values."""
    sp = load_sympy()
    assert robot.dh is not None
    named = named_offsets(robot)
    values: dict[Any, float] = {s: v for v, (s, _) in named.items()}
    notes = {s: note for _, (s, note) in named.items() if note}
    links = []
    for i, row in enumerate(robot.dh.rows, start=1):
        parts = []
        for name, v in (("d", row.d), ("a", row.a)):
            sym = sp.Symbol(f"{name}_{i}")
            if v != 0.0:
                values[sym] = v
            parts.append(sym if v != 0.0 else sp.Integer(0))
        alpha = exact_angle(row.alpha)
        if alpha is None:
            alpha = sp.Symbol(f"alpha_{i}")
            values[alpha] = row.alpha
        offset = angle(row.theta_offset, {v: s for v, (s, _) in named.items()})
        links.append(dh_matrix(q[i - 1] + offset, parts[0], parts[1], alpha))
    return links, values, notes


def _joint_links(robot: Robot, q: tuple[Any, ...]) -> list[Any]:
    """Each joint's ``origin · M(q_i)``: a rotation about, or a translation along, its axis."""
    sp = load_sympy()
    links = []
    for j, qi in zip(robot.chain.joints, q, strict=True):
        if j.kind == "prismatic":
            move = sp.eye(4)
            move[:3, 3] = sp.Matrix([exact(float(v)) for v in j.axis]) * qi
        else:
            move = _rotation_about(j.axis, qi)
        links.append(_constant(j.origin) * move)
    return links


def _simplify(e: Any) -> Any:
    """Cheap trigonometric simplification: expand, then ``cos a cos b - sin a sin b -> cos(a + b)``."""
    sp = load_sympy()
    from sympy.simplify.fu import TR10i

    const, rest = TR10i(sp.expand(e)).as_coeff_Add()
    return const + sp.factor_terms(rest)


@lru_cache(maxsize=16)
def symbolic_chain(robot: Robot) -> SymbolicChain:
    """Derive ``robot``'s forward kinematics symbolically.

    From its DH table when it has one (``T[world→0] = chain.base · dh.base``, the tool
    ``dh.tool``), else from ``robot.chain.joints``. The product is simplified joint by joint with
    the angle-sum identities only (no full ``sympy.simplify``, which takes minutes for six joints);
    beyond MAX_SIMPLIFY_DOF joints it is left expanded.
    """
    sp = load_sympy()
    q = tuple(sp.Symbol(f"q_{i}") for i in range(1, robot.dof + 1))
    values: dict[Any, float] = {}
    notes: dict[Any, str] = {}
    if robot.dh is not None:
        links, values, notes = _dh_links(robot, q)
        base = _constant(robot.chain.base @ robot.dh.base)
        tool = _constant(robot.dh.tool)
        source = "dh"
    else:
        links = _joint_links(robot, q)
        base, tool, source = _constant(robot.chain.base), _constant(robot.chain.tool), "joints"
    simplify = robot.dof <= MAX_SIMPLIFY_DOF
    T = base
    for M in [*links, tool]:
        T = T * M
        if simplify:
            T = T.applyfunc(_simplify)
    return SymbolicChain(q, base, tuple(links), tool, T, values, notes, source, simplify)


# ---------------------------------------------------------------------------------------- closed form
class ClosedForm(NamedTuple):
    """The closed-form IK of a yaw + three-pitch arm, the steps :class:`~robokin.ik.analytic.PlanarArm`
    computes, as sympy assignments ``(symbol, expression)`` to evaluate in order.

    ``inputs`` are the target ``(x, y, z, pitch)``; ``elbow`` is the symbol ``e = ±1`` (elbow up
    is ``e = +1`` when ``r_w >= 0``, else ``e = -1``); ``front`` faces the target, ``back`` reaches back
    over the base; ``values`` gives the arm's numbers for the parameter symbols (``L_2`` ...).
    """

    inputs: tuple[Any, Any, Any, Any]
    elbow: Any
    front: tuple[tuple[Any, Any], ...]
    back: tuple[tuple[Any, Any], ...]
    pitch: tuple[Any, Any]
    values: dict[Any, float]


def closed_form(arm: PlanarArm) -> ClosedForm:
    """The closed-form equations of ``arm`` (``robot.planar``), as the solver evaluates them."""
    sp = load_sympy()
    S = sp.Symbol
    x, y, z, pitch, e = S("x"), S("y"), S("z"), S("pitch"), S("e")
    x1, y1, psi0, pitch0 = S("x_1"), S("y_1"), S("psi_0"), S("pitch_0")
    s1, s2, s3, s4 = (S(f"sigma_{k}") for k in range(1, 5))
    r2, z2, L2, L3, L4 = S("r_2"), S("z_2"), S("L_2"), S("L_3"), S("L_4")
    e2, e3, e4 = S("epsilon_2"), S("epsilon_3"), S("epsilon_4")
    rho, r, beta, rw, zw, D, c = S("rho"), S("r"), S("beta"), S("r_w"), S("z_w"), S("D"), S("c")
    g2, g3, delta = S("gamma_2"), S("gamma_3"), S("delta")
    q1, q2, q3, q4 = (S(f"q_{k}") for k in range(1, 5))
    sigma = dict(zip((s1, s2, s3, s4), arm.sigma, strict=True))
    values = {x1: arm.x1, y1: arm.y1, psi0: arm.psi0, pitch0: arm.pitch0, r2: arm.r2, z2: arm.z2}
    values |= {L2: arm.L2, L3: arm.L3, L4: arm.L4, e2: arm.a2, e3: arm.a3, e4: arm.a4, **sigma}
    yaw = sp.atan2(y - y1, x - x1)

    def steps(q1_expr: Any, r_expr: Any) -> tuple[tuple[Any, Any], ...]:
        return (
            (rho, sp.sqrt((x - x1) ** 2 + (y - y1) ** 2)),
            (q1, q1_expr),
            (r, r_expr),
            (beta, pitch - pitch0),
            (rw, r - L4 * sp.cos(e4 - beta) - r2),
            (zw, z - L4 * sp.sin(e4 - beta) - z2),
            (D, sp.sqrt(rw**2 + zw**2)),
            (c, (D**2 + L2**2 - L3**2) / (2 * L2 * D)),
            (g2, sp.acos(c)),
            (g3, sp.atan2(L2 * sp.sin(g2), D - L2 * sp.cos(g2))),
            (delta, sp.atan2(zw, rw)),
            (q2, e2 - delta - e * g2),
            (q3, s3 * (e3 - q2 - delta + e * g3)),
            (q4, s4 * (beta - q2 - s3 * q3)),
        )

    front = steps(s1 * (yaw - psi0), rho)
    back = steps(s1 * (yaw + sp.pi - psi0), -rho)
    return ClosedForm((x, y, z, pitch), e, front, back, (pitch, pitch0 + s2 * q2 + s3 * q3 + s4 * q4), values)
