"""How far the tool is from a target: the residual vector the solver drives to zero, and the
errors it reports (position in m, orientation in rad).

Every function takes the output tuple of a compiled kernel (``fk`` or ``fk_jacobian``: the 16
entries of ``T_world_tool`` first) and exists twice, on Python floats (one target) and on NumPy
arrays (a batch), with the same formulas in the same order. These are the reference: the solver
measures every answer with them and ``robot``'s own ``fk`` kernel; the iteration runs the same
formulas written out by :mod:`robokin.ik.lm_codegen`.

The orientation residual of a pose target is the rotation vector ``log(R_target R^T)`` in the
world frame (axis times angle, angle in [0, pi]), so that a step along the world-frame angular
Jacobian reduces it; its length is the reported orientation error.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from robokin.geometry import Array

#: below this sine of the error angle the rotation vector uses a series (near 0) or the
#: symmetric part of the rotation (near pi) instead of the skew part
SIN_EPS = 1e-7
TAU = 2.0 * math.pi


def wrap(d: float) -> float:
    """``d`` in (-pi, pi] (values already there are returned unchanged)."""
    return d if -math.pi < d <= math.pi else math.pi - (math.pi - d) % TAU


def wrap_array(d: Array) -> Array:
    """:func:`wrap` on an array."""
    out: Array = np.where((d > -math.pi) & (d <= math.pi), d, math.pi - np.mod(math.pi - d, TAU))
    return out


def near_pi_axis(m: Sequence[float], c: float, v: Sequence[float]) -> tuple[float, float, float]:
    """The unit axis of ``Re`` (row-major 3x3) when its angle is close to pi, from its symmetric
    part ``(Re + Re^T)/2 = c I + (1 - c) a a^T``, signed to agree with the skew part ``v``."""
    diag = (m[0], m[4], m[8])
    i = 0 if diag[0] >= diag[1] and diag[0] >= diag[2] else (1 if diag[1] >= diag[2] else 2)
    one_c = 1.0 - c
    ai = math.sqrt(max(diag[i] - c, 0.0) / one_c)
    a = [0.0, 0.0, 0.0]
    for j in range(3):
        a[j] = ai if j == i else (m[3 * j + i] + m[3 * i + j]) * 0.5 / (one_c * ai)
    if a[0] * v[0] + a[1] * v[1] + a[2] * v[2] < 0.0:
        return -a[0], -a[1], -a[2]
    return a[0], a[1], a[2]


def _error_rotation(out: Sequence[Any], t: Any) -> tuple[Any, ...]:
    """The 9 entries (row-major) of ``R_t R^T``: the target's rotation (``t[3:12]``) times the
    transpose of the kernel's (``out``, a 4x4 row-major); floats or arrays alike."""
    r00, r01, r02, _, r10, r11, r12, _, r20, r21, r22 = out[:11]
    t00, t01, t02, t10, t11, t12, t20, t21, t22 = t[3:12]
    return (
        t00 * r00 + t01 * r01 + t02 * r02,
        t00 * r10 + t01 * r11 + t02 * r12,
        t00 * r20 + t01 * r21 + t02 * r22,
        t10 * r00 + t11 * r01 + t12 * r02,
        t10 * r10 + t11 * r11 + t12 * r12,
        t10 * r20 + t11 * r21 + t12 * r22,
        t20 * r00 + t21 * r01 + t22 * r02,
        t20 * r10 + t21 * r11 + t22 * r12,
        t20 * r20 + t21 * r21 + t22 * r22,
    )


def pose(out: Sequence[float], t: Sequence[float], w: float) -> tuple[list[float], float, float]:
    """Residual ``(w (p_t - p), log(R_t R^T))``, position error (m) and angle (rad) of one pose.

    ``t`` is the target: position (3) then rotation (9, row-major).
    """
    px, py, pz = t[0] - out[3], t[1] - out[7], t[2] - out[11]
    e00, e01, e02, e10, e11, e12, e20, e21, e22 = _error_rotation(out, t)
    vx, vy, vz = e21 - e12, e02 - e20, e10 - e01
    c = (e00 + e11 + e22 - 1.0) * 0.5
    s = 0.5 * math.sqrt(vx * vx + vy * vy + vz * vz)
    theta = math.atan2(s, c)
    if s >= SIN_EPS or c > 0.0:
        k = theta / (2.0 * s) if s >= SIN_EPS else 0.5 + theta * theta / 12.0
        ox, oy, oz = k * vx, k * vy, k * vz
    else:
        ax, ay, az = near_pi_axis((e00, e01, e02, e10, e11, e12, e20, e21, e22), c, (vx, vy, vz))
        ox, oy, oz = theta * ax, theta * ay, theta * az
    return [px * w, py * w, pz * w, ox, oy, oz], math.sqrt(px * px + py * py + pz * pz), theta


def position(out: Sequence[float], t: Sequence[float], w: float) -> tuple[list[float], float, float]:
    """Residual ``w (p_t - p)``, position error (m) and 0 (no orientation) of one target."""
    px, py, pz = t[0] - out[3], t[1] - out[7], t[2] - out[11]
    return [px * w, py * w, pz * w], math.sqrt(px * px + py * py + pz * pz), 0.0


def position_pitch(
    out: Sequence[float], t: Sequence[float], w: float, q: Sequence[float], pitch0: float, row: Sequence[float]
) -> tuple[list[float], float, float]:
    """Residual ``(w (p_t - p), wrap(pitch_t - pitch(q)))``; ``t`` is position (3) then pitch."""
    px, py, pz = t[0] - out[3], t[1] - out[7], t[2] - out[11]
    p = pitch0
    for r, v in zip(row, q, strict=True):
        p += r * v
    d = wrap(t[3] - p)
    return [px * w, py * w, pz * w, d], math.sqrt(px * px + py * py + pz * pz), abs(d)


# ---------------------------------------------------------------------------------------- batches
def pose_batch(out: Sequence[Any], t: Array, w: float) -> tuple[list[Array], Array, Array]:
    """:func:`pose` on a batch: ``out`` holds kernel outputs of shape (N,), ``t`` is (12, N)."""
    px, py, pz = t[0] - out[3], t[1] - out[7], t[2] - out[11]
    e00, e01, e02, e10, e11, e12, e20, e21, e22 = _error_rotation(out, t)
    vx, vy, vz = e21 - e12, e02 - e20, e10 - e01
    c = (e00 + e11 + e22 - 1.0) * 0.5
    s = 0.5 * np.sqrt(vx * vx + vy * vy + vz * vz)
    theta = np.arctan2(s, c)
    big = s >= SIN_EPS
    with np.errstate(divide="ignore", invalid="ignore"):
        k = np.where(big, theta / (2.0 * s), 0.5 + theta * theta / 12.0)
    ox, oy, oz = k * vx, k * vy, k * vz
    flip = np.flatnonzero(~big & (c <= 0.0))
    for i in flip.tolist():  # angle near pi: rare, so one at a time with the float formula
        m = [float(x[i]) for x in (e00, e01, e02, e10, e11, e12, e20, e21, e22)]
        ax, ay, az = near_pi_axis(m, float(c[i]), (float(vx[i]), float(vy[i]), float(vz[i])))
        th = float(theta[i])
        ox[i], oy[i], oz[i] = th * ax, th * ay, th * az
    return [px * w, py * w, pz * w, ox, oy, oz], np.sqrt(px * px + py * py + pz * pz), theta


def position_batch(out: Sequence[Any], t: Array, w: float) -> tuple[list[Array], Array, Array]:
    """:func:`position` on a batch; ``t`` is (3, N)."""
    px, py, pz = t[0] - out[3], t[1] - out[7], t[2] - out[11]
    return [px * w, py * w, pz * w], np.sqrt(px * px + py * py + pz * pz), np.zeros_like(px)


def position_pitch_batch(
    out: Sequence[Any], t: Array, w: float, q: Array, pitch0: float, row: Sequence[float]
) -> tuple[list[Array], Array, Array]:
    """:func:`position_pitch` on a batch; ``t`` is (4, N), ``q`` is (n, N)."""
    px, py, pz = t[0] - out[3], t[1] - out[7], t[2] - out[11]
    p: Any = pitch0
    for r, v in zip(row, q, strict=True):
        p = p + r * v
    d = wrap_array(t[3] - p)
    return [px * w, py * w, pz * w, d], np.sqrt(px * px + py * py + pz * pz), np.abs(d)
