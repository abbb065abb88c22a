"""The :class:`Robot`: a chain plus what a user needs around it (limits, named poses, solvers)."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from robokin import validate
from robokin._compile import CompiledChain, compile_chain, evaluate
from robokin.chain import Chain, DHTable
from robokin.errors import InputError, RobokinError
from robokin.geometry import Array
from robokin.ik.analytic import PlanarArm
from robokin.ik.result import LIMIT_TOLERANCE, IKBatch, IKResult, Violation, violations_of


@dataclass(frozen=True)
class Gripper:
    """A gripper driven as one prismatic value (m): the travel of one finger from closed-centre."""

    joint: str
    lower: float
    upper: float
    velocity: float


@dataclass(frozen=True, eq=False)
class Robot:
    """A serial arm. Build one with :func:`robokin.load`.

    All methods take joint values in radians (metres for prismatic joints) as ``(n,)`` or
    ``(..., n)`` arrays and positions in metres, in the world frame.
    """

    name: str
    chain: Chain
    description: str = ""
    poses: Mapping[str, Array] = field(default_factory=dict)
    dh: DHTable | None = None
    gripper: Gripper | None = None
    hardware: Mapping[str, Any] = field(default_factory=dict)
    source: str = ""

    # ------------------------------------------------------------------ facts
    @property
    def dof(self) -> int:
        return self.chain.dof

    @property
    def joint_names(self) -> tuple[str, ...]:
        return self.chain.names

    @cached_property
    def lower(self) -> Array:
        return self.chain.lower

    @cached_property
    def upper(self) -> Array:
        return self.chain.upper

    @cached_property
    def velocity_limits(self) -> Array:
        return np.array([j.velocity for j in self.chain.joints])

    @cached_property
    def acceleration_limits(self) -> Array:
        return np.array([j.acceleration for j in self.chain.joints])

    @cached_property
    def _kernels(self) -> CompiledChain:
        return compile_chain(self.chain)

    @cached_property
    def _planar(self) -> tuple[PlanarArm | None, str]:
        return PlanarArm.from_chain(self.chain)

    @property
    def planar(self) -> PlanarArm | None:
        """The closed-form geometry when the arm is a yaw joint + three parallel pitch joints."""
        return self._planar[0]

    def dh_chain(self) -> Chain:
        """The chain of this robot's DH table (the paper's model), on the same base."""
        if self.dh is None:
            raise RobokinError(f"{self.name} has no DH table in its robot file")
        return self.dh.to_chain(self.chain.joints, self.chain.base, self.chain.tool_name)

    @property
    def has_closed_form(self) -> bool:
        return self._planar[0] is not None

    def with_base(self, base: ArrayLike) -> Robot:
        """This robot standing on another base: ``base`` is a 3-vector (m) or a 4x4 ``T_world_base``."""
        b = validate.finite_array(base, "base")
        if b.shape == (3,):
            T = self.chain.base.copy()
            T[:3, 3] = b
        elif b.shape == (4, 4):
            T = b
        else:
            raise InputError(f"a base is an (x, y, z) translation or a 4x4 pose, got shape {b.shape}")
        return Robot(
            self.name,
            self.chain.with_base(T),
            self.description,
            self.poses,
            self.dh,
            self.gripper,
            self.hardware,
            self.source,
        )

    def pose(self, name: str) -> Array:
        """A named configuration, e.g. ``"home"``."""
        try:
            return self.poses[name].copy()
        except KeyError:
            known = ", ".join(sorted(self.poses)) or "none"
            raise InputError(f"{self.name} has no pose named {name!r}; known poses: {known}") from None

    # ------------------------------------------------------------------ kinematics
    def _batch(self, kernel: Any, q: Array, width: int, skip: int = 0) -> Array:
        flat = q.reshape(-1, self.dof)
        return evaluate(kernel, flat, width, skip).reshape(q.shape[:-1] + (width,))

    def fk(self, q: object) -> Array:
        """Tool pose ``T_world_tool``: ``(n,) -> (4, 4)``, ``(..., n) -> (..., 4, 4)``."""
        v = validate.joint_values(q, self.joint_names)
        if isinstance(v, np.ndarray):
            return self._batch(self._kernels.fk, v, 16).reshape(v.shape[:-1] + (4, 4))
        return np.array(self._kernels.fk(v, math.cos, math.sin)).reshape(4, 4)

    def fk_frames(self, q: object) -> Array:
        """Every frame ``(..., n + 2, 4, 4)``: the base, each joint's child frame, the tool."""
        v = validate.joint_values(q, self.joint_names)
        a = np.asarray(v, dtype=float)
        F = self.dof + 2
        return self._batch(self._kernels.frames, a, 16 * F).reshape(a.shape[:-1] + (F, 4, 4))

    def jacobian(self, q: object) -> Array:
        """Geometric Jacobian ``(..., 6, n)`` at the tool point, world frame, rows (v, omega)."""
        v = validate.joint_values(q, self.joint_names)
        a = np.asarray(v, dtype=float)
        n = self.dof
        return self._batch(self._kernels.fk_jacobian, a, 6 * n, skip=16).reshape(a.shape[:-1] + (6, n))

    def pitch(self, q: object) -> Array:
        """Tool pitch (rad, +pi/2 = pointing down) of ``(..., n)``; only for closed-form arms."""
        arm = self._require_planar()
        out: Array = np.asarray(arm.pitch(validate.joint_values(q, self.joint_names)), dtype=float)
        return out

    # ------------------------------------------------------------------ limits
    def check_limits(self, q: object) -> tuple[Violation, ...]:
        """The limits one configuration breaks (empty when it is allowed)."""
        v = validate.joint_values(q, self.joint_names)
        a = np.asarray(v, dtype=float)
        if a.ndim != 1:
            raise InputError(f"check_limits takes one configuration of {self.dof} values, got shape {a.shape}")
        return violations_of(a.tolist(), self.chain.joints, LIMIT_TOLERANCE)

    def within_limits(self, q: object) -> Array:
        """Boolean ``(...)``: every joint within its limits."""
        a = np.asarray(validate.joint_values(q, self.joint_names), dtype=float)
        out: Array = np.all((a >= self.lower - LIMIT_TOLERANCE) & (a <= self.upper + LIMIT_TOLERANCE), axis=-1)
        return out

    def random_configurations(self, count: int, rng: np.random.Generator | int | None = None) -> Array:
        """``(count, n)`` configurations drawn uniformly within the limits."""
        g = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
        return g.uniform(self.lower, self.upper, size=(count, self.dof))

    # ------------------------------------------------------------------ inverse kinematics
    def _require_planar(self) -> PlanarArm:
        arm, why = self._planar
        if arm is None:
            raise RobokinError(
                f"{self.name} has no closed-form IK ({why}); position + pitch targets need an arm with "
                "one yaw joint followed by three parallel pitch joints"
            )
        return arm

    @cached_property
    def _default_near(self) -> list[float]:
        home = self.poses.get("home")
        return [0.0] * self.dof if home is None else [float(v) for v in home]

    def _near(self, near: object | None) -> list[float]:
        if near is None:
            return self._default_near
        v = validate.joint_values(near, self.joint_names)
        if not isinstance(v, list):
            if v.ndim != 1:
                raise InputError(f"near is one configuration of {self.dof} values, got shape {v.shape}")
            return [float(x) for x in v]
        return v

    def ik(self, position: object, pitch: object, *, near: object | None = None) -> IKResult:
        """Every closed-form solution putting the tool at ``position`` (m) with ``pitch`` (rad).

        ``best`` is the solution within limits nearest to ``near`` (default: the ``home`` pose, or
        zeros). The result never raises for an unreachable target: ``best`` is None and ``reason``
        says why; call ``.require()`` to get ``best`` or an exception.
        """
        arm = self._require_planar()
        p = validate.position(position)
        w = validate.finite_scalar(pitch, "pitch")
        return arm.solve(self.chain, float(p[0]), float(p[1]), float(p[2]), w, self._near(near))

    def ik_batch(self, positions: object, pitches: object, *, near: object | None = None) -> IKBatch:
        """Closed-form IK of ``(N, 3)`` positions and ``(N,)`` (or one) pitches in one call."""
        arm = self._require_planar()
        P = validate.finite_array(positions, "target positions")
        if P.ndim != 2 or P.shape[1] != 3:
            raise InputError(f"target positions are an (N, 3) array in metres, got shape {P.shape}")
        W = np.broadcast_to(validate.finite_array(pitches, "pitches"), (P.shape[0],)).astype(float)
        if near is None:
            nr = np.broadcast_to(np.array(self._near(None)), (P.shape[0], self.dof))
        else:
            nr = np.broadcast_to(np.asarray(validate.joint_values(near, self.joint_names)), (P.shape[0], self.dof))
        return arm.solve_batch(self.chain, P, W, nr)
