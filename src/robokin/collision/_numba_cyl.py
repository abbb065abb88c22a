"""Compiled cylinder-box and cylinder-cylinder distances (numba), pair by pair.

The algorithms of :mod:`robokin.collision.distance` in the same order, scalar, with the same
arithmetic (no ``fastmath``): :func:`box_cyl` is ``_solve(A, B, _sep_box_cyl_checked,
_cyl_depth, lift=1e-7, resep=_sep_box_cyl)`` and :func:`cyl_cyl` the same with ``_sep_cyl_cyl``.
Separated: the box's edges against the solid cylinder (Newton's method along the edge) and the
cylinder's support against the box's faces; two cylinders' side-side, cap-support, rim-line and
rim-rim candidates; each certified by the separation along the direction found. Touching or
overlapping: the least overlap over the fixed axes, the great circles of axes (sampled, then
zoomed with the Lipschitz pruning) and, for two cylinders, the rim-rim axes; the witness points
from the supports, or the separated algorithm once more with B moved out; GJK where the overlap is
under 1e-5 m. Used by :func:`robokin.collision.distance.pair_distance` when the accelerator is on
(:mod:`robokin.accel`); tested against the NumPy code to 1e-12.

Vectors are tuples of three floats (no allocations in the pair loop). The constant angles (the
circles' samples, the zoom's half brackets) are computed by NumPy as the reference computes them
and handed in; the angles found by Newton's method use the C library's trigonometry, as NumPy
does on the machines tested (agreement to rounding either way: every iteration there converges).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import njit
from numpy.typing import NDArray

from robokin.collision import _numba_boxes

Array = NDArray[Any]
Vec = tuple[float, float, float]

BOX, CYL = 0, 1
_TOUCH = 1e-10
_UNSURE = 1e-5
_GJK_TOL = 1e-10
_GJK_ITERS = 64
_CIRCLE_SAMPLES = 16
_SAMPLES = 8
_ZOOM_TOL = 5e-7
_NEWTON_ITERS = 14
_RIM_STARTS = 3
_INF = np.inf
#: the margin (m) by which a candidate's lower bound must exceed the best distance to be skipped
_SKIP = 1e-9
#: :func:`robokin.collision._numba_boxes._seg_seg`, here on tuples
_seg_seg: Any = _numba_boxes._seg_seg


def _tables() -> tuple[Array, ...]:
    """The constant cosines and sines, by NumPy as :mod:`.distance` computes them."""
    S = _CIRCLE_SAMPLES
    step = np.pi / S
    grid = np.arange(S) * step
    mid = grid + 0.5 * step
    halves = []
    width = step
    while width > _ZOOM_TOL:
        h = 0.5 * width
        halves.append((np.cos(h), np.sin(h)))
        width = h
    rg = np.arange(_SAMPLES) * (np.pi / _SAMPLES)
    return (
        np.cos(grid),
        np.sin(grid),
        np.cos(mid),
        np.sin(mid),
        np.array([c for c, _ in halves]),
        np.array([s for _, s in halves]),
        np.cos(rg),
        np.sin(rg),
    )


TABLES = _tables()


# ---------------------------------------------------------------------------------- vectors
@njit(cache=True, nogil=True)
def _dot(a: Vec, b: Vec) -> float:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@njit(cache=True, nogil=True)
def _cross(a: Vec, b: Vec) -> Vec:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@njit(cache=True, nogil=True)
def _add(a: Vec, b: Vec) -> Vec:
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


@njit(cache=True, nogil=True)
def _sub(a: Vec, b: Vec) -> Vec:
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


@njit(cache=True, nogil=True)
def _mul(s: float, a: Vec) -> Vec:
    return (s * a[0], s * a[1], s * a[2])


@njit(cache=True, nogil=True)
def _neg(a: Vec) -> Vec:
    return (-a[0], -a[1], -a[2])


@njit(cache=True, nogil=True)
def _norm(a: Vec) -> float:
    return math.sqrt(_dot(a, a))


@njit(cache=True, nogil=True)
def _clip(x: float, lo: float, hi: float) -> float:
    return lo if x < lo else hi if x > hi else x


@njit(cache=True, nogil=True)
def _sgn(x: float) -> float:
    return -1.0 if x < 0.0 else 1.0


@njit(cache=True, nogil=True)
def _sign(x: float) -> float:
    """``np.sign``: 0 at 0."""
    return 1.0 if x > 0.0 else -1.0 if x < 0.0 else 0.0


@njit(cache=True, nogil=True)
def _rot(X: Vec, Y: Vec, Z: Vec, v: Vec) -> Vec:
    """``R @ v`` for ``R``'s columns ``X, Y, Z``."""
    return (
        X[0] * v[0] + Y[0] * v[1] + Z[0] * v[2],
        X[1] * v[0] + Y[1] * v[1] + Z[1] * v[2],
        X[2] * v[0] + Y[2] * v[1] + Z[2] * v[2],
    )


@njit(cache=True, nogil=True)
def _rot_t(X: Vec, Y: Vec, Z: Vec, v: Vec) -> Vec:
    """``R.T @ v`` for ``R``'s columns ``X, Y, Z``."""
    return (
        X[0] * v[0] + X[1] * v[1] + X[2] * v[2],
        Y[0] * v[0] + Y[1] * v[1] + Y[2] * v[2],
        Z[0] * v[0] + Z[1] * v[1] + Z[2] * v[2],
    )


@njit(cache=True, nogil=True)
def _unit(a: Vec, fallback: Vec) -> Vec:
    n = _norm(a)
    if n > 1e-300:
        return (a[0] / n, a[1] / n, a[2] / n)
    return fallback


@njit(cache=True, nogil=True)
def _perp(a: Vec) -> Vec:
    """:func:`robokin.collision.distance._perp`."""
    x0, x1, x2 = abs(a[0]), abs(a[1]), abs(a[2])
    ix = x0 <= x1 and x0 <= x2
    iy = (not ix) and x1 <= x2
    e = (1.0 if ix else 0.0, 1.0 if iy else 0.0, 1.0 if (not ix and not iy) else 0.0)
    return _unit(_cross(a, e), (1.0, 0.0, 0.0))


@njit(cache=True, nogil=True)
def _normalised(u: Vec) -> tuple[Vec, bool]:
    n = _norm(u)
    ok = n > 1e-12
    s = n if ok else 1.0
    return (u[0] / s, u[1] / s, u[2] / s), ok


# ---------------------------------------------------------------------------------- cores
# A core: (kind, centre, X, Y, Z (the rotation's columns), h): a box's half extents, or a
# cylinder's (radius, 0, half length).


@njit(cache=True, nogil=True)
def _extent(kind: int, X: Vec, Y: Vec, Z: Vec, h: Vec, u: Vec) -> float:
    if kind == BOX:
        out = 0.0
        out = out + h[0] * abs(_dot(X, u))
        out = out + h[1] * abs(_dot(Y, u))
        return out + h[2] * abs(_dot(Z, u))
    au = _dot(Z, u)
    side = _norm(_cross(Z, u))
    return h[2] * abs(au) + h[0] * side


@njit(cache=True, nogil=True)
def _support(kind: int, c: Vec, X: Vec, Y: Vec, Z: Vec, h: Vec, u: Vec) -> Vec:
    if kind == BOX:
        out = _add(c, _mul(h[0] * _sign(_dot(X, u)), X))
        out = _add(out, _mul(h[1] * _sign(_dot(Y, u)), Y))
        return _add(out, _mul(h[2] * _sign(_dot(Z, u)), Z))
    au = _dot(Z, u)
    out = _add(c, _mul(h[2] * _sign(au), Z))
    w = _sub(u, _mul(au, Z))
    w = _sub(w, _mul(_dot(Z, w), Z))
    wn = _norm(w)
    ok = wn > 1e-9 * (_norm(u) + 1e-300)
    f = (h[0] * (1.0 if ok else 0.0)) / (wn if ok else 1.0)
    return _add(out, _mul(f, w))


@njit(cache=True, nogil=True)
def _overlap(
    ka: int, ca: Vec, Xa: Vec, Ya: Vec, Za: Vec, ha: Vec, kb: int, cb: Vec, Xb: Vec, Yb: Vec, Zb: Vec, hb: Vec, u: Vec
) -> float:
    return _extent(ka, Xa, Ya, Za, ha, u) + _extent(kb, Xb, Yb, Zb, hb, u) - abs(_dot(_sub(cb, ca), u))


@njit(cache=True, nogil=True)
def _sep_ok(
    ka: int,
    ca: Vec,
    Xa: Vec,
    Ya: Vec,
    Za: Vec,
    ha: Vec,
    kb: int,
    cb: Vec,
    Xb: Vec,
    Yb: Vec,
    Zb: Vec,
    hb: Vec,
    d: float,
    pa: Vec,
    pb: Vec,
) -> bool:
    """:func:`robokin.collision.distance._certified`."""
    if not d > _TOUCH:
        return True
    u = ((pb[0] - pa[0]) / d, (pb[1] - pa[1]) / d, (pb[2] - pa[2]) / d)
    sep = _dot(u, _sub(cb, ca)) - _extent(ka, Xa, Ya, Za, ha, u) - _extent(kb, Xb, Yb, Zb, hb, u)
    return sep >= d - _GJK_TOL


@njit(cache=True, nogil=True)
def _side_point(c: Vec, Z: Vec, h: Vec, x: Vec) -> Vec:
    """:func:`robokin.collision.distance._side_point` of a cylinder."""
    z = _clip(_dot(_sub(x, c), Z), -h[2], h[2])
    foot = _add(c, _mul(z, Z))
    v = _sub(x, foot)
    v = _sub(v, _mul(_dot(v, Z), Z))
    return _add(foot, _mul(h[0], _unit(v, _perp(Z))))


# ---------------------------------------------------------------------------------- segment kernels
@njit(cache=True, nogil=True)
def _seg_box(p0: Vec, d: Vec, h: Vec) -> tuple[Vec, Vec, float]:
    """:func:`robokin.collision.distance._seg_box` of one segment: ``(q, b, d2)``."""
    tb0 = 0.0
    tb1 = 1.0
    t_lo, t_hi, g_lo, g_hi = -1.0, 2.0, -_INF, _INF
    for i in range(8):
        if i == 0:
            t = tb0
        elif i == 1:
            t = tb1
        else:
            k = (i - 2) % 3
            inv = 1.0 / d[k] if abs(d[k]) > 1e-300 else 0.0
            t = _clip(((-h[k] if i < 5 else h[k]) - p0[k]) * inv, 0.0, 1.0)
        g = 0.0
        for k in range(3):
            x = p0[k] + t * d[k]
            g = g + (x - _clip(x, -h[k], h[k])) * d[k]
        if g <= 0.0:
            t_lo = max(t_lo, t)
            g_lo = max(g_lo, g)
        else:
            t_hi = min(t_hi, t)
            g_hi = min(g_hi, g)
    den = g_hi - g_lo
    if t_lo >= 0.0 and t_hi <= 1.0 and den > 0.0:
        t = t_lo - g_lo * (t_hi - t_lo) / den
    else:
        t = 0.0 if t_lo < 0.0 else 1.0 if t_hi > 1.0 else t_lo
    t = _clip(t, 0.0, 1.0)
    q = (p0[0] + t * d[0], p0[1] + t * d[1], p0[2] + t * d[2])
    b = (_clip(q[0], -h[0], h[0]), _clip(q[1], -h[1], h[1]), _clip(q[2], -h[2], h[2]))
    e = _sub(q, b)
    return q, b, _dot(e, e)


@njit(cache=True, nogil=True)
def _g_dg(t: float, p: Vec, e: Vec, r: float, hl: float) -> tuple[float, float, float]:
    x = p[0] + t * e[0]
    y = p[1] + t * e[1]
    z = p[2] + t * e[2]
    bb = e[0] * e[0] + e[1] * e[1]
    pb = x * e[0] + y * e[1]
    inv = 1.0 / max(math.sqrt(x * x + y * y), 1e-300)
    out = r * inv < 1.0
    ri = r * inv if out else 1.0
    ez = z - _clip(z, -hl, hl)
    g = (1.0 - ri) * pb + ez * e[2]
    dg = (bb - ri * (bb - pb * pb * inv * inv) if out else 0.0) + (e[2] * e[2] if ez != 0.0 else 0.0)
    return g, dg, bb + e[2] * e[2]


@njit(cache=True, nogil=True)
def _seg_cyl(p0: Vec, d: Vec, r: float, hl: float) -> tuple[Vec, Vec, float]:
    """:func:`robokin.collision.distance._seg_cyl` of one segment: ``(p, q, d2)``."""
    g0 = _g_dg(0.0, p0, d, r, hl)[0]
    g1 = _g_dg(0.0 + 1.0, p0, d, r, hl)[0]
    span = g1 - g0
    t_all = _clip(-g0 / span if span > 0.0 else 0.5, 0.0, 1.0)
    if g0 < 0.0 and g1 > 0.0:
        t, lo, hi = t_all, 0.0, 1.0
        for _ in range(_NEWTON_ITERS):
            g, dg, dd = _g_dg(t, p0, d, r, hl)
            if g < 0.0:
                lo = t
            else:
                hi = t
            tn = t - g / (dg if dg > 0.0 else _INF)
            done = abs(g) <= 1e-15 * dd
            newton = tn >= lo and tn <= hi
            t_new = t if done else (tn if newton else 0.5 * (lo + hi))
            fin = done or (newton and abs(tn - t) <= 1e-13)
            t = t_new
            if fin:
                break
        t_all = t
    if g0 >= 0.0:
        t_all = 0.0
    elif g1 <= 0.0:
        t_all = 1.0
    p = (p0[0] + t_all * d[0], p0[1] + t_all * d[1], p0[2] + t_all * d[2])
    rho = math.hypot(p[0], p[1])
    k = min(1.0, r / max(rho, 1e-300))
    q = (p[0] * k, p[1] * k, _clip(p[2], -hl, hl))
    e = _sub(p, q)
    return p, q, _dot(e, e)


# ---------------------------------------------------------------------------------- separated cores
@njit(cache=True, nogil=True)
def _sep_box_cyl(
    cA: Vec, XA: Vec, YA: Vec, ZA: Vec, hA: Vec, cB: Vec, XB: Vec, YB: Vec, ZB: Vec, hB: Vec
) -> tuple[float, Vec, Vec]:
    """:func:`robokin.collision.distance._sep_box_cyl` of one pair."""
    r, hl = hB[0], hB[2]
    cb = _rot_t(XA, YA, ZA, _sub(cB, cA))
    aB = _rot_t(XA, YA, ZA, ZB)
    s = (_sgn(cb[0]), _sgn(cb[1]), _sgn(cb[2]))
    wide = False
    for m in range(3):
        reach = hl * abs(aB[m]) + r * math.sqrt(max(1.0 - aB[m] * aB[m], 0.0))
        if reach - abs(cb[m]) >= hA[m] - 1e-9 * (hA[m] + reach):
            wide = True
    ca = _rot_t(XB, YB, ZB, _sub(cA, cB))
    ax0 = _mul(hA[0], _rot_t(XB, YB, ZB, XA))
    ax1 = _mul(hA[1], _rot_t(XB, YB, ZB, YA))
    ax2 = _mul(hA[2], _rot_t(XB, YB, ZB, ZA))
    best = _INF
    pe_b = (0.0, 0.0, 0.0)
    qe_b = (0.0, 0.0, 0.0)
    for k in range(3):
        a_k = ax0 if k == 0 else ax1 if k == 1 else ax2
        k1, k2 = (k + 1) % 3, (k + 2) % 3
        a1 = ax0 if k1 == 0 else ax1 if k1 == 1 else ax2
        a2 = ax0 if k2 == 0 else ax1 if k2 == 1 else ax2
        p0 = _add(_add(_sub(ca, a_k), _mul(s[k1], a1)), _mul(s[k2], a2))
        pe, qe, d2 = _seg_cyl(p0, _mul(2.0, a_k), r, hl)
        if d2 < best:
            best, pe_b, qe_b = d2, pe, qe
    if wide:
        best = _INF
        for e in range(12):
            k = e // 4
            i, j = (1, 2) if k == 0 else (0, 2) if k == 1 else (0, 1)
            si = -1.0 if (e % 4) < 2 else 1.0
            sj = -1.0 if e % 2 == 0 else 1.0
            st = [0.0, 0.0, 0.0]
            st[k], st[i], st[j] = -1.0, si, sj
            dr = [0.0, 0.0, 0.0]
            dr[k] = 2.0
            p0 = (
                ((ca[0] + ax0[0] * st[0]) + ax1[0] * st[1]) + ax2[0] * st[2],
                ((ca[1] + ax0[1] * st[0]) + ax1[1] * st[1]) + ax2[1] * st[2],
                ((ca[2] + ax0[2] * st[0]) + ax1[2] * st[1]) + ax2[2] * st[2],
            )
            dw = (
                (ax0[0] * dr[0] + ax1[0] * dr[1]) + ax2[0] * dr[2],
                (ax0[1] * dr[0] + ax1[1] * dr[1]) + ax2[1] * dr[2],
                (ax0[2] * dr[0] + ax1[2] * dr[1]) + ax2[2] * dr[2],
            )
            pe, qe, d2 = _seg_cyl(p0, dw, r, hl)
            if d2 < best:
                best, pe_b, qe_b = d2, pe, qe
    pa = _add(cB, _rot(XB, YB, ZB, pe_b))
    pb = _add(cB, _rot(XB, YB, ZB, qe_b))
    for j in range(3):  # the cylinder's support points against the box's faces towards its centre
        av = -s[j] * aB[j]
        w0, w1, w2 = -av * aB[0], -av * aB[1], -av * aB[2]
        if j == 0:
            w0 -= s[0]
        elif j == 1:
            w1 -= s[1]
        else:
            w2 -= s[2]
        w = (w0, w1, w2)
        w = _sub(w, _mul(_dot(aB, w), aB))
        wn = _norm(w)
        ok = wn > 1e-9
        f = (r * (1.0 if ok else 0.0)) / (wn if ok else 1.0)
        q = _add(_add(cb, _mul(hl * _sign(av), aB)), _mul(f, w))
        gap = s[j] * q[j] - hA[j]
        k1, k2 = (j + 1) % 3, (j + 2) % 3
        inside = gap > 0.0 and abs(q[k1]) <= hA[k1] and abs(q[k2]) <= hA[k2]
        if inside and gap * gap < best:
            face = s[j] * hA[j]
            bq = (face if j == 0 else q[0], face if j == 1 else q[1], face if j == 2 else q[2])
            best = gap * gap
            pa = _add(cA, _rot(XA, YA, ZA, bq))
            pb = _add(cA, _rot(XA, YA, ZA, q))
    d2x = _seg_box(_sub(cb, _mul(hl, aB)), _mul(2.0 * hl, aB), hA)[2]
    if d2x <= 0.0:
        best = 0.0
    return math.sqrt(best), pa, pb


@njit(cache=True, nogil=True)
def _rim_vs_line(C: Vec, e1: Vec, e2: Vec, r: float, p: Vec, b: Vec) -> Vec:
    """:func:`robokin.collision.distance._rim_vs_line` of one circle."""
    q = _sub(C, p)
    qe1, qe2, qb, be1, be2 = _dot(q, e1), _dot(q, e2), _dot(q, b), _dot(b, e1), _dot(b, e2)
    al = math.atan2(qb * be2 - qe2, qb * be1 - qe1)
    rr = r * r
    for _ in range(_NEWTON_ITERS // 2):
        cs, sn = math.cos(al), math.sin(al)
        rab = be1 * cs + be2 * sn
        tab = be2 * cs - be1 * sn
        wb = qb + r * rab
        g = r * ((qe2 * cs - qe1 * sn) - wb * tab)
        h = rr * (1.0 - tab * tab) - r * ((qe1 * cs + qe2 * sn + r) - wb * rab)
        al = al - _clip(g / (h if h > 1e-30 else abs(h) + rr + 1e-300), -0.5, 0.5)
    ca, sa = math.cos(al), math.sin(al)
    return (
        C[0] + r * (e1[0] * ca + e2[0] * sa),
        C[1] + r * (e1[1] * ca + e2[1] * sa),
        C[2] + r * (e1[2] * ca + e2[2] * sa),
    )


@njit(cache=True, nogil=True)
def _rim_terms(
    g: tuple[float, float, float, float],
    dl: tuple[float, float, float, float],
    rA: float,
    rB: float,
    al: float,
    be: float,
) -> tuple[float, float, float, float, float]:
    """:func:`robokin.collision.distance._rim_terms`."""
    g11, g12, g21, g22 = g
    de1, de2, df1, df2 = dl
    ca, sa, cb, sb = math.cos(al), math.sin(al), math.cos(be), math.sin(be)
    x1, x2 = g11 * cb + g12 * sb, g21 * cb + g22 * sb
    y1, y2 = g12 * cb - g11 * sb, g22 * cb - g21 * sb
    rarb, tarb = ca * x1 + sa * x2, ca * x2 - sa * x1
    ratb, tatb = ca * y1 + sa * y2, ca * y2 - sa * y1
    wta = de2 * ca - de1 * sa - rB * tarb
    wra = de1 * ca + de2 * sa + rA - rB * rarb
    wtb = df2 * cb - df1 * sb + rA * ratb
    wrb = df1 * cb + df2 * sb + rA * rarb - rB
    return rA * wta, -rB * wtb, rA * rA - rA * wra, rB * rB + rB * wrb, -rA * rB * tatb


@njit(cache=True, nogil=True)
def _rim_dots(
    CA: Vec, e1: Vec, e2: Vec, CB: Vec, f1: Vec, f2: Vec
) -> tuple[tuple[float, float, float, float], tuple[float, float, float, float]]:
    D = _sub(CA, CB)
    return (_dot(e1, f1), _dot(e1, f2), _dot(e2, f1), _dot(e2, f2)), (
        _dot(D, e1),
        _dot(D, e2),
        _dot(D, f1),
        _dot(D, f2),
    )


@njit(cache=True, nogil=True)
def _rim_vs_rim(CA: Vec, e1: Vec, e2: Vec, rA: float, CB: Vec, f1: Vec, f2: Vec, rB: float) -> tuple[Vec, Vec]:
    """:func:`robokin.collision.distance._rim_vs_rim` of one pair of circles."""
    g, dl = _rim_dots(CA, e1, e2, CB, f1, f2)
    al = math.atan2(-dl[1], -dl[0])
    be = math.atan2(dl[3], dl[2])
    for _ in range(_NEWTON_ITERS // 2):
        ga, gb, haa, hbb, hab = _rim_terms(g, dl, rA, rB, al, be)
        det = haa * hbb - hab * hab
        if det > 1e-30 and haa > 0.0:
            da = (hbb * ga - hab * gb) / det
            db = (haa * gb - hab * ga) / det
        else:
            da = ga / (abs(haa) + rA * rA)
            db = gb / (abs(hbb) + rB * rB)
        al = al - _clip(da, -0.5, 0.5)
        be = be - _clip(db, -0.5, 0.5)
    ca, sa, cb, sb = math.cos(al), math.sin(al), math.cos(be), math.sin(be)
    pa = (
        CA[0] + rA * (e1[0] * ca + e2[0] * sa),
        CA[1] + rA * (e1[1] * ca + e2[1] * sa),
        CA[2] + rA * (e1[2] * ca + e2[2] * sa),
    )
    pb = (
        CB[0] + rB * (f1[0] * cb + f2[0] * sb),
        CB[1] + rB * (f1[1] * cb + f2[1] * sb),
        CB[2] + rB * (f1[2] * cb + f2[2] * sb),
    )
    return pa, pb


@njit(cache=True, nogil=True)
def _d2(a: Vec, b: Vec) -> float:
    e = _sub(b, a)
    return _dot(e, e)


@njit(cache=True, nogil=True)
def _point_axis(x: Vec, c: Vec, Z: Vec, hl: float) -> float:
    """The distance of ``x`` from the axis segment of half length ``hl`` through ``c`` along unit ``Z``."""
    v = _sub(x, c)
    z = _clip(_dot(v, Z), -hl, hl)
    return _norm(_sub(v, _mul(z, Z)))


@njit(cache=True, nogil=True)
def _sep_cyl_cyl(
    cA: Vec, XA: Vec, YA: Vec, ZA: Vec, hA: Vec, cB: Vec, XB: Vec, YB: Vec, ZB: Vec, hB: Vec
) -> tuple[float, Vec, Vec]:
    """:func:`robokin.collision.distance._sep_cyl_cyl` of one pair."""
    p1, d1 = _sub(cA, _mul(hA[2], ZA)), _mul(2.0 * hA[2], ZA)
    p2, d2 = _sub(cB, _mul(hB[2], ZB)), _mul(2.0 * hB[2], ZB)
    s, t = _seg_seg(p1, d1, p2, d2)
    qa, qb = _add(p1, _mul(s, d1)), _add(p2, _mul(t, d2))
    out_a, out_b = _side_point(cA, ZA, hA, qb), _side_point(cB, ZB, hB, qa)
    best = _d2(out_a, out_b)
    sA = _sgn(_dot(ZA, _sub(cB, cA)))
    sB = _sgn(_dot(ZB, _sub(cA, cB)))
    for x_is_a in (True, False):  # a cap against the other's support point
        if x_is_a:
            cX, XX, YX, ZX, hX, cY, ZY, hY, sY = cA, XA, YA, ZA, hA, cB, ZB, hB, sB
        else:
            cX, XX, YX, ZX, hX, cY, ZY, hY, sY = cB, XB, YB, ZB, hB, cA, ZA, hA, sA
        q = _support(CYL, cX, XX, YX, ZX, hX, _mul(-sY, ZY))
        z = _dot(_sub(q, cY), ZY)
        rad = _sub(_sub(q, cY), _mul(z, ZY))
        if sY * z > hY[2] and _dot(rad, rad) <= hY[0] * hY[0]:
            y = _sub(q, _mul(z - sY * hY[2], ZY))
            xa, xb = (q, y) if x_is_a else (y, q)
            d2_ = _d2(xa, xb)
            if d2_ < best:
                best, out_a, out_b = d2_, xa, xb
    # the facing rims (first) and the far ones against the other's side line, and each other
    CA0 = _add(cA, _mul(sA * hA[2], ZA))
    CA1 = _sub(cA, _mul(sA * hA[2], ZA))
    CB0 = _add(cB, _mul(sB * hB[2], ZB))
    CB1 = _sub(cB, _mul(sB * hB[2], ZB))
    # a rim's candidate is skipped where a lower bound of its distance (its circle's centre from
    # the other's axis or rim centre, less the radii) exceeds the best so far: it cannot win
    lim = math.sqrt(best) + _SKIP
    for a_rim in (True, False):
        cX, XX, YX, rX, cY, ZY, hY = (cA, XA, YA, hA[0], cB, ZB, hB) if a_rim else (cB, XB, YB, hB[0], cA, ZA, hA)
        C0, C1 = (CA0, CA1) if a_rim else (CB0, CB1)
        k_on, k_off, k2 = C0, C0, _INF
        for far in (False, True):
            C = C1 if far else C0
            if _point_axis(C, cY, ZY, hY[2]) - rX - hY[0] > lim:
                continue
            x_on = _rim_vs_line(C, XX, YX, rX, cY, ZY)
            x_off = _side_point(cY, ZY, hY, x_on)
            d2_ = _d2(x_on, x_off)
            if d2_ < k2:
                k_on, k_off, k2 = x_on, x_off, d2_
        if k2 < best:
            best = k2
            out_a, out_b = (k_on, k_off) if a_rim else (k_off, k_on)
            lim = math.sqrt(best) + _SKIP
    k2 = _INF
    ka = kb = CA0
    for m in range(4):
        C, D = (CA0 if m < 2 else CA1), (CB0 if m % 2 == 0 else CB1)
        if _norm(_sub(C, D)) - hA[0] - hB[0] > lim:
            continue
        xa, xb = _rim_vs_rim(C, XA, YA, hA[0], D, XB, YB, hB[0])
        if _d2(xa, xb) < k2:
            ka, kb, k2 = xa, xb, _d2(xa, xb)
    if k2 < best:
        best, out_a, out_b = k2, ka, kb
    return math.sqrt(best), out_a, out_b


# ---------------------------------------------------------------------------------- penetration
@njit(cache=True, nogil=True)
def _circle_value(coef: Array, f: int, nl: int, ns: int, c: float, s: float) -> float:
    """:func:`robokin.collision.distance._circle_value` of circle ``f``."""
    tot = -abs(coef[2 * nl, f] * c + coef[2 * nl + 1, f] * s)
    for i in range(nl):
        tot += abs(coef[2 * i, f] * c + coef[2 * i + 1, f] * s)
    for m in range(ns):
        o = 2 * nl + 2 + 3 * m
        ax = coef[o + 1, f] * c + coef[o + 2, f] * s
        tot += coef[o, f] * math.sqrt(max(1.0 - ax * ax, 0.0))
    return float(tot)


@njit(cache=True, nogil=True)
def _circle_values2(coef: Array, f: int, nl: int, c1: float, s1: float, c2: float, s2: float) -> tuple[float, float]:
    """:func:`_circle_value` at two angles, unrolled for the two layouts (a box and a cylinder:
    ``nl`` 4, ``ns`` 1; two cylinders: 2, 2), each sum in the reference's order."""
    if nl == 4:
        a0, b0, a1, b1, a2, b2, a3, b3 = (
            coef[0, f],
            coef[1, f],
            coef[2, f],
            coef[3, f],
            coef[4, f],
            coef[5, f],
            coef[6, f],
            coef[7, f],
        )
        p, q, r, x, y = coef[8, f], coef[9, f], coef[10, f], coef[11, f], coef[12, f]
        t1 = -abs(p * c1 + q * s1)
        t2 = -abs(p * c2 + q * s2)
        t1 += abs(a0 * c1 + b0 * s1)
        t2 += abs(a0 * c2 + b0 * s2)
        t1 += abs(a1 * c1 + b1 * s1)
        t2 += abs(a1 * c2 + b1 * s2)
        t1 += abs(a2 * c1 + b2 * s1)
        t2 += abs(a2 * c2 + b2 * s2)
        t1 += abs(a3 * c1 + b3 * s1)
        t2 += abs(a3 * c2 + b3 * s2)
        ax1 = x * c1 + y * s1
        ax2 = x * c2 + y * s2
        t1 += r * math.sqrt(max(1.0 - ax1 * ax1, 0.0))
        t2 += r * math.sqrt(max(1.0 - ax2 * ax2, 0.0))
        return t1, t2
    a0, b0, a1, b1, p, q = coef[0, f], coef[1, f], coef[2, f], coef[3, f], coef[4, f], coef[5, f]
    r, x, y, r2, x2, y2 = coef[6, f], coef[7, f], coef[8, f], coef[9, f], coef[10, f], coef[11, f]
    t1 = -abs(p * c1 + q * s1)
    t2 = -abs(p * c2 + q * s2)
    t1 += abs(a0 * c1 + b0 * s1)
    t2 += abs(a0 * c2 + b0 * s2)
    t1 += abs(a1 * c1 + b1 * s1)
    t2 += abs(a1 * c2 + b1 * s2)
    ax1 = x * c1 + y * s1
    ax2 = x * c2 + y * s2
    t1 += r * math.sqrt(max(1.0 - ax1 * ax1, 0.0))
    t2 += r * math.sqrt(max(1.0 - ax2 * ax2, 0.0))
    ax1 = x2 * c1 + y2 * s1
    ax2 = x2 * c2 + y2 * s2
    t1 += r2 * math.sqrt(max(1.0 - ax1 * ax1, 0.0))
    t2 += r2 * math.sqrt(max(1.0 - ax2 * ax2, 0.0))
    return t1, t2


@njit(cache=True, nogil=True)
def _circle_samples(coef: Array, f: int, nl: int, ns: int, c: Array, s: Array, val: Array, slope: Array) -> None:
    """:func:`robokin.collision.distance._circle_value_slope` of circle ``f`` at the angles of
    cosines and sines ``c``, ``s`` (S,): the values and slopes written to ``val``, ``slope`` (S,).
    Term by term over the angles (each angle's sums in the reference's order), so that the angles
    run in vector lanes; ``sign(x) x`` is ``|x|``."""
    S = c.shape[0]
    p, q = coef[2 * nl, f], coef[2 * nl + 1, f]
    for k in range(S):
        dl = p * c[k] + q * s[k]
        sd = (1.0 if dl > 0.0 else 0.0) - (1.0 if dl < 0.0 else 0.0)
        val[k] = -abs(dl)
        slope[k] = -sd * (q * c[k] - p * s[k])
    for i in range(nl):
        p, q = coef[2 * i, f], coef[2 * i + 1, f]
        for k in range(S):
            lin = p * c[k] + q * s[k]
            sg = (1.0 if lin > 0.0 else 0.0) - (1.0 if lin < 0.0 else 0.0)
            val[k] += abs(lin)
            slope[k] += sg * (q * c[k] - p * s[k])
    for m in range(ns):
        o = 2 * nl + 2 + 3 * m
        r, p, q = coef[o, f], coef[o + 1, f], coef[o + 2, f]
        for k in range(S):
            ax = p * c[k] + q * s[k]
            dax = q * c[k] - p * s[k]
            root = math.sqrt(max(1.0 - ax * ax, 0.0))
            val[k] += r * root
            slope[k] -= r * ax * dax / (root if root > 1e-300 else 1.0)


@njit(cache=True, nogil=True)
def _circle_min(
    coef: Array, F: int, nl: int, ns: int, lip: float, best: float, tabs: Any, scr: Any
) -> tuple[float, float, float, int]:
    """:func:`robokin.collision.distance._circle_min` of one pair's ``F`` circles: ``(value, cos,
    sin, circle)`` (``best`` and -1 where no circle is better)."""
    gcos, gsin, mcos, msin, zcos, zsin = tabs[0], tabs[1], tabs[2], tabs[3], tabs[4], tabs[5]
    vals, sl, ent, ecs, eva = scr[0], scr[1], scr[2], scr[3], scr[4]
    S = _CIRCLE_SAMPLES
    step = np.pi / S
    for f in range(F):  # the samples, term by term over the angles (in the reference's order)
        _circle_samples(coef, f, nl, ns, gcos, gsin, vals[f], sl[f])
    f0 = 0
    for f in range(1, F):
        if vals[f, 0] < vals[f0, 0]:
            f0 = f
    v0 = vals[f0, 0]
    out_v = min(best, v0)
    out_m = f0 if v0 < best else -1
    out_c, out_s = 1.0, 0.0
    bound = out_v + lip * step
    n = 0
    # the samples that are local minima, then the minima between two samples (appended without
    # branches: written always, counted where they are)
    for k in range(S):
        kp, kn = (k - 1) % S, (k + 1) % S
        for f in range(F):
            v, vp, vn = vals[f, k], vals[f, kp], vals[f, kn]
            at = (((v < vp) & (v <= vn)) | ((v <= vp) & (v < vn))) & (v <= bound)
            ent[n] = f
            ecs[n, 0], ecs[n, 1] = gcos[k], gsin[k]
            n += 1 if at else 0
    for k in range(S):
        kp, kn, kn2 = (k - 1) % S, (k + 1) % S, (k + 2) % S
        for f in range(F):
            v, vp, vn, vn2 = vals[f, k], vals[f, kp], vals[f, kn], vals[f, kn2]
            at_k = (((v < vp) & (v <= vn)) | ((v <= vp) & (v < vn))) & (v <= bound)
            at_n = (((vn < v) & (vn <= vn2)) | ((vn <= v) & (vn < vn2))) & (vn <= bound)
            btw = (sl[f, k] <= 0.0) & (sl[f, kn] > 0.0) & (min(v, vn) <= bound) & ~at_k & ~at_n
            ent[n] = f
            ecs[n, 0], ecs[n, 1] = mcos[k], msin[k]
            n += 1 if btw else 0
    for i in range(n):
        eva[i] = _circle_value(coef, ent[i], nl, ns, ecs[i, 0], ecs[i, 1])
    width = step
    rnd = 0
    while width > _ZOOM_TOL and n > 0:
        h = 0.5 * width
        ch, sh = zcos[rnd], zsin[rnd]
        for i in range(n):
            ca, sa, va = ecs[i, 0], ecs[i, 1], eva[i]
            cp, sp = ca * ch - sa * sh, sa * ch + ca * sh
            cm, sm = ca * ch + sa * sh, sa * ch - ca * sh
            vp, vm = _circle_values2(coef, ent[i], nl, cp, sp, cm, sm)
            up = vp < va
            dn = (vm < va) & (vm < vp)
            ecs[i, 0] = cm if dn else (cp if up else ca)
            ecs[i, 1] = sm if dn else (sp if up else sa)
            eva[i] = vm if dn else (vp if up else va)
        width = h
        rnd += 1
        if rnd <= 6 or rnd % 4 == 0:  # drop the starts that cannot win
            for i in range(n):
                out_v = min(out_v, eva[i])
            m = 0
            for i in range(n):
                if eva[i] - lip * width <= out_v:
                    ent[m], ecs[m, 0], ecs[m, 1], eva[m] = ent[i], ecs[i, 0], ecs[i, 1], eva[i]
                    m += 1
            n = m
    if n > 0:
        for i in range(n):
            out_v = min(out_v, eva[i])
        for i in range(n):  # the last winner, as NumPy's assignment keeps
            if eva[i] <= out_v:
                out_m, out_c, out_s = ent[i], ecs[i, 0], ecs[i, 1]
    return out_v, out_c, out_s, out_m


@njit(cache=True, nogil=True)
def _radius(kind: int, h: Vec) -> float:
    return _norm(h) if kind == BOX else math.hypot(h[0], h[2])


@njit(cache=True, nogil=True)
def _rim_rim(cA: Vec, XA: Vec, YA: Vec, ZA: Vec, hA: Vec, cB: Vec, XB: Vec, YB: Vec, ZB: Vec, hB: Vec, u: Vec) -> Vec:
    """:func:`robokin.collision.distance._rim_rim` of one pair (zero where the tangents are parallel)."""
    rA, rB = hA[0], hB[0]
    ca = _add(cA, _mul(hA[2] * _sgn(_dot(ZA, u)), ZA))
    cb = _sub(cB, _mul(hB[2] * _sgn(_dot(ZB, u)), ZB))
    al = math.atan2(_dot(YA, u), _dot(XA, u))
    be = math.atan2(-_dot(YB, u), -_dot(XB, u))
    g, dl = _rim_dots(ca, XA, YA, cb, XB, YB)
    for _ in range(8):
        ga, gb, haa, hbb, hab = _rim_terms(g, dl, rA, rB, al, be)
        det = haa * hbb - hab * hab
        if abs(det) > 1e-30:
            al = al - _clip((hbb * ga - hab * gb) / det, -0.5, 0.5)
            be = be - _clip((haa * gb - hab * ga) / det, -0.5, 0.5)
    c1, s1, c2, s2 = math.cos(al), math.sin(al), math.cos(be), math.sin(be)
    ta = (YA[0] * c1 - XA[0] * s1, YA[1] * c1 - XA[1] * s1, YA[2] * c1 - XA[2] * s1)
    tb = (YB[0] * c2 - XB[0] * s2, YB[1] * c2 - XB[1] * s2, YB[2] * c2 - XB[2] * s2)
    n, ok = _normalised(_cross(ta, tb))
    return n if ok else (0.0, 0.0, 0.0)


@njit(cache=True, nogil=True)
def _directed(cA: Vec, cB: Vec, u: Vec) -> Vec:
    return _mul(_sgn(_dot(_sub(cB, cA), u)), u)


@njit(cache=True, nogil=True)
def _cyl_depth(
    ka: int,
    cA: Vec,
    XA: Vec,
    YA: Vec,
    ZA: Vec,
    hA: Vec,
    cB: Vec,
    XB: Vec,
    YB: Vec,
    ZB: Vec,
    hB: Vec,
    tabs: Any,
    scr: Any,
) -> tuple[float, Vec]:
    """:func:`robokin.collision.distance._cyl_depth` of one pair: A a box (``ka`` BOX) or a
    cylinder, B a cylinder. Returns ``(depth, u)``."""
    delta = _sub(cB, cA)
    best = _INF
    u_best = (0.0, 0.0, 0.0)
    nf = 8 if ka == BOX else 4
    for i in range(nf):  # the fixed axes: faces / axes, the crosses of the straight edges, the centres'
        if ka == BOX:
            ax = (
                XA if i == 0 else YA if i == 1 else ZA if i == 2 else ZB if i == 3
                else _cross(XA, ZB) if i == 4 else _cross(YA, ZB) if i == 5 else _cross(ZA, ZB) if i == 6 else delta
            )  # fmt: skip
        else:
            ax = ZA if i == 0 else ZB if i == 1 else _cross(ZA, ZB) if i == 2 else delta
        u, ok = _normalised(ax)
        ov = _overlap(ka, cA, XA, YA, ZA, hA, CYL, cB, XB, YB, ZB, hB, u) if ok else _INF
        if ov < best or i == 0:
            best, u_best = ov, u
    # the circles of axes perpendicular to each straight direction
    coef, E = scr[5], scr[6]
    F = 4 if ka == BOX else 2
    for f in range(F):
        if ka == BOX:
            E1 = YA if f == 0 else ZA if f == 1 else XA if f == 2 else XB
            E2 = ZA if f == 0 else XA if f == 1 else YA if f == 2 else YB
        else:
            E1 = XA if f == 0 else XB
            E2 = YA if f == 0 else YB
        for c in range(3):
            E[0, f, c], E[1, f, c] = E1[c], E2[c]
        row = 0
        if ka == BOX:
            for j in range(3):
                v = XA if j == 0 else YA if j == 1 else ZA
                coef[row, f], coef[row + 1, f] = hA[j] * _dot(v, E1), hA[j] * _dot(v, E2)
                row += 2
        else:
            ap, aq = _dot(ZA, E1), _dot(ZA, E2)
            coef[row, f], coef[row + 1, f] = hA[2] * ap, hA[2] * aq
            row += 2
        bp, bq = _dot(ZB, E1), _dot(ZB, E2)
        coef[row, f], coef[row + 1, f] = hB[2] * bp, hB[2] * bq
        row += 2
        coef[row, f], coef[row + 1, f] = _dot(delta, E1), _dot(delta, E2)
        row += 2
        if ka != BOX:
            coef[row, f], coef[row + 1, f], coef[row + 2, f] = hA[0], ap, aq
            row += 3
        coef[row, f], coef[row + 1, f], coef[row + 2, f] = hB[0], bp, bq
    nl = 4 if ka == BOX else 2
    ns = 1 if ka == BOX else 2
    lip = _norm(delta) + _radius(ka, hA) + _radius(CYL, hB)
    v_c, cos_c, sin_c, m = _circle_min(coef, F, nl, ns, lip, best, tabs, scr)
    if m >= 0:
        u1 = (
            E[0, m, 0] * cos_c + E[1, m, 0] * sin_c,
            E[0, m, 1] * cos_c + E[1, m, 1] * sin_c,
            E[0, m, 2] * cos_c + E[1, m, 2] * sin_c,
        )
        best, u_best = v_c, _normalised(u1)[0]
    if ka == BOX:
        return best, u_best
    # two cylinders: the rim-rim axes near the best sampled tangent angles
    rcos, rsin, vals2 = tabs[6], tabs[7], scr[7]
    g11, g12, g21, g22 = _dot(XA, XB), _dot(XA, YB), _dot(YA, XB), _dot(YA, YB)
    k11, k12 = _dot(delta, _cross(XA, XB)), _dot(delta, _cross(XA, YB))
    k21, k22 = _dot(delta, _cross(YA, XB)), _dot(delta, _cross(YA, YB))
    S = _SAMPLES
    for ia in range(S):
        for ib in range(S):
            ca_, sa_, cb_, sb_ = rcos[ia], rsin[ia], rcos[ib], rsin[ib]
            ss, sc, cs, cc = sa_ * sb_, sa_ * cb_, ca_ * sb_, ca_ * cb_
            tatb = ss * g11 - sc * g12 - cs * g21 + cc * g22
            au = -(cc * g12 - cs * g11 - ss * g21 + sc * g22)
            bu = cc * g21 + cs * g22 - sc * g11 - ss * g12
            du = ss * k11 - sc * k12 - cs * k21 + cc * k22
            uu = 1.0 - tatb * tatb
            if uu > 1e-24:
                tot = (
                    hA[2] * abs(au)
                    + hA[0] * math.sqrt(max(uu - au * au, 0.0))
                    + hB[2] * abs(bu)
                    + hB[0] * math.sqrt(max(uu - bu * bu, 0.0))
                    - abs(du)
                )
                vals2[ia * S + ib] = tot / math.sqrt(uu)
            else:
                vals2[ia * S + ib] = _INF
    # the _RIM_STARTS least sampled values, least first (ties: the lower index)
    i0 = i1 = i2 = -1
    for k in range(S * S):
        v = vals2[k]
        if i2 >= 0 and not v < vals2[i2]:
            continue
        if i0 < 0 or v < vals2[i0]:
            i0, i1, i2 = k, i0, i1
        elif i1 < 0 or v < vals2[i1]:
            i1, i2 = k, i1
        else:
            i2 = k
    k2_v = _INF
    k2_u = (0.0, 0.0, 0.0)
    start0 = u_best
    for ci in range(_RIM_STARTS + 1):
        if ci == 0:
            u0 = start0
        else:
            kc = i0 if ci == 1 else i1 if ci == 2 else i2
            ia, ib = kc // S, kc % S
            ta = (
                YA[0] * rcos[ia] - XA[0] * rsin[ia],
                YA[1] * rcos[ia] - XA[1] * rsin[ia],
                YA[2] * rcos[ia] - XA[2] * rsin[ia],
            )
            tb = (
                YB[0] * rcos[ib] - XB[0] * rsin[ib],
                YB[1] * rcos[ib] - XB[1] * rsin[ib],
                YB[2] * rcos[ib] - XB[2] * rsin[ib],
            )
            u0 = _directed(cA, cB, _normalised(_cross(ta, tb))[0])
            if vals2[kc] < best:
                best, u_best = vals2[kc], u0
        u2 = _rim_rim(cA, XA, YA, ZA, hA, cB, XB, YB, ZB, hB, _directed(cA, cB, u0))
        v2 = _overlap(CYL, cA, XA, YA, ZA, hA, CYL, cB, XB, YB, ZB, hB, u2) if _dot(u2, u2) > 0.5 else _INF
        if v2 < k2_v or ci == 0:
            k2_v, k2_u = v2, u2
    if k2_v < best:
        best, u_best = k2_v, k2_u
    return best, u_best


@njit(cache=True, nogil=True)
def _sharpness(kind: int, X: Vec, Y: Vec, Z: Vec, u: Vec) -> float:
    if kind == BOX:
        return min(min(abs(_dot(X, u)), abs(_dot(Y, u))), abs(_dot(Z, u)))
    au = abs(_dot(Z, u))
    return min(au, math.sqrt(max(1.0 - au * au, 0.0)))


@njit(cache=True, nogil=True)
def _support_edge(kind: int, c: Vec, X: Vec, Y: Vec, Z: Vec, h: Vec, u: Vec) -> tuple[Vec, Vec, bool]:
    """:func:`robokin.collision.distance._support_edge` (tolerance 1e-6)."""
    tol = 1e-6
    if kind == BOX:
        au = (_dot(X, u), _dot(Y, u), _dot(Z, u))
        nflat = 0
        j = 0
        for m in range(3):
            if abs(au[m]) <= tol:
                nflat += 1
            if abs(au[m]) < abs(au[j]):
                j = m
        start = c
        for m in range(3):
            am = X if m == 0 else Y if m == 1 else Z
            start = _add(start, _mul(-h[m] if j == m else h[m] * _sign(au[m]), am))
        aj = X if j == 0 else Y if j == 1 else Z
        return start, _mul(2.0 * h[j], aj), nflat == 1
    az = _dot(Z, u)
    w = _sub(u, _mul(az, Z))
    wn = _norm(w)
    ok = wn > tol
    side = _add(c, _mul((h[0] * (1.0 if ok else 0.0)) / (wn if ok else 1.0), w))
    return _sub(side, _mul(h[2], Z)), _mul(2.0 * h[2], Z), abs(az) <= tol and ok


@njit(cache=True, nogil=True)
def _touch_points(
    ka: int,
    cA: Vec,
    XA: Vec,
    YA: Vec,
    ZA: Vec,
    hA: Vec,
    cB: Vec,
    XB: Vec,
    YB: Vec,
    ZB: Vec,
    hB: Vec,
    u: Vec,
    depth: float,
) -> tuple[Vec, bool]:
    """:func:`robokin.collision.distance._touch_points` of one pair (B a cylinder)."""
    sa = _sharpness(ka, XA, YA, ZA, u)
    sb = _sharpness(CYL, XB, YB, ZB, u)
    if sa >= sb:
        pa = _support(ka, cA, XA, YA, ZA, hA, u)
    else:
        pa = _add(_support(CYL, cB, XB, YB, ZB, hB, _neg(u)), _mul(depth, u))
    ok = max(sa, sb) > 1e-6
    if not ok:
        s0a, da, ea = _support_edge(ka, cA, XA, YA, ZA, hA, u)
        s0b, db, eb = _support_edge(CYL, cB, XB, YB, ZB, hB, _neg(u))
        if ea and eb:
            s, _t = _seg_seg(s0a, da, _add(s0b, _mul(depth, u)), db)
            pa = _add(s0a, _mul(s, da))
            ok = True
    return pa, ok


# ---------------------------------------------------------------------------------- GJK
@njit(cache=True, nogil=True)
def _hull_closest(W: Array, lam: Array) -> tuple[Vec, bool]:
    """:func:`robokin.collision.distance._hull_closest` of the 4 points ``W`` (4, 3): the point,
    whether the origin is inside; the weights written to ``lam`` (4,)."""
    best = _INF
    kind, which = 0, 0
    bt, bs = 0.0, 0.0
    for k in range(4):
        d2 = W[k, 0] * W[k, 0] + W[k, 1] * W[k, 1] + W[k, 2] * W[k, 2]
        if d2 < best:
            best, kind, which = d2, 0, k
    EI = (0, 0, 0, 1, 1, 2)
    EJ = (1, 2, 3, 2, 3, 3)
    for k in range(6):
        a = (W[EI[k], 0], W[EI[k], 1], W[EI[k], 2])
        b = (W[EJ[k], 0], W[EJ[k], 1], W[EJ[k], 2])
        e = _sub(b, a)
        ee = _dot(e, e)
        te = _clip(-_dot(a, e) / (ee if ee > 1e-300 else 1.0), 0.0, 1.0)
        pe = _add(a, _mul(te, e))
        d2 = _dot(pe, pe)
        if d2 < best:
            best, kind, which, bt = d2, 1, k, te
    T0 = (0, 0, 0, 1)
    T1 = (1, 1, 2, 2)
    T2 = (2, 3, 3, 3)
    for k in range(4):
        a = (W[T0[k], 0], W[T0[k], 1], W[T0[k], 2])
        b = (W[T1[k], 0], W[T1[k], 1], W[T1[k], 2])
        c = (W[T2[k], 0], W[T2[k], 1], W[T2[k], 2])
        e1, e2 = _sub(b, a), _sub(c, a)
        a11, a12, a22 = _dot(e1, e1), _dot(e1, e2), _dot(e2, e2)
        r1, r2 = -_dot(a, e1), -_dot(a, e2)
        det = a11 * a22 - a12 * a12
        ok = det > 1e-13 * a11 * a22 + 1e-300
        dets = det if ok else 1.0
        s = (r1 * a22 - r2 * a12) / dets
        t = (r2 * a11 - r1 * a12) / dets
        if ok and s >= 0.0 and t >= 0.0 and s + t <= 1.0:
            pt = _add(_add(a, _mul(s, e1)), _mul(t, e2))
            d2 = _dot(pt, pt)
            if d2 < best:
                best, kind, which, bs, bt = d2, 2, k, s, t
    w0 = (W[0, 0], W[0, 1], W[0, 2])
    f1 = _sub((W[1, 0], W[1, 1], W[1, 2]), w0)
    f2 = _sub((W[2, 0], W[2, 1], W[2, 2]), w0)
    f3 = _sub((W[3, 0], W[3, 1], W[3, 2]), w0)
    vol = _dot(f1, _cross(f2, f3))
    big = abs(vol) > 1e-13 * (_norm(f1) * _norm(f2) * _norm(f3)) + 1e-300
    vs = vol if big else 1.0
    o = _neg(w0)
    l1 = _dot(o, _cross(f2, f3)) / vs
    l2 = _dot(f1, _cross(o, f3)) / vs
    l3 = _dot(f1, _cross(f2, o)) / vs
    l0 = 1.0 - l1 - l2 - l3
    inside = big and l0 >= 0.0 and l1 >= 0.0 and l2 >= 0.0 and l3 >= 0.0
    if inside:
        lam[0], lam[1], lam[2], lam[3] = l0, l1, l2, l3
        return (0.0, 0.0, 0.0), True
    for k in range(4):
        lam[k] = 0.0
    if kind == 0:
        lam[which] = 1.0
    elif kind == 1:
        lam[EI[which]] = 1.0 - bt
        lam[EJ[which]] = bt
    else:
        lam[T0[which]] = 1.0 - bs - bt
        lam[T1[which]] = bs
        lam[T2[which]] = bt
    return _weighted(W, lam), False


@njit(cache=True, nogil=True)
def _weighted(P: Array, lam: Array) -> Vec:
    return (
        ((P[0, 0] * lam[0] + P[1, 0] * lam[1]) + P[2, 0] * lam[2]) + P[3, 0] * lam[3],
        ((P[0, 1] * lam[0] + P[1, 1] * lam[1]) + P[2, 1] * lam[2]) + P[3, 1] * lam[3],
        ((P[0, 2] * lam[0] + P[1, 2] * lam[1]) + P[2, 2] * lam[2]) + P[3, 2] * lam[3],
    )


@njit(cache=True, nogil=True)
def _gjk(
    ka: int, cA: Vec, XA: Vec, YA: Vec, ZA: Vec, hA: Vec, cB: Vec, XB: Vec, YB: Vec, ZB: Vec, hB: Vec, scr: Any
) -> tuple[float, Vec, Vec]:
    """:func:`robokin.collision.distance._gjk` of one pair: ``(d, pa, pb)``, 0 where overlapping."""
    WA, WB, W, lam = scr[8], scr[9], scr[10], scr[11]
    x = _sub(cA, cB)
    for k in range(4):
        for c in range(3):
            WA[k, c], WB[k, c] = cA[c], cB[c]
        lam[k] = 0.0
    lam[0] = 1.0
    xx = _dot(x, x)
    xx_old = xx
    hit = False
    out_hit = False
    for it in range(_GJK_ITERS + 1):
        sa = _support(ka, cA, XA, YA, ZA, hA, _neg(x))
        sb = _support(CYL, cB, XB, YB, ZB, hB, x)
        gap = xx - _dot(x, _sub(sa, sb))
        go = gap > _GJK_TOL * math.sqrt(xx) and xx > 1e-26
        if it > 0:
            go = go and not hit and xx < xx_old * (1.0 - 1e-13)
        if it == _GJK_ITERS:
            go = False
        if not go:
            if it > 0:
                out_hit = hit
            break
        slot = 0 if lam[0] <= 0.0 else 1 if lam[1] <= 0.0 else 2 if lam[2] <= 0.0 else 3
        for c in range(3):
            WA[slot, c], WB[slot, c] = sa[c], sb[c]
        for k in range(4):
            for c in range(3):
                W[k, c] = WA[k, c] - WB[k, c]
        x, hit = _hull_closest(W, lam)
        xx_old, xx = xx, _dot(x, x)
    pa = _weighted(WA, lam)
    pb = _weighted(WB, lam)
    if out_hit:
        return 0.0, pa, pa
    return _norm(_sub(pa, pb)), pa, pb


# ---------------------------------------------------------------------------------- pair drivers
@njit(cache=True, nogil=True)
def _sep_checked(
    ka: int, cA: Vec, XA: Vec, YA: Vec, ZA: Vec, hA: Vec, cB: Vec, XB: Vec, YB: Vec, ZB: Vec, hB: Vec
) -> tuple[float, Vec, Vec]:
    """``_sep_box_cyl_checked`` / ``_sep_cyl_cyl_checked`` of one pair."""
    z = (0.0, 0.0, 0.0)
    if ka == BOX:
        aB = _rot_t(XA, YA, ZA, ZB)
        cb = _rot_t(XA, YA, ZA, _sub(cB, cA))
        deep = _seg_box(_sub(cb, _mul(hB[2], aB)), _mul(2.0 * hB[2], aB), hA)[2] <= 0.0
        if deep:
            return 0.0, z, z
        d, pa, pb = _sep_box_cyl(cA, XA, YA, ZA, hA, cB, XB, YB, ZB, hB)
    else:
        p1, d1 = _sub(cA, _mul(hA[2], ZA)), _mul(2.0 * hA[2], ZA)
        p2, d2 = _sub(cB, _mul(hB[2], ZB)), _mul(2.0 * hB[2], ZB)
        s, t = _seg_seg(p1, d1, p2, d2)
        if _inside_cyl(cB, ZB, hB, _add(p1, _mul(s, d1))) or _inside_cyl(cA, ZA, hA, _add(p2, _mul(t, d2))):
            return 0.0, z, z
        d, pa, pb = _sep_cyl_cyl(cA, XA, YA, ZA, hA, cB, XB, YB, ZB, hB)
    if not _sep_ok(ka, cA, XA, YA, ZA, hA, CYL, cB, XB, YB, ZB, hB, d, pa, pb):
        d = 0.0
    return d, pa, pb


@njit(cache=True, nogil=True)
def _inside_cyl(c: Vec, Z: Vec, h: Vec, x: Vec) -> bool:
    v = _sub(x, c)
    z = _dot(v, Z)
    w = _sub(v, _mul(z, Z))
    tol = 1e-9 * (h[0] + h[2])
    return abs(z) < h[2] - tol and _dot(w, w) < (h[0] - tol) ** 2


@njit(cache=True, nogil=True)
def _pair(
    ka: int,
    cA: Vec,
    XA: Vec,
    YA: Vec,
    ZA: Vec,
    hA: Vec,
    cB: Vec,
    XB: Vec,
    YB: Vec,
    ZB: Vec,
    hB: Vec,
    tabs: Any,
    scr: Any,
) -> tuple[float, Vec, Vec, Vec]:
    """``_solve`` of one pair: ``(d, pa, pb, n)``."""
    d, pa, pb = _sep_checked(ka, cA, XA, YA, ZA, hA, cB, XB, YB, ZB, hB)
    if d > _TOUCH:
        return d, pa, pb, ((pb[0] - pa[0]) / d, (pb[1] - pa[1]) / d, (pb[2] - pa[2]) / d)
    depth, u = _cyl_depth(ka, cA, XA, YA, ZA, hA, cB, XB, YB, ZB, hB, tabs, scr)
    u = _directed(cA, cB, u)
    qa, ok = _touch_points(ka, cA, XA, YA, ZA, hA, cB, XB, YB, ZB, hB, u, depth)
    if not ok:  # both deepest features flat: the touching points of B moved out
        lift = 1e-7
        shift = depth + lift
        cm = _add(cB, _mul(shift, u))
        if ka == BOX:
            qb = _sep_box_cyl(cA, XA, YA, ZA, hA, cm, XB, YB, ZB, hB)[2]
        else:
            qb = _sep_cyl_cyl(cA, XA, YA, ZA, hA, cm, XB, YB, ZB, hB)[2]
        qa = _sub(qb, _mul(lift, u))
    d = -depth
    pa, pb, n = qa, _sub(qa, _mul(depth, u)), u
    if d > -_UNSURE:  # GJK decides
        dg, ga, gb = _gjk(ka, cA, XA, YA, ZA, hA, cB, XB, YB, ZB, hB, scr)
        if dg > _TOUCH:
            d, pa, pb = dg, ga, gb
            n = ((gb[0] - ga[0]) / dg, (gb[1] - ga[1]) / dg, (gb[2] - ga[2]) / dg)
    return d, pa, pb, n


@njit(cache=True, nogil=True)
def _batch(
    ka: int, cA: Array, RA: Array, hA: Array, cB: Array, RB: Array, hB: Array, tabs: Any
) -> tuple[Array, Array, Array, Array]:
    N = cA.shape[1]
    d_out = np.empty(N)
    pa_out = np.empty((3, N))
    pb_out = np.empty((3, N))
    n_out = np.empty((3, N))
    S = _CIRCLE_SAMPLES
    scr = (
        np.empty((4, S)),
        np.empty((4, S)),
        np.empty(2 * S * 4, dtype=np.int64),
        np.empty((2 * S * 4, 2)),
        np.empty(2 * S * 4),
        np.empty((13, 4)),
        np.empty((2, 4, 3)),
        np.empty(_SAMPLES * _SAMPLES),
        np.empty((4, 3)),
        np.empty((4, 3)),
        np.empty((4, 3)),
        np.empty(4),
    )
    for s in range(N):
        ca = (cA[0, s], cA[1, s], cA[2, s])
        XA = (RA[0, 0, s], RA[1, 0, s], RA[2, 0, s])
        YA = (RA[0, 1, s], RA[1, 1, s], RA[2, 1, s])
        ZA = (RA[0, 2, s], RA[1, 2, s], RA[2, 2, s])
        ha = (hA[0, s], hA[1, s], hA[2, s])
        cb = (cB[0, s], cB[1, s], cB[2, s])
        XB = (RB[0, 0, s], RB[1, 0, s], RB[2, 0, s])
        YB = (RB[0, 1, s], RB[1, 1, s], RB[2, 1, s])
        ZB = (RB[0, 2, s], RB[1, 2, s], RB[2, 2, s])
        hb = (hB[0, s], hB[1, s], hB[2, s])
        d, pa, pb, n = _pair(ka, ca, XA, YA, ZA, ha, cb, XB, YB, ZB, hb, tabs, scr)
        d_out[s] = d
        for c in range(3):
            pa_out[c, s], pb_out[c, s], n_out[c, s] = pa[c], pb[c], n[c]
    return d_out, pa_out, pb_out, n_out


def box_cyl(cA: Array, RA: Array, hA: Array, cB: Array, RB: Array, hB: Array) -> tuple[Array, Array, Array, Array]:
    """``_solve(A, B, _sep_box_cyl_checked, _cyl_depth, lift=1e-7, resep=_sep_box_cyl)`` of a
    batch: A boxes, B cylinders' cores, component first as there (centres (3, N), rotations
    (3, 3, N), half extents or (radius, 0, half length) (3, N)). Returns ``(d, pa, pb, n)``: the
    signed core distances (N,), the points and the unit direction A -> B (3, N), world."""
    out: tuple[Array, Array, Array, Array] = _batch(BOX, cA, RA, hA, cB, RB, hB, TABLES)
    return out


def cyl_cyl(cA: Array, RA: Array, hA: Array, cB: Array, RB: Array, hB: Array) -> tuple[Array, Array, Array, Array]:
    """:func:`box_cyl` for two cylinders (``_sep_cyl_cyl`` and its checks)."""
    out: tuple[Array, Array, Array, Array] = _batch(CYL, cA, RA, hA, cB, RB, hB, TABLES)
    return out
