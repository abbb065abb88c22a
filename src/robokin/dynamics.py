"""Rigid-body dynamics of a robot's chain: the joint torques a motion needs (pure NumPy; with the
fast extra's accelerator on, the same algorithm compiled: :mod:`robokin._numba_dynamics`).

:func:`inverse_dynamics` is the recursive Newton-Euler algorithm, vectorised over any leading
shape ``(..., n)``: a forward pass takes each link's angular velocity and acceleration and the
acceleration of its joint's point from the base out, a backward pass sums the forces and moments
each link needs from the tool in, and each joint's torque is that moment about its axis (or that
force along it, for a prismatic joint). Everything is expressed in the world frame, with the link
poses of :meth:`robokin.model.Robot.fk_frames`; gravity enters as an upward acceleration of the base.

The links' masses are ``robot.inertials`` (:class:`robokin.model.Inertial`), summed per link by
:func:`link_bodies`, with ``robot.payload`` a point mass at the tool point on the last link. With
servos known (``robot.servos``), each joint also needs ``armature * qdd`` to turn its motor's rotor.

When robokin's accelerator is on (:func:`robokin.accel.enabled`: numba, the ``fast``
extra), the same algorithm runs compiled (:mod:`robokin._numba_dynamics`) on what this
module has validated and computed (the frames, the link bodies): the NumPy code stays the
reference and the default, and the two agree to 1e-12 of the torques (tests/test_dynamics_accel.py).
"""

from __future__ import annotations

import weakref
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from robokin import accel, validate
from robokin.errors import InputError
from robokin.geometry import Array
from robokin.model import MAX_PAYLOAD, Robot

#: standard gravity in the world frame (m/s^2): z is up
GRAVITY = (0.0, 0.0, -9.81)


class Bodies(NamedTuple):
    """Each moving link's mass properties, every :class:`~robokin.model.Inertial` on it (and the
    payload, on the last link) added up, in that link's frame (``robot.fk_frames(q)[i + 1]``)."""

    #: (n,) kg
    mass: Array
    #: (n, 3) m: the centre of mass (the link's origin when it has no mass)
    com: Array
    #: (n, 3, 3) kg m^2: about the centre of mass
    inertia: Array


def _payload(robot: Robot, payload: float | None) -> float:
    if payload is None:
        return robot.payload
    if isinstance(payload, bool) or not isinstance(payload, int | float | np.floating | np.integer):
        raise InputError(f"a payload is a number of kilograms, got {validate.shown(payload)}")
    m = float(payload)
    if not (np.isfinite(m) and 0.0 <= m <= MAX_PAYLOAD):
        raise InputError(f"a payload must be from 0 to {MAX_PAYLOAD:g} kg, got {validate.shown(payload)}")
    return m


def _tool_in_last(robot: Robot) -> Array:
    """The tool point in the last joint's frame (constant: the tool is fixed to that link)."""
    F = robot.fk_frames(np.zeros(robot.dof))
    out: Array = np.linalg.solve(F[-2], F[-1][:, 3])[:3]
    return out


def link_bodies(robot: Robot, payload: float | None = None) -> Bodies:
    """The mass, centre of mass and inertia of each moving link (:class:`Bodies`), with
    ``payload`` kg (default ``robot.payload``) at the tool point. The base's inertials are left out:
    it does not move."""
    n = robot.dof
    index = {name: i for i, name in enumerate(robot.joint_names)}
    parts: list[list[tuple[float, Array, Array]]] = [[] for _ in range(n)]
    for body in robot.inertials:
        if body.link in index:
            parts[index[body.link]].append((body.mass, np.asarray(body.com, float), np.asarray(body.inertia, float)))
    m_pay = _payload(robot, payload)
    if m_pay > 0.0:
        parts[-1].append((m_pay, _tool_in_last(robot), np.zeros((3, 3))))
    mass, com, inertia = np.zeros(n), np.zeros((n, 3)), np.zeros((n, 3, 3))
    for i, bodies in enumerate(parts):
        if bodies:
            mass[i], com[i], inertia[i] = combined(bodies)
    return Bodies(mass, com, inertia)


#: each robot's link bodies by payload, for :func:`inverse_dynamics` (a robot is immutable; the
#: arrays are read-only): summing them cost more than the compiled dynamics of a 2 s move
_BODIES: weakref.WeakKeyDictionary[Robot, dict[float, Bodies]] = weakref.WeakKeyDictionary()


def _bodies(robot: Robot, payload: float | None) -> Bodies:
    """:func:`link_bodies` of ``robot`` with ``payload``, computed once (read-only arrays)."""
    m = _payload(robot, payload)
    per = _BODIES.setdefault(robot, {})
    bodies = per.get(m)
    if bodies is None:
        bodies = link_bodies(robot, m)
        for a in bodies:
            a.flags.writeable = False
        if len(per) < 16:  # a few payloads per robot; a sweep over many is not kept
            per[m] = bodies
    return bodies


def combined(parts: Sequence[tuple[float, Array, Array]]) -> tuple[float, Array, Array]:
    """One rigid body's ``(mass, com (3,), inertia (3, 3) about the com)`` from parts ``(mass, com,
    inertia about its own com)`` in one frame: each moved to the common centre of mass (parallel axes)."""
    m = sum(b[0] for b in parts)
    c: Array = sum((b[0] * b[1] for b in parts), np.zeros(3)) / m
    total = np.zeros((3, 3))
    for mk, ck, Ik in parts:
        d = ck - c
        total += Ik + mk * (float(d @ d) * np.eye(3) - np.outer(d, d))
    return m, c, total


def _motion(robot: Robot, q: object, qd: object, qdd: object) -> tuple[Array, Array, Array, tuple[int, ...]]:
    """``q``, ``qd`` and ``qdd`` broadcast together, as ``(N, n)`` arrays, and the leading shape."""
    n = robot.dof
    qa = np.asarray(validate.joint_values(q, robot.joint_names), dtype=float)
    arrays = [qa]
    for what, v in (("joint velocities", qd), ("joint accelerations", qdd)):
        a = validate.finite_array(v, what)
        if a.ndim == 0 or a.shape[-1] != n:
            raise InputError(f"{what} are (..., {n}) values for {robot.name}'s joints, got shape {a.shape}")
        arrays.append(a)
    try:
        b = np.broadcast_arrays(*arrays)
    except ValueError:
        shapes = ", ".join(str(a.shape) for a in arrays)
        raise InputError(f"q, qd and qdd must have shapes that broadcast together, got {shapes}") from None
    lead = b[0].shape[:-1]
    q2, qd2, qdd2 = (np.ascontiguousarray(x, dtype=float).reshape(-1, n) for x in b)
    return q2, qd2, qdd2, lead


def _cross(a: Array, b: Array) -> Array:
    """``a x b`` over the last axis of two ``(..., 3)`` arrays (what :func:`numpy.cross` gives, without
    its per-call overhead, which dominated :func:`inverse_dynamics` on a few hundred samples)."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack((a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0), axis=-1)


def inverse_dynamics(
    robot: Robot,
    q: object,
    qd: object,
    qdd: object,
    *,
    gravity: object = GRAVITY,
    payload: float | None = None,
    armature: bool = True,
) -> Array:
    """The joint torques (N m, or N for prismatic joints) that give ``qdd`` at ``(q, qd)``.

    Parameters
    ----------
    q, qd, qdd : (..., n) array_like
        Positions (rad or m), velocities and accelerations; they broadcast together.
    gravity : (3,) array_like
        In the world frame (m/s^2); default :data:`GRAVITY`.
    payload : float, optional
        kg at the tool point; default ``robot.payload``.
    armature : bool
        Add each known servo's ``armature * qdd`` (the rotor's inertia seen at the joint).

    Returns
    -------
    (..., n) array
        Rigid-body torques only: no friction and no back-EMF.
    """
    qa, qda, qdda, lead = _motion(robot, q, qd, qdd)
    g = validate.finite_array(gravity, "gravity")
    if g.shape != (3,):
        raise InputError(f"gravity is a 3-vector (m/s^2, world frame), got shape {g.shape}")
    bodies = _bodies(robot, payload)
    joints = robot.chain.joints
    n, N = robot.dof, qa.shape[0]
    F = robot.fk_frames(qa)  # (N, n + 2, 4, 4)
    if accel.enabled():  # the same algorithm compiled (robokin._numba_dynamics)
        return _compiled(robot, F, qda, qdda, g, bodies, armature).reshape(lead + (n,))
    R = F[:, 1 : n + 1, :3, :3]  # each moving link's rotation (N, n, 3, 3)
    p = F[:, 1 : n + 1, :3, 3]  # each joint's point (N, n, 3)
    axes = np.stack([j.axis for j in joints])  # (n, 3) in the link frames
    z = (R @ axes[:, :, None])[..., 0]
    c = (R @ bodies.com[:, :, None])[..., 0]  # centre of mass from the joint's point, world axes
    inertia = R @ bodies.inertia @ np.swapaxes(R, -1, -2)  # world axes, about the com

    w = np.zeros((N, 3))
    dw = np.zeros((N, 3))
    a = np.broadcast_to(-g, (N, 3)).copy()  # the base accelerates up: gravity on every link
    point = F[:, 0, :3, 3]
    force = np.zeros((N, n, 3))
    moment = np.zeros((N, n, 3))
    for i, joint in enumerate(joints):
        r = p[:, i] - point
        a = a + _cross(dw, r) + _cross(w, _cross(w, r))
        zi = z[:, i]
        if joint.kind == "revolute":
            dw = dw + zi * qdda[:, i, None] + _cross(w, zi * qda[:, i, None])
            w = w + zi * qda[:, i, None]
        else:
            a = a + zi * qdda[:, i, None] + 2.0 * _cross(w, zi * qda[:, i, None])
        point = p[:, i]
        ci = c[:, i]
        a_com = a + _cross(dw, ci) + _cross(w, _cross(w, ci))
        Ii = inertia[:, i]
        force[:, i] = bodies.mass[i] * a_com
        Iw = (Ii @ w[:, :, None])[:, :, 0]
        moment[:, i] = (Ii @ dw[:, :, None])[:, :, 0] + _cross(w, Iw) + _cross(ci, force[:, i])

    tau = np.zeros((N, n))
    f_out = np.zeros((N, 3))  # what link i + 1 takes from link i
    m_out = np.zeros((N, 3))  # its moment about joint i + 1's point
    for i in range(n - 1, -1, -1):
        if i < n - 1:
            m_out = m_out + _cross(p[:, i + 1] - p[:, i], f_out)
        f_out = force[:, i] + f_out
        m_out = moment[:, i] + m_out
        along = f_out if joints[i].kind == "prismatic" else m_out
        tau[:, i] = (z[:, i] * along).sum(axis=-1)
    if armature:
        arm = np.array([0.0 if s is None else s.armature for s in robot.servos])
        tau = tau + arm * qdda
    return tau.reshape(lead + (n,))


def _compiled(robot: Robot, F: Array, qd: Array, qdd: Array, g: Array, bodies: Bodies, armature: bool) -> Array:
    """:func:`inverse_dynamics`'s ``(N, n)`` torques from the validated ``(N, n)`` rates, the frames
    ``F`` and the link bodies, by the compiled kernel."""
    joints = robot.chain.joints
    axes = np.array([j.axis for j in joints], dtype=float)
    prismatic = np.array([j.kind == "prismatic" for j in joints])
    arm = np.array([0.0 if s is None or not armature else s.armature for s in robot.servos], dtype=float)
    gravity = np.ascontiguousarray(g, dtype=float)
    tau: Array = accel.dynamics().rnea(
        F, qd, qdd, bodies.mass, bodies.com, bodies.inertia, axes, prismatic, gravity, arm
    )
    return tau


def gravity_torques(robot: Robot, q: object, *, payload: float | None = None) -> Array:
    """``(..., n)``: the torques that hold the arm still at ``q`` against gravity (N m)."""
    qa = np.asarray(validate.joint_values(q, robot.joint_names), dtype=float)
    zero = np.zeros(qa.shape)
    return inverse_dynamics(robot, qa, zero, zero, payload=payload, armature=False)
