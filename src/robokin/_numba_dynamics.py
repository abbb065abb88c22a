"""Compiled inverse dynamics (numba): :func:`robokin.dynamics.inverse_dynamics`, sample by sample.

The same recursive Newton-Euler in the world frame, scalar: the forward pass takes each link's
angular velocity and acceleration and its joint point's acceleration from the base out (gravity
an upward acceleration of the base), the backward pass sums each link's force and moment from the
tool in, and a joint's torque is the moment about its axis (the force along it, prismatic), plus
the rotor's ``armature * qdd``. It takes what the NumPy wrapper has already validated and
computed: the frames of :meth:`robokin.model.Robot.fk_frames` (no FK here), the links' mass
properties (:func:`robokin.dynamics.link_bodies`), the joint axes in their link frames and which
joints are prismatic. Imported only through :func:`robokin.accel.dynamics` when the
accelerator is on; never by ``import robokin``. Tested against the NumPy path to 1e-12
(tests/test_dynamics_accel.py).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numba import njit
from numpy.typing import NDArray

Array = NDArray[Any]


@njit(cache=True, nogil=True)
def rnea(
    F: Array,
    q_dot: Array,
    q_ddot: Array,
    mass: Array,
    com: Array,
    inertia: Array,
    axes: Array,
    prismatic: Array,
    gravity: Array,
    armature: Array,
) -> Array:
    """``(N, n)`` joint torques from the frames ``F`` ``(N, n + 2, 4, 4)``, the velocities and
    accelerations ``(N, n)``, each link's ``mass`` ``(n,)``, ``com`` ``(n, 3)`` and ``inertia``
    ``(n, 3, 3)`` (link frame, about the com), ``axes`` ``(n, 3)`` (link frames), ``prismatic``
    ``(n,)`` bool, ``gravity`` ``(3,)`` and ``armature`` ``(n,)`` (zeros: none)."""
    N, n = q_dot.shape
    tau = np.zeros((N, n))
    z = np.empty((n, 3))  # per sample: each joint's axis, the com offset, the link's force and moment
    c = np.empty((n, 3))
    force = np.empty((n, 3))
    moment = np.empty((n, 3))
    RI = np.empty((3, 3))
    Iw = np.empty(3)
    Idw = np.empty(3)
    for k in range(N):
        w0, w1, w2 = 0.0, 0.0, 0.0
        dw0, dw1, dw2 = 0.0, 0.0, 0.0
        a0, a1, a2 = -gravity[0], -gravity[1], -gravity[2]
        x0, x1, x2 = F[k, 0, 0, 3], F[k, 0, 1, 3], F[k, 0, 2, 3]
        for i in range(n):
            T = F[k, i + 1]
            for r in range(3):
                z[i, r] = T[r, 0] * axes[i, 0] + T[r, 1] * axes[i, 1] + T[r, 2] * axes[i, 2]
                c[i, r] = T[r, 0] * com[i, 0] + T[r, 1] * com[i, 1] + T[r, 2] * com[i, 2]
            # the point's acceleration carried from the last joint's point: dw x r + w x (w x r)
            r0, r1, r2 = T[0, 3] - x0, T[1, 3] - x1, T[2, 3] - x2
            u0, u1, u2 = w1 * r2 - w2 * r1, w2 * r0 - w0 * r2, w0 * r1 - w1 * r0
            a0 += (dw1 * r2 - dw2 * r1) + (w1 * u2 - w2 * u1)
            a1 += (dw2 * r0 - dw0 * r2) + (w2 * u0 - w0 * u2)
            a2 += (dw0 * r1 - dw1 * r0) + (w0 * u1 - w1 * u0)
            zi0, zi1, zi2 = z[i, 0], z[i, 1], z[i, 2]
            v, acc = q_dot[k, i], q_ddot[k, i]
            s0, s1, s2 = zi0 * v, zi1 * v, zi2 * v  # the joint's rate along its axis
            ws0, ws1, ws2 = w1 * s2 - w2 * s1, w2 * s0 - w0 * s2, w0 * s1 - w1 * s0
            if prismatic[i]:
                a0 += zi0 * acc + 2.0 * ws0
                a1 += zi1 * acc + 2.0 * ws1
                a2 += zi2 * acc + 2.0 * ws2
            else:
                dw0 += zi0 * acc + ws0
                dw1 += zi1 * acc + ws1
                dw2 += zi2 * acc + ws2
                w0 += s0
                w1 += s1
                w2 += s2
            x0, x1, x2 = T[0, 3], T[1, 3], T[2, 3]
            ci0, ci1, ci2 = c[i, 0], c[i, 1], c[i, 2]
            u0, u1, u2 = w1 * ci2 - w2 * ci1, w2 * ci0 - w0 * ci2, w0 * ci1 - w1 * ci0
            m = mass[i]
            f0 = m * (a0 + (dw1 * ci2 - dw2 * ci1) + (w1 * u2 - w2 * u1))
            f1 = m * (a1 + (dw2 * ci0 - dw0 * ci2) + (w2 * u0 - w0 * u2))
            f2 = m * (a2 + (dw0 * ci1 - dw1 * ci0) + (w0 * u1 - w1 * u0))
            force[i, 0], force[i, 1], force[i, 2] = f0, f1, f2
            # the inertia in world axes, R I R^T, times w and dw
            for r in range(3):
                for s in range(3):
                    RI[r, s] = T[r, 0] * inertia[i, 0, s] + T[r, 1] * inertia[i, 1, s] + T[r, 2] * inertia[i, 2, s]
            for r in range(3):
                g0 = RI[r, 0] * T[0, 0] + RI[r, 1] * T[0, 1] + RI[r, 2] * T[0, 2]
                g1 = RI[r, 0] * T[1, 0] + RI[r, 1] * T[1, 1] + RI[r, 2] * T[1, 2]
                g2 = RI[r, 0] * T[2, 0] + RI[r, 1] * T[2, 1] + RI[r, 2] * T[2, 2]
                Iw[r] = g0 * w0 + g1 * w1 + g2 * w2
                Idw[r] = g0 * dw0 + g1 * dw1 + g2 * dw2
            moment[i, 0] = Idw[0] + (w1 * Iw[2] - w2 * Iw[1]) + (ci1 * f2 - ci2 * f1)
            moment[i, 1] = Idw[1] + (w2 * Iw[0] - w0 * Iw[2]) + (ci2 * f0 - ci0 * f2)
            moment[i, 2] = Idw[2] + (w0 * Iw[1] - w1 * Iw[0]) + (ci0 * f1 - ci1 * f0)
        fo0, fo1, fo2 = 0.0, 0.0, 0.0  # what link i + 1 takes from link i
        mo0, mo1, mo2 = 0.0, 0.0, 0.0  # its moment about joint i + 1's point
        for i in range(n - 1, -1, -1):
            if i < n - 1:
                r0 = F[k, i + 2, 0, 3] - F[k, i + 1, 0, 3]
                r1 = F[k, i + 2, 1, 3] - F[k, i + 1, 1, 3]
                r2 = F[k, i + 2, 2, 3] - F[k, i + 1, 2, 3]
                mo0 += r1 * fo2 - r2 * fo1
                mo1 += r2 * fo0 - r0 * fo2
                mo2 += r0 * fo1 - r1 * fo0
            fo0, fo1, fo2 = force[i, 0] + fo0, force[i, 1] + fo1, force[i, 2] + fo2
            mo0, mo1, mo2 = moment[i, 0] + mo0, moment[i, 1] + mo1, moment[i, 2] + mo2
            if prismatic[i]:
                t = z[i, 0] * fo0 + z[i, 1] * fo1 + z[i, 2] * fo2
            else:
                t = z[i, 0] * mo0 + z[i, 1] * mo1 + z[i, 2] * mo2
            tau[k, i] = t + armature[i] * q_ddot[k, i]
    return tau
