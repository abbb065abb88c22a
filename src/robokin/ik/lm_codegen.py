"""Code generation for the numeric solver: straight-line Python for the pieces of a Levenberg-Marquardt step.

This module writes source code and compiles it when a robot's solver first needs it (nothing is
stored as a file). For one robot and one task it writes:

* :func:`evaluation_lines` / :func:`evaluator`: from ``q`` and the target, the tool pose and
  geometric Jacobian (the expressions of :mod:`robokin.chain_codegen`, made by its walker on the
  chain with its constants snapped, :func:`snapped`, and with like terms collected), the cost
  ``E = |e|^2 / 2`` of the weighted residual ``e``, the position error (m), the angle error (rad),
  ``A = J^T J`` (upper triangle, row by row) and ``g = J^T e``. Row weights and the structural
  zeros of the Jacobian are folded in, equal Jacobian entries (parallel axes) share their
  products, and expressions the task does not use are dropped;
* :func:`ldl_lines` / :func:`ldl_solver`: the ``n x n`` LDL^T solve of ``(A + lam I) x = g``.

:mod:`robokin.ik.lm_loop_codegen` builds a whole Levenberg-Marquardt start from these lines, on floats.
The evaluator and the solver also run, in their ``vector`` form, on NumPy arrays (one value per
target) with the same expressions in the same order, so a batch follows looped single solves: the
same success, answers within about 1e-12 (NumPy's SIMD kernels and ``math`` may differ in the last bit).
The residuals are those of :mod:`robokin.ik.residual`, written out.

The chain walker, the builder and the exec helper are :mod:`robokin.chain_codegen`'s, so that the
solver's kernel has exactly the structure of ``robot.fk``'s (each joint composed on its own, without
merging parallel axes).
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Sequence
from dataclasses import replace
from typing import Any

import numpy as np

from robokin.chain import Chain
from robokin.chain_codegen import Builder, Expr, exec_function, flat, jacobian_entries, walk
from robokin.ik.residual import SIN_EPS, TAU, near_pi_axis

Fn = Callable[..., tuple[Any, ...]]

#: constants this close to 0 or +-1 are taken as exactly that in the solver's own kernel
SNAP = 1e-15


def _snap(a: np.ndarray) -> np.ndarray:
    """``a`` with entries within :data:`SNAP` of 0 or +-1 set to exactly that (the rounding of
    ``cos(pi / 2)`` in a DH table), so that the builder folds them away."""
    out = a.copy()
    for v in (0.0, 1.0, -1.0):
        out[np.abs(a - v) < SNAP] = v
    return out


def snapped(chain: Chain) -> Chain:
    """``chain`` with :func:`_snap` applied to every constant transform and axis: the same
    kinematics to within 1e-15 relative, with fewer operations."""
    joints = tuple(replace(j, origin=_snap(j.origin), axis=_snap(j.axis)) for j in chain.joints)
    return Chain(joints, _snap(chain.base), _snap(chain.tool), chain.tool_name)


class _Folding(Builder):
    """The expression builder of :mod:`robokin.chain_codegen`, also collecting like terms, so that
    ``x - x`` vanishes and ``-(-x)`` is ``x`` (DH chains and tool frames at a joint's origin give
    many of both)."""

    def __init__(self) -> None:
        super().__init__()
        self.neg: dict[str, str] = {}  # variable -> the variable it is minus

    def _plain(self, v: str) -> tuple[str, float]:
        sign = 1.0
        while v in self.neg:
            v, sign = self.neg[v], -sign
        return v, sign

    def dot(self, pairs: Sequence[tuple[Expr, Expr]]) -> Expr:
        const = 0.0
        coef: dict[str, float] = {}
        for a, b in pairs:
            if isinstance(a, float) and isinstance(b, float):
                const += a * b
                continue
            if isinstance(b, float):
                a, b = b, a
            assert isinstance(b, str)
            if isinstance(a, float):
                if a == 0.0:
                    continue
                v, sign = self._plain(b)
                coef[v] = coef.get(v, 0.0) + sign * a
            else:
                (x, sx), (y, sy) = self._plain(a), self._plain(b)
                key = f"{x} * {y}" if x <= y else f"{y} * {x}"
                coef[key] = coef.get(key, 0.0) + sx * sy
        terms = []
        for v, k in coef.items():
            if k == 0.0:
                continue
            terms.append(v if k == 1.0 else (f"-{v}" if k == -1.0 else f"{k!r} * {v}"))
        if not terms:
            return const
        if const != 0.0:
            terms.append(repr(const))
        if len(terms) == 1 and " " not in terms[0]:
            if not terms[0].startswith("-"):
                return terms[0]
            name = self.emit(terms[0])
            self.neg[name] = terms[0][1:]
            return name
        return self.emit(" + ".join(terms))


def kernel_source(
    chain: Chain, qsrc: Callable[[int], str] = "q[{}]".format
) -> tuple[list[str], list[Expr], list[Expr]]:
    """Assignments computing the tool pose and Jacobian of ``chain`` from ``q`` (the expressions
    of the ``fk_jacobian`` kernel, on the :func:`snapped` chain), the 16 entries of
    ``T_world_tool`` and the 6 x n Jacobian entries (row-major), each a variable name or a
    constant. ``qsrc(i)`` is the source of joint ``i``'s value (default ``q[i]``)."""
    chain = snapped(chain)
    b = _Folding()
    frames, axes = walk(b, chain, qsrc, merge_parallel=False)
    jac = jacobian_entries(b, chain, frames, axes)
    head = [f"    q{i} = {qsrc(i)}" for i, j in enumerate(chain.joints) if j.kind == "prismatic"]
    return head + b.lines, flat(frames[-1]), jac


_NAME = re.compile(r"\b[a-z]\w*\b")


def _prune(lines: list[str]) -> list[str]:
    """Drop assignments whose variable nothing after them reads (one name per line, ``x = ...``;
    lines of several statements are kept)."""
    used: set[str] = set()
    kept: list[str] = []
    for line in reversed(lines):
        parts = line.strip().split(" = ", 1)
        if len(parts) == 2 and _NAME.fullmatch(parts[0]) and "\n" not in line:
            if parts[0] not in used:
                continue
            used.discard(parts[0])
        used.update(_NAME.findall(line))
        kept.append(line)
    return kept[::-1]


def _src(e: Expr) -> str:
    return repr(e) if isinstance(e, float) else e


def _product(x: Expr, y: Expr) -> Expr | None:
    """``x * y`` as source, folded; None when it is 0."""
    if x == 0.0 or y == 0.0:
        return None
    if isinstance(x, float) and isinstance(y, float):
        return x * y
    if isinstance(x, float) or isinstance(y, float):
        k, v = (x, y) if isinstance(x, float) else (y, x)
        return v if k == 1.0 else f"{k!r} * {v}"
    return f"{x} * {y}" if x <= y else f"{y} * {x}"


class _Sums:
    """Emits dot products of Jacobian columns, reusing partial sums that repeat (parallel axes
    give equal orientation entries)."""

    def __init__(self, lines: list[str]) -> None:
        self.lines = lines
        self.seen: dict[str, str] = {}

    def dot(self, pairs: Sequence[tuple[Expr, Expr]], share: bool = True) -> str:
        terms = [p for p in (_product(x, y) for x, y in pairs) if p is not None]
        if not terms:
            return "0.0"
        const = sum(t for t in terms if isinstance(t, float))
        body = " + ".join(t for t in terms if isinstance(t, str))
        if not body:
            return repr(const)
        if share and " + " in body:
            name = self.seen.get(body)
            if name is None:
                name = self.seen[body] = f"u{len(self.seen)}"
                self.lines.append(f"    {name} = {body}")
            body = name
        return body if const == 0.0 else f"{body} + {const!r}"


_POSE = """\
    T00, T01, T02, T10, T11, T12, T20, T21, T22 = t[3], t[4], t[5], t[6], t[7], t[8], t[9], t[10], t[11]
    m00 = T00 * {r00} + T01 * {r01} + T02 * {r02}
    m01 = T00 * {r10} + T01 * {r11} + T02 * {r12}
    m02 = T00 * {r20} + T01 * {r21} + T02 * {r22}
    m10 = T10 * {r00} + T11 * {r01} + T12 * {r02}
    m11 = T10 * {r10} + T11 * {r11} + T12 * {r12}
    m12 = T10 * {r20} + T11 * {r21} + T12 * {r22}
    m20 = T20 * {r00} + T21 * {r01} + T22 * {r02}
    m21 = T20 * {r10} + T21 * {r11} + T22 * {r12}
    m22 = T20 * {r20} + T21 * {r21} + T22 * {r22}
    vx = m21 - m12
    vy = m02 - m20
    vz = m10 - m01
    cc = (m00 + m11 + m22 - 1.0) * 0.5
    ss = 0.5 * sqrt(vx * vx + vy * vy + vz * vz)
    {eo} = atan2(ss, cc)
"""
_POSE_SCALAR = """\
    if ss >= SIN_EPS or cc > 0.0:
        kk = {eo} / (2.0 * ss) if ss >= SIN_EPS else 0.5 + {eo} * {eo} / 12.0
        e3 = kk * vx
        e4 = kk * vy
        e5 = kk * vz
    else:
        ax, ay, az = near_pi_axis((m00, m01, m02, m10, m11, m12, m20, m21, m22), cc, (vx, vy, vz))
        e3 = {eo} * ax
        e4 = {eo} * ay
        e5 = {eo} * az
"""
_POSE_VECTOR = """\
    big = ss >= SIN_EPS
    with errstate(divide="ignore", invalid="ignore"):
        kk = where(big, {eo} / (2.0 * ss), 0.5 + {eo} * {eo} / 12.0)
    e3 = kk * vx
    e4 = kk * vy
    e5 = kk * vz
    fix_pi(~big & (cc <= 0.0), (m00, m01, m02, m10, m11, m12, m20, m21, m22), cc, (vx, vy, vz), {eo}, (e3, e4, e5))
"""


def _fix_pi(sel: np.ndarray, m: Sequence[np.ndarray], c: np.ndarray, v: Sequence[np.ndarray], eo: np.ndarray,
            e: Sequence[np.ndarray]) -> None:  # fmt: skip
    """The vector twin of the ``near_pi_axis`` branch: patch ``e`` in place where ``sel`` (rare)."""
    for i in np.flatnonzero(sel).tolist():
        ax, ay, az = near_pi_axis([float(x[i]) for x in m], float(c[i]), [float(x[i]) for x in v])
        th = float(eo[i])
        e[0][i], e[1][i], e[2][i] = th * ax, th * ay, th * az


def evaluation_lines(
    chain: Chain,
    mask: str,
    weight: float,
    pitch0: float,
    pitch_row: Sequence[float] | None,
    vector: bool,
    qsrc: Callable[[int], str] = "q[{}]".format,
    out: tuple[str, str, str] = ("E", "ep", "eo"),
) -> tuple[list[str], list[str], list[str]]:
    """The body of an evaluation at ``q`` (joint ``i`` read from ``qsrc(i)``) for target ``t``,
    in two parts: lines computing the cost, position and angle errors (named ``out``) and the
    residuals ``e0 ..``, then lines computing ``A`` and ``g``; and the names of ``A``'s upper
    triangle and of ``g``. Unused expressions are dropped."""
    n = chain.dof
    E, ep, eo = out
    lines, T, jac = kernel_source(chain, qsrc)
    w = repr(weight)
    lines.append(f"    px = t[0] - {_src(T[3])}\n    py = t[1] - {_src(T[7])}\n    pz = t[2] - {_src(T[11])}")
    lines.append(f"    e0 = px * {w}\n    e1 = py * {w}\n    e2 = pz * {w}")
    rows: list[tuple[float, list[Expr]]] = [(weight, jac[r * n : (r + 1) * n]) for r in range(3)]
    if mask == "pose":
        names = ("r00", "r01", "r02", "r10", "r11", "r12", "r20", "r21", "r22")
        where = (0, 1, 2, 4, 5, 6, 8, 9, 10)
        fill = {k: _src(T[i]) for k, i in zip(names, where, strict=True)} | {"eo": eo}
        lines.append(_POSE.format(**fill).rstrip("\n"))
        lines.append((_POSE_VECTOR if vector else _POSE_SCALAR).format(eo=eo).rstrip("\n"))
        rows += [(1.0, jac[r * n : (r + 1) * n]) for r in range(3, 6)]
    elif mask == "position+pitch":
        assert pitch_row is not None
        p = " + ".join([repr(pitch0)] + [f"{r!r} * {qsrc(i)}" for i, r in enumerate(pitch_row)])
        lines.append(f"    dp = t[3] - ({p})")
        if vector:
            lines.append("    e3 = where((dp > -PI) & (dp <= PI), dp, PI - mod(PI - dp, TAU))")
        else:
            lines.append("    e3 = dp if -PI < dp <= PI else PI - (PI - dp) % TAU")
        lines.append(f"    {eo} = abs(e3)")
        rows.append((1.0, [float(r) for r in pitch_row]))
    else:
        lines.append(f"    {eo} = 0.0 * px" if vector else f"    {eo} = 0.0")
    m = len(rows)
    lines.append(f"    {E} = 0.5 * (" + " + ".join(f"e{r} * e{r}" for r in range(m)) + ")")
    lines.append(f"    {ep} = sqrt(px * px + py * py + pz * pz)")
    lines.append("    # normal equations")
    # weighted Jacobian entries; a weight of 1 keeps the kernel's own (possibly shared) names
    J: list[list[Expr]] = []
    for r, (wr, entries) in enumerate(rows):
        row: list[Expr] = []
        for c, x in enumerate(entries):
            if isinstance(x, float) or wr == 1.0:
                row.append(x * wr if isinstance(x, float) else x)
            else:
                lines.append(f"    j{r}_{c} = {x} * {wr!r}")
                row.append(f"j{r}_{c}")
        J.append(row)
    sums = _Sums(lines)
    outs = []
    for a in range(n):
        for b in range(a, n):
            # position rows and orientation rows summed apart, so that equal orientation parts repeat
            parts = [
                sums.dot([(J[r][a], J[r][b]) for r in range(3)]),
                sums.dot([(J[r][a], J[r][b]) for r in range(3, m)]),
            ]
            lines.append(f"    a{a}_{b} = {' + '.join(p for p in parts if p != '0.0') or '0.0'}")
            outs.append(f"a{a}_{b}")
    for a in range(n):
        lines.append(f"    g{a} = {sums.dot([(J[r][a], f'e{r}') for r in range(m)], share=False)}")
        outs.append(f"g{a}")
    kept = _prune([*lines, f"    return ({E}, {ep}, {eo}, " + ", ".join(outs) + ",)"])[:-1]
    cut = kept.index("    # normal equations")
    return kept[:cut], kept[cut + 1 :], outs


def environment(vector: bool) -> dict[str, Any]:
    """The names generated code reads (the functions of ``math``, or NumPy's for ``vector``)."""
    env: dict[str, Any] = {"SIN_EPS": SIN_EPS, "TAU": TAU, "PI": math.pi, "near_pi_axis": near_pi_axis}
    if vector:
        env |= {"sqrt": np.sqrt, "atan2": np.arctan2, "where": np.where, "mod": np.mod, "abs": np.abs}
        env |= {"errstate": np.errstate, "fix_pi": _fix_pi, "cos": np.cos, "sin": np.sin}
    else:
        env |= {"sqrt": math.sqrt, "atan2": math.atan2, "cos": math.cos, "sin": math.sin}
    return env


def evaluator(
    chain: Chain,
    mask: str,
    weight: float,
    pitch0: float,
    pitch_row: Sequence[float] | None,
    vector: bool,
) -> Fn:
    """``f(q, t) -> (E, position error, angle error, A upper triangle..., g...)``.

    ``q`` is a sequence of the n joint values; ``t`` the target (position, then the rotation
    row-major for ``"pose"`` or the pitch for ``"position+pitch"``). With ``vector`` every value is
    an array over targets.
    """
    head, normal, outs = evaluation_lines(chain, mask, weight, pitch0, pitch_row, vector)
    ret = "    return (E, ep, eo, " + ", ".join(outs) + ",)"
    return exec_function(
        "evaluate", "\n".join(["def evaluate(q, t):", *head, *normal, ret]) + "\n", environment(vector)
    )


def ldl_lines(n: int, a: Callable[[int, int], str], g: Callable[[int], str], out: str) -> list[str]:
    """Lines solving ``(A + lam I) x = g`` by LDL^T into ``{out}0 ..``; ``a(i, j)`` (``i <= j``)
    and ``g(i)`` are the sources of the entries."""
    lines = []
    for j in range(n):
        # d_j = A_jj + lam - sum_k L_jk^2 d_k;  L_ij = (A_ij - sum_k L_ik L_jk d_k) / d_j
        acc = "".join(f" - L{j}_{k} * L{j}_{k} * P{k}" for k in range(j))
        lines.append(f"    P{j} = {a(j, j)} + lam{acc}")
        for i in range(j + 1, n):
            acc = "".join(f" - L{i}_{k} * L{j}_{k} * P{k}" for k in range(j))
            lines.append(f"    L{i}_{j} = ({a(j, i)}{acc}) / P{j}")
    for i in range(n):  # L y = g
        acc = "".join(f" - L{i}_{k} * Y{k}" for k in range(i))
        lines.append(f"    Y{i} = {g(i)}{acc}")
    for i in reversed(range(n)):  # D L^T x = y
        acc = "".join(f" - L{k}_{i} * {out}{k}" for k in range(i + 1, n))
        lines.append(f"    {out}{i} = Y{i} / P{i}{acc}")
    return lines


def upper_index(n: int) -> dict[tuple[int, int], int]:
    """Position of ``A_ij`` (either order) in the upper triangle, row by row."""
    index = {}
    k = 0
    for i in range(n):
        for j in range(i, n):
            index[i, j] = index[j, i] = k
            k += 1
    return index


def ldl_solver(n: int) -> Fn:
    """``f(ag, lam) -> x`` solving ``(A + lam I) x = g`` by LDL^T; ``ag`` holds the upper triangle
    of the symmetric ``A`` row by row, then ``g`` (as :func:`evaluator` returns them from index 3
    on)."""
    index = upper_index(n)
    na = n * (n + 1) // 2
    lines = ["def solve(ag, lam):", *ldl_lines(n, lambda i, j: f"ag[{index[i, j]}]", lambda i: f"ag[{na + i}]", "x")]
    lines.append("    return (" + ", ".join(f"x{i}" for i in range(n)) + ",)")
    return exec_function("solve", "\n".join(lines) + "\n")
