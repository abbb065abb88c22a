"""Code generation from a :class:`~robokin.chain.Chain`: straight-line Python for FK and the Jacobian.

This module writes source code and compiles it (``exec``) when a robot's kernels are first needed;
nothing it produces is stored as a file. It holds the pieces every generator of robokin shares:

* :class:`Builder`, which emits assignments, folding constants and reusing identical expressions;
* :func:`walk`, the one walk along a chain: the frame after each joint and each joint's world axis
  and position, as expressions;
* :func:`jacobian_entries`, the geometric Jacobian from what :func:`walk` returns;
* :func:`exec_function`, which compiles one generated function.

:func:`compile_chain` makes the kernels ``robot.fk``, ``fk_frames`` and ``jacobian`` run;
:mod:`robokin.ik.lm_codegen` builds the numeric solver's kernel from the same pieces.

The chain's constant transforms are folded in at generation time: multiplications by 0 and 1
vanish, products of constants become one constant, and what is left is a short list of assignments
on the cosines and sines of the joint angles. The same generated function runs on Python floats (one
configuration, no NumPy overhead) and on NumPy arrays of any shape (a batch), so there is one code
path for one call and a million. This is what makes robokin's generic FK as fast as an FK written
by hand for one arm.
"""

from __future__ import annotations

import math
import re
import struct
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from robokin.chain import Chain

Expr = float | str  # a folded constant, or the name of a generated variable

Frame = tuple[list[list[Expr]], list[Expr]]  # (R 3x3, p 3)


class Builder:
    """Emits assignments, folding constants and reusing identical expressions."""

    def __init__(self) -> None:
        self.lines: list[str] = []
        self._seen: dict[str, str] = {}
        self._negated: dict[str, str] = {}  # name -> the variable it is the negation of

    def emit(self, code: str) -> str:
        name = self._seen.get(code)
        if name is None:
            name = f"t{len(self._seen)}"
            self._seen[code] = name
            self.lines.append(f"    {name} = {code}")
            if code.startswith("-") and code[1:].isidentifier():
                self._negated[name] = code[1:]
        return name

    def dot(self, pairs: Sequence[tuple[Expr, Expr]]) -> Expr:
        """The folded expression for ``sum(a * b for a, b in pairs)``."""
        const = 0.0
        terms: list[str] = []
        for a, b in pairs:
            if isinstance(a, float) and isinstance(b, float):
                const += a * b
                continue
            if isinstance(b, float):  # keep constants on the left
                a, b = b, a
            if a == 0.0:
                continue
            if isinstance(a, float) and b in self._negated:  # a * (-x) is (-a) * x, exactly
                a, b = -a, self._negated[b]
            if a == 1.0:
                terms.append(str(b))
            elif a == -1.0:
                terms.append(f"-{b}")
            elif isinstance(a, float):
                terms.append(f"{a!r} * {b}")
            else:
                terms.append(f"{a} * {b}")
        if not terms:
            return const
        if const != 0.0:
            terms.append(repr(const))
        if len(terms) == 1 and not terms[0].startswith("-") and " " not in terms[0]:
            return terms[0]
        return self.emit(" + ".join(terms))


def _const_frame(T: np.ndarray) -> Frame:
    return [[float(T[i, j]) for j in range(3)] for i in range(3)], [float(T[i, 3]) for i in range(3)]


def _compose(b: Builder, A: Frame, B: Frame) -> Frame:
    (Ra, pa), (Rb, pb) = A, B
    R = [[b.dot([(Ra[i][k], Rb[k][j]) for k in range(3)]) for j in range(3)] for i in range(3)]
    p = [b.dot([(Ra[i][k], pb[k]) for k in range(3)] + [(pa[i], 1.0)]) for i in range(3)]
    return R, p


def _motion(b: Builder, kind: str, axis: np.ndarray, i: int) -> Frame:
    """The joint's own motion ``M_i(q_i)`` as a frame of expressions (``c{i}``, ``s{i}`` or
    ``q{i}`` must be defined by the caller)."""
    u = [float(x) for x in axis]
    if kind == "prismatic":
        eye: list[list[Expr]] = [[1.0 if r == c else 0.0 for c in range(3)] for r in range(3)]
        return eye, [b.dot([(u[k], f"q{i}")]) for k in range(3)]
    return _rotation(b, u, f"c{i}", f"s{i}"), [0.0, 0.0, 0.0]


def _rotation(b: Builder, u: list[float], c: str, s: str) -> list[list[Expr]]:
    """The rotation about the unit axis ``u`` by the angle whose cosine and sine are ``c``, ``s``."""
    # Rodrigues: R = u u^T + c (I - u u^T) + s [u]x
    K = [[0.0, -u[2], u[1]], [u[2], 0.0, -u[0]], [-u[1], u[0], 0.0]]
    return [
        [
            b.dot(
                [
                    (u[r] * u[col], 1.0),
                    ((1.0 if r == col else 0.0) - u[r] * u[col], c),
                    (K[r][col], s),
                ]
            )
            for col in range(3)
        ]
        for r in range(3)
    ]


def flat(F: Frame) -> list[Expr]:
    """The 16 entries of the 4x4 matrix, row-major."""
    R, p = F
    return [*R[0], p[0], *R[1], p[1], *R[2], p[2], 0.0, 0.0, 0.0, 1.0]


def _cross(b: Builder, u: Sequence[Expr], v: Sequence[Expr]) -> list[Expr]:
    return [
        b.dot([(u[1], v[2]), (b.dot([(-1.0, u[2])]), v[1])]),
        b.dot([(u[2], v[0]), (b.dot([(-1.0, u[0])]), v[2])]),
        b.dot([(u[0], v[1]), (b.dot([(-1.0, u[1])]), v[0])]),
    ]


def exec_function(name: str, source: str, env: dict[str, Any] | None = None) -> Callable[..., tuple[Any, ...]]:
    """Compile the generated ``source``, which defines the function ``name``, with the names in
    ``env`` as its globals; the function, its source as its ``__doc__``."""
    namespace: dict[str, Any] = dict(env or {})
    exec(compile(source, f"<robokin {name}>", "exec"), namespace)  # noqa: S102 - our own generated code
    fn: Callable[..., tuple[Any, ...]] = namespace[name]
    fn.__doc__ = source
    return fn


#: a joint's (world axis, world position), each 3 expressions
Axis = tuple[list[Expr], list[Expr]]


def walk(
    b: Builder,
    chain: Chain,
    angle: Callable[[int], str] = "q{}".format,
    *,
    merge_parallel: bool = True,
    first: int = 0,
) -> tuple[list[Frame], list[Axis]]:
    """The one walk along ``chain``: the frames (the base, the frame after each joint, the tool)
    and each joint's (world axis, world position), as expressions of ``b``.

    Revolute joint ``i`` gets the lines ``c{i} = cos(angle(i))`` and ``s{i} = sin(angle(i))``;
    prismatic joint ``i`` reads the variable ``q{i}``, which the caller defines.

    With ``merge_parallel``, consecutive revolute joints about the same axis (no rotation in the
    origin between them, like the OMX's three pitch joints) rotate their frames by the sum of their
    angles: their frame is the group's first frame rotated by ``cos``/``sin`` of the running sum,
    which costs fewer operations than multiplying the rotations one by one. Without it, every joint
    composes its own rotation (what the numeric solver's kernel does, :mod:`robokin.ik.lm_codegen`).

    ``first`` is the index of the chain's first joint in the names (``q{first}``, ``c{first}``...):
    :func:`tool_frame` walks a chain's tail with it.
    """
    F = _const_frame(chain.base)
    frames = [F]
    axes: list[Axis] = []
    group: tuple[list[list[Expr]], tuple[float, ...], str] | None = None  # (R before, axis, angle)
    for i, j in enumerate(chain.joints, start=first):
        F = _compose(b, F, _const_frame(j.origin))
        R, p = F
        axes.append(([b.dot([(R[r][k], float(j.axis[k])) for k in range(3)]) for r in range(3)], p))
        u = tuple(float(x) for x in j.axis)
        if j.kind == "prismatic":
            group = None
            F = _compose(b, F, _motion(b, j.kind, j.axis, i))
        elif merge_parallel and group is not None and group[1] == u and np.array_equal(j.origin[:3, :3], np.eye(3)):
            total = b.emit(f"{group[2]} + {angle(i)}")
            c, s = b.emit(f"cos({total})"), b.emit(f"sin({total})")
            R0 = group[0]
            Rm = _rotation(b, list(u), c, s)
            R = [[b.dot([(R0[r][k], Rm[k][col]) for k in range(3)]) for col in range(3)] for r in range(3)]
            F = (R, p)
            group = (R0, u, total)
        else:
            b.lines.append(f"    c{i} = cos({angle(i)})\n    s{i} = sin({angle(i)})")
            group = (R, u, angle(i))
            F = _compose(b, F, _motion(b, j.kind, j.axis, i))
        frames.append(F)
    frames.append(_compose(b, F, _const_frame(chain.tool)))
    return frames, axes


def tool_frame(b: Builder, chain: Chain) -> Frame:
    """``T_world_tool`` alone, as expressions of ``b``: ``(base origin_1 M_1) (origin_2 M_2 ... tool)``.

    The tail after joint 1 is walked from the identity and joint 1's frame is applied once at the
    end, instead of carrying joint 1's rotation through every frame of the walk: for an arm whose
    tail moves in a plane (the OMX's three pitch joints), the tail's entries are a few planar terms
    and only the last product touches ``c0``, ``s0`` (what a closed form written by hand does).
    """
    if not chain.joints:
        return walk(b, chain)[0][-1]
    j = chain.joints[0]
    head = _compose(b, _const_frame(chain.base), _const_frame(j.origin))
    if j.kind == "revolute":
        b.lines.append("    c0 = cos(q0)\n    s0 = sin(q0)")
    head = _compose(b, head, _motion(b, j.kind, j.axis, 0))
    tail = Chain(chain.joints[1:], np.eye(4), chain.tool, chain.tool_name)
    return _compose(b, head, walk(b, tail, first=1)[0][-1])


def jacobian_entries(b: Builder, chain: Chain, frames: list[Frame], axes: list[Axis]) -> list[Expr]:
    """The 6 x n geometric Jacobian at the tool point, world frame, row-major, rows (vx, vy, vz,
    wx, wy, wz), from what :func:`walk` returned."""
    p_tool = frames[-1][1]
    cols: list[list[Expr]] = []
    for (z, p), j in zip(axes, chain.joints, strict=True):
        if j.kind == "prismatic":
            cols.append(list(z) + [0.0, 0.0, 0.0])
        else:
            lever = [b.dot([(p_tool[k], 1.0), (-1.0, p[k])]) for k in range(3)]
            cols.append(_cross(b, z, lever) + list(z))
    return [cols[c][r] for r in range(6) for c in range(chain.dof)]


_NAME = re.compile(r"[A-Za-z_]\w*")


def pruned(lines: list[str], outputs: list[Expr]) -> list[str]:
    """``lines`` (``"    name = expression"``, possibly several joined by newlines) without the
    assignments that no output needs, in their order."""
    need = {e for e in outputs if isinstance(e, str)}
    kept: list[str] = []
    for entry in reversed([one for line in lines for one in line.split("\n")]):
        name, _, code = entry.strip().partition(" = ")
        if name in need:
            kept.append(entry)
            need.update(_NAME.findall(code))
    return kept[::-1]


#: single calls of ``Robot.fk`` and of the closed-form ``Robot.ik`` before their generated code is
#: compiled (it takes milliseconds: a process that makes a few calls never pays for it)
WARM_CALLS = 50


def source_entries(outputs: list[Expr]) -> str:
    """The generated expressions ``outputs`` as the items of a tuple or call, comma-separated."""
    return ", ".join(repr(e) if isinstance(e, float) else e for e in outputs)


def _kernel(name: str, chain: Chain, body: Builder, outputs: list[Expr]) -> Callable[..., tuple[Any, ...]]:
    head = [f"def {name}(q, cos, sin):"] + [f"    q{i} = q[{i}]" for i in range(chain.dof)]
    ret = "    return (" + source_entries(outputs) + ",)"
    return exec_function(name, "\n".join(head + pruned(body.lines, outputs) + [ret]) + "\n")


#: revolute angles (rad) from this size on are reduced to (-pi, pi] before any kernel runs on them
#: (``Robot._reduced``): the kernels add the angles of parallel joints, and a sum of angles this
#: large rounds by more than 1e-12 rad (beyond 2**53, by whole radians)
REDUCE_BEYOND = 1e4


def _single(chain: Chain, body: Builder, outputs: list[Expr]) -> str:
    """The source of ``fk(q)``, a robot's single call (:meth:`CompiledChain.fk_single` compiles it):
    a list of n numbers, or a 1-D float64 ndarray of n, to its ``(4, 4)`` ndarray. Anything else,
    values whose sum of squares is not below ``REDUCE_BEYOND ** 2`` (a NaN or an infinity among
    them, or a value that must be reduced first) and values on which the arithmetic raises
    (TypeError, ValueError, OverflowError: text, a list of lists, the wrong count) go to
    ``general(q)``, the robot's checked path, which says what is wrong or reduces large angles; so
    does an array of another shape (a batch, at once).

    Without a frame more than the kinematics: ``math``'s functions and NumPy's constructor are bound
    as defaults (local lookups), and the 16 entries are packed as C doubles into a new ``bytearray``
    that the ``(4, 4)`` ndarray is made on (writable, aligned, its own buffer): a quarter faster
    than ``np.fromiter`` and a reshape, half of ``np.array``'s time."""
    n = chain.dof
    names = [f"q{i}" for i in range(n)]
    head = [
        "def fk(q, cos=cos, sin=sin, ndarray=ndarray, f8=f8, pack=pack, buffer=bytearray,",
        "       general=general, list=list):",
        "    t = type(q)",
        "    if t is list:",
        "        v = q",
        "    elif t is ndarray and q.ndim == 1 and q.dtype is f8:  # not tolist() of a batch",
        "        v = q.tolist()",
        "    else:",
        "        return general(q)",
        "    try:",
        f"        {', '.join(names)}{',' if n == 1 else ''} = v" if n else "        () = v",
        f"        if {' + '.join(f'{v} * {v}' for v in names) or '0.0'} < {REDUCE_BEYOND**2!r}:",
    ]
    lines = ["        " + line for line in pruned(body.lines, outputs)]
    ret = [
        "            return ndarray((4, 4), f8, buffer(pack(" + source_entries(outputs) + ")))",
        "    except (TypeError, ValueError, OverflowError):",
        "        pass",
        "    return general(q)",
    ]
    return "\n".join(head + lines + ret) + "\n"


@dataclass(frozen=True)
class CompiledChain:
    """Generated kernels. Each takes ``(q, cos, sin)``: a sequence of the n joint values (floats,
    or arrays of one shape) and the cosine and sine functions to use on them (``math``'s or
    NumPy's).

    ``fk`` returns the 16 entries of ``T_world_tool`` (row-major); ``frames`` returns 16 entries
    per frame for the base, each joint's child frame and the tool; ``fk_jacobian`` returns
    ``fk``'s 16 entries then the 6 x n geometric Jacobian, row-major, rows (vx, vy, vz, wx, wy, wz)
    in the world frame at the tool point.
    """

    fk: Callable[..., tuple[Any, ...]]
    frames: Callable[..., tuple[Any, ...]]
    fk_jacobian: Callable[..., tuple[Any, ...]]
    #: the source of :meth:`fk_single`'s function
    fk_single_source: str

    def fk_single(self, general: Callable[[object], Any]) -> Callable[[object], Any]:
        """A robot's single FK call (see :func:`_single`), falling back on ``general`` for anything
        but n finite numbers. Compiling it takes some milliseconds: ``Robot.fk`` asks for it only
        after a few single calls, so a process that makes one never pays for it."""
        env = {
            "cos": math.cos,
            "sin": math.sin,
            "ndarray": np.ndarray,
            "f8": np.dtype(np.float64),
            "pack": struct.Struct(f"{4 * 4}d").pack,
            "general": general,
        }
        return exec_function("fk", self.fk_single_source, env)


def compile_chain(chain: Chain) -> CompiledChain:
    """The kernels of ``chain`` (each from its own walk, so that each keeps only what it needs)."""
    b = Builder()
    tool = flat(tool_frame(b, chain))
    fk = _kernel("fk", chain, b, tool)
    fk_single_source = _single(chain, b, tool)

    b = Builder()
    frames, _ = walk(b, chain)
    frames_fn = _kernel("frames", chain, b, [e for F in frames for e in flat(F)])

    b = Builder()
    frames, axes = walk(b, chain)
    fkj = _kernel("fk_jacobian", chain, b, flat(frames[-1]) + jacobian_entries(b, chain, frames, axes))
    return CompiledChain(fk, frames_fn, fkj, fk_single_source)


#: rows per chunk when a kernel runs on a batch: small enough that temporaries stay in cache
CHUNK = 8192


def evaluate(kernel: Callable[..., tuple[Any, ...]], q: np.ndarray, width: int, skip: int = 0) -> np.ndarray:
    """Run ``kernel`` on the rows of ``q (N, n)``; return its outputs from ``skip`` on, ``(N, width)``.

    The batch is cut into chunks so that the temporaries of the straight-line code stay small.
    """
    N = q.shape[0]
    out = np.empty((N, width))
    for start in range(0, N, CHUNK):
        qT = q[start : start + CHUNK].T
        e = kernel(qT, np.cos, np.sin)
        o = out[start : start + CHUNK]
        for k in range(width):
            o[:, k] = e[skip + k]
    return out
