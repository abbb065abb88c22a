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
"""

from __future__ import annotations

import math
import re
import textwrap
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property, lru_cache
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np

from robokin import extras
from robokin.errors import InputError
from robokin.geometry import Array

if TYPE_CHECKING:
    from robokin.ik.analytic import PlanarArm
    from robokin.model import Robot

#: values closer than this to an integer, or to a multiple of pi/12, are shown exactly
EXACT = 1e-12
#: significant digits of the numbers shown in formulas
DIGITS = 4
#: decimals of the numbers shown in evaluated matrices
DECIMALS = 6
#: symbolic expressions wider than this (characters) are wrapped
WIDTH = 110
#: beyond this many joints the forward kinematics is left unsimplified
MAX_SIMPLIFY_DOF = 8

CONVENTIONS = (
    "T[a→b] is the pose of frame b in frame a, so T[a→c] = T[a→b]·T[b→c]; angles in rad, lengths in m.",
    "pitch = +π/2 means the tool points straight down; a positive rotation about +y tilts the arm down.",
)


def _sympy() -> Any:
    """sympy, imported on first use (:class:`~robokin.errors.MissingExtraError` without it)."""
    return extras.require("sympy", "explaining a robot", "explain")


# ---------------------------------------------------------------------------------------- numbers
def _exact(v: float) -> Any:
    """``v`` as a sympy number: an Integer when it is one (to EXACT), else a full-precision Float."""
    sp = _sympy()
    return sp.Integer(round(v)) if abs(v - round(v)) < EXACT else sp.Float(v)


def _exact_angle(v: float) -> Any | None:
    """``v`` as an exact multiple of pi/12 (``-pi/2``, ``pi``, ...), or None when it is not one."""
    sp = _sympy()
    k = v * 12.0 / math.pi
    return sp.Rational(round(k), 12) * sp.pi if abs(k - round(k)) < EXACT else None


def _short(v: float, digits: int = DIGITS) -> Any:
    """``v`` rounded to ``digits`` significant digits, as a sympy number that prints compactly."""
    sp = _sympy()
    text = f"{v:.{digits}g}"
    if float(text) == round(float(text)):
        return sp.Integer(round(float(text)))
    mantissa = text.split("e")[0].lstrip("-").replace(".", "").lstrip("0")
    return sp.Float(text, max(len(mantissa), 1))


def _rounded(expr: Any, digits: int = DIGITS) -> Any:
    """``expr`` (or a matrix) with every Float rounded for display."""
    sp = _sympy()
    if isinstance(expr, sp.MatrixBase):
        return expr.applyfunc(lambda e: _rounded(e, digits))
    return expr.xreplace({f: _short(float(f), digits) for f in expr.atoms(sp.Float)})


def _angle(v: float, named: dict[float, Any]) -> Any:
    """An angle as shown: an exact multiple of pi/12, a named symbol (or its negative), or a number."""
    exact = _exact_angle(v)
    if exact is not None:
        return exact
    for value, sym in named.items():
        if abs(abs(v) - value) < EXACT:
            return sym if v > 0 else -sym
    return _short(v)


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
        return M.xreplace({s: _exact(v) for s, v in self.values.items()})

    @cached_property
    def _function(self) -> Any:
        sp = _sympy()
        return sp.lambdify(self.q, self.numeric(self.T).tolist(), "math")

    def evaluate(self, q: Sequence[float] | Array, M: Any = None) -> Array:
        """``T`` (or the matrix ``M`` of these symbols) at the joint values ``q``, as a float array."""
        if M is None:
            return np.array(self._function(*[float(v) for v in q]), dtype=float)
        sub = dict(zip(self.q, (_exact(float(v)) for v in q), strict=True))
        return np.array(self.numeric(M).xreplace(sub).evalf(), dtype=float)


def _rotation_about(axis: Array, t: Any) -> Any:
    """The sympy 4x4 rotation by angle ``t`` about the unit ``axis`` (Rodrigues' formula)."""
    sp = _sympy()
    ux, uy, uz = (_exact(float(v)) for v in axis)
    K = sp.Matrix([[0, -uz, uy], [uz, 0, -ux], [-uy, ux, 0]])
    R = sp.eye(3) + sp.sin(t) * K + (1 - sp.cos(t)) * K * K
    return sp.diag(R, 1)


def _constant(T: Array) -> Any:
    """A numeric 4x4 transform as a sympy matrix (integers exact)."""
    sp = _sympy()
    return sp.Matrix(4, 4, [_exact(float(v)) for v in np.asarray(T).ravel()])


def dh_matrix(theta: Any, d: Any, a: Any, alpha: Any) -> Any:
    """The standard DH link transform ``Rz(theta) Tz(d) Tx(a) Rx(alpha)`` as a sympy matrix."""
    sp = _sympy()
    ct, st, ca, sa = sp.cos(theta), sp.sin(theta), sp.cos(alpha), sp.sin(alpha)
    return sp.Matrix([[ct, -st * ca, st * sa, a * ct], [st, ct * ca, -ct * sa, a * st], [0, sa, ca, d], [0, 0, 0, 1]])


def named_offsets(robot: Robot) -> dict[float, tuple[Any, str]]:
    """Names for the DH joint offsets that are not multiples of pi/12: ``{|offset|: (symbol, note)}``.

    Offsets equal up to sign share one symbol (``phi``, or ``phi_1``, ``phi_2`` ...). The note
    says where the value comes from when it is the angle of a vector in the chain's geometry (a
    joint origin or the tool), e.g. ``"atan2(0.128, 0.024)"``; otherwise it is empty.
    """
    sp = _sympy()
    if robot.dh is None:
        return {}
    found: list[float] = []
    for row in robot.dh.rows:
        v = abs(row.theta_offset)
        if _exact_angle(v) is None and all(abs(v - w) >= EXACT for w in found):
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
    sp = _sympy()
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
        alpha = _exact_angle(row.alpha)
        if alpha is None:
            alpha = sp.Symbol(f"alpha_{i}")
            values[alpha] = row.alpha
        offset = _angle(row.theta_offset, {v: s for v, (s, _) in named.items()})
        links.append(dh_matrix(q[i - 1] + offset, parts[0], parts[1], alpha))
    return links, values, notes


def _joint_links(robot: Robot, q: tuple[Any, ...]) -> list[Any]:
    """Each joint's ``origin · M(q_i)``: a rotation about, or a translation along, its axis."""
    sp = _sympy()
    links = []
    for j, qi in zip(robot.chain.joints, q, strict=True):
        if j.kind == "prismatic":
            move = sp.eye(4)
            move[:3, 3] = sp.Matrix([_exact(float(v)) for v in j.axis]) * qi
        else:
            move = _rotation_about(j.axis, qi)
        links.append(_constant(j.origin) * move)
    return links


def _simplify(e: Any) -> Any:
    """Cheap trigonometric simplification: expand, then ``cos a cos b - sin a sin b -> cos(a + b)``."""
    sp = _sympy()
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
    sp = _sympy()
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
    sp = _sympy()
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


# ---------------------------------------------------------------------------------------- blocks
class Label(NamedTuple):
    """A name written differently in text and LaTeX."""

    text: str
    latex: str


def _T(a: str, b: str, of_q: bool = False) -> Label:
    def tex(s: str) -> str:
        return s if s.isdigit() or len(s) == 1 else rf"\mathrm{{{s}}}"

    return Label(f"T[{a}→{b}]" + ("(q)" if of_q else ""), f"T_{{{tex(a)}}}^{{{tex(b)}}}" + ("(q)" if of_q else ""))


@dataclass(frozen=True)
class _Heading:
    title: str


@dataclass(frozen=True)
class _Line:
    """Running text mixing strings and sympy expressions (printed inline)."""

    parts: tuple[Any, ...]


@dataclass(frozen=True)
class _Math:
    """A displayed equation ``lhs = rhs[0] = rhs[1] ...``, then ``note``."""

    lhs: Any
    rhs: tuple[Any, ...]
    note: str = ""


@dataclass(frozen=True)
class _Table:
    header: tuple[Label, ...]
    rows: tuple[tuple[Label, ...], ...]


@dataclass(frozen=True)
class _Numbers:
    """A numeric matrix, printed with DECIMALS decimals."""

    values: Array


_Block = _Heading | _Line | _Math | _Table


def _line(*parts: Any) -> _Line:
    return _Line(parts)


def _cell(expr: Any) -> Label:
    sp = _sympy()
    return Label(_inline(expr), sp.latex(expr))


def _theta(qi: Any, offset: Any) -> Label:
    """``q_i + offset`` in the order a DH table writes it."""
    sp = _sympy()
    if offset == 0:
        return _cell(qi)
    sign, mag = ("-", -offset) if offset.could_extract_minus_sign() else ("+", offset)
    return Label(f"{_inline(qi)} {sign} {_inline(mag)}", f"{sp.latex(qi)} {sign} {sp.latex(mag)}")


# ---------------------------------------------------------------------------------------- sections
def _header(robot: Robot) -> list[_Block]:
    sp = _sympy()
    q = [_inline(sp.Symbol(f"q_{i}")) for i in (1, robot.dof)]
    out: list[_Block] = [_Heading(f"robokin explain: {robot.name}")]
    if robot.description:
        out.append(_line(robot.description))
    out.append(_line(f"{robot.dof} joints, variables {q[0]} … {q[1]} in this order: {', '.join(robot.joint_names)}."))
    out.append(_line(CONVENTIONS[0]))
    return out


def _section_model(robot: Robot, sc: SymbolicChain) -> list[_Block]:
    if robot.dh is None:
        return _section_joints(robot)
    named = {v: s for v, (s, _) in named_offsets(robot).items()}
    rows = []
    for i, row in enumerate(robot.dh.rows):
        rows.append(
            (
                Label(row.joint, rf"\text{{{_tex_text(row.joint)}}}"),
                _theta(sc.q[i], _angle(row.theta_offset, named)),
                _cell(_short(row.d)),
                _cell(_short(row.a)),
                _cell(_angle(row.alpha, named)),
            )
        )
    header = (Label("joint", r"\text{joint}"), Label("θ", r"\theta"), Label("d", "d"), Label("a", "a"))
    out: list[_Block] = [
        _Heading("1. DH table (standard convention)"),
        _line("Link i: T[i-1→i] = Rz(θ) · Tz(d) · Tx(a) · Rx(α), with θ = q_i + offset."),
        _Table((*header, Label("α", r"\alpha")), tuple(rows)),
    ]
    lengths = [(s, v) for s, v in sc.values.items() if re.fullmatch(r"[da]_\d+", s.name)]
    if lengths:
        out.append(_line("In the matrices: ", *_pairs(lengths), " (m)."))
    for s, v in sc.values.items():
        if s.name.startswith("alpha"):
            out.append(_line(s, f" = {v:.6g} rad"))
        elif s.name.startswith("phi"):
            how = f" = {sc.notes[s]}" if s in sc.notes else ""
            out.append(_line(s, f"{how} = {v:.6g} rad, a joint offset in the table."))
    return out


def _pairs(items: list[tuple[Any, float]]) -> list[Any]:
    out: list[Any] = []
    for k, (s, v) in enumerate(items):
        out += [", " if k else "", s, " = ", _short(v)]
    return out


def _section_joints(robot: Robot) -> list[_Block]:
    from robokin.geometry import rpy_from_matrix

    rows = []
    for j in robot.chain.joints:
        xyz = ", ".join(_inline(_short(float(v))) for v in j.origin[:3, 3])
        rpy = ", ".join(_inline(_angle(float(v), {})) for v in rpy_from_matrix(j.origin[:3, :3]))
        axis = ", ".join(_inline(_short(float(v))) for v in j.axis)
        cells = (j.name, j.kind, f"({xyz})", f"({rpy})", f"({axis})")
        rows.append(tuple(Label(c, rf"\text{{{_tex_text(c)}}}") for c in cells))
    names = ("joint", "type", "origin xyz", "origin rpy", "axis")
    where = f" (read from {robot.source})" if robot.source else ""
    return [
        _Heading("1. Joint transforms (no DH table)"),
        _line(
            f"This robot has no DH table{where}, so the transforms are derived from its joints: "
            "T[i-1→i] = origin_i · M_i(q_i), M_i a rotation by q_i about axis_i (or a translation along it)."
        ),
        _Table(tuple(Label(n, rf"\text{{{n}}}") for n in names), tuple(rows)),
    ]


def _section_links(robot: Robot, sc: SymbolicChain) -> list[_Block]:
    n = robot.dof
    out: list[_Block] = [_Heading(f"2. Link transforms T[i-1→i], i = 1..{n}")]
    base = (
        "chain.base · dh.base: the robot's base, then DH frame 0 on it" if _has_dh_base(robot) else "the robot's base"
    )
    out.append(_Math(_T("world", "0"), (_rounded(sc.base),), _identity_note(sc.base, base)))
    for i, M in enumerate(sc.links, start=1):
        out.append(_Math(_T(str(i - 1), str(i)), (_rounded(M),), robot.joint_names[i - 1]))
    out.append(_Math(_T(str(n), "tool"), (_rounded(sc.tool),), _identity_note(sc.tool, robot.chain.tool_name)))
    return out


def _has_dh_base(robot: Robot) -> bool:
    return robot.dh is not None and not np.allclose(robot.dh.base, np.eye(4), rtol=0, atol=EXACT)


def _identity_note(M: Any, what: str) -> str:
    sp = _sympy()
    return f"{what}: identity" if sp.eye(4) == M else what


def _section_fk(robot: Robot, sc: SymbolicChain) -> list[_Block]:
    sp = _sympy()
    n = robot.dof
    chain = " · ".join(_T(str(i - 1), str(i)).text for i in range(1, n + 1))
    T = _rounded(sc.T)
    out: list[_Block] = [
        _Heading("3. Forward kinematics T[world→tool]"),
        _line(f"T[world→tool] = T[world→0] · {chain} · T[{n}→tool] = [R p; 0 1], with"),
    ]
    R = T[:3, :3]
    if _width(R) <= WIDTH:
        out.append(_Math(sp.Symbol("R"), (R,)))
    else:
        out += [_Math(sp.Symbol(f"R_{i + 1}{j + 1}"), (R[i, j],)) for i in range(3) for j in range(3)]
    out += [_Math(sp.Symbol(a), (T[k, 3],)) for k, a in enumerate("xyz")]
    if sc.simplified:
        out.append(
            _line(
                "Simplified joint by joint with the angle-sum identities "
                "(cos a·cos b - sin a·sin b = cos(a + b), ...), not a full sympy simplify."
            )
        )
    else:
        out.append(_line(f"Left unsimplified: with more than {MAX_SIMPLIFY_DOF} joints it would take too long."))
    Q = robot.random_configurations(5, 0)
    err = max(float(np.max(np.abs(sc.evaluate(qk) - robot.fk(qk)))) for qk in Q)
    ok = "✓ equals" if err < 1e-9 else "✗ DIFFERS FROM"
    out.append(_line(f"{ok} robot.fk(q) at 5 random configurations within the limits (max difference {err:.1e})."))
    return out


def _section_ik(robot: Robot) -> list[_Block]:
    arm, why = robot._planar
    if arm is None:
        return [
            _Heading("4. Inverse kinematics: no closed form"),
            _line(
                f"No closed form: {why}. robokin's closed form covers one yaw joint followed by three parallel "
                "pitch joints; for this arm inverse kinematics is numeric (iterative)."
            ),
        ]
    cf = closed_form(arm)
    v = cf.values
    syms = {s.name: s for s in v}

    def num(expr: Any) -> Any:
        return _rounded(expr.xreplace({s: _exact(val) for s, val in v.items()}))

    def show(s: Any, expr: Any, note: str = "") -> _Math:
        n = num(expr)
        return _Math(s, (expr,) if n == expr else (expr, n), note)

    def pairs(*names: str) -> list[Any]:
        return _pairs([(syms[k], v[syms[k]]) for k in names])

    same = [f" (ε₂ = {_inline(s)})" for w, (s, _) in named_offsets(robot).items() if abs(w - arm.a2) < EXACT]
    signs = ", ".join(f"{s:+.0f}" for s in arm.sigma)
    lo, hi = arm.reach
    notes = {
        "rho": "distance of the target from joint 1's axis",
        "r": "front: the arm faces the target",
        "r_w": "the wrist point, joint 4, in the arm plane from joint 2",
        "c": "law of cosines: c = cos(γ₂), clipped to [-1, 1]",
        "gamma_2": "at joint 2, between link 2 and the line to the wrist",
        "gamma_3": "at the wrist, between that line and link 3",
        "q_2": "e = ±1: the two elbows",
    }
    out: list[_Block] = [
        _Heading("4. Closed-form inverse kinematics"),
        _line(
            "One yaw joint, then three parallel pitch joints: a target position (x, y, z) and pitch give up to "
            "four solutions (front / back × elbow up / down)."
        ),
        _line(CONVENTIONS[1]),
        _line("The arm's geometry (robot.planar, measured from the chain at q = 0):"),
        _line("  link lengths (m): ", *pairs("L_2", "L_3", "L_4")),
        _line("  link elevations at q = 0 (rad): ", *pairs("epsilon_2", "epsilon_3", "epsilon_4"), *same),
        _line("  joint 1's axis at ", *pairs("x_1", "y_1"), ", the arm's forward direction ", *pairs("psi_0")),
        _line("  joint 2 in the arm plane at ", *pairs("r_2", "z_2"), "; ", *pairs("pitch_0")),
        _line(f"  axis signs along the pitch axis u: σ = ({signs})"),
        show(cf.pitch[0], cf.pitch[1], "σ₂ = +1: u is joint 2's axis"),
        _line("Front (the arm faces the target):"),
    ]
    out += [show(s, expr, notes.get(s.name, "")) for s, expr in cf.front]
    out.append(_line("Back (reaching back over the base): the same steps, with"))
    out += [show(s, b, "") for (s, f), (_, b) in zip(cf.front, cf.back, strict=True) if f != b]
    out += [
        _line(
            f"Reachable when |L₂ - L₃| ≤ D ≤ L₂ + L₃, i.e. {lo:.4g} m ≤ D ≤ {hi:.4g} m. Elbow up is e = +1 when "
            "r_w ≥ 0 and e = -1 when r_w < 0; elbow down the other sign."
        ),
        _line(
            "Each solution is wrapped to (-π, π]; robot.ik keeps those within the joint limits and returns the "
            "one nearest `near` as best. On joint 1's axis (ρ = 0) q₁ keeps its `near` value."
        ),
    ]
    return out


def _section_numeric(robot: Robot, sc: SymbolicChain, q: Array) -> list[_Block]:
    n = robot.dof
    deg = ", ".join(f"{math.degrees(v):.2f}" for v in q)
    out: list[_Block] = [
        _Heading("5. Numeric values at q"),
        _line(f"q = ({', '.join(f'{v:.6g}' for v in q)}) rad = ({deg})°"),
        _Math(_T("world", "0"), (_Numbers(sc.evaluate(q, sc.base)),)),
    ]
    for i, M in enumerate(sc.links, start=1):
        out.append(_Math(_T(str(i - 1), str(i), of_q=True), (_Numbers(sc.evaluate(q, M)),)))
    out.append(_Math(_T(str(n), "tool"), (_Numbers(sc.evaluate(q, sc.tool)),)))
    T = sc.evaluate(q)
    out.append(_Math(_T("world", "tool", of_q=True), (_Numbers(T),)))
    err = float(np.max(np.abs(T - robot.fk(q))))
    ok = "✓ equals" if err < 1e-9 else "✗ DIFFERS FROM"
    out.append(_line(f"{ok} robot.fk(q) (max difference {err:.1e})."))
    return out


# ---------------------------------------------------------------------------------------- output
@lru_cache(maxsize=1)
def _inline_printer() -> Any:
    sp = _sympy()
    from sympy.printing.str import StrPrinter

    class Inline(StrPrinter):  # type: ignore[misc]
        """One-line printing with Unicode symbol names (q₁, φ, π)."""

        def _print_Symbol(self, s: Any) -> str:
            return str(sp.pretty(s, use_unicode=True))

        def _print_Pi(self, e: Any) -> str:
            return "π"

    return Inline({"order": "none"})


def _inline(expr: Any) -> str:
    text = str(_inline_printer().doprint(expr))
    return text.replace("**", "^").replace("*", "·")


def _pretty(obj: Any) -> Any:
    """A sympy stringPict of ``obj`` (an expression, a Label, a string or _Numbers)."""
    from sympy.printing.pretty.pretty import PrettyPrinter
    from sympy.printing.pretty.stringpict import prettyForm, stringPict

    if isinstance(obj, Label):
        return prettyForm(obj.text)
    if isinstance(obj, str):
        return prettyForm(obj)
    if isinstance(obj, _Numbers):
        lines = _number_rows(obj.values)
        return stringPict("\n".join(lines), baseline=(len(lines) - 1) // 2)
    sp = _sympy()
    pict = PrettyPrinter({"use_unicode": True, "wrap_line": False})._print(obj)
    if isinstance(obj, sp.MatrixBase) and all(_pretty(e).height() == 1 for e in obj):
        rows = [line for line in pict.picture if line.strip(" ⎢⎥")]  # drop the blank lines between rows
        return stringPict("\n".join(rows), baseline=(len(rows) - 1) // 2)
    return pict


def _width(expr: Any) -> int:
    return int(_pretty(expr).width())


def _number_rows(A: Array) -> list[str]:
    cells = [[f"{0.0 if abs(v) < 0.5 * 10**-DECIMALS else v:.{DECIMALS}f}" for v in row] for row in A]
    w = max(len(c) for row in cells for c in row)
    body = ["  ".join(c.rjust(w) for c in row) for row in cells]
    if len(body) == 1:
        return [f"[{body[0]}]"]
    return [
        ("⎡" if k == 0 else "⎣" if k == len(body) - 1 else "⎢")
        + b
        + ("⎤" if k == 0 else "⎦" if k == len(body) - 1 else "⎥")
        for k, b in enumerate(body)
    ]


def _wrap_terms(line: str, indent: int) -> list[str]:
    """A one-line equation broken before top-level ``+`` / ``-`` signs to fit in WIDTH."""
    if len(line) <= WIDTH:
        return [line]
    cuts: list[int] = []
    depth = 0
    for i, ch in enumerate(line):
        depth += (ch in "([") - (ch in ")]")
        if depth == 0 and ch in "+-" and line[i - 1 : i] == " " and line[i + 1 : i + 2] == " " and i > indent:
            cuts.append(i)
    out: list[str] = []
    start = last = 0
    for cut in [*cuts, len(line)]:
        if cut - start > WIDTH - (indent if out else 0) and last > start:
            out.append(line[start:last])
            start = last
        last = cut
    out.append(line[start:])
    return [out[0]] + [" " * indent + piece for piece in out[1:]]


def _equation_lines(pict: Any, indent: int, note: str) -> list[str]:
    """An equation's lines, with its note after it when that fits in WIDTH, else below it."""
    from sympy.printing.pretty.stringpict import prettyForm, stringPict

    tail = f"    ({note})" if note else ""
    if pict.height() == 1:
        lines = _wrap_terms(pict.picture[0], indent)
        if len(lines[-1]) + len(tail) <= WIDTH:
            lines[-1], tail = lines[-1] + tail, ""
    else:
        if pict.width() + len(tail) <= WIDTH:
            pict, tail = prettyForm(*stringPict.next(pict, tail)), ""
        lines = pict.render(wrap_line=True, num_columns=WIDTH, use_unicode=True).split("\n")
    return [line.rstrip() for line in lines] + ([tail] if tail else [])


def _text(blocks: list[_Block]) -> str:
    from sympy.printing.pretty.stringpict import prettyForm, stringPict

    out: list[str] = []
    for b in blocks:
        if isinstance(b, _Heading):
            out += ["", b.title, "─" * len(b.title)]
        elif isinstance(b, _Line):
            text = "".join(p if isinstance(p, str) else _inline(p) for p in b.parts)
            indent = " " * (len(text) - len(text.lstrip(" ")))
            out += textwrap.wrap(text, WIDTH, subsequent_indent=indent + "  ") or [""]
        elif isinstance(b, _Table):
            cols = list(zip(b.header, *b.rows, strict=True))
            widths = [max(len(c.text) for c in col) for col in cols]
            for row in (b.header, *b.rows):
                out.append("  " + "  ".join(c.text.ljust(w) for c, w in zip(row, widths, strict=True)).rstrip())
        else:
            parts: list[Any] = [_pretty(b.lhs)]
            for r in b.rhs:
                parts += [" = ", _pretty(r)]
            out += _equation_lines(prettyForm(*stringPict.next(*parts)), parts[0].width() + 3, b.note)
    return "\n".join(out).strip("\n") + "\n"


_TEX_CHARS = {
    "π": r"$\pi$", "φ": r"$\phi$", "θ": r"$\theta$", "α": r"$\alpha$", "ε": r"$\epsilon$", "ψ": r"$\psi$",
    "σ": r"$\sigma$", "ρ": r"$\rho$", "γ": r"$\gamma$", "β": r"$\beta$", "δ": r"$\delta$",
    "→": r"$\to$", "≤": r"$\le$", "≥": r"$\ge$", "·": r"$\cdot$", "×": r"$\times$", "°": r"$^\circ$",
    "✓": r"$\checkmark$", "✗": r"$\times$", "±": r"$\pm$", "…": r"\ldots{}",
}  # fmt: skip
_TEX_CHARS |= {chr(0x2080 + k): f"$_{k}$" for k in range(10)}
_TEX_SPECIAL = {"\\": r"\textbackslash{}", "&": r"\&", "%": r"\%", "$": r"\$", "#": r"\#", "_": r"\_"}
_TEX_SPECIAL |= {"{": r"\{", "}": r"\}", "~": r"\textasciitilde{}", "^": r"\textasciicircum{}"}


def _tex_text(s: str) -> str:
    """Plain text as LaTeX: specials escaped, the Unicode this module writes as math."""
    out = "".join(_TEX_SPECIAL.get(ch, _TEX_CHARS.get(ch, ch)) for ch in s)
    return re.sub(r"`([^`]*)`", r"\\texttt{\1}", out)


def _tex(obj: Any) -> str:
    sp = _sympy()
    if isinstance(obj, Label):
        return obj.latex
    if isinstance(obj, _Numbers):
        rows = [" & ".join(f"{0.0 if abs(v) < 0.5 * 10**-DECIMALS else v:.{DECIMALS}f}" for v in r) for r in obj.values]
        return r"\begin{bmatrix}" + r" \\ ".join(rows) + r"\end{bmatrix}"
    return str(
        sp.latex(obj, symbol_names={sp.Symbol("pitch"): r"\mathrm{pitch}", sp.Symbol("pitch_0"): r"\mathrm{pitch}_0"})
    )


def _latex(blocks: list[_Block]) -> str:
    out = ["% robokin explain (LaTeX fragment; needs amsmath and amssymb)"]
    for b in blocks:
        if isinstance(b, _Heading):
            out.append(rf"\subsection*{{{_tex_text(b.title)}}}")
        elif isinstance(b, _Line):
            out.append("".join(_tex_text(p) if isinstance(p, str) else f"${_tex(p)}$" for p in b.parts) + r"\\")
        elif isinstance(b, _Table):
            out.append(r"\begin{tabular}{" + "l" * len(b.header) + "}")
            out.append(" & ".join(f"${c.latex}$" for c in b.header) + r" \\ \hline")
            out += [" & ".join(f"${c.latex}$" for c in r) + r" \\" for r in b.rows]
            out.append(r"\end{tabular}\\")
        else:
            eq = " = ".join([_tex(b.lhs), *(_tex(r) for r in b.rhs)])
            note = rf" \quad \text{{({_tex_text(b.note)})}}" if b.note else ""
            out.append(rf"\[ {eq}{note} \]")
    return "\n".join(out) + "\n"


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
    sc = symbolic_chain(robot)
    blocks: list[_Block] = _header(robot)
    blocks += _section_model(robot, sc) + _section_links(robot, sc) + _section_fk(robot, sc) + _section_ik(robot)
    if qv is not None:
        blocks += _section_numeric(robot, sc, qv)
    else:
        blocks.append(_line("(Give joint values q to evaluate every matrix there and check it against robot.fk.)"))
    return _latex(blocks) if latex else _text(blocks)
