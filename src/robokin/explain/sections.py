"""The sections of an explanation, as blocks: the model (DH table or joint transforms), the link
transforms, the forward kinematics, the closed-form inverse kinematics and the numeric values at ``q``.
"""

from __future__ import annotations

import math
import re
from typing import TYPE_CHECKING, Any

import numpy as np

from robokin.explain.derive import MAX_SIMPLIFY_DOF, SymbolicChain, closed_form, named_offsets, symbolic_chain
from robokin.explain.document import Block, Heading, Label, Line, Math, Numbers, Table
from robokin.explain.latex import tex_text
from robokin.explain.numbers import EXACT, angle, exact, load_sympy, rounded, short
from robokin.explain.text import WIDTH, inline, pretty_width
from robokin.geometry import Array

if TYPE_CHECKING:
    from robokin.model import Robot


CONVENTIONS = (
    "T[a→b] is the pose of frame b in frame a, so T[a→c] = T[a→b]·T[b→c]; angles in rad, lengths in m.",
    "pitch = +π/2 means the tool points straight down; a positive rotation about +y tilts the arm down.",
)


def _T(a: str, b: str, of_q: bool = False) -> Label:
    def tex(s: str) -> str:
        return s if s.isdigit() or len(s) == 1 else rf"\mathrm{{{s}}}"

    return Label(f"T[{a}→{b}]" + ("(q)" if of_q else ""), f"T_{{{tex(a)}}}^{{{tex(b)}}}" + ("(q)" if of_q else ""))


def _line(*parts: Any) -> Line:
    return Line(parts)


def _cell(expr: Any) -> Label:
    sp = load_sympy()
    return Label(inline(expr), sp.latex(expr))


def _theta(qi: Any, offset: Any) -> Label:
    """``q_i + offset`` in the order a DH table writes it."""
    sp = load_sympy()
    if offset == 0:
        return _cell(qi)
    sign, mag = ("-", -offset) if offset.could_extract_minus_sign() else ("+", offset)
    return Label(f"{inline(qi)} {sign} {inline(mag)}", f"{sp.latex(qi)} {sign} {sp.latex(mag)}")


# ---------------------------------------------------------------------------------------- sections
def _header(robot: Robot) -> list[Block]:
    sp = load_sympy()
    q = [inline(sp.Symbol(f"q_{i}")) for i in (1, robot.dof)]
    out: list[Block] = [Heading(f"robokin explain: {robot.name}")]
    if robot.description:
        out.append(_line(robot.description))
    out.append(_line(f"{robot.dof} joints, variables {q[0]} … {q[1]} in this order: {', '.join(robot.joint_names)}."))
    out.append(_line(CONVENTIONS[0]))
    return out


def _section_model(robot: Robot, sc: SymbolicChain) -> list[Block]:
    if robot.dh is None:
        return _section_joints(robot)
    named = {v: s for v, (s, _) in named_offsets(robot).items()}
    rows = []
    for i, row in enumerate(robot.dh.rows):
        rows.append(
            (
                Label(row.joint, rf"\text{{{tex_text(row.joint)}}}"),
                _theta(sc.q[i], angle(row.theta_offset, named)),
                _cell(short(row.d)),
                _cell(short(row.a)),
                _cell(angle(row.alpha, named)),
            )
        )
    header = (Label("joint", r"\text{joint}"), Label("θ", r"\theta"), Label("d", "d"), Label("a", "a"))
    out: list[Block] = [
        Heading("1. DH table (standard convention)"),
        _line("Link i: T[i-1→i] = Rz(θ) · Tz(d) · Tx(a) · Rx(α), with θ = q_i + offset."),
        Table((*header, Label("α", r"\alpha")), tuple(rows)),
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
        out += [", " if k else "", s, " = ", short(v)]
    return out


def _section_joints(robot: Robot) -> list[Block]:
    from robokin.geometry import rpy_from_matrix

    rows = []
    for j in robot.chain.joints:
        xyz = ", ".join(inline(short(float(v))) for v in j.origin[:3, 3])
        rpy = ", ".join(inline(angle(float(v), {})) for v in rpy_from_matrix(j.origin[:3, :3]))
        axis = ", ".join(inline(short(float(v))) for v in j.axis)
        cells = (j.name, j.kind, f"({xyz})", f"({rpy})", f"({axis})")
        rows.append(tuple(Label(c, rf"\text{{{tex_text(c)}}}") for c in cells))
    names = ("joint", "type", "origin xyz", "origin rpy", "axis")
    where = f" (read from {robot.source})" if robot.source else ""
    return [
        Heading("1. Joint transforms (no DH table)"),
        _line(
            f"This robot has no DH table{where}, so the transforms are derived from its joints: "
            "T[i-1→i] = origin_i · M_i(q_i), M_i a rotation by q_i about axis_i (or a translation along it)."
        ),
        Table(tuple(Label(n, rf"\text{{{n}}}") for n in names), tuple(rows)),
    ]


def _section_links(robot: Robot, sc: SymbolicChain) -> list[Block]:
    n = robot.dof
    out: list[Block] = [Heading(f"2. Link transforms T[i-1→i], i = 1..{n}")]
    base = (
        "chain.base · dh.base: the robot's base, then DH frame 0 on it" if _has_dh_base(robot) else "the robot's base"
    )
    out.append(Math(_T("world", "0"), (rounded(sc.base),), _identity_note(sc.base, base)))
    for i, M in enumerate(sc.links, start=1):
        out.append(Math(_T(str(i - 1), str(i)), (rounded(M),), robot.joint_names[i - 1]))
    out.append(Math(_T(str(n), "tool"), (rounded(sc.tool),), _identity_note(sc.tool, robot.chain.tool_name)))
    return out


def _has_dh_base(robot: Robot) -> bool:
    return robot.dh is not None and not np.allclose(robot.dh.base, np.eye(4), rtol=0, atol=EXACT)


def _identity_note(M: Any, what: str) -> str:
    sp = load_sympy()
    return f"{what}: identity" if sp.eye(4) == M else what


def _section_fk(robot: Robot, sc: SymbolicChain) -> list[Block]:
    sp = load_sympy()
    n = robot.dof
    chain = " · ".join(_T(str(i - 1), str(i)).text for i in range(1, n + 1))
    T = rounded(sc.T)
    out: list[Block] = [
        Heading("3. Forward kinematics T[world→tool]"),
        _line(f"T[world→tool] = T[world→0] · {chain} · T[{n}→tool] = [R p; 0 1], with"),
    ]
    R = T[:3, :3]
    if pretty_width(R) <= WIDTH:
        out.append(Math(sp.Symbol("R"), (R,)))
    else:
        out += [Math(sp.Symbol(f"R_{i + 1}{j + 1}"), (R[i, j],)) for i in range(3) for j in range(3)]
    out += [Math(sp.Symbol(a), (T[k, 3],)) for k, a in enumerate("xyz")]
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


def _section_ik(robot: Robot) -> list[Block]:
    arm, why = robot.planar, robot.no_closed_form
    if arm is None:
        return [
            Heading("4. Inverse kinematics: no closed form"),
            _line(
                f"No closed form: {why}. robokin's closed form covers one yaw joint followed by three parallel "
                "pitch joints; for this arm inverse kinematics is numeric (iterative)."
            ),
        ]
    cf = closed_form(arm)
    v = cf.values
    syms = {s.name: s for s in v}

    def num(expr: Any) -> Any:
        return rounded(expr.xreplace({s: exact(val) for s, val in v.items()}))

    def show(s: Any, expr: Any, note: str = "") -> Math:
        n = num(expr)
        return Math(s, (expr,) if n == expr else (expr, n), note)

    def pairs(*names: str) -> list[Any]:
        return _pairs([(syms[k], v[syms[k]]) for k in names])

    same = [f" (ε₂ = {inline(s)})" for w, (s, _) in named_offsets(robot).items() if abs(w - arm.a2) < EXACT]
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
    out: list[Block] = [
        Heading("4. Closed-form inverse kinematics"),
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


def _section_numeric(robot: Robot, sc: SymbolicChain, q: Array) -> list[Block]:
    n = robot.dof
    deg = ", ".join(f"{math.degrees(v):.2f}" for v in q)
    out: list[Block] = [
        Heading("5. Numeric values at q"),
        _line(f"q = ({', '.join(f'{v:.6g}' for v in q)}) rad = ({deg})°"),
        Math(_T("world", "0"), (Numbers(sc.evaluate(q, sc.base)),)),
    ]
    for i, M in enumerate(sc.links, start=1):
        out.append(Math(_T(str(i - 1), str(i), of_q=True), (Numbers(sc.evaluate(q, M)),)))
    out.append(Math(_T(str(n), "tool"), (Numbers(sc.evaluate(q, sc.tool)),)))
    T = sc.evaluate(q)
    out.append(Math(_T("world", "tool", of_q=True), (Numbers(T),)))
    err = float(np.max(np.abs(T - robot.fk(q))))
    ok = "✓ equals" if err < 1e-9 else "✗ DIFFERS FROM"
    out.append(_line(f"{ok} robot.fk(q) (max difference {err:.1e})."))
    return out


def document(robot: Robot, q: Array | None) -> list[Block]:
    """Every section of ``robot``'s explanation, with the numeric one when joint values ``q`` are given."""
    sc = symbolic_chain(robot)
    blocks: list[Block] = _header(robot)
    blocks += _section_model(robot, sc) + _section_links(robot, sc) + _section_fk(robot, sc) + _section_ik(robot)
    if q is not None:
        blocks += _section_numeric(robot, sc, q)
    else:
        blocks.append(_line("(Give joint values q to evaluate every matrix there and check it against robot.fk.)"))
    return blocks
