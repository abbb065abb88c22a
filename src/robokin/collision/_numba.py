"""Compiled kernels (numba) of the motion check's bounds: the accelerator of :mod:`.check`.

Imported only through :mod:`robokin.accel` when numba is installed (the ``fast`` extra)
and the accelerator is on; never by ``import robokin``. Each kernel computes what the NumPy
reference computes, scalar by scalar, in the same order (no ``fastmath``): the shape poses of a
configuration (the chain's frames, the fingers, the shapes' local poses), the bounding-sphere
gap, the bounding-box separating-axis gap (:func:`robokin.collision.pairs.box_gap`), the table's
closed form (:meth:`robokin.collision.pairs.Measure.table`), and the adaptive refinement of
:func:`robokin.collision.check.first_contact` over all pairs at once, which stops where it needs
an exact distance and asks for it. Tests compare both paths (1e-12).

Compiled code is cached next to this file (``cache=True``): a new process loads it, it does not
compile it again.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import njit
from numpy.typing import NDArray

from robokin.collision._numba_boxes import _clip, _seg_box

#: any array (the kernels take float, int and bool arrays alike)
Array = NDArray[Any]
#: a tuple of arrays handed down to the kernels together
Pack = tuple[Any, ...]

SELF, FIXED, TABLE_PAIR = 0, 1, 2
#: shape kinds as numbers (:data:`KIND_CODES`)
BOX = 3
KIND_CODES = {"sphere": 0, "capsule": 1, "cylinder": 2, "box": BOX}


@njit(cache=True, nogil=True)
def _affine(A: Array, B: Array, out: Array) -> None:
    """``out = A @ B`` for rigid transforms (4, 4) (last rows 0 0 0 1): 36 products, not 64."""
    for i in range(3):
        a0, a1, a2 = A[i, 0], A[i, 1], A[i, 2]
        for j in range(3):
            out[i, j] = a0 * B[0, j] + a1 * B[1, j] + a2 * B[2, j]
        out[i, 3] = a0 * B[0, 3] + a1 * B[1, 3] + a2 * B[2, 3] + A[i, 3]
    out[3, 0] = 0.0
    out[3, 1] = 0.0
    out[3, 2] = 0.0
    out[3, 3] = 1.0


@njit(cache=True, nogil=True)
def _joint_motion(axis: Array, prismatic: bool, x: float, out: Array) -> None:
    """The joint's motion ``M(x)`` (4, 4): a turn by ``x`` about the unit ``axis``, or a shift along it."""
    for i in range(4):
        for j in range(4):
            out[i, j] = 1.0 if i == j else 0.0
    if prismatic:
        for i in range(3):
            out[i, 3] = axis[i] * x
        return
    c, s = math.cos(x), math.sin(x)
    v = 1.0 - c
    ax, ay, az = axis[0], axis[1], axis[2]
    out[0, 0] = c + ax * ax * v
    out[0, 1] = ax * ay * v - az * s
    out[0, 2] = ax * az * v + ay * s
    out[1, 0] = ay * ax * v + az * s
    out[1, 1] = c + ay * ay * v
    out[1, 2] = ay * az * v - ax * s
    out[2, 0] = az * ax * v - ay * s
    out[2, 1] = az * ay * v + ax * s
    out[2, 2] = c + az * az * v


@njit(cache=True, nogil=True)
def frames(k: int, q: Array, chain: Pack, opening: float, F: Array, have: Array, tmp: Array) -> None:
    """The frames ``F[k]`` (n + 4, 4, 4) at configuration ``k`` of ``q`` (M, n), unless ``have[k]``:
    the base, each joint's child frame, the tool (``robot.fk_frames``), the left finger and the
    right one (turned by pi about x). ``tmp`` (2, 4, 4): scratch."""
    if have[k]:
        return
    base, origins, axes, prismatic, tool = chain
    n = q.shape[1]
    Fk = F[k]
    Fk[0] = base
    for j in range(n):
        _affine(Fk[j], origins[j], tmp[0])
        _joint_motion(axes[j], prismatic[j], q[k, j], tmp[1])
        _affine(tmp[0], tmp[1], Fk[j + 1])
    T = Fk[n + 1]
    _affine(Fk[n], tool, T)
    L, R = Fk[n + 2], Fk[n + 3]
    h = opening / 2.0
    for i in range(4):  # tool @ shift(0, +-h, 0); the right one @ Rx(pi): its y and z axes negated
        L[i, 0], L[i, 1], L[i, 2] = T[i, 0], T[i, 1], T[i, 2]
        R[i, 0], R[i, 1], R[i, 2] = T[i, 0], -T[i, 1], -T[i, 2]
        L[i, 3] = T[i, 1] * h + T[i, 3]
        R[i, 3] = T[i, 1] * -h + T[i, 3]
    have[k] = True


@njit(cache=True, nogil=True)
def shape_poses(k: int, q: Array, chain: Pack, shapes: Pack, buf: Pack) -> None:
    """Every moving shape's pose ``poses[k]`` (S + C, 4, 4) at configuration ``k`` (the frames
    first if not yet); ``buf`` as in :func:`refine`."""
    F, have_f, tmp, poses, have_p = buf[0], buf[1], buf[2], buf[5], buf[6]
    opening, shape_frame, local, carried = shapes
    frames(k, q, chain, opening, F, have_f, tmp)
    S = local.shape[0]
    tool = q.shape[1] + 1
    for s in range(S + carried.shape[0]):
        A = F[k, shape_frame[s]] if s < S else F[k, tool]
        _affine(A, local[s] if s < S else carried[s - S], poses[k, s])
    have_p[k] = True


@njit(cache=True, nogil=True)
def shape_centres(k: int, q: Array, chain: Pack, shapes: Pack, buf: Pack) -> None:
    """Every moving shape's centre ``centres[k]`` (S + C, 3) at configuration ``k``: the
    translations of :func:`shape_poses`, computed alone."""
    F, have_f, tmp, centres, have_c = buf[0], buf[1], buf[2], buf[3], buf[4]
    opening, shape_frame, local, carried = shapes
    frames(k, q, chain, opening, F, have_f, tmp)
    S = local.shape[0]
    tool = q.shape[1] + 1
    for s in range(S + carried.shape[0]):
        A = F[k, shape_frame[s]] if s < S else F[k, tool]
        B = local[s] if s < S else carried[s - S]
        for i in range(3):
            centres[k, s, i] = A[i, 0] * B[0, 3] + A[i, 1] * B[1, 3] + A[i, 2] * B[2, 3] + A[i, 3]
    have_c[k] = True


@njit(cache=True, nogil=True)
def box_gap(Ta: Array, ha: Array, Tb: Array, hb: Array) -> float:
    """:func:`robokin.collision.pairs.box_gap` of one pair of boxes (poses (4, 4), half extents (3,))."""
    C = np.empty((3, 3))
    A = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            s = 0.0
            for m in range(3):
                s += Ta[m, i] * Tb[m, j]
            C[i, j] = s
            A[i, j] = abs(s) + 1e-12
    t = np.empty(3)
    for i in range(3):
        s = 0.0
        for m in range(3):
            s += Ta[m, i] * (Tb[m, 3] - Ta[m, 3])
        t[i] = s
    best = -np.inf
    for i in range(3):  # A's faces
        s = 0.0
        for j in range(3):
            s += A[i, j] * hb[j]
        best = max(best, abs(t[i]) - ha[i] - s)
    for j in range(3):  # B's faces
        s = 0.0
        r = 0.0
        for i in range(3):
            s += C[i, j] * t[i]
            r += A[i, j] * ha[i]
        best = max(best, abs(s) - r - hb[j])
    for i in range(3):  # a_i x b_j
        i1, i2 = (i + 1) % 3, (i + 2) % 3
        for j in range(3):
            l1, l2 = -C[i2, j], C[i1, j]
            norm = math.sqrt(l1 * l1 + l2 * l2)
            if norm <= 1e-6:
                continue
            proj = abs(t[i1] * l1 + t[i2] * l2)
            ra = ha[i1] * abs(l1) + ha[i2] * abs(l2)
            rb = 0.0
            for m in range(3):
                rb += abs(l1 * C[i1, m] + l2 * C[i2, m]) * hb[m]
            best = max(best, (proj - ra - rb) / norm)
    return best


@njit(cache=True, nogil=True)
def box_box(Ta: Array, ha: Array, Tb: Array, hb: Array) -> float:
    """The exact signed distance of two boxes (poses (4, 4), half extents (3,)), as
    :func:`robokin.collision.distance.pair_distance` gives it: overlapping (every one of the 15
    separating axes overlaps), minus the least overlap; apart, the nearest of B's 12 edges against
    box A and A's 8 vertices against box B (every gap is one of these)."""
    C = np.empty((3, 3))
    t = np.empty(3)
    for i in range(3):
        for j in range(3):
            C[i, j] = Ta[0, i] * Tb[0, j] + Ta[1, i] * Tb[1, j] + Ta[2, i] * Tb[2, j]
        t[i] = Ta[0, i] * (Tb[0, 3] - Ta[0, 3]) + Ta[1, i] * (Tb[1, 3] - Ta[1, 3]) + Ta[2, i] * (Tb[2, 3] - Ta[2, 3])
    depth = np.inf
    for i in range(3):
        ov = ha[i] + hb[0] * abs(C[i, 0]) + hb[1] * abs(C[i, 1]) + hb[2] * abs(C[i, 2]) - abs(t[i])
        depth = min(depth, ov)
    for j in range(3):
        tB = C[0, j] * t[0] + C[1, j] * t[1] + C[2, j] * t[2]
        ov = hb[j] + ha[0] * abs(C[0, j]) + ha[1] * abs(C[1, j]) + ha[2] * abs(C[2, j]) - abs(tB)
        depth = min(depth, ov)
    for i in range(3):
        k, m = (i + 1) % 3, (i + 2) % 3
        for j in range(3):
            q, r = (j + 1) % 3, (j + 2) % 3
            Ckj, Cmj = C[k, j], C[m, j]
            ln = math.sqrt(Ckj * Ckj + Cmj * Cmj)
            if ln > 1e-12:
                ra = ha[k] * abs(C[m, j]) + ha[m] * abs(C[k, j])
                rb = hb[q] * abs(C[i, r]) + hb[r] * abs(C[i, q])
                tl = t[m] * Ckj - t[k] * Cmj
                depth = min(depth, (ra + rb - abs(tl)) * (1.0 / ln))
    if depth > 0.0:
        return -depth
    best = np.inf
    p0 = np.empty(3)
    dd = np.empty(3)
    on_edge = np.empty(3)
    on_box = np.empty(3)
    for e in range(12):  # B's edges in A's frame: along axis k, the others at signs si, sj
        k = e // 4
        i, j = (1, 2) if k == 0 else (0, 2) if k == 1 else (0, 1)
        si, sj = -1.0 if (e % 4) < 2 else 1.0, -1.0 if e % 2 == 0 else 1.0
        for c in range(3):
            p0[c] = t[c] + C[c, k] * hb[k] * -1.0 + C[c, i] * hb[i] * si + C[c, j] * hb[j] * sj
            dd[c] = C[c, k] * hb[k] * 2.0
        best = min(best, _seg_box(p0, dd, ha, on_edge, on_box))
    for v in range(8):  # A's vertices in B's frame
        sx, sy, sz = -1.0 if v < 4 else 1.0, -1.0 if (v % 4) < 2 else 1.0, -1.0 if v % 2 == 0 else 1.0
        d2 = 0.0
        for c in range(3):
            x = (
                C[0, c] * ha[0] * sx
                + C[1, c] * ha[1] * sy
                + C[2, c] * ha[2] * sz
                - (C[0, c] * t[0] + C[1, c] * t[1] + C[2, c] * t[2])
            )
            g = x - _clip(x, -hb[c], hb[c])
            d2 += g * g
        best = min(best, d2)
    d = math.sqrt(best)
    return float(-depth if d <= 1e-10 else d)


@njit(cache=True, nogil=True)
def table_distance(T: Array, e: Array, rc: float, rs: float, table_z: float) -> float:
    """:meth:`robokin.collision.pairs.Measure.table` of one shape at pose ``T`` (4, 4)."""
    z2 = T[2, 2]
    side = math.sqrt(max(0.0, 1.0 - z2 * z2))
    out: float = T[2, 3] - table_z - (abs(T[2, 0]) * e[0] + abs(T[2, 1]) * e[1] + abs(z2) * e[2]) - rc * side - rs
    return out


@njit(cache=True, nogil=True)
def _gap(x: float, y: float, z: float) -> float:
    return math.sqrt(x * x + y * y + z * z)


@njit(cache=True, nogil=True)
def _push(buf: Array, n: int, x: int, y: int, z: int) -> Array:
    if n == buf.shape[0]:
        bigger = np.empty((2 * n + 16, 3), dtype=np.int64)
        bigger[:n] = buf[:n]
        buf = bigger
    buf[n, 0], buf[n, 1], buf[n, 2] = x, y, z
    return buf


@njit(cache=True, nogil=True)
def refine(
    work: Array, nwork: int, first: int, split: int, D: Array, tier: Array, travel: Array, levers: Array,
    limit: Array, row: int, threshold: float, q: Array, chain: Pack, shapes: Pack, buf: Pack, world: Pack,
) -> Pack:  # fmt: skip
    """:func:`robokin.collision.check.first_contact`'s refinement of the intervals ``work[:nwork]``
    (i0, i1, pair), depth first, earliest part first, as far as it goes without exact distances.
    Returns ``(first, deferred, n_deferred, requests, n_requests)``: the earliest configuration
    refused so far, the intervals to examine again once the requested entries (k, p, 0) have
    their exact distances (tier 3), and those entries (one may be asked for twice).

    With ``row >= 0``, instead: every pair at configuration ``row``, by bounding spheres, then
    boxes where below ``threshold``; the requests are the pairs still below it.

    ``D`` and ``tier`` are pair-major (P, M), so that a pair's refinement reads memory in order:
    ``tier`` says what ``D`` holds (0 nothing, 1 bounding spheres, 2 bounding boxes, 3 exact).
    ``buf``: the frames (M, n + 4, 4, 4) and which are computed (M,), scratch (2, 4, 4), the
    shapes' centres (M, S + C, 3), their poses (M, S + C, 4, 4), and which are computed.
    ``world``: ``pairs`` (P, 3) type, a, b; ``geo`` (S + C, 6) radius, lowest-point terms ``e``
    (3), ``rc``, ``rs``; the moving shapes' bounding boxes; the fixed shapes' poses, radii and
    boxes; the table's height."""
    centres, have_c, poses, have_p = buf[3], buf[4], buf[5], buf[6]
    pairs, geo, boxes, fixed_T, fixed_r, fixed_box, table_z, kinds, fixed_kinds = world

    def measure(k: int, p: int, level: int) -> bool:
        """Bring entry (p, k) up to ``level``; False: it needs the exact distance."""
        if tier[p, k] >= level:
            return True
        t, a, b = pairs[p, 0], pairs[p, 1], pairs[p, 2]
        if t == TABLE_PAIR:
            if not have_p[k]:
                shape_poses(k, q, chain, shapes, buf)
            D[p, k] = table_distance(poses[k, a], geo[a, 1:4], geo[a, 4], geo[a, 5], table_z)
            tier[p, k] = 3
            return True
        if level >= 3:
            kb = kinds[b] if t == SELF else fixed_kinds[b]
            if kinds[a] != BOX or kb != BOX:
                return False
            if not have_p[k]:
                shape_poses(k, q, chain, shapes, buf)
            Tb = poses[k, b] if t == SELF else fixed_T[b]
            D[p, k] = box_box(poses[k, a], boxes[a], Tb, boxes[b] if t == SELF else fixed_box[b])
            tier[p, k] = 3
            return True
        if tier[p, k] == 0:
            if not have_c[k]:
                shape_centres(k, q, chain, shapes, buf)
            if t == SELF:
                x = centres[k, a, 0] - centres[k, b, 0]
                y = centres[k, a, 1] - centres[k, b, 1]
                z = centres[k, a, 2] - centres[k, b, 2]
                rb = geo[b, 0]
            else:
                x = centres[k, a, 0] - fixed_T[b, 0, 3]
                y = centres[k, a, 1] - fixed_T[b, 1, 3]
                z = centres[k, a, 2] - fixed_T[b, 2, 3]
                rb = fixed_r[b]
            D[p, k] = math.sqrt(x * x + y * y + z * z) - geo[a, 0] - rb
            tier[p, k] = 1
        if level == 2:
            if not have_p[k]:
                shape_poses(k, q, chain, shapes, buf)
            if t == SELF:
                g = box_gap(poses[k, a], boxes[a], poses[k, b], boxes[b])
            else:
                g = box_gap(poses[k, a], boxes[a], fixed_T[b], fixed_box[b])
            D[p, k] = max(D[p, k], g)
            tier[p, k] = 2
        return True

    deferred = np.empty((64, 3), dtype=np.int64)
    nd = 0
    req = np.empty((64, 3), dtype=np.int64)
    nr = 0
    if row >= 0:
        for p in range(D.shape[0]):
            measure(row, p, 1)
            if D[p, row] < threshold:
                measure(row, p, 2)
                if D[p, row] < threshold and tier[p, row] < 3:
                    req = _push(req, nr, row, p, 0)
                    nr += 1
        return first, deferred, nd, req, nr
    stack = np.empty((max(nwork, 1) + 64 * split, 3), dtype=np.int64)
    stack[:nwork] = work[:nwork]
    ns = nwork
    while ns > 0:
        ns -= 1
        i0, i1, p = stack[ns, 0], stack[ns, 1], stack[ns, 2]
        if i0 >= first:
            continue
        lim = limit[p]
        sweep = 0.0
        for j in range(travel.shape[1]):
            sweep += (travel[i1, j] - travel[i0, j]) * levers[p, j]
        unsure = (D[p, i0] + D[p, i1] - sweep) / 2.0 < lim
        wait = False
        for level in (2, 3):  # an end whose bound is below its limit: bound it better
            if not unsure:
                break
            for e in (i0, i1):
                if tier[p, e] < level and D[p, e] < lim and not measure(e, p, level):
                    req = _push(req, nr, e, p, 0)
                    nr += 1
                    wait = True
            if wait:
                break
            unsure = (D[p, i0] + D[p, i1] - sweep) / 2.0 < lim
        last = unsure and i1 - i0 == 1
        if last and not wait:  # finest: both ends are checked configurations, measured exactly
            for e in (i0, i1):
                if not measure(e, p, 3):
                    req = _push(req, nr, e, p, 0)
                    nr += 1
                    wait = True
        if wait:
            deferred = _push(deferred, nd, i0, i1, p)
            nd += 1
            continue
        for e in (i0, i1):  # an end measured exactly within its limit is refused
            if tier[p, e] == 3 and D[p, e] < lim and e < first:
                first = e
        if not unsure or last or i0 >= first:
            continue
        span = i1 - i0
        parts = min(split, span)
        if ns + parts > stack.shape[0]:
            bigger = np.empty((2 * stack.shape[0] + parts, 3), dtype=np.int64)
            bigger[:ns] = stack[:ns]
            stack = bigger
        hi = i1
        for j in range(parts - 1, -1, -1):  # pushed last to first: the earliest is examined first
            lo = i0 + (span * j) // parts
            if j > 0:
                measure(lo, p, 1)
            stack[ns, 0], stack[ns, 1], stack[ns, 2] = lo, hi, p
            ns += 1
            hi = lo
    return first, deferred, nd, req, nr


@njit(cache=True, nogil=True)
def densify(t: Array, q: Array, pieces: Array) -> Pack:
    """:func:`robokin.collision.check.densify` given its ``pieces`` (K - 1,): the times (M,), joints
    (M, n) (the same arithmetic: the same values), and the joints' travel from the start (M, n),
    each joint's sum of ``|dq|`` (``np.cumsum``'s order)."""
    K, n = q.shape
    M = 1
    for i in range(K - 1):
        M += pieces[i]
    tt = np.empty(M)
    qq = np.empty((M, n))
    travel = np.empty((M, n))
    row = 0
    for i in range(K - 1):
        c = pieces[i]
        for j in range(c):
            f = j / c
            tt[row] = t[i] + f * (t[i + 1] - t[i])
            for a in range(n):
                qq[row, a] = q[i, a] + f * (q[i + 1, a] - q[i, a])
            row += 1
    tt[M - 1] = t[K - 1]
    qq[M - 1] = q[K - 1]
    for a in range(n):
        travel[0, a] = 0.0
    for r in range(1, M):
        for a in range(n):
            travel[r, a] = travel[r - 1, a] + abs(qq[r, a] - qq[r - 1, a])
    return tt, qq, travel
