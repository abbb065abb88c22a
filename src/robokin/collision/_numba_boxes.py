"""Compiled box-box distances (numba): :func:`robokin.collision.distance._box_box` pair by pair.

The same algorithm in the same order, scalar: the 15 separating axes (Gottschalk's closed forms)
decide overlap and give the depth; apart, the nearest of the 16 vertex-box pairs and the 4 edge
pairs of the cross axis of largest separation (B's 12 edges against box A where two cross axes
tie); overlapping, the touching points of B moved out along the axis of least overlap. Used by
:func:`robokin.collision.distance.pair_distance` when the accelerator is on
(:mod:`robokin.accel`); tested against the NumPy code to 1e-12.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import njit
from numpy.typing import NDArray

Array = NDArray[Any]
_TOUCH = 1e-10


@njit(cache=True, nogil=True)
def _clip(x: float, lo: float, hi: float) -> float:
    return lo if x < lo else hi if x > hi else x


@njit(cache=True, nogil=True)
def _sgn(x: float) -> float:
    return -1.0 if x < 0.0 else 1.0


@njit(cache=True, nogil=True)
def _seg_seg(p1: Array, d1: Array, p2: Array, d2: Array) -> tuple[float, float]:
    """:func:`robokin.collision.distance._seg_seg` of one pair."""
    r0, r1, r2 = p1[0] - p2[0], p1[1] - p2[1], p1[2] - p2[2]
    a = d1[0] * d1[0] + d1[1] * d1[1] + d1[2] * d1[2]
    e = d2[0] * d2[0] + d2[1] * d2[1] + d2[2] * d2[2]
    f = d2[0] * r0 + d2[1] * r1 + d2[2] * r2
    c = d1[0] * r0 + d1[1] * r1 + d1[2] * r2
    b = d1[0] * d2[0] + d1[1] * d2[1] + d1[2] * d2[2]
    a_ok, e_ok = a > 1e-30, e > 1e-30
    a_s = a if a_ok else 1.0
    e_s = e if e_ok else 1.0
    denom = a * e - b * b
    s = _clip((b * f - c * e) / denom, 0.0, 1.0) if denom > 1e-14 * a * e else 0.0
    t = (b * s + f) / e_s
    if t < 0.0:
        s = _clip(-c / a_s, 0.0, 1.0)
    elif t > 1.0:
        s = _clip((b - c) / a_s, 0.0, 1.0)
    t = _clip(t, 0.0, 1.0)
    s = (s if e_ok else _clip(-c / a_s, 0.0, 1.0)) if a_ok else 0.0
    t = (t if a_ok else _clip(f / e_s, 0.0, 1.0)) if e_ok else 0.0
    return s, t


@njit(cache=True, nogil=True)
def _seg_box(p0: Array, d: Array, h: Array, q: Array, bp: Array) -> float:
    """:func:`robokin.collision.distance._seg_box` of one segment: the segment's point ``q`` and
    the box's ``bp`` (written), the squared distance (returned)."""
    tb = np.empty(8)
    tb[0], tb[1] = 0.0, 1.0
    for k in range(3):
        inv = 1.0 / d[k] if abs(d[k]) > 1e-300 else 0.0
        tb[2 + k] = _clip((-h[k] - p0[k]) * inv, 0.0, 1.0)
        tb[5 + k] = _clip((h[k] - p0[k]) * inv, 0.0, 1.0)
    t_lo, t_hi, g_lo, g_hi = -1.0, 2.0, -np.inf, np.inf
    for i in range(8):
        t = tb[i]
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
    out = 0.0
    for k in range(3):
        q[k] = p0[k] + t * d[k]
        bp[k] = _clip(q[k], -h[k], h[k])
        e = q[k] - bp[k]
        out += e * e
    return out


@njit(cache=True, nogil=True)
def _sat(t: Array, C: Array, ha: Array, hb: Array, ov: Array, L: Array) -> None:
    """:func:`robokin.collision.distance._bb_sat`: the overlaps ``ov`` (15,) along A's 3 faces,
    B's 3 and the 9 crosses (p = 3 i + j), and the unit cross axes ``L`` (3, 9)."""
    for i in range(3):
        ov[i] = ha[i] + hb[0] * abs(C[i, 0]) + hb[1] * abs(C[i, 1]) + hb[2] * abs(C[i, 2]) - abs(t[i])
    for j in range(3):
        tB = C[0, j] * t[0] + C[1, j] * t[1] + C[2, j] * t[2]
        ov[3 + j] = hb[j] + ha[0] * abs(C[0, j]) + ha[1] * abs(C[1, j]) + ha[2] * abs(C[2, j]) - abs(tB)
    for i in range(3):
        k, m = (i + 1) % 3, (i + 2) % 3
        for j in range(3):
            p = 3 * i + j
            q, r = (j + 1) % 3, (j + 2) % 3
            Ckj, Cmj = C[k, j], C[m, j]
            ln = math.sqrt(Ckj * Ckj + Cmj * Cmj)
            ok = ln > 1e-12
            inv = (1.0 if ok else 0.0) / (ln if ok else 1.0)
            ra = ha[k] * abs(C[m, j]) + ha[m] * abs(C[k, j])
            rb = hb[q] * abs(C[i, r]) + hb[r] * abs(C[i, q])
            tl = t[m] * Ckj - t[k] * Cmj
            ov[6 + p] = (ra + rb - abs(tl)) * inv if ok else np.inf
            L[i, p] = 0.0
            L[k, p] = -Cmj * inv
            L[m, p] = Ckj * inv


@njit(cache=True, nogil=True)
def _vertex_sign(v: int, axis: int) -> float:
    """The sign of vertex ``v`` (0..7, x slowest) along ``axis``."""
    bit = (v >> (2 - axis)) & 1
    return 1.0 if bit else -1.0


@njit(cache=True, nogil=True)
def _sep(t: Array, C: Array, ha: Array, hb: Array, ov: Array, L: Array, pa: Array, pb: Array) -> float:
    """:func:`robokin.collision.distance._bb_sep`: the distance of two disjoint boxes, their
    closest points ``pa``, ``pb`` (A's frame, written)."""
    p = 0
    for c in range(1, 9):
        if ov[6 + c] < ov[6 + p]:
            p = c
    s0 = ov[6 + p]
    s1 = np.inf
    for c in range(9):
        if c != p:
            s1 = min(s1, ov[6 + c])
    tie = s1 - s0 <= 1e-9
    tB = np.empty(3)
    for j in range(3):
        tB[j] = C[0, j] * t[0] + C[1, j] * t[1] + C[2, j] * t[2]
    best = np.inf
    kind, which = 0, 0
    for v in range(8):  # A's vertices against box B (B's frame), then B's against A
        d2 = 0.0
        for c in range(3):
            x = (C[0, c] * ha[0] * _vertex_sign(v, 0) + C[1, c] * ha[1] * _vertex_sign(v, 1)) + C[2, c] * ha[
                2
            ] * _vertex_sign(v, 2)
            x = x - tB[c]
            g = x - _clip(x, -hb[c], hb[c])
            d2 = d2 + g * g
        if d2 < best:
            best, kind, which = d2, 0, v
    for v in range(8):
        d2 = 0.0
        for c in range(3):
            x = (C[c, 0] * hb[0] * _vertex_sign(v, 0) + C[c, 1] * hb[1] * _vertex_sign(v, 1)) + C[c, 2] * hb[
                2
            ] * _vertex_sign(v, 2)
            x = x + t[c]
            g = x - _clip(x, -ha[c], ha[c])
            d2 = d2 + g * g
        if d2 < best:
            best, kind, which = d2, 1, v
    # the edge pairs of the cross axis p
    i, j = p // 3, p % 3
    u = np.empty(3)
    ut = L[0, p] * t[0] + L[1, p] * t[1] + L[2, p] * t[2]
    for c in range(3):
        u[c] = L[c, p] * _sgn(ut)
    uB = np.empty(3)
    for c in range(3):
        uB[c] = C[0, c] * u[0] + C[1, c] * u[1] + C[2, c] * u[2]
    k, m = (i + 1) % 3, (i + 2) % 3
    q, r = (j + 1) % 3, (j + 2) % 3
    sk, sm = _sgn(u[k]), _sgn(u[m])
    flip_a = abs(u[k]) < abs(u[m])
    sb_q, sb_r = -_sgn(uB[q]), -_sgn(uB[r])
    flip_b = abs(uB[q]) < abs(uB[r])
    D1 = np.zeros(3)
    D1[i] = 2.0 * ha[i]
    D2 = np.empty(3)
    for c in range(3):
        D2[c] = 2.0 * (C[c, j] * hb[j])
    P1 = np.empty((4, 3))
    P2 = np.empty((4, 3))
    Q1 = np.empty((4, 3))
    Q2 = np.empty((4, 3))
    for e in range(4):
        fa, fb = e % 2 == 1, e >= 2
        ska = -sk if (flip_a and fa) else sk
        sma = -sm if ((not flip_a) and fa) else sm
        P1[e, i] = -ha[i]
        P1[e, k] = ska * ha[k]
        P1[e, m] = sma * ha[m]
        sqb = -sb_q if (flip_b and fb) else sb_q
        srb = -sb_r if ((not flip_b) and fb) else sb_r
        for c in range(3):
            P2[e, c] = t[c] + sqb * (C[c, q] * hb[q]) + srb * (C[c, r] * hb[r]) - C[c, j] * hb[j]
        s, w = _seg_seg(P1[e], D1, P2[e], D2)
        d2 = 0.0
        for c in range(3):
            Q1[e, c] = P1[e, c] + s * D1[c]
            Q2[e, c] = P2[e, c] + w * D2[c]
            g = Q2[e, c] - Q1[e, c]
            d2 = d2 + g * g
        if d2 < best:
            best, kind, which = d2, 2, e
    if kind == 0:
        va = np.empty(3)
        for c in range(3):
            x = (C[0, c] * ha[0] * _vertex_sign(which, 0) + C[1, c] * ha[1] * _vertex_sign(which, 1)) + C[2, c] * ha[
                2
            ] * _vertex_sign(which, 2)
            va[c] = x - tB[c]
        for c in range(3):
            pa[c] = C[c, 0] * (va[0] + tB[0]) + C[c, 1] * (va[1] + tB[1]) + C[c, 2] * (va[2] + tB[2])
            pb[c] = t[c] + (
                C[c, 0] * _clip(va[0], -hb[0], hb[0])
                + C[c, 1] * _clip(va[1], -hb[1], hb[1])
                + C[c, 2] * _clip(va[2], -hb[2], hb[2])
            )
    elif kind == 1:
        for c in range(3):
            x = (C[c, 0] * hb[0] * _vertex_sign(which, 0) + C[c, 1] * hb[1] * _vertex_sign(which, 1)) + C[c, 2] * hb[
                2
            ] * _vertex_sign(which, 2)
            x = x + t[c]
            pa[c] = _clip(x, -ha[c], ha[c])
            pb[c] = x
    else:
        for c in range(3):
            pa[c] = Q1[which, c]
            pb[c] = Q2[which, c]
    if tie:  # B's 12 edges against box A
        p0 = np.empty(3)
        dd = np.empty(3)
        qe = np.empty(3)
        be = np.empty(3)
        for e in range(12):
            ax = e // 4
            o1, o2 = (1, 2) if ax == 0 else (0, 2) if ax == 1 else (0, 1)
            st = np.zeros(3)
            st[ax] = -1.0
            st[o1] = -1.0 if (e % 4) < 2 else 1.0
            st[o2] = -1.0 if e % 2 == 0 else 1.0
            di = np.zeros(3)
            di[ax] = 2.0
            for c in range(3):
                p0[c] = ((t[c] + C[c, 0] * hb[0] * st[0]) + C[c, 1] * hb[1] * st[1]) + C[c, 2] * hb[2] * st[2]
                dd[c] = (C[c, 0] * hb[0] * di[0] + C[c, 1] * hb[1] * di[1]) + C[c, 2] * hb[2] * di[2]
            d2 = _seg_box(p0, dd, ha, qe, be)
            if d2 < best:
                best = d2
                for c in range(3):
                    pa[c] = be[c]
                    pb[c] = qe[c]
    return math.sqrt(best)


@njit(cache=True, nogil=True)
def box_box(cA: Array, RA: Array, hA: Array, cB: Array, RB: Array, hB: Array) -> tuple[Array, Array, Array, Array]:
    """:func:`robokin.collision.distance._box_box` of a batch, component first as there: centres
    (3, N), rotations (3, 3, N), half extents (3, N). Returns ``(d, pa, pb, n)``: the signed
    distances (N,), the points and the unit direction A -> B (3, N), world."""
    N = cA.shape[1]
    d_out = np.empty(N)
    pa_out = np.empty((3, N))
    pb_out = np.empty((3, N))
    n_out = np.empty((3, N))
    t = np.empty(3)
    t2 = np.empty(3)
    C = np.empty((3, 3))
    ha = np.empty(3)
    hb = np.empty(3)
    ov = np.empty(15)
    L = np.empty((3, 9))
    ov2 = np.empty(15)
    L2 = np.empty((3, 9))
    pa = np.empty(3)
    pb = np.empty(3)
    nl = np.empty(3)
    ut = np.empty(3)
    for s in range(N):
        for c in range(3):
            ha[c], hb[c] = hA[c, s], hB[c, s]
        for i in range(3):
            t[i] = (RA[0, i, s] * (cB[0, s] - cA[0, s]) + RA[1, i, s] * (cB[1, s] - cA[1, s])) + RA[2, i, s] * (
                cB[2, s] - cA[2, s]
            )
            for j in range(3):
                C[i, j] = (RA[0, i, s] * RB[0, j, s] + RA[1, i, s] * RB[1, j, s]) + RA[2, i, s] * RB[2, j, s]
        _sat(t, C, ha, hb, ov, L)
        kmin = 0
        for c in range(1, 15):
            if ov[c] < ov[kmin]:
                kmin = c
        depth = ov[kmin]
        if depth <= 0.0:
            d = _sep(t, C, ha, hb, ov, L, pa, pb)
        else:
            d = 0.0
            for c in range(3):
                pa[c] = 0.0
                pb[c] = 0.0
        sc = d if d > _TOUCH else 1.0
        for c in range(3):
            nl[c] = (pb[c] - pa[c]) / sc
        if d <= _TOUCH:
            for c in range(3):
                if kmin < 3:
                    ut[c] = 1.0 if c == kmin else 0.0
                elif kmin < 6:
                    ut[c] = C[c, kmin - 3]
                else:
                    ut[c] = L[c, kmin - 6]
            sg = _sgn(t[0] * ut[0] + t[1] * ut[1] + t[2] * ut[2])
            for c in range(3):
                ut[c] = ut[c] * sg
                t2[c] = t[c] + ut[c] * depth
            _sat(t2, C, ha, hb, ov2, L2)
            _sep(t2, C, ha, hb, ov2, L2, pa, pb)
            d = -depth
            for c in range(3):
                pb[c] = pb[c] - ut[c] * depth
                nl[c] = ut[c]
        d_out[s] = d
        for c in range(3):
            pa_out[c, s] = cA[c, s] + ((RA[c, 0, s] * pa[0] + RA[c, 1, s] * pa[1]) + RA[c, 2, s] * pa[2])
            pb_out[c, s] = cA[c, s] + ((RA[c, 0, s] * pb[0] + RA[c, 1, s] * pb[1]) + RA[c, 2, s] * pb[2])
            n_out[c, s] = (RA[c, 0, s] * nl[0] + RA[c, 1, s] * nl[1]) + RA[c, 2, s] * nl[2]
    return d_out, pa_out, pb_out, n_out
