"""Compiled kinematics (numba): batched FK of any chain and the batched closed-form IK, on every core.

Imported only through :func:`robokin.accel.kinematics` when the accelerator is on (the ``fast``
extra); never by ``import robokin``. Every kernel takes what the NumPy wrapper has already
validated (finite joint values, finite targets, pitches in ``(-pi, pi]``) and computes what the
NumPy reference computes, to 1e-12 (tests/test_kinematics_accel.py):

* :func:`fk_batch`: ``T_world_tool`` of ``(N, n)`` configurations, as :meth:`robokin.model.Robot.fk`
  of a batch. The chain is data (:func:`chain_data`): ``T = C_0 M_0(q_0) C_1 M_1(q_1) ... M_{n-1} C_n``
  with ``C_0`` the base times joint 1's origin, ``C_i`` joint ``i + 1``'s origin and ``C_n`` the tool;
  a rotation about a coordinate axis (every joint of the OMX and of most URDFs) mixes two columns
  only, a constant frame without rotation moves the position only.
* :func:`ik_batch`: :meth:`robokin.ik.analytic.PlanarArm.solve_batch` per target, the same formulas
  in the same order (:meth:`~robokin.ik.analytic.PlanarArm._solve` and ``_solve_chunk``).

They live in :mod:`robokin.ik` because every module needs a layer in tests/test_layering.py and
this package has one (core). Compiled with ``cache=True``: a process loads them from numba's cache
instead of compiling them; the parallel ones split the rows over numba's threads
(``numba.set_num_threads`` chooses how many).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import njit, prange
from numpy.typing import NDArray

Array = NDArray[Any]

#: rows per task of the parallel loops
BLOCK = 1024
#: below this many rows the serial kernels run (a parallel region costs tens of microseconds)
PARALLEL_FROM = 4096

#: joint codes of :func:`chain_data`
REVOLUTE_AXIS, REVOLUTE, PRISMATIC = 0, 1, 2


def chain_data(chain: Any) -> tuple[Array, Array, Array, Array, Array]:
    """The chain as the arrays :func:`fk_batch` reads: ``C (n + 1, 3, 4)`` constant frames,
    ``plain (n + 1,)`` (bits 0-2: which entries of the frame's translation are nonzero; bit 3: it
    rotates), ``kind (n,)`` (:data:`REVOLUTE_AXIS`: about the
    coordinate axis ``axis_index`` with the sign ``sign``; :data:`REVOLUTE`; :data:`PRISMATIC`),
    ``axis_index (n,)`` and ``axes (n, 4)`` (the unit axis, then the sign)."""
    n = chain.dof
    frames = [chain.base @ chain.joints[0].origin] if n else [chain.base]
    frames += [j.origin for j in chain.joints[1:]]
    frames.append(chain.tool if n else np.eye(4))
    if not n:  # no joint: base @ tool, one constant
        frames = [chain.base @ chain.tool, np.eye(4)]
    C = np.ascontiguousarray(np.array([F[:3, :4] for F in frames], dtype=float))
    # per frame: bits 0-2 the nonzero entries of its translation (x, y, z), bit 3 a rotation
    plain = np.array(
        [
            int((F[0, 3] != 0.0) + 2 * (F[1, 3] != 0.0) + 4 * (F[2, 3] != 0.0))
            + 8 * (not np.array_equal(F[:3, :3], np.eye(3)))
            for F in frames
        ],
        dtype=np.int64,
    )
    kind = np.empty(n, dtype=np.int64)
    index = np.zeros(n, dtype=np.int64)
    axes = np.zeros((n, 4))
    for i, j in enumerate(chain.joints):
        u = np.asarray(j.axis, dtype=float)
        axes[i, :3] = u
        axes[i, 3] = 1.0
        if j.kind == "prismatic":
            kind[i] = PRISMATIC
            continue
        kind[i] = REVOLUTE
        for k in range(3):
            if abs(u[k]) == 1.0 and np.count_nonzero(u) == 1:
                kind[i], index[i], axes[i, 3] = REVOLUTE_AXIS, k, u[k]
    return C, plain, kind, index, axes


@njit(cache=True, nogil=True)
def _fk_rows(
    Q: Array, C: Array, plain: Array, kind: Array, index: Array, axes: Array, out: Array, a: int, b: int
) -> None:
    """Rows ``a:b``. The frame is twelve scalars (registers), not an array: ``A <- A @ M(q_i)``
    then ``A <- A @ C_{i+1}`` per joint."""
    n = Q.shape[1]
    for k in range(a, b):
        a00, a01, a02, a03 = C[0, 0, 0], C[0, 0, 1], C[0, 0, 2], C[0, 0, 3]
        a10, a11, a12, a13 = C[0, 1, 0], C[0, 1, 1], C[0, 1, 2], C[0, 1, 3]
        a20, a21, a22, a23 = C[0, 2, 0], C[0, 2, 1], C[0, 2, 2], C[0, 2, 3]
        for i in range(n):
            v = Q[k, i]
            kd = kind[i]
            if kd == PRISMATIC:
                ux, uy, uz = axes[i, 0] * v, axes[i, 1] * v, axes[i, 2] * v
                a03 += a00 * ux + a01 * uy + a02 * uz
                a13 += a10 * ux + a11 * uy + a12 * uz
                a23 += a20 * ux + a21 * uy + a22 * uz
            else:
                c = math.cos(v)
                s = math.sin(v)
                if kd == REVOLUTE_AXIS:  # about a coordinate axis: two columns change
                    s = s * axes[i, 3]
                    ax = index[i]
                    if ax == 2:  # columns x, y
                        a00, a01 = c * a00 + s * a01, c * a01 - s * a00
                        a10, a11 = c * a10 + s * a11, c * a11 - s * a10
                        a20, a21 = c * a20 + s * a21, c * a21 - s * a20
                    elif ax == 1:  # columns z, x
                        a02, a00 = c * a02 + s * a00, c * a00 - s * a02
                        a12, a10 = c * a12 + s * a10, c * a10 - s * a12
                        a22, a20 = c * a22 + s * a20, c * a20 - s * a22
                    else:  # columns y, z
                        a01, a02 = c * a01 + s * a02, c * a02 - s * a01
                        a11, a12 = c * a11 + s * a12, c * a12 - s * a11
                        a21, a22 = c * a21 + s * a22, c * a22 - s * a21
                else:  # Rodrigues: R = u u^T + c (I - u u^T) + s [u]x
                    x, y, z = axes[i, 0], axes[i, 1], axes[i, 2]
                    h = 1.0 - c
                    r00, r01, r02 = c + h * x * x, h * x * y - s * z, h * x * z + s * y
                    r10, r11, r12 = h * y * x + s * z, c + h * y * y, h * y * z - s * x
                    r20, r21, r22 = h * z * x - s * y, h * z * y + s * x, c + h * z * z
                    a00, a01, a02 = (
                        a00 * r00 + a01 * r10 + a02 * r20,
                        a00 * r01 + a01 * r11 + a02 * r21,
                        a00 * r02 + a01 * r12 + a02 * r22,
                    )
                    a10, a11, a12 = (
                        a10 * r00 + a11 * r10 + a12 * r20,
                        a10 * r01 + a11 * r11 + a12 * r21,
                        a10 * r02 + a11 * r12 + a12 * r22,
                    )
                    a20, a21, a22 = (
                        a20 * r00 + a21 * r10 + a22 * r20,
                        a20 * r01 + a21 * r11 + a22 * r21,
                        a20 * r02 + a21 * r12 + a22 * r22,
                    )
            # A <- A @ C_{i+1}: the translation (along one axis: one column), then the rotation
            tc = plain[i + 1]
            px, py, pz = C[i + 1, 0, 3], C[i + 1, 1, 3], C[i + 1, 2, 3]
            along = tc & 7
            if along == 1:
                a03 += a00 * px
                a13 += a10 * px
                a23 += a20 * px
            elif along == 2:
                a03 += a01 * py
                a13 += a11 * py
                a23 += a21 * py
            elif along == 4:
                a03 += a02 * pz
                a13 += a12 * pz
                a23 += a22 * pz
            elif along != 0:
                a03 += a00 * px + a01 * py + a02 * pz
                a13 += a10 * px + a11 * py + a12 * pz
                a23 += a20 * px + a21 * py + a22 * pz
            if tc & 8:
                R = C[i + 1]
                a00, a01, a02 = (
                    a00 * R[0, 0] + a01 * R[1, 0] + a02 * R[2, 0],
                    a00 * R[0, 1] + a01 * R[1, 1] + a02 * R[2, 1],
                    a00 * R[0, 2] + a01 * R[1, 2] + a02 * R[2, 2],
                )
                a10, a11, a12 = (
                    a10 * R[0, 0] + a11 * R[1, 0] + a12 * R[2, 0],
                    a10 * R[0, 1] + a11 * R[1, 1] + a12 * R[2, 1],
                    a10 * R[0, 2] + a11 * R[1, 2] + a12 * R[2, 2],
                )
                a20, a21, a22 = (
                    a20 * R[0, 0] + a21 * R[1, 0] + a22 * R[2, 0],
                    a20 * R[0, 1] + a21 * R[1, 1] + a22 * R[2, 1],
                    a20 * R[0, 2] + a21 * R[1, 2] + a22 * R[2, 2],
                )
        o = out[k]
        o[0, 0], o[0, 1], o[0, 2], o[0, 3] = a00, a01, a02, a03
        o[1, 0], o[1, 1], o[1, 2], o[1, 3] = a10, a11, a12, a13
        o[2, 0], o[2, 1], o[2, 2], o[2, 3] = a20, a21, a22, a23
        o[3, 0], o[3, 1], o[3, 2], o[3, 3] = 0.0, 0.0, 0.0, 1.0


@njit(cache=True, nogil=True)
def _fk_serial(Q: Array, C: Array, plain: Array, kind: Array, index: Array, axes: Array, out: Array) -> None:
    _fk_rows(Q, C, plain, kind, index, axes, out, 0, Q.shape[0])


@njit(cache=True, nogil=True, parallel=True)
def _fk_parallel(Q: Array, C: Array, plain: Array, kind: Array, index: Array, axes: Array, out: Array) -> None:
    N = Q.shape[0]
    blocks = (N + BLOCK - 1) // BLOCK
    for blk in prange(blocks):
        a = blk * BLOCK
        _fk_rows(Q, C, plain, kind, index, axes, out, a, min(a + BLOCK, N))


def fk_batch(Q: Array, data: tuple[Array, Array, Array, Array, Array]) -> Array:
    """``(N, 4, 4)`` tool poses of the finite ``(N, n)`` configurations ``Q`` of the chain ``data``
    (:func:`chain_data`)."""
    Q = np.ascontiguousarray(Q, dtype=float)
    out = np.empty((Q.shape[0], 4, 4))
    kernel = _fk_parallel if Q.shape[0] >= PARALLEL_FROM else _fk_serial
    kernel(Q, *data, out)
    return out


# ---------------------------------------------------------------------------------- closed-form IK
@njit(cache=True, nogil=True, inline="always")
def _norm(a: float, b: float) -> tuple[float, float]:
    """:func:`robokin.ik.analytic._norm2` of one pair."""
    sq = a * a + b * b
    if math.isinf(sq):
        return math.hypot(a, b), 1e300
    return math.sqrt(sq), sq


@njit(cache=True, nogil=True, inline="always")
def _wrap(x: float) -> float:
    """:func:`robokin.geometry.wrap_angle` of one angle, the same operations (which leave an angle
    in ``(-pi, pi]`` as it is: the ceil is 0)."""
    if -math.pi < x <= math.pi:
        return x
    tau = 2.0 * math.pi
    r = x - math.ceil((x - math.pi) / tau) * tau
    if r > math.pi:
        r -= tau
    if r <= -math.pi:
        r += tau
    return r


@njit(cache=True, nogil=True)
def _ik_rows(
    P: Array,
    W: Array,
    near: Array,
    one_near: bool,
    c: Array,
    bounds: Array,
    wide: bool,
    q_out: Array,
    reach_out: Array,
    inside_out: Array,
    best_out: Array,
    has_out: Array,
    miss_out: Array,
    a: int,
    b: int,
) -> None:
    """Targets ``a:b``; ``near`` is one row per target, or one for all (``one_near``); ``c`` holds
    (x1, y1, psi0, s1, s3, s4, r2, z2, L2, a2, L3, a3, L4, a4, pitch0, on_axis, reach_tolerance)."""
    x1, y1, psi0, s1, s3, s4 = c[0], c[1], c[2], c[3], c[4], c[5]
    r2, z2, L2, a2, L3, a3, L4, a4c, pitch0 = c[6], c[7], c[8], c[9], c[10], c[11], c[12], c[13], c[14]
    on_axis, tolerance = c[15], c[16]
    lo, hi = abs(L2 - L3), L2 + L3
    tau = 2.0 * math.pi
    cand = np.empty(4)
    for t in range(a, b):
        dx = P[t, 0] - x1
        dy = P[t, 1] - y1
        rho, _ = _norm(dx, dy)
        nt = 0 if one_near else t
        theta = psi0 + s1 * near[nt, 0] if rho < on_axis else math.atan2(dy, dx)
        beta = W[t] - pitch0
        a4 = a4c - beta
        rt = L4 * math.cos(a4) + r2
        dz = P[t, 2] - L4 * math.sin(a4) - z2
        best_d = math.inf
        best_k = 0
        any_reach = False
        miss = math.inf
        for sd in range(2):
            side = 0.0 if sd == 0 else math.pi
            r = rho if sd == 0 else -rho
            q1 = s1 * (theta + side - psi0)
            dr = r - rt
            D, D2 = _norm(dr, dz)
            if D < 1e-300:
                D = 1e-300
            m = max(max(D - hi, lo - D), 0.0)
            miss = min(miss, m)
            ok = m <= tolerance
            any_reach = any_reach or ok
            cg = (D2 + L2 * L2 - L3 * L3) / (2.0 * L2 * D)
            cg = min(max(cg, -1.0), 1.0)
            sg = math.sqrt(1.0 - cg * cg)
            g2 = math.atan2(sg, cg)
            g3 = math.atan2(L2 * sg, D - L2 * cg)
            delta = math.atan2(dz, dr)
            up = 1.0 if dr >= 0.0 else -1.0
            for el in range(2):
                e = up if el == 0 else -up
                k = 2 * sd + el
                tilt2 = a2 - delta - e * g2
                tilt3 = a3 - tilt2 - delta + e * g3
                cand[0] = q1
                cand[1] = tilt2
                cand[2] = s3 * tilt3
                cand[3] = s4 * (beta - tilt2 - tilt3)
                inside = ok
                d = 0.0
                for j in range(4):
                    w = _wrap(cand[j])
                    if wide:
                        if w < bounds[j, 0]:
                            w = w + tau
                        if w > bounds[j, 1]:
                            w = w - tau
                    inside = inside and bounds[j, 0] <= w <= bounds[j, 1]
                    nj = min(max(near[nt, j], -1e150), 1e150)
                    d += (w - nj) ** 2
                    q_out[t, k, j] = w
                reach_out[t, k] = ok
                inside_out[t, k] = inside
                if not inside:
                    d = math.inf
                if d < best_d:
                    best_d = d
                    best_k = k
        has = best_d < math.inf
        has_out[t] = has
        for j in range(4):
            best_out[t, j] = q_out[t, best_k, j] if has else np.nan
        for k in range(4):
            if not reach_out[t, k]:
                for j in range(4):
                    q_out[t, k, j] = np.nan
        miss_out[t] = 0.0 if any_reach else miss


@njit(cache=True, nogil=True)
def _ik_serial(
    P: Array,
    W: Array,
    near: Array,
    one_near: bool,
    c: Array,
    bounds: Array,
    wide: bool,
    q: Array,
    reach: Array,
    inside: Array,
    best: Array,
    has: Array,
    miss: Array,
) -> None:
    _ik_rows(P, W, near, one_near, c, bounds, wide, q, reach, inside, best, has, miss, 0, P.shape[0])


@njit(cache=True, nogil=True, parallel=True)
def _ik_parallel(
    P: Array,
    W: Array,
    near: Array,
    one_near: bool,
    c: Array,
    bounds: Array,
    wide: bool,
    q: Array,
    reach: Array,
    inside: Array,
    best: Array,
    has: Array,
    miss: Array,
) -> None:
    N = P.shape[0]
    blocks = (N + BLOCK - 1) // BLOCK
    for blk in prange(blocks):
        a = blk * BLOCK
        _ik_rows(P, W, near, one_near, c, bounds, wide, q, reach, inside, best, has, miss, a, min(a + BLOCK, N))


def ik_batch(
    arm: Any, bounds: Array, wide: bool, P: Array, W: Array, near: Array, on_axis: float, tolerance: float
) -> tuple[Array, Array, Array, Array, Array, Array]:
    """:meth:`robokin.ik.analytic.PlanarArm.solve_batch`'s arrays: ``q (N, 4, 4)``, ``reachable``,
    ``within_limits`` ``(N, 4)``, ``best (N, 4)``, ``has_best (N,)``, ``miss (N,)``."""
    s1, _, s3, s4 = arm.sigma
    c = np.array(
        [arm.x1, arm.y1, arm.psi0, s1, s3, s4, arm.r2, arm.z2, arm.L2, arm.a2, arm.L3, arm.a3, arm.L4, arm.a4]
        + [arm.pitch0, on_axis, tolerance]
    )
    N = P.shape[0]
    q = np.empty((N, 4, 4))
    reach = np.empty((N, 4), dtype=np.bool_)
    inside = np.empty((N, 4), dtype=np.bool_)
    best = np.empty((N, 4))
    has = np.empty(N, dtype=np.bool_)
    miss = np.empty(N)
    P = np.ascontiguousarray(P, dtype=float)
    W = np.ascontiguousarray(W, dtype=float)
    one_near = near.ndim == 2 and near.shape[0] > 0 and near.strides[0] == 0  # one near for all (broadcast)
    near = np.ascontiguousarray(near[:1] if one_near else near, dtype=float)
    kernel = _ik_parallel if N >= PARALLEL_FROM else _ik_serial
    kernel(P, W, near, one_near, c, bounds, wide, q, reach, inside, best, has, miss)
    return q, reach, inside, best, has, miss
