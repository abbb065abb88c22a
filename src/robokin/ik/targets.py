"""Turn what a user passed as an IK target into the solver's task and flat target numbers.

A target is a 4x4 pose ``T_world_tool``, or a position (3 numbers, m) with optionally a rotation
(3x3) or a pitch (rad). The task (``mask``) follows from what was given, or is named:

=====================  =============================  ===========================
given                  default mask                   other masks allowed
=====================  =============================  ===========================
4x4, or position + R   ``"pose"``                     ``"position"``
position + pitch       ``"position+pitch"``           ``"position"``
position               ``"position"``                 --
=====================  =============================  ===========================

The tasks are

* ``"pose"``: position and orientation of the tool;
* ``"position"``: the tool point only;
* ``"position+pitch"``: the tool point and the pitch of the yaw + three-pitch family
  (``pitch0 + s2 q2 + s3 q3 + s4 q4``, see ``docs/conventions.md``).

The flat target is the position, then the 9 rotation entries (row-major) for ``"pose"`` or the
pitch for ``"position+pitch"``.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np

from robokin import validate
from robokin.errors import InputError
from robokin.geometry import Array

Mask = Literal["pose", "position", "position+pitch"]
MASKS: tuple[Mask, ...] = ("pose", "position", "position+pitch")


def parse_mask(mask: object) -> Mask:
    """``mask`` as one of :data:`MASKS`, or InputError naming the valid ones."""
    for m in MASKS:
        if mask == m:
            return m
    raise InputError(f"mask must be one of {', '.join(repr(m) for m in MASKS)}, got {mask!r}")


def looks_like_pose(target: object) -> bool:
    """Whether ``target`` is shaped like a 4x4 pose (a 4 x 4 array, or 4 rows), cheaply."""
    if type(target) is list or type(target) is tuple:
        return len(target) == 4 and all(isinstance(r, list | tuple | np.ndarray) for r in target)
    return isinstance(target, np.ndarray) and bool(target.shape == (4, 4))


#: how far from orthonormal (largest entry of R^T R - I) a target rotation may be
ROTATION_TOLERANCE = 1e-6


def _check_rotation(R: Array, what: str) -> None:
    """InputError unless every ``(..., 3, 3)`` in ``R`` is a rotation (orthonormal, det +1)."""
    err = np.abs(np.swapaxes(R, -1, -2) @ R - np.eye(3)).max(axis=(-1, -2))
    det = np.linalg.det(R)
    bad = (err > ROTATION_TOLERANCE) | (det <= 0.0)
    if np.any(bad):
        i = int(np.argmax(np.ravel(bad)))
        e, d = float(np.ravel(err)[i]), float(np.ravel(det)[i])
        where = "" if R.ndim == 2 else f" (target {i})"
        raise InputError(
            f"{what}{where} is not a rotation: R^T R differs from I by {e:.2g} and det R = {d:.6g}; "
            f"give an orthonormal matrix with det +1 (to {ROTATION_TOLERANCE:g})"
        )


def _split_poses(T: Array, what: str) -> tuple[Array, Array]:
    """Positions ``(..., 3)`` and rotations ``(..., 3, 3)`` of poses ``(..., 4, 4)``."""
    bottom = T[..., 3, :]
    if np.any(np.abs(bottom - np.array([0.0, 0.0, 0.0, 1.0])) > 1e-9):
        raise InputError(f"{what} must have the last row (0, 0, 0, 1) of a homogeneous transform")
    R = T[..., :3, :3]
    _check_rotation(R, f"the rotation of {what}")
    return T[..., :3, 3], R


def _resolve(given: Mask, mask: object | None) -> Mask:
    if mask is None:
        return given
    m = parse_mask(mask)
    allowed = {
        "pose": ("pose", "position"),
        "position+pitch": ("position+pitch", "position"),
        "position": ("position",),
    }
    if m not in allowed[given]:
        need = {"pose": "a 4x4 pose or a position with a rotation", "position+pitch": "a position with a pitch"}
        raise InputError(f"mask {m!r} needs {need.get(m, 'a position')}; the target given has no {m.split('+')[-1]}")
    return m


def _fast_pose(target: object) -> list[float] | None:
    """``[x, y, z, r00, r01, .., r22]`` of a finite 4x4 pose whose rotation is orthonormal with
    det +1, on floats; None when ``target`` is anything else (the NumPy path then says what is
    wrong)."""
    if isinstance(target, np.ndarray):
        if target.shape != (4, 4) or target.dtype != np.float64:
            return None
        flat = target.ravel().tolist()
    elif isinstance(target, list | tuple) and len(target) == 4:
        try:
            flat = [float(v) for row in target for v in row]
        except (TypeError, ValueError):
            return None
        if len(flat) != 16:
            return None
    else:
        return None
    r00, r01, r02, x, r10, r11, r12, y, r20, r21, r22, z, b0, b1, b2, b3 = flat
    if not math.isfinite(r00 + r01 + r02 + x + r10 + r11 + r12 + y + r20 + r21 + r22 + z):
        return None  # a NaN, an infinity, or numbers too large to be a pose
    if abs(b0) > 1e-9 or abs(b1) > 1e-9 or abs(b2) > 1e-9 or abs(b3 - 1.0) > 1e-9:
        return None
    tol = ROTATION_TOLERANCE
    if (
        abs(r00 * r00 + r10 * r10 + r20 * r20 - 1.0) > tol
        or abs(r01 * r01 + r11 * r11 + r21 * r21 - 1.0) > tol
        or abs(r02 * r02 + r12 * r12 + r22 * r22 - 1.0) > tol
        or abs(r00 * r01 + r10 * r11 + r20 * r21) > tol
        or abs(r00 * r02 + r10 * r12 + r20 * r22) > tol
        or abs(r01 * r02 + r11 * r12 + r21 * r22) > tol
        or r00 * (r11 * r22 - r12 * r21) - r01 * (r10 * r22 - r12 * r20) + r02 * (r10 * r21 - r11 * r20) <= 0.0
    ):
        return None
    return [x, y, z, r00, r01, r02, r10, r11, r12, r20, r21, r22]


def single_target(
    target: object, pitch: object | None = None, rotation: object | None = None, mask: object | None = None
) -> tuple[Mask, list[float]]:
    """``(mask, flat target)`` for one target (see the module docstring)."""
    if pitch is None and rotation is None and mask in (None, "pose"):
        flat = _fast_pose(target)
        if flat is not None:
            return "pose", flat
        if (type(target) is list or type(target) is tuple) and len(target) == 3:
            try:
                return _resolve("position", mask), list(validate.position(target))
            except InputError:
                pass  # the NumPy path below says what is wrong
    a = validate.finite_array(target, "the target")
    if a.shape == (4, 4):
        if pitch is not None or rotation is not None:
            raise InputError("a 4x4 target pose already holds the orientation; drop pitch / rotation")
        p, R = _split_poses(a, "the target pose")
        m = _resolve("pose", mask)
        return m, p.tolist() + (R.ravel().tolist() if m == "pose" else [])
    if a.shape != (3,):
        raise InputError(f"a target is a 4x4 pose or a position of 3 numbers (m), got shape {a.shape}")
    pos = a.tolist()
    if rotation is not None:
        if pitch is not None:
            raise InputError("give a rotation or a pitch, not both")
        R = validate.finite_array(rotation, "the target rotation")
        if R.shape != (3, 3):
            raise InputError(f"a target rotation is a 3x3 matrix, got shape {R.shape}")
        _check_rotation(R, "the target rotation")
        m = _resolve("pose", mask)
        return m, pos + (R.ravel().tolist() if m == "pose" else [])
    if pitch is not None:
        m = _resolve("position+pitch", mask)
        return m, pos + ([validate.finite_scalar(pitch, "pitch")] if m == "position+pitch" else [])
    return _resolve("position", mask), pos


def batch_targets(targets: object, pitches: object | None = None, mask: object | None = None) -> tuple[Mask, Array]:
    """``(mask, (N, k) flat targets)`` for ``(N, 4, 4)`` poses or ``(N, 3)`` positions with
    optional ``(N,)`` (or one) pitches."""
    a = validate.finite_array(targets, "the targets")
    if a.ndim == 3 and a.shape[1:] == (4, 4):
        if pitches is not None:
            raise InputError("4x4 target poses already hold the orientation; drop pitches")
        P, R = _split_poses(a, "the target poses")
        m = _resolve("pose", mask)
        flat = np.concatenate([P, R.reshape(-1, 9)], axis=1) if m == "pose" else P.copy()
        return m, np.ascontiguousarray(flat)
    if a.ndim != 2 or a.shape[1] != 3:
        raise InputError(f"targets are an (N, 4, 4) array of poses or an (N, 3) array of positions, got {a.shape}")
    if pitches is None:
        return _resolve("position", mask), a.copy()
    W = validate.finite_array(pitches, "pitches")
    if W.ndim > 1 or (W.ndim == 1 and W.shape[0] != a.shape[0]):
        raise InputError(f"pitches are one number or {a.shape[0]} numbers, got shape {W.shape}")
    m = _resolve("position+pitch", mask)
    if m == "position":
        return m, a.copy()
    return m, np.concatenate([a, np.broadcast_to(W, (a.shape[0],))[:, None]], axis=1)
