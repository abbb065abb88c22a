"""Signed distances between convex collision primitives: exact, vectorised, pure NumPy.

Every function works on a whole batch at once (any leading shape) and returns a :class:`Distance`:
the signed distance (> 0 the gap, < 0 minus the penetration depth, the shortest translation that
separates the shapes) and a witness point on each shape.

How each pair is computed. Every shape is a *core* (a point, a segment, a box or a cylinder) swept
by a radius (a sphere is a point swept by its radius, a capsule a segment swept by its radius), so
the distance of two shapes is the distance of their cores minus both radii, and their penetration
depth the depth of their cores plus both radii.

=====================  ================================================  =====================================
cores                  separated                                         cores overlapping
=====================  ================================================  =====================================
point/segment pairs    closest points of two segments (closed form)      depth 0 (segments are flat)
box - point/segment    the segment's distance to the box: a convex,      separating axes: the box's faces and
                       piecewise quadratic function of the segment's     the segment x the box's edges (exact)
                       parameter, minimised exactly
box - box              the 12 edges of one box against the other box     15 separating axes (exact)
                       and the 8 vertices of the other against the first
cylinder - point       closed form                                       closed form
cylinder - segment     Newton's method on the convex distance along      separating axes, plus the cylinders'
                       the segment (bracketed)                           curved families of normals sampled
cylinder - box         box edges against the cylinder (as above), the    and refined together (about 1e-9 m);
                       cylinder's support against the box faces          rim-rim axes of two cylinders by
cylinder - cylinder    side-side, cap-support, rim-side line, rim-rim    Newton's method on the rims'
                       pairs (Newton); each certified by the separation  stationary points; overlaps under
                       along the found direction, else GJK (1e-10 m)     1e-5 m confirmed by GJK
=====================  ================================================  =====================================

When the cores overlap, the witness points come from the separated algorithm run once more with
shape B moved out along the separating direction by the depth: the two then touch, and their touching
point, moved back, gives both points.

The cylinders' curved families of normals are great circles of directions (those perpendicular to
a cylinder's axis, a segment's or a box's edge); every local minimum the samples show is refined,
and starts that cannot beat the least overlap found so far (by the overlap's Lipschitz bound) are
dropped as the brackets shrink. Pairs whose cores surely overlap (a point of one axis inside the
other shape) go to the penetration path without the separated features.

Internally vectors are stored component first, ``(3, N)``, and rotations ``(3, 3, N)``, so every
operation is plain arithmetic on contiguous arrays.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robokin import accel
from robokin.geometry import Array

Mask = NDArray[np.bool_]

__all__ = ["Distance", "halfspace_distance", "pair_distance"]

KINDS = ("sphere", "capsule", "cylinder", "box")

#: below this core distance (m) the cores count as touching and the penetration path runs
_TOUCH = 1e-10
#: overlaps found by separating axes below this (m) are confirmed by GJK (see _solve)
_UNSURE = 1e-5
#: the GJK stopping gap (m): the distance is within this of the truth
_GJK_TOL = 1e-10
_GJK_ITERS = 64
#: pairs processed at once in the heavy paths (bounded memory, cache-friendly)
_CHUNK = 8192
#: angles sampled on each curved family of normals (over half a turn), then refined
_CIRCLE_SAMPLES = 16
#: angles sampled on each rim of two cylinders for their rim-rim axes (over half a turn)
_SAMPLES = 8
#: the curved families' minima: the final bracket (rad)
_ZOOM_TOL = 5e-7
#: Newton steps of the segment - cylinder minimisation
_NEWTON_ITERS = 14
#: rim-rim axes refined by Newton's method from the best sampled ones
_RIM_STARTS = 3


class Distance(NamedTuple):
    """The signed distance of two shapes and their witness points.

    Attributes
    ----------
    distance : (...,) array
        Signed, m: > 0 the gap between the shapes, < 0 minus the penetration depth.
    point_a : (..., 3) array
        World: the point of A nearest B (when overlapping: A's deepest point inside B).
    point_b : (..., 3) array
        World: the point of B nearest A (when overlapping: B's deepest point inside A).
    """

    distance: Array
    point_a: Array
    point_b: Array


# ---------------------------------------------------------------------------------- vector helpers
def _dot(a: Array, b: Array) -> Array:
    out: Array = a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
    return out


def _cross(a: Array, b: Array) -> Array:
    return np.stack((a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]))


def _norm(a: Array) -> Array:
    out: Array = np.sqrt(_dot(a, a))
    return out


def _rot(R: Array, v: Array) -> Array:
    """``R @ v`` for ``R`` (3, 3, ...) and ``v`` (3, ...)."""
    out: Array = R[:, 0] * v[0] + R[:, 1] * v[1] + R[:, 2] * v[2]
    return out


def _rot_t(R: Array, v: Array) -> Array:
    """``R.T @ v`` for ``R`` (3, 3, ...) and ``v`` (3, ...)."""
    out: Array = R[0] * v[0] + R[1] * v[1] + R[2] * v[2]
    return out


def _sgn(x: Array) -> Array:
    """Sign with sign(0) = +1."""
    out: Array = np.where(x < 0.0, -1.0, 1.0)
    return out


def _unit(a: Array, fallback: Array) -> Array:
    """``a / |a|``, or ``fallback`` where ``|a|`` is (nearly) zero."""
    n = _norm(a)
    ok = n > 1e-300
    out: Array = np.where(ok, a / np.where(ok, n, 1.0), fallback)
    return out


def _perp(a: Array) -> Array:
    """A unit vector perpendicular to ``a`` (3, ...): ``a`` crossed with its least aligned axis."""
    ax = np.abs(a)
    e = np.zeros_like(a)
    ix = (ax[0] <= ax[1]) & (ax[0] <= ax[2])
    iy = ~ix & (ax[1] <= ax[2])
    e[0] = ix
    e[1] = iy
    e[2] = ~ix & ~iy
    c = _cross(a, e)
    return _unit(c, np.broadcast_to(np.array([1.0, 0.0, 0.0]).reshape((3,) + (1,) * (a.ndim - 1)), a.shape))


def _x(a: Array, nd: int) -> Array:
    """``a`` with ``nd`` trailing axes added (to broadcast against feature axes)."""
    return a.reshape(a.shape + (1,) * nd) if nd else a


# ---------------------------------------------------------------------------------- cores
class _Core(NamedTuple):
    """A shape without its swept radius, component first.

    kind: "point", "segment", "box" or "cylinder"; c (3, N) centre; R (3, 3, N) rotation (axis k is
    ``R[:, k]``, segments and cylinders along axis 2); h (3, N) box half extents, or (radius, 0,
    half length) for a cylinder, (0, 0, half length) for a segment; r (N,) the radius swept round
    the core (sphere, capsule) or 0.
    """

    kind: str
    c: Array
    R: Array
    h: Array
    r: Array

    def take(self, idx: NDArray[np.intp] | NDArray[np.bool_]) -> _Core:
        return _Core(self.kind, self.c[:, idx], self.R[:, :, idx], self.h[:, idx], self.r[idx])

    def moved(self, t: Array) -> _Core:
        return _Core(self.kind, self.c + t, self.R, self.h, self.r)


SepFn = Callable[[_Core, _Core], tuple[Array, Array, Array]]

_CORE_KIND = {"sphere": "point", "capsule": "segment", "box": "box", "cylinder": "cylinder"}


def _core(kind: str, half: Array, R: Array, p: Array) -> _Core:
    """The core of a shape from its ``half`` (3, N), rotation (3, 3, N) and position (3, N)."""
    z = np.zeros_like(half[0])
    if kind == "sphere":
        return _Core("point", p, R, np.stack((z, z, z)), half[0])
    if kind == "capsule":
        return _Core("segment", p, R, np.stack((z, z, half[1])), half[0])
    if kind == "cylinder":
        return _Core("cylinder", p, R, np.stack((half[0], z, half[1])), z)
    return _Core("box", p, R, half, z)


def _extent(k: _Core, u: Array) -> Array:
    """Half the width of the core along ``u`` (3, N, ...): ``h(u) - c . u`` (not counting ``r``)."""
    nd = u.ndim - 2
    if k.kind == "point":
        return np.zeros(u.shape[1:])
    if k.kind == "box":
        out = np.zeros(u.shape[1:])
        for j in range(3):
            out = out + _x(k.h[j], nd) * np.abs(_dot(_x(k.R[:, j], nd), u))
        return out
    au = _dot(_x(k.R[:, 2], nd), u)
    if k.kind == "segment":
        res: Array = _x(k.h[2], nd) * np.abs(au)
        return res
    side = _norm(_cross(_x(k.R[:, 2], nd), u))  # not sqrt(u.u - au^2): exact near the axis
    res = _x(k.h[2], nd) * np.abs(au) + _x(k.h[0], nd) * side
    return res


def _support(k: _Core, u: Array) -> Array:
    """The core's point farthest along ``u`` (3, N), ties broken towards the centre."""
    if k.kind == "point":
        return k.c
    if k.kind == "box":
        out: Array = k.c
        for j in range(3):
            aj = k.R[:, j]
            out = out + (k.h[j] * np.sign(_dot(aj, u))) * aj
        return out
    a = k.R[:, 2]
    au = _dot(a, u)
    out = k.c + (k.h[2] * np.sign(au)) * a
    if k.kind == "segment":
        return out
    w = u - au * a
    w = w - _dot(a, w) * a  # once more: w is tiny when u is nearly along the axis
    wn = _norm(w)
    ok = wn > 1e-9 * (_norm(u) + 1e-300)
    res: Array = out + w * (k.h[0] * np.where(ok, 1.0, 0.0) / np.where(ok, wn, 1.0))
    return res


# ---------------------------------------------------------------------------------- kernels
def _seg_seg(p1: Array, d1: Array, p2: Array, d2: Array) -> tuple[Array, Array]:
    """Parameters ``s, t`` in [0, 1] of the closest points of ``p1 + s d1`` and ``p2 + t d2``.

    Ericson's closed form (Real-Time Collision Detection, 5.1.9), branch-free, safe for points
    (zero ``d``) and parallel segments.
    """
    r = p1 - p2
    a = _dot(d1, d1)
    e = _dot(d2, d2)
    f = _dot(d2, r)
    c = _dot(d1, r)
    b = _dot(d1, d2)
    a_ok = a > 1e-30
    e_ok = e > 1e-30
    a_s = np.where(a_ok, a, 1.0)
    e_s = np.where(e_ok, e, 1.0)
    denom = a * e - b * b
    gen = denom > 1e-14 * a * e
    s = np.where(gen, np.clip((b * f - c * e) / np.where(gen, denom, 1.0), 0.0, 1.0), 0.0)
    t = (b * s + f) / e_s
    s = np.where(t < 0.0, np.clip(-c / a_s, 0.0, 1.0), np.where(t > 1.0, np.clip((b - c) / a_s, 0.0, 1.0), s))
    t = np.clip(t, 0.0, 1.0)
    # degenerate segments (points)
    s = np.where(a_ok, np.where(e_ok, s, np.clip(-c / a_s, 0.0, 1.0)), 0.0)
    t = np.where(e_ok, np.where(a_ok, t, np.clip(f / e_s, 0.0, 1.0)), 0.0)
    return s, t


def _seg_box(p0: Array, d: Array, h: Array) -> tuple[Array, Array, Array]:
    """Closest points of the segment ``p0 + t d`` (t in [0, 1]) and the box ``|x_k| <= h_k``.

    ``p0, d, h``: (3, ...), in the box's frame. ``g(t)``, the squared distance of the segment's
    point to the box, is convex and piecewise quadratic with a continuous, piecewise linear
    derivative; its minimum is found exactly between the two breakpoints where the derivative
    changes sign. Returns ``(q, b, d2)``: the segment's point, the box's point, the squared distance.
    """
    inv = np.where(np.abs(d) > 1e-300, 1.0 / np.where(np.abs(d) > 1e-300, d, 1.0), 0.0)
    tb = np.concatenate(
        (
            np.zeros((1,) + p0.shape[1:]),
            np.ones((1,) + p0.shape[1:]),
            np.clip((-h - p0) * inv, 0.0, 1.0),
            np.clip((h - p0) * inv, 0.0, 1.0),
        )
    )  # (8, ...)

    def slope(t: Array) -> Array:
        out = np.zeros(t.shape)
        for k in range(3):
            x = p0[k] + t * d[k]
            out = out + (x - np.clip(x, -h[k], h[k])) * d[k]
        return out

    g = slope(tb)  # (8, ...) non-decreasing in t
    neg = g <= 0.0
    t_lo = np.max(np.where(neg, tb, -1.0), axis=0)
    t_hi = np.min(np.where(~neg, tb, 2.0), axis=0)
    g_lo = np.max(np.where(neg, g, -np.inf), axis=0)  # g is monotone: its largest value <= 0 is at t_lo
    g_hi = np.min(np.where(~neg, g, np.inf), axis=0)
    # t_lo = -1: g > 0 already at t = 0, so t* = 0; t_hi = 2: g <= 0 up to t = 1, so t* = 1
    den = g_hi - g_lo
    inner = (t_lo >= 0.0) & (t_hi <= 1.0) & (den > 0.0)
    t = np.where(
        inner,
        t_lo - np.where(inner, g_lo, 0.0) * (t_hi - t_lo) / np.where(inner, den, 1.0),
        np.where(t_lo < 0.0, 0.0, np.where(t_hi > 1.0, 1.0, t_lo)),
    )
    t = np.clip(t, 0.0, 1.0)
    q = p0 + t * d
    bpt = np.clip(q, -h, h)
    dq = q - bpt
    return q, bpt, _dot(dq, dq)


# ---------------------------------------------------------------------------------- separated cores
# Each returns (d, pa, pb): the cores' distance (N,) and their closest points (3, N), world.


def _sep_swept(A: _Core, B: _Core) -> tuple[Array, Array, Array]:
    """Point/segment cores."""
    aA, aB = A.R[:, 2], B.R[:, 2]
    p1 = A.c - A.h[2] * aA
    p2 = B.c - B.h[2] * aB
    d1 = (2.0 * A.h[2]) * aA
    d2 = (2.0 * B.h[2]) * aB
    s, t = _seg_seg(p1, d1, p2, d2)
    pa = p1 + s * d1
    pb = p2 + t * d2
    return _norm(pb - pa), pa, pb


def _sep_box_seg(A: _Core, B: _Core) -> tuple[Array, Array, Array]:
    """A box, B a point or a segment."""
    aB = B.R[:, 2]
    p0 = _rot_t(A.R, B.c - B.h[2] * aB - A.c)
    d = _rot_t(A.R, (2.0 * B.h[2]) * aB)
    q, b, d2 = _seg_box(p0, d, A.h)
    return np.sqrt(d2), A.c + _rot(A.R, b), A.c + _rot(A.R, q)


def _edge_tables() -> tuple[Array, Array]:
    """Start signs (12, 3) and direction (12, 3) of the box's edges, in units of the half extents."""
    starts, dirs = [], []
    for k in range(3):
        i, j = [m for m in range(3) if m != k]
        for si in (-1.0, 1.0):
            for sj in (-1.0, 1.0):
                s = [0.0, 0.0, 0.0]
                s[k], s[i], s[j] = -1.0, si, sj
                dd = [0.0, 0.0, 0.0]
                dd[k] = 2.0
                starts.append(s)
                dirs.append(dd)
    return np.array(starts), np.array(dirs)


_EDGE_START, _EDGE_DIR = _edge_tables()
_VERTS = np.array([[sx, sy, sz] for sx in (-1.0, 1.0) for sy in (-1.0, 1.0) for sz in (-1.0, 1.0)])


def _sep_box_box(A: _Core, B: _Core) -> tuple[Array, Array, Array]:
    """Two boxes: B's 12 edges against box A, A's 8 vertices against box B; 0 if they overlap."""
    # B's edges in A's frame
    cB = _rot_t(A.R, B.c - A.c)  # (3, N)
    axB = [_rot_t(A.R, B.R[:, m]) * B.h[m] for m in range(3)]  # scaled axes of B in A's frame
    p0 = cB[:, :, None] + sum(axB[m][:, :, None] * _EDGE_START[:, m] for m in range(3))
    d = sum(axB[m][:, :, None] * _EDGE_DIR[:, m] for m in range(3))
    q, b, d2e = _seg_box(p0, d, A.h[:, :, None])  # (3, N, 12)
    # A's vertices in B's frame
    cA = _rot_t(B.R, A.c - B.c)
    axA = [_rot_t(B.R, A.R[:, m]) * A.h[m] for m in range(3)]
    v = cA[:, :, None] + sum(axA[m][:, :, None] * _VERTS[:, m] for m in range(3))  # (3, N, 8)
    vb = np.clip(v, -B.h[:, :, None], B.h[:, :, None])
    dv = v - vb
    d2v = _dot(dv, dv)
    ie = np.argmin(d2e, axis=1)
    iv = np.argmin(d2v, axis=1)
    n = np.arange(d2e.shape[0])
    use_e = d2e[n, ie] <= d2v[n, iv]
    pa = np.where(use_e, A.c + _rot(A.R, b[:, n, ie]), B.c + _rot(B.R, v[:, n, iv]))
    pb = np.where(use_e, A.c + _rot(A.R, q[:, n, ie]), B.c + _rot(B.R, vb[:, n, iv]))
    d = np.sqrt(np.where(use_e, d2e[n, ie], d2v[n, iv]))
    # these features find every gap, but not every overlap (an edge of A through a face of B):
    # the separating axes tell
    overlap, _ = _best_axis(A, B, _polytope_axes(A, B))
    return np.where(overlap > 0.0, 0.0, d), pa, pb


# ---------------------------------------------------------------------------------- box - box, fast
# Everything in A's frame: t (3, N) B's centre, C (3, 3, N) B's axes (C[i, j] = e_i . f_j, A's
# axis i and B's axis j). The cross axes e_i x f_j are numbered p = 3 i + j.
_BB_I = np.repeat(np.arange(3), 3)
_BB_J = np.tile(np.arange(3), 3)
_BB_K, _BB_M = (_BB_I + 1) % 3, (_BB_I + 2) % 3  # A's other two axes (cyclic)
_BB_P, _BB_Q = (_BB_J + 1) % 3, (_BB_J + 2) % 3  # B's other two axes (cyclic)
_VS = _VERTS.T[:, :, None]  # (3, 8, 1) vertex signs


def _bb_frame(A: _Core, B: _Core) -> tuple[Array, Array]:
    t = _rot_t(A.R, B.c - A.c)
    C = np.empty((3, 3, t.shape[1]))
    for j in range(3):
        C[:, j] = _rot_t(A.R, B.R[:, j])
    return t, C


def _bb_sat(t: Array, C: Array, ha: Array, hb: Array) -> tuple[Array, Array, Array]:
    """Overlaps of two boxes on their separating axes (Gottschalk's closed forms), A's frame.

    Returns ``(ov_face (6, N), ov_cross (9, N), cross axes (3, 9, N) unit)``: the overlap along A's
    three face normals, B's three, and the nine edge crosses (inf where an edge pair is parallel).
    """
    aC = np.abs(C)
    tB = _rot_t(C, t)  # B's centre offset in B's frame
    ov_face = np.empty((6, t.shape[1]))
    ov_face[:3] = ha + hb[0] * aC[:, 0] + hb[1] * aC[:, 1] + hb[2] * aC[:, 2] - np.abs(t)
    ov_face[3:] = hb + ha[0] * aC[0] + ha[1] * aC[1] + ha[2] * aC[2] - np.abs(tB)
    Ckj, Cmj = C[_BB_K, _BB_J], C[_BB_M, _BB_J]
    L = np.zeros((3, 9, t.shape[1]))  # e_i x f_j: component k is -C[m, j], component m is C[k, j]
    L[_BB_K, np.arange(9)] = -Cmj
    L[_BB_M, np.arange(9)] = Ckj
    ln = np.sqrt(Ckj * Ckj + Cmj * Cmj)
    ok = ln > 1e-12
    inv = np.where(ok, 1.0, 0.0) / np.where(ok, ln, 1.0)
    ra = ha[_BB_K] * aC[_BB_M, _BB_J] + ha[_BB_M] * aC[_BB_K, _BB_J]
    rb = hb[_BB_P] * aC[_BB_I, _BB_Q] + hb[_BB_Q] * aC[_BB_I, _BB_P]
    tl = t[_BB_M] * Ckj - t[_BB_K] * Cmj
    ov_cross = np.where(ok, (ra + rb - np.abs(tl)) * inv, np.inf)
    return ov_face, ov_cross, L * inv


def _bb_sep(t: Array, C: Array, ha: Array, hb: Array, ov_cross: Array, L: Array) -> tuple[Array, Array, Array]:
    """Distance of two disjoint (or touching) boxes and their closest points, in A's frame.

    The closest points of two disjoint boxes are a vertex of one and its nearest point of the other
    (point - box, closed form), or interior points of an edge of A along axis i and an edge of B
    along axis j, whose common normal ``e_i x f_j`` is then the direction of the gap. The separation
    along that axis is then the distance, and along any other axis less: so only the cross axis
    ``p`` (N,) of largest separation can be it. Its edges are A's farthest along the axis and B's
    farthest against it (signs of the other two components in each frame); where one of these is
    (nearly) 0 the neighbouring edge is tried too (four edge pairs in all). Where two cross axes
    separate equally (within 1 nm: parallel axes, as for boxes turned about one common axis), the
    rows are checked by B's 12 edges against box A as well (exact, slower).
    """
    N = t.shape[1]
    n = np.arange(N)
    two = np.partition(ov_cross, 1, axis=0)
    p = np.argmin(ov_cross, axis=0)
    tie = np.flatnonzero(two[1] - two[0] <= 1e-9)
    # A's vertices against box B, in B's frame
    tB = _rot_t(C, t)
    a_ax = C * ha[:, None]  # a_ax[i] (3, N): A's axis i scaled, B's frame
    va = (a_ax[0][:, None] * _VS[0] + a_ax[1][:, None] * _VS[1] + a_ax[2][:, None] * _VS[2]) - tB[:, None]
    dv = va - np.clip(va, -hb[:, None], hb[:, None])
    d2a = _dot(dv, dv)  # (8, N)
    # B's vertices against box A
    b_ax = C * hb[None]  # b_ax[:, j]: B's axis j scaled, A's frame
    vb = (b_ax[:, 0, None] * _VS[0] + b_ax[:, 1, None] * _VS[1] + b_ax[:, 2, None] * _VS[2]) + t[:, None]
    dv = vb - np.clip(vb, -ha[:, None], ha[:, None])
    d2b = _dot(dv, dv)
    # the edge pair of the cross axis p
    i, j = _BB_I[p], _BB_J[p]
    u = L[:, p, n]
    u = u * _sgn(_dot(u, t))  # from A towards B
    uB = _rot_t(C, u)
    k, m = (i + 1) % 3, (i + 2) % 3
    q, r = (j + 1) % 3, (j + 2) % 3
    # A's edge: coordinate i from -h_i to h_i, k and m at the signs of u
    sk, sm = _sgn(u[k, n]), _sgn(u[m, n])
    flip_a = np.abs(u[k, n]) < np.abs(u[m, n])  # the alternative flips the smaller component
    sb_q, sb_r = -_sgn(uB[q, n]), -_sgn(uB[r, n])
    flip_b = np.abs(uB[q, n]) < np.abs(uB[r, n])
    P1 = np.empty((3, 4, N))
    P2 = np.empty((3, 4, N))
    D1 = np.zeros((3, N))
    D1[i, n] = 2.0 * ha[i, n]
    D2 = 2.0 * b_ax[:, j, n]
    for c, (fa, fb) in enumerate(((False, False), (True, False), (False, True), (True, True))):
        ska = np.where(flip_a & fa, -sk, sk)
        sma = np.where(~flip_a & fa, -sm, sm)
        pa = np.empty((3, N))
        pa[i, n] = -ha[i, n]
        pa[k, n] = ska * ha[k, n]
        pa[m, n] = sma * ha[m, n]
        P1[:, c] = pa
        sqb = np.where(flip_b & fb, -sb_q, sb_q)
        srb = np.where(~flip_b & fb, -sb_r, sb_r)
        P2[:, c] = t + sqb * b_ax[:, q, n] + srb * b_ax[:, r, n] - b_ax[:, j, n]
    s, w = _seg_seg(P1, D1[:, None], P2, D2[:, None])
    Q1 = P1 + s * D1[:, None]
    Q2 = P2 + w * D2[:, None]
    de = Q2 - Q1
    d2e = _dot(de, de)  # (4, N)
    d2 = np.concatenate((d2a, d2b, d2e))  # (20, N)
    kk = np.argmin(d2, axis=0)
    best = d2[kk, n]
    # the points of the winner
    ia = np.minimum(kk, 7)
    v = va[:, ia, n]  # A's vertex in B's frame
    pa_v = _rot(C, v + tB)  # ... in A's frame
    pb_v = t + _rot(C, np.clip(v, -hb, hb))
    ib = np.clip(kk - 8, 0, 7)
    w2 = vb[:, ib, n]
    pa_w = np.clip(w2, -ha, ha)
    ie = np.clip(kk - 16, 0, 3)
    pa_e, pb_e = Q1[:, ie, n], Q2[:, ie, n]
    isa, isb = kk < 8, (kk >= 8) & (kk < 16)
    pa = np.where(isa, pa_v, np.where(isb, pa_w, pa_e))
    pb = np.where(isa, pb_v, np.where(isb, w2, pb_e))
    if tie.size:
        tf = t[:, tie]
        axf = b_ax[:, :, tie]
        p0 = tf[:, :, None] + axf[:, 0, :, None] * _EDGE_START[:, 0]
        dd = axf[:, 0, :, None] * _EDGE_DIR[:, 0]
        for m_ in (1, 2):
            p0 = p0 + axf[:, m_, :, None] * _EDGE_START[:, m_]
            dd = dd + axf[:, m_, :, None] * _EDGE_DIR[:, m_]
        qe, be, d2f = _seg_box(p0, dd, ha[:, tie, None])  # (3, n, 12)
        je = np.argmin(d2f, axis=1)
        mm = np.arange(tie.size)
        better = d2f[mm, je] < best[tie]
        g = tie[better]
        best[g] = d2f[mm, je][better]
        pa[:, g] = be[:, mm, je][:, better]
        pb[:, g] = qe[:, mm, je][:, better]
    return np.sqrt(best), pa, pb


def _box_box(A: _Core, B: _Core) -> tuple[Array, Array, Array, Array]:
    """Two boxes: the 15 separating axes decide overlap and give the depth; :func:`_bb_sep` the gap."""
    t, C = _bb_frame(A, B)
    ha, hb = A.h, B.h
    N = t.shape[1]
    n = np.arange(N)
    ov_face, ov_cross, L = _bb_sat(t, C, ha, hb)
    ov = np.concatenate((ov_face, ov_cross))
    kmin = np.argmin(ov, axis=0)
    depth = ov[kmin, n]
    # the gap only where no axis overlaps (elsewhere the boxes overlap: 0)
    apart = np.flatnonzero(depth <= 0.0)
    d, pa, pb = np.zeros(N), np.zeros((3, N)), np.zeros((3, N))
    if apart.size == N:
        d, pa, pb = _bb_sep(t, C, ha, hb, ov_cross, L)
    elif apart.size:
        ta, Ca = t[:, apart], C[:, :, apart]
        d[apart], pa[:, apart], pb[:, apart] = _bb_sep(
            ta, Ca, ha[:, apart], hb[:, apart], ov_cross[:, apart], L[:, :, apart]
        )
    nl = (pb - pa) / np.where(d > _TOUCH, d, 1.0)
    touch = np.flatnonzero(d <= _TOUCH)
    if touch.size:
        kt = kmin[touch]
        # the axis of least overlap: a face normal of A (the identity), of B (C's columns), or a cross
        ut = np.where(kt < 3, np.eye(3)[:, np.minimum(kt, 2)], C[:, np.clip(kt - 3, 0, 2), touch])
        ut = np.where(kt < 6, ut, L[:, np.clip(kt - 6, 0, 8), touch])
        dt = depth[touch]
        ut = ut * _sgn(_dot(t[:, touch], ut))
        t2 = t[:, touch] + ut * dt
        Ct, hat, hbt = C[:, :, touch], ha[:, touch], hb[:, touch]
        _, oc2, L2 = _bb_sat(t2, Ct, hat, hbt)
        _, qa, qb = _bb_sep(t2, Ct, hat, hbt, oc2, L2)
        d[touch] = -dt
        pa[:, touch] = qa
        pb[:, touch] = qb - ut * dt
        nl[:, touch] = ut
    return d, A.c + _rot(A.R, pa), A.c + _rot(A.R, pb), _rot(A.R, nl)


def _seg_cyl(p0: Array, d: Array, r: Array, hl: Array, iters: int = _NEWTON_ITERS) -> tuple[Array, Array, Array]:
    """Closest points of the segment ``p0 + t d`` (t in [0, 1]) and the solid cylinder ``rho <= r``,
    ``|z| <= hl`` (its frame; arrays (3, ...) and (...)).

    The squared distance of the segment's point to the cylinder is convex and continuously
    differentiable in ``t``; its derivative ``g(t) = (1 - r/rho)+ (p_xy . d_xy) + (z - clip(z)) d_z``
    is non-decreasing, with a closed-form derivative piece by piece. Its root is found by Newton's
    method inside a shrinking bracket (bisection where a step leaves it), from the regula falsi
    point of the ends: quadratic in each smooth piece, it reaches the root to rounding in a few
    steps. Returns ``(p, q, d2)``: the segment's point, the cylinder's point, the squared distance.
    """
    shape = np.broadcast_shapes(p0.shape[1:], d.shape[1:], np.shape(r), np.shape(hl))
    M = int(np.prod(shape, dtype=np.int64))
    P0 = np.broadcast_to(p0, (3,) + shape).reshape(3, M)
    D = np.broadcast_to(d, (3,) + shape).reshape(3, M)
    rr = np.broadcast_to(r, shape).reshape(M)
    hh = np.broadcast_to(hl, shape).reshape(M)

    def g_dg(t: Array, p: Array, e: Array, r_: Array, h_: Array) -> tuple[Array, Array, Array]:
        x = p[0] + t * e[0]
        y = p[1] + t * e[1]
        z = p[2] + t * e[2]
        bb = e[0] * e[0] + e[1] * e[1]
        pb = x * e[0] + y * e[1]
        inv = 1.0 / np.maximum(np.sqrt(x * x + y * y), 1e-300)
        out = r_ * inv < 1.0
        ri = np.where(out, r_ * inv, 1.0)
        ez = z - np.clip(z, -h_, h_)
        g = (1.0 - ri) * pb + ez * e[2]
        dg = np.where(out, bb - ri * (bb - pb * pb * inv * inv), 0.0) + np.where(ez != 0.0, e[2] * e[2], 0.0)
        return g, dg, bb + e[2] * e[2]

    zero = np.zeros(M)
    g0, _, _ = g_dg(zero, P0, D, rr, hh)
    g1, _, _ = g_dg(zero + 1.0, P0, D, rr, hh)
    span = g1 - g0
    t_all = np.clip(np.where(span > 0.0, -g0 / np.where(span > 0.0, span, 1.0), 0.5), 0.0, 1.0)
    # Newton's method where the root is inside (0, 1), on the entries not yet converged only
    act = np.flatnonzero((g0 < 0.0) & (g1 > 0.0))
    t, lo, hi = t_all[act], np.zeros(act.size), np.ones(act.size)
    pa, ea, ra, ha = P0[:, act], D[:, act], rr[act], hh[act]
    for _ in range(iters):
        if act.size == 0:
            break
        g, dg, dd = g_dg(t, pa, ea, ra, ha)
        neg = g < 0.0
        lo = np.where(neg, t, lo)
        hi = np.where(neg, hi, t)
        tn = t - g / np.where(dg > 0.0, dg, np.inf)
        # |g| at rounding level: converged (on a flat stretch of the distance, e.g. a segment
        # parallel to the side, g is only rounding and its Newton steps would be noise)
        done = np.abs(g) <= 1e-15 * dd
        newton = (tn >= lo) & (tn <= hi)
        t_new = np.where(done, t, np.where(newton, tn, 0.5 * (lo + hi)))
        # a Newton step this small leaves t at rounding level (quadratic convergence): stop there
        fin = done | (newton & (np.abs(tn - t) <= 1e-13))
        t = t_new
        if fin.any():
            t_all[act[fin]] = t[fin]
            go = ~fin
            act, t, lo, hi, pa, ea, ra, ha = act[go], t[go], lo[go], hi[go], pa[:, go], ea[:, go], ra[go], ha[go]
    t_all[act] = t
    t_all = np.where(g0 >= 0.0, 0.0, np.where(g1 <= 0.0, 1.0, t_all))
    p = P0 + t_all * D
    rho = np.hypot(p[0], p[1])
    k = np.minimum(1.0, rr / np.maximum(rho, 1e-300))
    q = np.empty_like(p)
    q[0], q[1], q[2] = p[0] * k, p[1] * k, np.clip(p[2], -hh, hh)
    dq = p - q
    return p.reshape((3,) + shape), q.reshape((3,) + shape), _dot(dq, dq).reshape(shape)


def _sep_cyl_seg(A: _Core, B: _Core) -> tuple[Array, Array, Array]:
    """A cylinder, B a segment (or a point): :func:`_seg_cyl` in the cylinder's frame."""
    aB = B.R[:, 2]
    p0 = _rot_t(A.R, B.c - B.h[2] * aB - A.c)
    d = _rot_t(A.R, (2.0 * B.h[2]) * aB)
    p, q, d2 = _seg_cyl(p0, d, A.h[0], A.h[2])
    return np.sqrt(d2), A.c + _rot(A.R, q), A.c + _rot(A.R, p)


# ---------------------------------------------------------------------------------- GJK
_EI = np.array([0, 0, 0, 1, 1, 2])
_EJ = np.array([1, 2, 3, 2, 3, 3])
_TRI = np.array([[0, 1, 2], [0, 1, 3], [0, 2, 3], [1, 2, 3]])


def _hull_closest(W: Array) -> tuple[Array, Array, Mask]:
    """The point of the convex hull of 4 points ``W`` (3, 4, M) nearest the origin.

    Brute force over the hull's features (4 vertices, 6 edges, 4 triangles, the tetrahedron), each
    giving a point of the hull where valid; the nearest valid one is the answer. Returns the
    point (3, M), its barycentric weights (4, M) and whether the origin is inside (M,).
    """
    M = W.shape[2]
    # vertices
    d2v = _dot(W, W)  # (4, M)
    # edges
    a, b = W[:, _EI], W[:, _EJ]  # (3, 6, M)
    e = b - a
    ee = _dot(e, e)
    te = np.clip(-_dot(a, e) / np.where(ee > 1e-300, ee, 1.0), 0.0, 1.0)
    pe = a + te * e
    d2e = _dot(pe, pe)  # (6, M)
    # triangles
    a, b, c = W[:, _TRI[:, 0]], W[:, _TRI[:, 1]], W[:, _TRI[:, 2]]  # (3, 4, M)
    e1, e2 = b - a, c - a
    a11, a12, a22 = _dot(e1, e1), _dot(e1, e2), _dot(e2, e2)
    r1, r2 = -_dot(a, e1), -_dot(a, e2)
    det = a11 * a22 - a12 * a12
    tri_ok = det > 1e-13 * a11 * a22 + 1e-300
    dets = np.where(tri_ok, det, 1.0)
    s = (r1 * a22 - r2 * a12) / dets
    t = (r2 * a11 - r1 * a12) / dets
    tri_ok &= (s >= 0.0) & (t >= 0.0) & (s + t <= 1.0)
    pt = a + s * e1 + t * e2
    d2t = np.where(tri_ok, _dot(pt, pt), np.inf)  # (4, M)
    # the tetrahedron
    f1, f2, f3 = W[:, 1] - W[:, 0], W[:, 2] - W[:, 0], W[:, 3] - W[:, 0]
    vol = _dot(f1, _cross(f2, f3))
    big = np.abs(vol) > 1e-13 * (_norm(f1) * _norm(f2) * _norm(f3)) + 1e-300
    vs = np.where(big, vol, 1.0)
    o = -W[:, 0]
    l1 = _dot(o, _cross(f2, f3)) / vs
    l2 = _dot(f1, _cross(o, f3)) / vs
    l3 = _dot(f1, _cross(f2, o)) / vs
    l0 = 1.0 - l1 - l2 - l3
    inside = big & (l0 >= 0.0) & (l1 >= 0.0) & (l2 >= 0.0) & (l3 >= 0.0)

    d2 = np.concatenate((d2v, d2e, d2t))  # (14, M)
    k = np.argmin(d2, axis=0)
    lam = np.zeros((4, M))
    cols = np.arange(M)
    isv = k < 4
    lam[np.where(isv, k, 0)[isv], cols[isv]] = 1.0
    ise = (k >= 4) & (k < 10)
    ke = np.where(ise, k - 4, 0)
    lam[_EI[ke[ise]], cols[ise]] = 1.0 - te[ke[ise], cols[ise]]
    lam[_EJ[ke[ise]], cols[ise]] = te[ke[ise], cols[ise]]
    ist = k >= 10
    kt = np.where(ist, k - 10, 0)
    st, tt = s[kt[ist], cols[ist]], t[kt[ist], cols[ist]]
    lam[_TRI[kt[ist], 0], cols[ist]] = 1.0 - st - tt
    lam[_TRI[kt[ist], 1], cols[ist]] = st
    lam[_TRI[kt[ist], 2], cols[ist]] = tt
    lam = np.where(inside, np.stack((l0, l1, l2, l3)), lam)
    x: Array = np.where(inside, 0.0, (W * lam).sum(axis=1))
    return x, lam, inside


def _gjk(A: _Core, B: _Core) -> tuple[Array, Array, Array]:
    """Distance of two cores by GJK on their support functions (to :data:`_GJK_TOL`).

    The simplex keeps four slots; a new support point replaces one of weight 0 (points left over
    in the other slots are still points of ``A - B``, so the hull stays inside it). Returns
    ``(d, pa, pb)``; ``d`` is 0 where the cores overlap.
    """
    N = A.c.shape[1]
    out_pa = np.empty((3, N))
    out_pb = np.empty((3, N))
    out_hit = np.zeros(N, dtype=bool)
    idx = np.arange(N)
    x = A.c - B.c  # a point of A - B: both centres are inside their shapes
    WA = np.repeat(A.c[:, None], 4, axis=1)
    WB = np.repeat(B.c[:, None], 4, axis=1)
    lam = np.zeros((4, N))
    lam[0] = 1.0
    xx = _dot(x, x)
    xx_old = xx
    hit = np.zeros(N, dtype=bool)
    for it in range(_GJK_ITERS + 1):
        sa = _support(A, -x)
        sb = _support(B, x)
        gap = xx - _dot(x, sa - sb)
        go = (gap > _GJK_TOL * np.sqrt(xx)) & (xx > 1e-26)
        if it > 0:
            go &= ~hit & (xx < xx_old * (1.0 - 1e-13))  # overlap found, or no more progress
        if it == _GJK_ITERS:
            go[:] = False
        if not go.all():
            done = ~go
            gi = idx[done]
            out_pa[:, gi] = (WA[:, :, done] * lam[:, done]).sum(axis=1)
            out_pb[:, gi] = (WB[:, :, done] * lam[:, done]).sum(axis=1)
            if it > 0:
                out_hit[gi] = hit[done]
            idx, A, B, x, xx = idx[go], A.take(go), B.take(go), x[:, go], xx[go]
            WA, WB, lam, sa, sb = WA[:, :, go], WB[:, :, go], lam[:, go], sa[:, go], sb[:, go]
            if idx.size == 0:
                break
        cols = np.arange(idx.size)
        slot = np.where(lam[0] <= 0.0, 0, np.where(lam[1] <= 0.0, 1, np.where(lam[2] <= 0.0, 2, 3)))
        WA[:, slot, cols] = sa
        WB[:, slot, cols] = sb
        x, lam, hit = _hull_closest(WA - WB)
        xx_old, xx = xx, _dot(x, x)
    d = np.where(out_hit, 0.0, _norm(out_pa - out_pb))
    return d, out_pa, np.where(out_hit, out_pa, out_pb)


def _certified(A: _Core, B: _Core, d: Array, pa: Array, pb: Array) -> Mask:
    """Where the closest points ``pa, pb`` (3, N) found ``d`` (N,) apart are sure: the cores'
    separation along ``pb - pa`` (a lower bound of their distance) is ``d`` to :data:`_GJK_TOL`, or
    the cores touch (``d <= _TOUCH``, then they do)."""
    pos = d > _TOUCH
    u = (pb - pa) / np.where(pos, d, 1.0)
    sep = _dot(u, B.c - A.c) - _extent(A, u) - _extent(B, u)
    out: Mask = ~pos | (sep >= d - _GJK_TOL)
    return out


def _sep_box_cyl(A: _Core, B: _Core) -> tuple[Array, Array, Array]:
    """A box, B a cylinder, separated: the nearest of the box's 12 edges against the solid cylinder
    (:func:`_seg_cyl`) and the cylinder's support point against each of the 3 box faces towards it
    (where it lies over the face). The closest point of the box is on an edge (or a vertex) or inside
    a face, and then the cylinder's is its support point against that face: so one of these is the
    distance. Checked by :func:`_certified`; GJK where not (overlapping cores)."""
    N = A.c.shape[1]
    n = np.arange(N)
    r, hl = B.h[0], B.h[2]
    # the box's edges in the cylinder's frame. The closest point of the box on an edge along axis k
    # with signs s_i, s_j on the others has the cylinder's beyond both those faces; where the
    # cylinder reaches beyond no face opposite its centre's side, that is the edge on the centre's
    # side (3 edges); elsewhere all 12 are tried.
    cB = _rot_t(A.R, B.c - A.c)
    aB = _rot_t(A.R, B.R[:, 2])
    s = _sgn(cB)
    reach = hl * np.abs(aB) + r * np.sqrt(np.maximum(1.0 - aB * aB, 0.0))  # the cylinder's half widths
    wide = np.flatnonzero((reach - np.abs(cB) >= A.h - 1e-9 * (A.h + reach)).any(axis=0))
    cA = _rot_t(B.R, A.c - B.c)
    ax = [_rot_t(B.R, A.R[:, m]) * A.h[m] for m in range(3)]
    side = [s[m] * ax[m] for m in range(3)]
    p0 = np.stack([cA - ax[k] + side[(k + 1) % 3] + side[(k + 2) % 3] for k in range(3)], axis=2)
    de = np.stack([2.0 * ax[k] for k in range(3)], axis=2)
    pe, qe, d2e = _seg_cyl(p0, de, r[:, None], hl[:, None])  # (3, N, 3)
    ie = np.argmin(d2e, axis=1)
    best = d2e[n, ie]
    pe_b, qe_b = pe[:, n, ie], qe[:, n, ie]
    if wide.size:
        axw = [a[:, wide, None] for a in ax]
        p0 = cA[:, wide, None] + axw[0] * _EDGE_START[:, 0]
        dw = axw[0] * _EDGE_DIR[:, 0]
        for m in (1, 2):
            p0 = p0 + axw[m] * _EDGE_START[:, m]
            dw = dw + axw[m] * _EDGE_DIR[:, m]
        pw, qw, d2w = _seg_cyl(p0, dw, r[wide, None], hl[wide, None])  # (3, W, 12)
        iw = np.argmin(d2w, axis=1)
        mw = np.arange(wide.size)
        best[wide] = d2w[mw, iw]
        pe_b[:, wide], qe_b[:, wide] = pw[:, mw, iw], qw[:, mw, iw]
    pa = B.c + _rot(B.R, pe_b)
    pb = B.c + _rot(B.R, qe_b)
    # the cylinder's support points against the box's faces towards its centre, in the box's frame
    for j in range(3):
        av = -s[j] * aB[j]  # aB . v for v = -s_j e_j
        w = -av * aB
        w[j] -= s[j]
        w = w - _dot(aB, w) * aB
        wn = _norm(w)
        ok = wn > 1e-9
        q = cB + (hl * np.sign(av)) * aB + w * (r * np.where(ok, 1.0, 0.0) / np.where(ok, wn, 1.0))
        gap = s[j] * q[j] - A.h[j]
        k1, k2 = (j + 1) % 3, (j + 2) % 3
        inside = (gap > 0.0) & (np.abs(q[k1]) <= A.h[k1]) & (np.abs(q[k2]) <= A.h[k2])
        better = inside & (gap * gap < best)
        if better.any():
            bq = q.copy()
            bq[j] = s[j] * A.h[j]
            best = np.where(better, gap * gap, best)
            pa = np.where(better, A.c + _rot(A.R, bq), pa)
            pb = np.where(better, A.c + _rot(A.R, q), pb)
    # overlap the features miss: the cylinder's axis through the box (then the cores overlap)
    _, _, d2x = _seg_box(cB - hl * aB, (2.0 * hl) * aB, A.h)
    best = np.where(d2x <= 0.0, 0.0, best)
    return np.sqrt(best), pa, pb


def _sep_checked(A: _Core, B: _Core, sep: SepFn, deep: Mask) -> tuple[Array, Array, Array]:
    """``sep`` on the pairs not ``deep`` (N,) (cores surely overlapping: 0), with 0 (touching: the
    penetration path then decides) where its result is not :func:`_certified` (the cores overlap,
    or some feature pair was missed)."""
    N = A.c.shape[1]
    d, pa, pb = np.zeros(N), np.zeros((3, N)), np.zeros((3, N))
    rest = np.flatnonzero(~deep)
    if rest.size == N:
        d, pa, pb = sep(A, B)
    elif rest.size:
        d[rest], pa[:, rest], pb[:, rest] = sep(A.take(rest), B.take(rest))
    return np.where(_certified(A, B, d, pa, pb), d, 0.0), pa, pb


def _inside_cyl(k: _Core, x: Array) -> Mask:
    """Where ``x`` (3, N) is inside cylinder ``k``, by a margin (surely)."""
    v = x - k.c
    z = _dot(v, k.R[:, 2])
    w = v - z * k.R[:, 2]
    tol = 1e-9 * (k.h[0] + k.h[2])
    out: Mask = (np.abs(z) < k.h[2] - tol) & (_dot(w, w) < (k.h[0] - tol) ** 2)
    return out


def _sep_box_cyl_checked(A: _Core, B: _Core) -> tuple[Array, Array, Array]:
    """:func:`_sep_box_cyl` through :func:`_sep_checked`; surely overlapping: the cylinder's axis
    through the box."""
    aB = _rot_t(A.R, B.R[:, 2])
    cB = _rot_t(A.R, B.c - A.c)
    _, _, d2x = _seg_box(cB - B.h[2] * aB, (2.0 * B.h[2]) * aB, A.h)
    return _sep_checked(A, B, _sep_box_cyl, d2x <= 0.0)


def _rim(k: _Core, sign: Array) -> tuple[Array, Array, Array, Array]:
    """The rim circle of cylinder ``k`` on the cap of ``sign`` (N,): centre, in-plane axes, radius."""
    return k.c + (sign * k.h[2]) * k.R[:, 2], k.R[:, 0], k.R[:, 1], k.h[0]


def _angle_towards(v: Array, e1: Array, e2: Array) -> Array:
    out: Array = np.arctan2(_dot(v, e2), _dot(v, e1))
    return out


def _rim_vs_line(
    C: Array, e1: Array, e2: Array, r: Array, p: Array, b: Array, iters: int = _NEWTON_ITERS // 2
) -> Array:
    """The point of the circle ``C + r (e1 cos + e2 sin)`` nearest the line ``p + s b`` (b unit): a
    local minimum of the squared distance by Newton's method from the circle's point towards the
    line's foot of ``C``. Every dot product is taken once: the steps are scalar arithmetic."""
    q = C - p
    qe1, qe2, qb, be1, be2 = _dot(q, e1), _dot(q, e2), _dot(q, b), _dot(b, e1), _dot(b, e2)
    al = np.arctan2(qb * be2 - qe2, qb * be1 - qe1)  # towards the foot p + (q . b) b
    rr = r * r
    for _ in range(iters):
        cs, sn = np.cos(al), np.sin(al)
        rab = be1 * cs + be2 * sn
        tab = be2 * cs - be1 * sn
        wb = qb + r * rab
        g = r * ((qe2 * cs - qe1 * sn) - wb * tab)
        h = rr * (1.0 - tab * tab) - r * ((qe1 * cs + qe2 * sn + r) - wb * rab)
        al = al - np.clip(g / np.where(h > 1e-30, h, np.abs(h) + rr + 1e-300), -0.5, 0.5)
    out: Array = C + r * (e1 * np.cos(al) + e2 * np.sin(al))
    return out


def _rim_terms(
    g: tuple[Array, Array, Array, Array],
    dl: tuple[Array, Array, Array, Array],
    rA: Array,
    rB: Array,
    al: Array,
    be: Array,
) -> tuple[Array, Array, Array, Array, Array]:
    """Gradient and Hessian of ``|a(al) - b(be)|^2 / 2`` for the circles ``a = CA + rA (e1 cos al +
    e2 sin al)``, ``b = CB + rB (f1 cos be + f2 sin be)``, from ``g = (e1.f1, e1.f2, e2.f1, e2.f2)``
    and ``dl = (D.e1, D.e2, D.f1, D.f2)`` (``D = CA - CB``): ``(ga, gb, haa, hbb, hab)``."""
    g11, g12, g21, g22 = g
    de1, de2, df1, df2 = dl
    ca, sa, cb, sb = np.cos(al), np.sin(al), np.cos(be), np.sin(be)
    x1, x2 = g11 * cb + g12 * sb, g21 * cb + g22 * sb  # e_i . rb
    y1, y2 = g12 * cb - g11 * sb, g22 * cb - g21 * sb  # e_i . tb
    rarb, tarb = ca * x1 + sa * x2, ca * x2 - sa * x1
    ratb, tatb = ca * y1 + sa * y2, ca * y2 - sa * y1
    wta = de2 * ca - de1 * sa - rB * tarb
    wra = de1 * ca + de2 * sa + rA - rB * rarb
    wtb = df2 * cb - df1 * sb + rA * ratb
    wrb = df1 * cb + df2 * sb + rA * rarb - rB
    return rA * wta, -rB * wtb, rA * rA - rA * wra, rB * rB + rB * wrb, -rA * rB * tatb


def _rim_dots(
    CA: Array, e1: Array, e2: Array, CB: Array, f1: Array, f2: Array
) -> tuple[tuple[Array, Array, Array, Array], tuple[Array, Array, Array, Array]]:
    """The dot products :func:`_rim_terms` works from."""
    D = CA - CB
    return (_dot(e1, f1), _dot(e1, f2), _dot(e2, f1), _dot(e2, f2)), (
        _dot(D, e1),
        _dot(D, e2),
        _dot(D, f1),
        _dot(D, f2),
    )


def _rim_vs_rim(
    CA: Array, e1: Array, e2: Array, rA: Array, CB: Array, f1: Array, f2: Array, rB: Array, iters: int
) -> tuple[Array, Array]:
    """Nearest points of two circles: a local minimum of the squared distance by Newton's method in
    the two angles (gradient steps where the Hessian is not positive), from the points facing."""
    g, dl = _rim_dots(CA, e1, e2, CB, f1, f2)
    al = np.arctan2(-dl[1], -dl[0])
    be = np.arctan2(dl[3], dl[2])
    for _ in range(iters):
        ga, gb, haa, hbb, hab = _rim_terms(g, dl, rA, rB, al, be)
        det = haa * hbb - hab * hab
        pd = (det > 1e-30) & (haa > 0.0)
        dets = np.where(pd, det, 1.0)
        da = np.where(pd, (hbb * ga - hab * gb) / dets, ga / (np.abs(haa) + rA * rA))
        db = np.where(pd, (haa * gb - hab * ga) / dets, gb / (np.abs(hbb) + rB * rB))
        al = al - np.clip(da, -0.5, 0.5)
        be = be - np.clip(db, -0.5, 0.5)
    pa = CA + rA * (e1 * np.cos(al) + e2 * np.sin(al))
    pb = CB + rB * (f1 * np.cos(be) + f2 * np.sin(be))
    return pa, pb


def _side_point(k: _Core, x: Array) -> Array:
    """The point of cylinder ``k``'s side nearest ``x`` (3, N) radially: its axis point (clipped to
    the length) plus the radius towards ``x``."""
    nd = x.ndim - 2
    a, c = _x(k.R[:, 2], nd), _x(k.c, nd)
    z = np.clip(_dot(x - c, a), -_x(k.h[2], nd), _x(k.h[2], nd))
    foot = c + z * a
    v = x - foot
    v = v - _dot(v, a) * a
    out: Array = foot + _x(k.h[0], nd) * _unit(v, np.broadcast_to(_x(_perp(k.R[:, 2]), nd), v.shape))
    return out


def _pick(xa: Array, xb: Array) -> list[tuple[Array, Array]]:
    """The nearest of candidate point pairs ``xa, xb`` (3, N, K), as a one-pair list."""
    dv = xb - xa
    k = np.argmin(_dot(dv, dv), axis=1)
    n = np.arange(xa.shape[1])
    return [(xa[:, n, k], xb[:, n, k])]


def _sep_cyl_cyl(A: _Core, B: _Core) -> tuple[Array, Array, Array]:
    """Two cylinders, separated: the nearest of the pairs of features that can hold the closest
    points: side against side (the axes' closest points), a cap against the other's support point
    (where it lies over the cap), each facing rim against the other's side line and the facing rims
    against each other (local minima by Newton's method). Checked by :func:`_certified` (its
    caller); a pair missed (a rim's other local minimum) is not certified and goes to the penetration
    path and GJK."""
    aA, aB = A.R[:, 2], B.R[:, 2]
    cand: list[tuple[Array, Array]] = []
    # side - side
    p1, d1 = A.c - A.h[2] * aA, (2.0 * A.h[2]) * aA
    p2, d2 = B.c - B.h[2] * aB, (2.0 * B.h[2]) * aB
    s, t = _seg_seg(p1, d1, p2, d2)
    qa, qb = p1 + s * d1, p2 + t * d2
    cand.append((_side_point(A, qb), _side_point(B, qa)))
    # a cap against the other's support point
    big = 1e100
    sA = _sgn(_dot(aA, B.c - A.c))
    sB = _sgn(_dot(aB, A.c - B.c))
    for X, Y, sY, x_is_a in ((A, B, sB, True), (B, A, sA, False)):
        aY = Y.R[:, 2]
        q = _support(X, -sY * aY)
        z = _dot(q - Y.c, aY)
        rad = q - Y.c - z * aY
        ok = (sY * z > Y.h[2]) & (_dot(rad, rad) <= Y.h[0] * Y.h[0])
        y = q - (z - sY * Y.h[2]) * aY
        far = np.where(ok, 0.0, big)
        cand.append((q, y + far) if x_is_a else (y + far, q))
    # the facing rims against the other's side line, and against each other
    CA, e1, e2, rA = _rim(A, sA)
    CB, f1, f2, rB = _rim(B, sB)
    CA2 = np.stack((CA, A.c - sA * A.h[2] * aA), axis=2)  # both rims (3, N, 2): facing first
    CB2 = np.stack((CB, B.c - sB * B.h[2] * aB), axis=2)
    ex = [v[:, :, None] for v in (e1, e2, f1, f2, A.c, aA, B.c, aB)]
    pa2 = _rim_vs_line(CA2, ex[0], ex[1], rA[:, None], ex[6], ex[7])
    cand.extend(_pick(pa2, _side_point(B, pa2)))
    pb2 = _rim_vs_line(CB2, ex[2], ex[3], rB[:, None], ex[4], ex[5])
    cand.extend(_pick(_side_point(A, pb2), pb2))
    ia, ib = np.array([0, 0, 1, 1]), np.array([0, 1, 0, 1])
    cand.extend(
        _pick(
            *_rim_vs_rim(
                CA2[:, :, ia], ex[0], ex[1], rA[:, None], CB2[:, :, ib], ex[2], ex[3], rB[:, None], _NEWTON_ITERS // 2
            )
        )
    )
    best = np.full(A.c.shape[1], np.inf)
    out_a, out_b = cand[0]
    for xa, xb in cand:
        dv = xb - xa
        d2_ = _dot(dv, dv)
        better = d2_ < best
        best = np.where(better, d2_, best)
        out_a = np.where(better, xa, out_a)
        out_b = np.where(better, xb, out_b)
    return np.sqrt(best), out_a, out_b


def _sep_cyl_cyl_checked(A: _Core, B: _Core) -> tuple[Array, Array, Array]:
    """:func:`_sep_cyl_cyl` through :func:`_sep_checked`; surely overlapping: where the point of
    either axis nearest the other axis is inside the other cylinder."""
    aA, aB = A.R[:, 2], B.R[:, 2]
    p1, d1 = A.c - A.h[2] * aA, (2.0 * A.h[2]) * aA
    p2, d2 = B.c - B.h[2] * aB, (2.0 * B.h[2]) * aB
    s, t = _seg_seg(p1, d1, p2, d2)
    deep = _inside_cyl(B, p1 + s * d1) | _inside_cyl(A, p2 + t * d2)
    return _sep_checked(A, B, _sep_cyl_cyl, deep)


# ---------------------------------------------------------------------------------- penetration
def _overlap(A: _Core, B: _Core, u: Array) -> Array:
    """How far B must move along unit ``u`` (3, N, ...) or against it to clear A (cores only)."""
    nd = u.ndim - 2
    delta = _x(B.c - A.c, nd)
    out: Array = _extent(A, u) + _extent(B, u) - np.abs(_dot(delta, u))
    return out


def _normalised(u: Array) -> tuple[Array, Mask]:
    n = _norm(u)
    ok = n > 1e-12
    return u / np.where(ok, n, 1.0), ok


def _best_axis(A: _Core, B: _Core, axes: Array) -> tuple[Array, Array]:
    """The least overlap over candidate ``axes`` (3, N, K): ``(depth (N,), unit axis (3, N))``."""
    u, ok = _normalised(axes)
    ov = np.where(ok, _overlap(A, B, u), np.inf)
    k = np.argmin(ov, axis=1)
    n = np.arange(axes.shape[1])
    return ov[n, k], u[:, n, k]


def _directed(A: _Core, B: _Core, u: Array) -> Array:
    """``u`` (3, N) turned to point from A's centre towards B's."""
    res: Array = u * _sgn(_dot(B.c - A.c, u))
    return res


def _polytope_axes(A: _Core, B: _Core) -> Array:
    """The separating axes of point/segment/box cores (3, N, K): face normals and edge crosses."""
    faces: list[Array] = []
    edges_a: list[Array] = []
    edges_b: list[Array] = []
    for k, faces_k, edges in ((A, faces, edges_a), (B, faces, edges_b)):
        if k.kind == "box":
            faces_k.extend(k.R[:, j] for j in range(3))
            edges.extend(k.R[:, j] for j in range(3))
        elif k.kind == "segment":
            edges.append(k.R[:, 2])
    crosses = [_cross(ea, eb) for ea in edges_a for eb in edges_b]
    return np.stack(faces + crosses, axis=2)


def _cyl_circles(A: _Core, B: _Core) -> tuple[Array, Array]:
    """The curved families of separating axes of a cylinder pair, as great circles of directions:
    orthonormal ``E1, E2`` (3, N, F), the axes ``u(theta) = E1 cos(theta) + E2 sin(theta)``.

    A cylinder's side has the radial normals, the circle perpendicular to its axis; its rim circles
    run along the tangents ``t`` of its cap plane, whose crosses ``t x e`` with the other core's
    straight edges ``e`` are the directions perpendicular to ``e``. So the families are the circles
    perpendicular to each straight direction of either core (a cylinder's or segment's axis, a box's
    edges), each once: for two cylinders the radial normals of one are the rim crosses of the other.
    A direction ``R[:, j]`` of a core has the circle spanned by its other two axes. (The rim-rim
    family of two cylinders, two angles, is searched by :func:`_rim_rim`.)
    """
    E1s: list[Array] = []
    E2s: list[Array] = []
    for k in (A, B):
        dirs = (0, 1, 2) if k.kind == "box" else (2,) if k.kind in ("segment", "cylinder") else ()
        for j in dirs:
            E1s.append(k.R[:, (j + 1) % 3])
            E2s.append(k.R[:, (j + 2) % 3])
    return np.stack(E1s, axis=2), np.stack(E2s, axis=2)


def _circle_coefs(A: _Core, B: _Core, E1: Array, E2: Array) -> tuple[Array, int, int]:
    """The overlap of the cores along ``u = E1 cos + E2 sin`` (E1, E2 (3, N, F) orthonormal) as
    coefficients (T, F * N), column ``f * N + n`` the circle ``f`` of pair ``n``: every dot product
    of ``u`` with a fixed vector is ``alpha cos + beta sin``. Rows: ``nl`` pairs (alpha, beta) of
    the terms ``|alpha cos + beta sin|`` (box faces, segment and cylinder lengths), the pair of the
    centres' offset, then ``ns`` triples (r, alpha, beta) of the cylinders' sides
    ``r sqrt(1 - (alpha cos + beta sin)^2)``. See :func:`_circle_value`."""
    lin: list[Array] = []
    sides: list[Array] = []
    for k in (A, B):
        if k.kind == "box":
            for j in range(3):
                v = k.R[:, j][:, :, None]
                hj = k.h[j][:, None]
                lin.extend((hj * _dot(v, E1), hj * _dot(v, E2)))
        elif k.kind in ("segment", "cylinder"):
            v = k.R[:, 2][:, :, None]
            ap, aq = _dot(v, E1), _dot(v, E2)
            lin.extend((k.h[2][:, None] * ap, k.h[2][:, None] * aq))
            if k.kind == "cylinder":
                sides.extend((np.broadcast_to(k.h[0][:, None], ap.shape), ap, aq))
    delta = (B.c - A.c)[:, :, None]
    rows = lin + [_dot(delta, E1), _dot(delta, E2)] + sides
    coef = np.ascontiguousarray(np.stack(rows).transpose(0, 2, 1)).reshape(len(rows), -1)  # circle-major
    return coef, len(lin) // 2, len(sides) // 3


def _circle_value(coef: Array, nl: int, ns: int, c: Array, s: Array) -> Array:
    """The cores' overlap along the axes of cosine and sine ``c, s`` on the circles of ``coef``
    (T, M) (:func:`_circle_coefs`): ``c, s`` (M,) or (K, 1), the result (M,) or (K, M)."""
    cf = coef if c.ndim == 1 else coef[:, None]
    tot: Array = -np.abs(cf[2 * nl] * c + cf[2 * nl + 1] * s)
    for i in range(nl):  # explicit sums: a reduction over a short axis costs more
        tot += np.abs(cf[2 * i] * c + cf[2 * i + 1] * s)
    for m in range(ns):
        o = 2 * nl + 2 + 3 * m
        ax = cf[o + 1] * c + cf[o + 2] * s
        tot += cf[o] * np.sqrt(np.maximum(1.0 - ax * ax, 0.0))
    return tot


def _circle_value_slope(coef: Array, nl: int, ns: int, c: Array, s: Array) -> tuple[Array, Array]:
    """:func:`_circle_value` and its derivative in the angle (where it is smooth), as it."""
    cf = coef if c.ndim == 1 else coef[:, None]
    dl = cf[2 * nl] * c + cf[2 * nl + 1] * s
    sd = np.sign(dl)
    val: Array = -sd * dl
    slope: Array = -sd * (cf[2 * nl + 1] * c - cf[2 * nl] * s)
    for i in range(nl):
        lin = cf[2 * i] * c + cf[2 * i + 1] * s
        sg = np.sign(lin)
        val += sg * lin
        slope += sg * (cf[2 * i + 1] * c - cf[2 * i] * s)
    for m in range(ns):
        o = 2 * nl + 2 + 3 * m
        ax = cf[o + 1] * c + cf[o + 2] * s
        dax = cf[o + 2] * c - cf[o + 1] * s
        root = np.sqrt(np.maximum(1.0 - ax * ax, 0.0))
        val += cf[o] * root
        slope -= cf[o] * ax * dax / np.where(root > 1e-300, root, 1.0)
    return val, slope


def _circle_min(coef: Array, nl: int, ns: int, lip: Array, best: Array, F: int) -> tuple[Array, Array, Array, Array]:
    """The least overlap over the circles of ``coef`` (T, F * N) (:func:`_circle_coefs`), below
    ``best`` (N,), the least found so far over the pair's other axes: ``(value, cos, sin, column)``
    (N,) at the best axis found (``best`` and column -1 where none is better).

    :data:`_CIRCLE_SAMPLES` angles over the half turn. A circle has several local minima: its
    kinks, where a box's or segment's support changes, are among the fixed axes; in between are
    smooth minima, each started from a sample below the one before and not above the one after
    (bracketed by those two), or from between two samples where the slope turns from falling to
    rising (a minimum between samples that are both higher). Each start is refined by rounds that
    score the angles half the bracket away on both sides and keep the best of the three (then the
    minimum is within half the bracket of it), elementwise, to :data:`_ZOOM_TOL`; angles turned by
    the angle-sum rules, no trigonometric calls on arrays.

    Starts that cannot win are dropped as the bracket shrinks: along unit axes the overlap is
    Lipschitz with ``lip`` (N,) (the centres' distance plus both cores' radii), so within a bracket
    of half width ``w`` the minimum is at least the best value less ``lip * w``; where that exceeds
    the pair's least overlap found so far, the start cannot give the depth."""
    M = coef.shape[1]
    N = M // F
    S = _CIRCLE_SAMPLES
    step = np.pi / S
    grid = np.arange(S) * step
    gcos, gsin = np.cos(grid)[:, None], np.sin(grid)[:, None]
    vals, sl = _circle_value_slope(coef, nl, ns, gcos, gsin)  # (S, M)
    lipm = np.tile(lip, F)
    # a circle without a strict local minimum (flat) still counts with its first sample
    v0 = vals[0].reshape(F, N).min(axis=0)
    out_v = np.minimum(best, v0)
    first = vals[0].reshape(F, N).argmin(axis=0) * N + np.arange(N)
    out_m = np.where(v0 < best, first, -1)
    out_c, out_s = np.ones(N), np.zeros(N)
    # the half turn is periodic
    prev = np.concatenate((vals[-1:], vals[:-1]))
    nxt = np.concatenate((vals[1:], vals[:1]))
    bound = np.tile(out_v, F) + lipm * step
    at = ((vals < prev) & (vals <= nxt) | (vals <= prev) & (vals < nxt)) & (vals <= bound)
    between = (sl <= 0.0) & (np.concatenate((sl[1:], sl[:1])) > 0.0) & (np.minimum(vals, nxt) <= bound)
    between &= ~at & ~np.concatenate((at[1:], at[:1]))  # not already inside a sample's bracket
    k1, e1 = np.nonzero(at)
    k2, e2 = np.nonzero(between)
    ent = np.concatenate((e1, e2))
    own = ent % N
    th = np.concatenate((grid[k1], grid[k2] + 0.5 * step))
    ca, sa = np.cos(th), np.sin(th)
    cfa, lipa = coef[:, ent], lip[own]
    va = _circle_value(cfa, nl, ns, ca, sa)
    width = step  # the minimum is within the width of each start
    rnd = 0
    while width > _ZOOM_TOL and ent.size:
        h = 0.5 * width
        ch, sh = np.cos(h), np.sin(h)
        cp, sp = ca * ch - sa * sh, sa * ch + ca * sh
        cm, sm = ca * ch + sa * sh, sa * ch - ca * sh
        vp = _circle_value(cfa, nl, ns, cp, sp)
        vm = _circle_value(cfa, nl, ns, cm, sm)
        up = vp < va
        dn = (vm < va) & (vm < vp)
        ca = np.where(dn, cm, np.where(up, cp, ca))
        sa = np.where(dn, sm, np.where(up, sp, sa))
        va = np.where(dn, vm, np.where(up, vp, va))
        width = h
        rnd += 1
        if rnd <= 6 or rnd % 4 == 0:
            np.minimum.at(out_v, own, va)
            keep = va - lipa * width <= out_v[own]
            if not keep.all():
                ent, own, ca, sa, va = ent[keep], own[keep], ca[keep], sa[keep], va[keep]
                cfa, lipa = cfa[:, keep], lipa[keep]
    # each pair's best start
    if ent.size:
        np.minimum.at(out_v, own, va)
        win = va <= out_v[own]
        ow = own[win]
        out_m[ow], out_c[ow], out_s[ow] = ent[win], ca[win], sa[win]
    return out_v, out_c, out_s, out_m


def _radius(k: _Core) -> Array:
    """The core's farthest point from its centre (N,)."""
    if k.kind == "point":
        return np.zeros_like(k.r)
    if k.kind == "box":
        return _norm(k.h)
    out: Array = np.hypot(k.h[0], k.h[2])
    return out


def _rim_rim(A: _Core, B: _Core, u: Array, iters: int = 8) -> Array:
    """The rim-rim axis of two cylinders near the axis ``u`` (3, N), directed A -> B.

    Where the least overlap is along a rim-rim axis, the deepest points ``a`` of A (along u) and
    ``b`` of B (against u) are points of a rim each, and ``a - b`` is perpendicular to both rims'
    tangents: a stationary point of ``|a(alpha) - b(beta)|^2 / 2``, found by Newton's method in the
    two angles from the rim points of the supports along ``u``. Returns the unit axis ``ta x tb``
    (zero where the tangents are parallel).
    """
    aA, aB = A.R[:, 2], B.R[:, 2]
    e1, e2, f1, f2 = A.R[:, 0], A.R[:, 1], B.R[:, 0], B.R[:, 1]
    rA, rB = A.h[0], B.h[0]
    ca = A.c + (A.h[2] * _sgn(_dot(aA, u))) * aA
    cb = B.c - (B.h[2] * _sgn(_dot(aB, u))) * aB
    al = np.arctan2(_dot(e2, u), _dot(e1, u))
    be = np.arctan2(-_dot(f2, u), -_dot(f1, u))
    g, dl = _rim_dots(ca, e1, e2, cb, f1, f2)
    for _ in range(iters):
        ga, gb, haa, hbb, hab = _rim_terms(g, dl, rA, rB, al, be)
        det = haa * hbb - hab * hab
        ok = np.abs(det) > 1e-30
        dets = np.where(ok, det, 1.0)
        da = np.clip((hbb * ga - hab * gb) / dets, -0.5, 0.5)
        db = np.clip((haa * gb - hab * ga) / dets, -0.5, 0.5)
        al = np.where(ok, al - da, al)
        be = np.where(ok, be - db, be)
    ta = e2 * np.cos(al) - e1 * np.sin(al)
    tb = f2 * np.cos(be) - f1 * np.sin(be)
    n, ok = _normalised(_cross(ta, tb))
    return np.where(ok, n, 0.0)


def _cyl_depth(A: _Core, B: _Core) -> tuple[Array, Array]:
    """Penetration depth and axis of overlapping cores, at least one a cylinder: ``(depth, u)``.

    The least overlap over the fixed axes (the cylinders' axes, box faces, crosses of straight
    edges) and over the curved families, great circles of axes (:func:`_cyl_circles`), all sampled
    at once then refined together by :func:`_circle_min`; for two cylinders also rim-rim axes near
    the best sampled ones (:func:`_rim_rim`).
    Every candidate axis is scored by the exact overlap along it, so the depth is never below the
    truth.
    """
    n = A.c.shape[1]
    fixed: list[Array] = []
    straight_a: list[Array] = []
    straight_b: list[Array] = []
    for k, edges in ((A, straight_a), (B, straight_b)):
        if k.kind == "box":
            fixed.extend(k.R[:, j] for j in range(3))
            edges.extend(k.R[:, j] for j in range(3))
        elif k.kind == "cylinder":
            fixed.append(k.R[:, 2])
            edges.append(k.R[:, 2])
        elif k.kind == "segment":
            edges.append(k.R[:, 2])
    fixed.extend(_cross(ea, eb) for ea in straight_a for eb in straight_b)
    fixed.append(B.c - A.c)
    best, u_best = _best_axis(A, B, np.stack(fixed, axis=2))

    def consider(depth: Array, u: Array) -> None:
        nonlocal best, u_best
        better = depth < best
        best = np.where(better, depth, best)
        u_best = np.where(better, u, u_best)

    E1, E2 = _cyl_circles(A, B)
    F = E1.shape[2]
    coef, nl, ns = _circle_coefs(A, B, E1, E2)
    rows = np.arange(n)
    lip = _norm(B.c - A.c) + _radius(A) + _radius(B)
    v, c, s, m = _circle_min(coef, nl, ns, lip, best, F)
    got = np.flatnonzero(m >= 0)
    if got.size:
        j = m[got] // n
        u1, _ = _normalised(E1[:, got, j] * c[got] + E2[:, got, j] * s[got])
        best[got] = v[got]
        u_best[:, got] = u1

    if A.kind == "cylinder" and B.kind == "cylinder":
        # the rim-rim axes u = ta x tb of the sampled tangent angles, scored without vectors: with
        # ra x ta = a (so a . u = -ra . tb, b . u = ta . rb) every term is bilinear in the angles'
        # cosines and sines, from the dot products of A's e1, e2 with B's f1, f2 and delta . (e_i x f_j)
        e1, e2, f1, f2 = A.R[:, 0], A.R[:, 1], B.R[:, 0], B.R[:, 1]
        delta = B.c - A.c
        g11, g12, g21, g22 = _dot(e1, f1), _dot(e1, f2), _dot(e2, f1), _dot(e2, f2)
        k11, k12 = _dot(delta, _cross(e1, f1)), _dot(delta, _cross(e1, f2))
        k21, k22 = _dot(delta, _cross(e2, f1)), _dot(delta, _cross(e2, f2))
        grid = np.arange(_SAMPLES) * (np.pi / _SAMPLES)
        ca_, sa_ = np.cos(grid)[:, None, None], np.sin(grid)[:, None, None]  # alpha: axis 0
        cb_, sb_ = np.cos(grid)[None, :, None], np.sin(grid)[None, :, None]  # beta: axis 1
        ss, sc, cs, cc = sa_ * sb_, sa_ * cb_, ca_ * sb_, ca_ * cb_  # (S, S, 1)
        tatb = ss * g11 - sc * g12 - cs * g21 + cc * g22
        au = -(cc * g12 - cs * g11 - ss * g21 + sc * g22)  # -ra . tb
        bu = cc * g21 + cs * g22 - sc * g11 - ss * g12  # ta . rb
        du = ss * k11 - sc * k12 - cs * k21 + cc * k22
        uu = 1.0 - tatb * tatb
        okg = uu > 1e-24
        tot = (
            A.h[2] * np.abs(au)
            + A.h[0] * np.sqrt(np.maximum(uu - au * au, 0.0))
            + B.h[2] * np.abs(bu)
            + B.h[0] * np.sqrt(np.maximum(uu - bu * bu, 0.0))
            - np.abs(du)
        )
        vals2 = np.where(okg, tot / np.sqrt(np.where(okg, uu, 1.0)), np.inf).reshape(_SAMPLES * _SAMPLES, n)
        order = np.argpartition(vals2, _RIM_STARTS, axis=0)[:_RIM_STARTS]
        starts = [u_best]
        for ci in range(_RIM_STARTS):
            kc = order[ci]
            ia, ib = kc // _SAMPLES, kc % _SAMPLES
            ta = e2 * np.cos(grid[ia]) - e1 * np.sin(grid[ia])
            tb = f2 * np.cos(grid[ib]) - f1 * np.sin(grid[ib])
            u0 = _directed(A, B, _normalised(_cross(ta, tb))[0])
            consider(vals2[kc, rows], u0)
            starts.append(u0)
        K = len(starts)  # all starts at once: the cores repeated K times
        rep = np.tile(rows, K)
        Ak, Bk = A.take(rep), B.take(rep)
        u2 = _rim_rim(Ak, Bk, _directed(Ak, Bk, np.concatenate(starts, axis=1)))
        ok2 = _dot(u2, u2) > 0.5
        v2 = np.where(ok2, _overlap(Ak, Bk, np.where(ok2, u2, 1.0)), np.inf).reshape(K, n)
        k2 = np.argmin(v2, axis=0)
        consider(v2[k2, rows], u2.reshape(3, K, n)[:, k2, rows])
    return best, u_best


# ---------------------------------------------------------------------------------- pair drivers


def _solve(
    A: _Core,
    B: _Core,
    sep: SepFn,
    depth_fn: Callable[[_Core, _Core], tuple[Array, Array]] | None,
    lift: float = 0.0,
    resep: SepFn | None = None,
) -> tuple[Array, Array, Array, Array]:
    """Signed core distance with points and the unit direction A -> B: ``(d, pa, pb, n)``.

    ``sep`` computes separated cores; where the cores touch or overlap, ``depth_fn`` gives the depth
    and axis (None: the cores are flat, depth 0), and ``sep`` runs again with B moved out along the
    axis by the depth (plus ``lift``) to find the touching points (with ``resep`` if given). Where
    ``sep`` reports touching cores that the separating axes find apart after all (a negative depth),
    GJK gives the distance.
    """
    N = A.c.shape[1]
    d = np.empty(N)
    pa = np.empty((3, N))
    pb = np.empty((3, N))
    if N <= _CHUNK:
        d, pa, pb = sep(A, B)
    for lo in range(0, N if N > _CHUNK else 0, _CHUNK):
        sl = slice(lo, min(N, lo + _CHUNK))
        idx = np.arange(sl.start, sl.stop)
        Ac, Bc = A.take(idx), B.take(idx)
        d[sl], pa[:, sl], pb[:, sl] = sep(Ac, Bc)
    n = (pb - pa) / np.where(d > _TOUCH, d, 1.0)
    touch = np.flatnonzero(d <= _TOUCH)
    if touch.size:
        At, Bt = A.take(touch), B.take(touch)
        if depth_fn is None:
            # flat cores (point/segment pairs): depth 0; any normal of both segments' lines
            fb = _cross(At.R[:, 2], Bt.R[:, 2])
            ok = _norm(fb) > 1e-9
            u = np.where(ok, _unit(fb, fb), _perp(At.R[:, 2] if At.kind == "segment" else Bt.R[:, 2]))
            n[:, touch] = u
        else:
            dd = np.empty(touch.size)
            uu = np.empty((3, touch.size))
            for lo in range(0, touch.size, _CHUNK):
                sl = slice(lo, min(touch.size, lo + _CHUNK))
                ii = np.arange(sl.start, sl.stop)
                Ac, Bc = At.take(ii), Bt.take(ii)
                depth, u = depth_fn(Ac, Bc)
                u = _directed(Ac, Bc, u)
                qa, ok = _touch_points(Ac, Bc, u, depth)
                redo = np.flatnonzero(~ok)
                if redo.size:  # both deepest features flat (face on face): the touching points
                    Ar, Br, ur = Ac.take(redo), Bc.take(redo), u[:, redo]
                    shift = depth[redo] + lift
                    _, qa[:, redo], qb = (resep or sep)(Ar, Br.moved(ur * shift))
                    qa[:, redo] = qb - ur * lift
                dd[sl] = -depth
                uu[:, sl] = u
                pa[:, touch[sl]] = qa
                pb[:, touch[sl]] = qa - u * depth
            d[touch] = dd
            n[:, touch] = uu
            # the separating axes searched are not all axes: where they find the cores apart, or
            # overlapping by less than _UNSURE (a separating axis may have been missed), GJK decides
            unsure = dd > (-_UNSURE if resep is not None else 0.0)
            check = touch[unsure]
            if check.size:
                Aa, Ba = A.take(check), B.take(check)
                dg, ga, gb = _gjk(Aa, Ba)
                apart = dg > _TOUCH
                sel = check[apart]
                d[sel], pa[:, sel], pb[:, sel] = dg[apart], ga[:, apart], gb[:, apart]
                n[:, sel] = (gb - ga)[:, apart] / dg[apart]
    return d, pa, pb, n


def _sharpness(k: _Core, u: Array) -> Array:
    """How sharp the core's support along unit ``u`` (3, N) is: 0 where it is a face or an edge
    (several points), otherwise the least sine of the angle between ``u`` and a flat feature."""
    if k.kind == "point":
        return np.ones(u.shape[1:])
    if k.kind == "box":
        return np.minimum(
            np.minimum(np.abs(_dot(k.R[:, 0], u)), np.abs(_dot(k.R[:, 1], u))), np.abs(_dot(k.R[:, 2], u))
        )
    au = np.abs(_dot(k.R[:, 2], u))
    if k.kind == "segment":
        return au
    return np.minimum(au, np.sqrt(np.maximum(1.0 - au * au, 0.0)))


def _support_edge(k: _Core, u: Array, tol: float = 1e-6) -> tuple[Array, Array, Mask]:
    """The core's support feature along unit ``u`` (3, N) where it is an edge (a straight segment):
    ``(start, direction, is_edge)``: a box edge (u perpendicular to one box axis only), a whole
    segment core (u perpendicular to it), a cylinder's side line (u perpendicular to its axis)."""
    N = u.shape[1]
    if k.kind == "point":
        return k.c, np.zeros((3, N)), np.zeros(N, dtype=bool)
    if k.kind == "box":
        au = np.stack([_dot(k.R[:, j], u) for j in range(3)])  # (3, N)
        flat = np.abs(au) <= tol
        j = np.argmin(np.abs(au), axis=0)
        n = np.arange(N)
        start = k.c.copy()
        for m in range(3):
            am = k.R[:, m]
            start = start + np.where(j == m, -k.h[m], k.h[m] * np.sign(au[m])) * am
        direction = 2.0 * k.h[j, n] * k.R[:, j, n]
        return start, direction, flat.sum(axis=0) == 1
    a = k.R[:, 2]
    au = _dot(a, u)
    w = u - au * a
    wn = _norm(w)
    ok = wn > tol
    side = k.c + w * (k.h[0] * np.where(ok, 1.0, 0.0) / np.where(ok, wn, 1.0))
    return side - k.h[2] * a, (2.0 * k.h[2]) * a, (np.abs(au) <= tol) & (ok | (k.kind == "segment"))


def _touch_points(A: _Core, B: _Core, u: Array, depth: Array) -> tuple[Array, Mask]:
    """A's deepest point inside B for overlapping cores, along the unit axis ``u`` (3, N) A -> B of
    least overlap ``depth``: A's support point along ``u`` where it is a single point (a vertex, a
    rim point), else B's support point against ``u`` moved out by the depth. Returns the point and
    where it is sure (False: both supports flat, e.g. a face on a face)."""
    sa, sb = _sharpness(A, u), _sharpness(B, u)
    use_a = sa >= sb
    pa = np.where(use_a, _support(A, u), _support(B, -u) + u * depth)
    ok = np.maximum(sa, sb) > 1e-6
    if not ok.all():  # an edge against an edge: their closest points
        sa0, da, ea = _support_edge(A, u)
        sb0, db, eb = _support_edge(B, -u)
        both = ~ok & ea & eb
        if both.any():
            s, _t = _seg_seg(sa0, da, sb0 + u * depth, db)
            pa = np.where(both, sa0 + s * da, pa)
            ok = ok | both
    return pa, ok


def _swap(a: _Core, b: _Core, sw: Mask) -> tuple[_Core, _Core]:
    """Exchange A and B where ``sw`` (N,) is true (the same kind on both sides)."""

    def pick(x: Array, y: Array) -> Array:
        out: Array = np.where(sw, y, x)
        return out

    A = _Core(a.kind, pick(a.c, b.c), pick(a.R, b.R), pick(a.h, b.h), pick(a.r, b.r))
    B = _Core(b.kind, pick(b.c, a.c), pick(b.R, a.R), pick(b.h, a.h), pick(b.r, a.r))
    return A, B


_KEY_W = np.array([1.0, 1.618, 2.718, 0.577, 1.414, 1.732, 0.301, 0.693, 1.099, 0.123, 0.456, 0.789, 2.236])


def _key(k: _Core) -> Array:
    """A scalar per shape that orders two shapes of one kind the same way whichever is A."""
    x = np.concatenate((k.c, k.R.reshape(9, -1)[:7], k.h))
    out: Array = (_KEY_W[:, None] * x).sum(axis=0)
    return out


def _cyl_point(A: _Core, B: _Core) -> tuple[Array, Array, Array, Array]:
    """A cylinder, B a point core: closed form, separated or inside."""
    q = _rot_t(A.R, B.c - A.c)
    r, hl = A.h[0], A.h[2]
    rho = np.hypot(q[0], q[1])
    radial = np.where(rho > 1e-300, 1.0, 0.0) / np.where(rho > 1e-300, rho, 1.0)
    ux, uy = np.where(rho > 1e-300, q[0] * radial, 1.0), q[1] * radial
    rc = np.minimum(rho, r)
    cp = np.stack((ux * rc, uy * rc, np.clip(q[2], -hl, hl)))
    cp[0] = np.where(rho > 1e-300, cp[0], 0.0)
    dq = q - cp
    dist = _norm(dq)
    # inside: the nearer of the side and the caps
    dr = r - rho
    dz = hl - np.abs(q[2])
    cap = dz <= dr
    sz = _sgn(q[2])
    n_in = np.stack((np.where(cap, 0.0, ux), np.where(cap, 0.0, uy), np.where(cap, sz, 0.0)))
    c_in = np.stack((np.where(cap, q[0], ux * r), np.where(cap, q[1], uy * r), np.where(cap, sz * hl, q[2])))
    inside = dist <= _TOUCH
    n_loc = np.where(inside, n_in, dq / np.where(inside, 1.0, dist))
    c_loc = np.where(inside, c_in, cp)
    d = np.where(inside, -np.minimum(dr, dz), dist)
    pa = A.c + _rot(A.R, c_loc)
    n = _rot(A.R, n_loc)
    pb = pa + d * n
    return d, pa, pb, n


def _core_pair(A: _Core, B: _Core) -> tuple[Array, Array, Array, Array]:
    """Dispatch on the core kinds; A's kind ranks first in box, cylinder, segment, point."""
    ka, kb = A.kind, B.kind
    if ka in ("point", "segment"):
        return _solve(A, B, _sep_swept, None)
    if ka == "box" and kb in ("point", "segment"):
        return _solve(A, B, _sep_box_seg, lambda a, b: _best_axis(a, b, _polytope_axes(a, b)))
    if ka == "box" and kb == "box":
        if accel.enabled():  # the same algorithm compiled (robokin.collision._numba_boxes)
            c = np.ascontiguousarray
            out: tuple[Array, Array, Array, Array] = accel.boxes().box_box(
                c(A.c), c(A.R), c(A.h), c(B.c), c(B.R), c(B.h)
            )
            return out
        return _box_box(A, B)
    if kb == "point":
        return _cyl_point(A, B)
    if kb == "segment":
        return _solve(A, B, _sep_cyl_seg, _cyl_depth, lift=1e-9)
    if accel.enabled():  # the same algorithms compiled (robokin.collision._numba_cyl)
        c = np.ascontiguousarray
        fn = accel.cylinders().box_cyl if ka == "box" else accel.cylinders().cyl_cyl
        res: tuple[Array, Array, Array, Array] = fn(c(A.c), c(A.R), c(A.h), c(B.c), c(B.R), c(B.h))
        return res
    if ka == "box":
        return _solve(A, B, _sep_box_cyl_checked, _cyl_depth, lift=1e-7, resep=_sep_box_cyl)
    return _solve(A, B, _sep_cyl_cyl_checked, _cyl_depth, lift=1e-7, resep=_sep_cyl_cyl)


_RANK = {"box": 0, "cylinder": 1, "capsule": 2, "sphere": 3}


# ---------------------------------------------------------------------------------- public API
def _flat(a: Array, shape: tuple[int, ...], n: int, tail: tuple[int, ...]) -> Array:
    """``a`` broadcast to ``shape + tail``, flattened to ``n`` and turned component first."""
    b = np.broadcast_to(a, shape + tail).reshape((n,) + tail)
    return np.ascontiguousarray(b.T if len(tail) == 1 else b.transpose(1, 2, 0))


def _poses(T: ArrayLike) -> Array:
    a = np.asarray(T, dtype=float)
    if a.shape[-2:] != (4, 4):
        raise ValueError(f"a pose is a (..., 4, 4) array, got shape {a.shape}")
    return a


def _halves(kind: str, half: ArrayLike) -> Array:
    if kind not in KINDS:
        raise ValueError(f"unknown shape kind {kind!r}: one of {', '.join(KINDS)}")
    a = np.asarray(half, dtype=float)
    if a.shape[-1:] != (3,):
        raise ValueError(f"a shape's half is a (..., 3) array, got shape {a.shape}")
    return a


def pair_distance(
    kind_a: str, half_a: ArrayLike, T_a: ArrayLike, kind_b: str, half_b: ArrayLike, T_b: ArrayLike
) -> Distance:
    """Signed distance and witness points of shapes A and B, batched.

    Parameters
    ----------
    kind_a, kind_b : str
        "sphere", "capsule", "cylinder" or "box" (see :mod:`robokin.shapes`).
    half_a, half_b : (3,) or (..., 3) array_like
        The shapes' sizes in half measures, m: sphere (r, 0, 0), capsule and cylinder (r, half
        length along local z, 0), box (hx, hy, hz).
    T_a, T_b : (4, 4) or (..., 4, 4) array_like
        World poses of the shapes' centres. All four arrays broadcast together.

    Returns
    -------
    Distance
        ``distance`` (...,): > 0 the gap, < 0 minus the penetration depth (m); ``point_a``,
        ``point_b`` (..., 3): the witness points in the world, ``|point_a - point_b| = |distance|``.
    """
    ha, hb = _halves(kind_a, half_a), _halves(kind_b, half_b)
    Ta, Tb = _poses(T_a), _poses(T_b)
    if _RANK[kind_a] > _RANK[kind_b]:
        r = pair_distance(kind_b, hb, Tb, kind_a, ha, Ta)
        return Distance(r.distance, r.point_b, r.point_a)
    shape = np.broadcast_shapes(ha.shape[:-1], hb.shape[:-1], Ta.shape[:-2], Tb.shape[:-2])
    N = int(np.prod(shape, dtype=np.int64))
    A = _core(
        kind_a,
        _flat(ha, shape, N, (3,)),
        _flat(Ta[..., :3, :3], shape, N, (3, 3)),
        _flat(Ta[..., :3, 3], shape, N, (3,)),
    )
    B = _core(
        kind_b,
        _flat(hb, shape, N, (3,)),
        _flat(Tb[..., :3, :3], shape, N, (3, 3)),
        _flat(Tb[..., :3, 3], shape, N, (3,)),
    )
    sw = None
    if kind_a == kind_b:
        sw = _key(A) > _key(B)
        A, B = _swap(A, B, sw)
    d, pa, pb, n = _core_pair(A, B)
    dist = d - A.r - B.r
    pa = pa + A.r * n
    pb = pb - B.r * n
    if sw is not None:
        pa, pb = np.where(sw, pb, pa), np.where(sw, pa, pb)
    return Distance(dist.reshape(shape), pa.T.reshape(shape + (3,)), pb.T.reshape(shape + (3,)))


def halfspace_distance(
    kind: str, half: ArrayLike, T: ArrayLike, normal: ArrayLike = (0.0, 0.0, 1.0), offset: float = 0.0
) -> Distance:
    """Signed distance of a shape to the half space ``{x : normal . x <= offset}``, batched.

    Parameters
    ----------
    kind : str
        "sphere", "capsule", "cylinder" or "box".
    half : (3,) or (..., 3) array_like
        The shape's size in half measures (m), as in :func:`pair_distance`.
    T : (4, 4) or (..., 4, 4) array_like
        World pose of the shape's centre.
    normal : (3,) or (..., 3) array_like
        The half space's outward normal (normalised here); the table top is ``(0, 0, 1)``.
    offset : float
        The plane is ``normal . x = offset`` (m, along the unit normal).

    Returns
    -------
    Distance
        ``distance`` (...,): > 0 the height of the shape's lowest point above the plane, < 0 minus
        how deep it goes in; ``point_a`` (..., 3) that lowest point, ``point_b`` (..., 3) its
        projection on the plane.
    """
    h = _halves(kind, half)
    Tm = _poses(T)
    nrm = np.asarray(normal, dtype=float)
    shape = np.broadcast_shapes(h.shape[:-1], Tm.shape[:-2], nrm.shape[:-1])
    N = int(np.prod(shape, dtype=np.int64))
    k = _core(
        kind, _flat(h, shape, N, (3,)), _flat(Tm[..., :3, :3], shape, N, (3, 3)), _flat(Tm[..., :3, 3], shape, N, (3,))
    )
    u = _flat(nrm, shape, N, (3,))
    un = _norm(u)
    if np.any(un < 1e-12):
        raise ValueError("the half space's normal is zero")
    u = u / un
    low = _support(k, -u) - k.r * u
    dist = _dot(u, low) - offset
    on = low - dist * u
    return Distance(dist.reshape(shape), low.T.reshape(shape + (3,)), on.T.reshape(shape + (3,)))
