"""Rigid transforms and rotations, batched over leading axes.

Conventions (see ``docs/conventions.md``): a pose ``T_a_b`` is the 4x4 homogeneous matrix of frame
``b`` expressed in frame ``a``, so ``T_a_c = T_a_b @ T_b_c``. Roll-pitch-yaw follows URDF: fixed
axes x, then y, then z, i.e. ``R = Rz(yaw) @ Ry(pitch) @ Rx(roll)``. Angles are radians.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

Array = NDArray[np.float64]

__all__ = [
    "Array",
    "invert_transform",
    "matrix_from_axis_angle",
    "matrix_from_rpy",
    "rpy_from_matrix",
    "transform_from",
    "wrap_angle",
]


def matrix_from_rpy(rpy: ArrayLike) -> Array:
    """Rotation matrix ``(..., 3, 3)`` from URDF roll-pitch-yaw angles ``(..., 3)``."""
    a = np.asarray(rpy, dtype=float)
    cr, cp, cy = np.cos(a[..., 0]), np.cos(a[..., 1]), np.cos(a[..., 2])
    sr, sp, sy = np.sin(a[..., 0]), np.sin(a[..., 1]), np.sin(a[..., 2])
    R = np.empty(a.shape[:-1] + (3, 3))
    R[..., 0, 0] = cy * cp
    R[..., 0, 1] = cy * sp * sr - sy * cr
    R[..., 0, 2] = cy * sp * cr + sy * sr
    R[..., 1, 0] = sy * cp
    R[..., 1, 1] = sy * sp * sr + cy * cr
    R[..., 1, 2] = sy * sp * cr - cy * sr
    R[..., 2, 0] = -sp
    R[..., 2, 1] = cp * sr
    R[..., 2, 2] = cp * cr
    return R


def rpy_from_matrix(R: ArrayLike) -> Array:
    """URDF roll-pitch-yaw ``(..., 3)`` of rotation matrices ``(..., 3, 3)``."""
    m = np.asarray(R, dtype=float)
    pitch = np.arctan2(-m[..., 2, 0], np.hypot(m[..., 0, 0], m[..., 1, 0]))
    roll = np.arctan2(m[..., 2, 1], m[..., 2, 2])
    yaw = np.arctan2(m[..., 1, 0], m[..., 0, 0])
    return np.stack([roll, pitch, yaw], axis=-1)


def matrix_from_axis_angle(axis: ArrayLike, angle: ArrayLike) -> Array:
    """Rotation ``(..., 3, 3)`` by ``angle`` about the unit ``axis`` (Rodrigues' formula)."""
    u = np.asarray(axis, dtype=float)
    t = np.asarray(angle, dtype=float)[..., None, None]
    K = np.zeros(u.shape[:-1] + (3, 3))
    K[..., 0, 1], K[..., 0, 2] = -u[..., 2], u[..., 1]
    K[..., 1, 0], K[..., 1, 2] = u[..., 2], -u[..., 0]
    K[..., 2, 0], K[..., 2, 1] = -u[..., 1], u[..., 0]
    R: Array = np.eye(3) + np.sin(t) * K + (1.0 - np.cos(t)) * (K @ K)
    return R


def transform_from(R: ArrayLike | None = None, p: ArrayLike | None = None) -> Array:
    """The 4x4 transform with rotation ``R`` (default identity) and translation ``p`` (default 0)."""
    T = np.eye(4)
    if R is not None:
        T[:3, :3] = np.asarray(R, dtype=float)
    if p is not None:
        T[:3, 3] = np.asarray(p, dtype=float)
    return T


def invert_transform(T: ArrayLike) -> Array:
    """Inverse of rigid transforms ``(..., 4, 4)`` using the transpose of the rotation."""
    m = np.asarray(T, dtype=float)
    out = np.zeros_like(m)
    Rt = np.swapaxes(m[..., :3, :3], -1, -2)
    out[..., :3, :3] = Rt
    out[..., :3, 3] = -(Rt @ m[..., :3, 3, None])[..., 0]
    out[..., 3, 3] = 1.0
    return out


def wrap_angle(a: ArrayLike) -> Array:
    """Angles wrapped to the half-open interval (-pi, pi]."""
    x = np.asarray(a, dtype=float)
    tau = 2.0 * math.pi
    if x.ndim == 0:
        r0 = x - tau * np.ceil((x - math.pi) / tau)
        wrapped: Array = np.where(r0 > math.pi, r0 - tau, np.where(r0 > -math.pi, r0, r0 + tau))
        return wrapped
    # r = x - tau * ceil((x - pi) / tau), in (-pi, pi] up to rounding at the two ends; in place
    r = np.subtract(x, math.pi)
    np.divide(r, tau, out=r)
    np.ceil(r, out=r)
    np.multiply(r, tau, out=r)
    np.subtract(x, r, out=r)
    above, below = r > math.pi, r <= -math.pi
    if above.any():
        r[above] -= tau
    if below.any():
        r[below] += tau
    out: Array = r
    return out
