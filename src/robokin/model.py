"""The :class:`Robot`: a chain plus what a user needs around it (limits, named poses, solvers)."""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from functools import cached_property, partial
from typing import TYPE_CHECKING, Any, Literal, Unpack, overload

import numpy as np

from robokin import validate
from robokin.chain import LIMIT_TOLERANCE, MAX_LENGTH, Chain, DHTable
from robokin.chain_codegen import REDUCE_BEYOND, WARM_CALLS, CompiledChain, evaluate
from robokin.errors import InputError, UnsupportedError
from robokin.geometry import Array
from robokin.ik.analytic import PlanarArm
from robokin.ik.result import IKBatch, IKResult, Violation, violations_of

if TYPE_CHECKING:  # IK dispatch, the numeric solver, the collision model and scenes are imported on first use
    from numpy.typing import ArrayLike

    from robokin.collision.model import CollisionModel
    from robokin.scene import Scene
    from robokin.shapes import Shape
if TYPE_CHECKING:  # IK dispatch and the numeric solver are imported on first use: `import robokin` stays light
    from robokin.ik.numeric_result import NumericIKBatch, NumericIKResult
    from robokin.ik.settings import NumericKeywords
    from robokin.ik.solve import IKSolver, Solver
    from robokin.ik.targets import Mask


@dataclass(frozen=True)
class Gripper:
    """A gripper driven as one prismatic value (m): the travel of one finger from closed-centre."""

    joint: str
    lower: float
    upper: float
    velocity: float


_F8 = np.dtype(np.float64)

#: the heaviest payload :meth:`Robot.with_payload` takes (kg): the largest industrial arms carry about 2.3 t
MAX_PAYLOAD = 10_000.0


@dataclass(frozen=True, eq=False)
class Inertial:
    """A rigid body's mass properties, fixed to one of the robot's frames.

    ``link`` is ``"base"`` (the ``[base]`` frame, ``robot.fk_frames(q)[0]``) or a joint's name: the
    link that joint moves, whose frame is ``robot.fk_frames(q)[i + 1]`` for joint ``i``. A link may
    carry several (e.g. a link and the gripper lumped into it): they add up.
    """

    link: str
    #: kg
    mass: float
    #: (3,) the centre of mass in the link frame (m)
    com: Array
    #: (3, 3) the inertia tensor about the centre of mass, in the link frame's axes (kg m^2)
    inertia: Array
    source: str = ""


@dataclass(frozen=True)
class Servo:
    """What a joint's actuator can do: a DYNAMIXEL-style position servo, in SI units except the
    control-table gains (``K_P = p_gain / 128``, ``K_I = i_gain / 65536``, ``K_D = d_gain / 16``,
    on errors in pulses, giving PWM counts out of ``pwm_limit``). A robot file's ``[servo]`` table
    (docs/robot-files.md); ``sources`` says where each number comes from."""

    model: str
    #: N m at the output, at ``supply_voltage``
    stall_torque: float
    #: rad/s at the output, at ``supply_voltage``
    no_load_speed: float
    #: V
    supply_voltage: float
    pulses_per_turn: int
    p_gain: int
    i_gain: int
    d_gain: int
    pwm_limit: int
    gear_ratio: float
    #: kg m^2: the motor's rotor inertia reflected to the output (times the gear ratio squared)
    armature: float
    #: N m: Coulomb friction at the output
    friction: float
    #: N m s/rad: viscous friction at the output besides the back-EMF
    damping: float = 0.0
    #: Hz: how often a command reaches the servo
    control_rate: float = 100.0
    #: cycles of :attr:`control_rate` between a command and the servo acting on it
    latency: int = 1
    #: field name -> where its number comes from
    sources: Mapping[str, str] = field(default_factory=dict)

    @property
    def stiffness(self) -> float:
        """N m/rad near the goal with no integral term: full PWM (about the stall torque) is
        reached at an error of ``pwm_limit / K_P`` pulses."""
        return self.stall_torque * (self.p_gain / 128.0) * self.pulses_per_turn / (2.0 * math.pi) / self.pwm_limit

    @property
    def back_emf(self) -> float:
        """N m s/rad: how much torque each rad/s of speed costs at full voltage (the slope of the
        torque-speed line)."""
        return self.stall_torque / self.no_load_speed

    def available_torque(self, speed: ArrayLike) -> Array:
        """The torque (N m) the servo can give at ``speed`` (rad/s, any shape): the torque-speed
        line ``stall_torque * (1 - |speed| / no_load_speed)``, 0 beyond the no-load speed."""
        s = np.abs(np.asarray(speed, dtype=float))
        out: Array = self.stall_torque * np.clip(1.0 - s / self.no_load_speed, 0.0, None)
        return out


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
    #: collision shapes on its links (:mod:`robokin.shapes`), from the robot file or the URDF
    shapes: tuple[Shape, ...] = ()
    allowed_pairs: tuple[tuple[str, str, str], ...] = ()
    #: the world it moves in (table, obstacles, clearance); None: the default :class:`~robokin.scene.Scene`
    scene: Scene | None = None
    #: mass properties of its links (empty when unknown): :class:`Inertial`
    inertials: tuple[Inertial, ...] = ()
    #: each joint's actuator, None where unknown (the file's ``[servo]``); ``()`` is read as all None
    servos: tuple[Servo | None, ...] = ()
    gripper_servo: Servo | None = None
    #: kg carried at the tool point
    payload: float = 0.0

    def __post_init__(self) -> None:
        if not self.servos:
            object.__setattr__(self, "servos", (None,) * self.chain.dof)
        elif len(self.servos) != self.chain.dof:
            raise InputError(f"a robot has one servo (or None) per joint: {self.chain.dof}, got {len(self.servos)}")

    # ------------------------------------------------------------------ facts

    @cached_property
    def joint_names(self) -> tuple[str, ...]:
        return self.chain.names

    @cached_property
    def dof(self) -> int:
        return self.chain.dof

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
        return self.chain.kernels

    @cached_property
    def _fk_kernel(self) -> Any:
        return self._kernels.fk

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
            raise UnsupportedError(f"{self.name} has no DH table in its robot file")
        return self.dh.to_chain(self.chain.joints, self.chain.base, self.chain.tool_name)

    @property
    def has_closed_form(self) -> bool:
        return self._planar[0] is not None

    @property
    def no_closed_form(self) -> str:
        """Why the arm has no closed-form IK, in a few words ("joint 1 is not a vertical (yaw) axis");
        empty when it has one."""
        return self._planar[1]

    def require_planar(self) -> PlanarArm:
        """:attr:`planar`, or :class:`~robokin.errors.UnsupportedError` saying why the arm has no
        closed form (position + pitch targets and :meth:`pitch` need one)."""
        return self._ik.require_planar()

    @property
    def world(self) -> Scene:
        """The scene its motions are checked against: :attr:`scene`, or the default (the table at
        z = 0, no obstacles, a 5 mm margin)."""
        if self.scene is not None:
            return self.scene
        from robokin.scene import DEFAULT_SCENE

        return DEFAULT_SCENE

    def with_scene(self, scene: Scene | None) -> Robot:
        """This robot in another world (``None``: the default scene)."""
        return replace(self, scene=scene)

    def with_payload(self, kg: object) -> Robot:
        """This robot carrying ``kg`` at its tool point (0: nothing)."""
        if isinstance(kg, bool) or not isinstance(kg, int | float | np.floating | np.integer):
            raise InputError(f"a payload is a number of kilograms, got {validate.shown(kg)}")
        try:
            m = float(kg)
        except OverflowError:
            m = math.inf
        if not (math.isfinite(m) and 0.0 <= m <= MAX_PAYLOAD):
            raise InputError(
                f"a payload must be from 0 to {MAX_PAYLOAD:g} kg (a mass carried at the tool point), "
                f"got {validate.shown(kg)}"
            )
        return replace(self, payload=m)

    @cached_property
    def collision(self) -> CollisionModel:
        """Where its shapes are at a configuration, and which pairs are checked (:mod:`robokin.collision`)."""
        from robokin.collision.model import CollisionModel

        return CollisionModel(self)

    def with_base(self, base: ArrayLike) -> Robot:
        """This robot standing on another base: ``base`` is a 3-vector (m) or a 4x4 ``T_world_base``."""
        b = validate.finite_array(base, "base")
        if b.shape == (3,):
            T = self.chain.base.copy()
            T[:3, 3] = b
        elif b.shape == (4, 4):
            T = b.copy()
            R = T[:3, :3]
            with np.errstate(over="ignore", invalid="ignore"):  # a huge matrix is refused below, silently
                err = float(np.abs(R.T @ R - np.eye(3)).max())
            if np.any(T[3] != [0.0, 0.0, 0.0, 1.0]) or not err <= 1e-6 or not np.linalg.det(R) > 0.0:
                raise InputError(
                    "a 4x4 base must be a rigid transform: an orthonormal rotation with det +1 (to 1e-06) "
                    f"and the last row (0, 0, 0, 1), got R^T R off I by {err:.2g} and last row {T[3].tolist()}"
                )
        else:
            raise InputError(f"a base is an (x, y, z) translation or a 4x4 pose, got shape {b.shape}")
        for axis, v in zip("xyz", T[:3, 3].tolist(), strict=True):
            if abs(v) > MAX_LENGTH:
                raise InputError(
                    f"base {axis} = {v:.6g} m is not where an arm can stand: a base is within ±{MAX_LENGTH:g} m "
                    "of the world origin on each axis"
                )
        return replace(self, chain=self.chain.with_base(T))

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
        t = type(q)
        if t is list or (t is np.ndarray and q.ndim == 1 and q.dtype is _F8):  # type: ignore[attr-defined]
            # the common single call, counted: after WARM_CALLS the robot's own generated fk
            # (CompiledChain.fk_single) answers it, set on the instance, without this frame
            calls = self.__dict__.get("_fk_calls", 0) + 1
            self.__dict__["_fk_calls"] = calls
            if calls == WARM_CALLS:
                entry = self._kernels.fk_single(self._fk_checked)
                entry.__doc__ = Robot.fk.__doc__
                self.__dict__["fk"] = entry
            v: Any = q if t is list else q.tolist()  # type: ignore[attr-defined]
            try:  # n finite values, none to be reduced (as the generated fk checks them)
                if len(v) == self.dof and math.fsum(x * x for x in v) < REDUCE_BEYOND**2:
                    return np.array(self._fk_kernel(v, math.cos, math.sin)).reshape(4, 4)
            except (TypeError, ValueError, OverflowError):
                pass  # validate.joint_values says what is wrong (or the angles are large: below)
        return self._fk_checked(q)

    def _fk_checked(self, q: object) -> Array:
        """:meth:`fk` of anything: checked by :func:`robokin.validate.joint_values`."""
        v = self._unwound(validate.joint_values(q, self.joint_names))
        if isinstance(v, list):
            return np.array(self._fk_kernel(v, math.cos, math.sin)).reshape(4, 4)
        return self._fk_batch(v)

    def _fk_batch(self, v: Array) -> Array:
        """FK of a validated ``(..., n)`` array of finite values, :meth:`_unwound`: compiled when the
        accelerator is on (:mod:`robokin.accel`), else the generated kernel on NumPy arrays, whose
        time counts towards the accelerator's automatic switch."""
        from robokin import accel

        shape = v.shape[:-1] + (4, 4)
        if accel.enabled():
            T: Array = accel.kinematics().fk_batch(v.reshape(-1, self.dof), self._fk_data)
            return T.reshape(shape)
        t0 = time.perf_counter()
        with np.errstate(over="ignore", invalid="ignore"):
            out = self._batch(self._kernels.fk, v, 16).reshape(shape)
        accel.spent(time.perf_counter() - t0)
        return out

    @cached_property
    def _fk_data(self) -> Any:
        """The chain as the compiled FK reads it (:func:`robokin.ik._numba_kin.chain_data`)."""
        from robokin import accel

        return accel.kinematics().chain_data(self.chain)

    @cached_property
    def _revolute(self) -> tuple[bool, ...]:
        return tuple(j.kind == "revolute" for j in self.chain.joints)

    def _reduced(self, v: list[float] | Array) -> Array:
        """Revolute angles from :data:`~robokin.chain_codegen.REDUCE_BEYOND` rad on reduced to
        (-pi, pi] exactly (``atan2(sin, cos)``: the sine and cosine of the value given, to the last
        bit): the kinematics are periodic in them, and the kernels' sums of such angles (parallel
        joints) round, by whole radians beyond 2**53, or overflow."""
        a = np.asarray(v, dtype=float)
        large = (np.abs(a) >= REDUCE_BEYOND) & np.array(self._revolute)
        out: Array = np.where(large, np.arctan2(np.sin(a), np.cos(a)), a)
        return out

    def _unwound(self, v: list[float] | Array) -> Any:
        """Validated joint values as every kinematics path takes them: as they are, or, where some
        revolute value reaches :data:`~robokin.chain_codegen.REDUCE_BEYOND`, :meth:`_reduced` (a
        list stays a list), so that all the paths compute the same thing."""
        if np.abs(v).max(initial=0.0) < REDUCE_BEYOND:
            return v
        r = self._reduced(v)
        return r.tolist() if isinstance(v, list) else r

    def _finite(self, kernel: Any, v: Array, width: int, skip: int = 0) -> Array:
        """:meth:`_batch` on :meth:`_unwound` values."""
        with np.errstate(over="ignore", invalid="ignore"):
            return self._batch(kernel, self._unwound(v), width, skip)

    def fk_frames(self, q: object) -> Array:
        """Every frame ``(..., n + 2, 4, 4)``: the base, each joint's child frame, the tool."""
        v = validate.joint_values(q, self.joint_names)
        a = np.asarray(v, dtype=float)
        F = self.dof + 2
        return self._finite(self._kernels.frames, a, 16 * F).reshape(a.shape[:-1] + (F, 4, 4))

    def jacobian(self, q: object) -> Array:
        """Geometric Jacobian ``(..., 6, n)`` at the tool point, world frame, rows (v, omega)."""
        v = validate.joint_values(q, self.joint_names)
        a = np.asarray(v, dtype=float)
        n = self.dof
        return self._finite(self._kernels.fk_jacobian, a, 6 * n, skip=16).reshape(a.shape[:-1] + (6, n))

    def pitch(self, q: object) -> Array:
        """Tool pitch (rad, +pi/2 = pointing down) of ``(..., n)``; only for closed-form arms."""
        arm = self.require_planar()
        out: Array = np.asarray(arm.pitch(self._unwound(validate.joint_values(q, self.joint_names))), dtype=float)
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
    @cached_property
    def _ik(self) -> IKSolver:
        """The dispatch of every IK call (:mod:`robokin.ik.solve`)."""
        from robokin.ik.solve import IKSolver

        arm, why = self._planar
        home = self.poses.get("home")
        return IKSolver(self.name, self.chain, arm, why, [0.0] * self.dof if home is None else [float(v) for v in home])

    @overload
    def ik(
        self, target: object, pitch: float, *, near: object | None = None, solver: Literal["auto", "closed-form"] = ...
    ) -> IKResult: ...

    @overload
    def ik(
        self,
        target: object,
        pitch: None = None,
        *,
        near: object | None = None,
        q0: object | None = None,
        solver: Solver = "auto",
        rotation: object | None = None,
        mask: Mask | None = None,
        **numeric: Unpack[NumericKeywords],
    ) -> NumericIKResult: ...

    @overload
    def ik(
        self,
        target: object,
        pitch: float,
        *,
        near: object | None = None,
        q0: object | None = None,
        solver: Literal["numeric"],
        mask: Mask | None = None,
        **numeric: Unpack[NumericKeywords],
    ) -> NumericIKResult: ...

    def ik(
        self,
        target: object,
        pitch: object | None = None,
        *,
        near: object | None = None,
        q0: object | None = None,
        solver: str = "auto",
        rotation: object | None = None,
        mask: str | None = None,
        **numeric: Unpack[NumericKeywords],
    ) -> IKResult | NumericIKResult:
        """Inverse kinematics: the closed form where the model has one, numeric otherwise.

        Parameters
        ----------
        target : (3,) or (4, 4) array
            A tool position (m) or a whole pose ``T_world_tool``.
        pitch : float, optional
            With a position: the tool pitch (rad, +pi/2 = pointing down), for yaw + three-pitch
            arms (the OMX). ``ik(position, pitch)`` is the closed form and returns an
            :class:`IKResult`, exactly as before; ``solver="numeric"`` solves the same target
            numerically.
        near : (n,) array, optional
            The configuration the answer should be close to (e.g. the current one). The closed
            form returns the allowed branch nearest it (default: the ``home`` pose); the numeric
            solver starts from it, so it stays on its branch when it can, and ends circular
            joints on the whole turn nearest it.
        q0 : (n,) array, optional
            Numeric only: the first start, when it should differ from ``near``.
        solver : "auto", "closed-form" or "numeric"
            ``"auto"`` takes the closed form for a position + pitch target and for a 4x4 pose on a
            yaw + three-pitch arm (falling back to numeric when the closed form finds nothing
            within the tolerances), numeric for everything else.
        rotation : (3, 3) array, optional
            With a position: the tool rotation, making a pose target.
        mask : "pose", "position" or "position+pitch", optional
            The task (default: what the target holds); e.g. ``mask="position"`` with a 4x4 pose
            solves for its position only.
        tol, tol_angle : float
            Numeric and pose targets: the position (m) and orientation (rad) tolerances. The
            closed form of a position + pitch target is exact and does not use them.
        max_iterations, restarts, seed : int
            Numeric: steps per start, random restarts after the first start, and the seed of the
            start table (:mod:`robokin.ik.starts`). These five are the fields of
            :class:`~robokin.ik.settings.NumericOptions`, which holds their defaults (1e-9, 1e-9,
            100, 30, 0) and checks.

        Returns
        -------
        IKResult
            For the closed form of a position + pitch target: every branch, ``best`` nearest
            ``near``.
        NumericIKResult
            Otherwise (:meth:`ik_numeric`; ``solver`` says which solver answered). ``success``
            is True only when ``fk(q)`` is within the tolerances and ``q`` within the limits.

        Neither raises for an unreachable target: ``best`` is None and ``reason`` says why; call
        ``.require()`` to get the answer or an exception.
        """
        if not numeric:  # the common call, answered without a frame more
            done = self._ik.fast_closed_form(target, pitch, near, solver, rotation, mask)
            if done is not None:
                # counted: after WARM_CALLS the robot's own generated ik answers it, set on the
                # instance (PlanarArm.fast_entry: this method's checks and the solver inline)
                calls = self.__dict__.get("_ik_calls", 0) + 1
                self.__dict__["_ik_calls"] = calls
                if calls == WARM_CALLS and self._ik.planar is not None:
                    entry = self._ik.planar.fast_entry(self.chain, self._ik.home, partial(Robot.ik, self))
                    if entry is not None:
                        entry.__doc__ = Robot.ik.__doc__
                        self.__dict__["ik"] = entry
                return done
        return self._ik.solve(target, pitch, near, q0, solver, rotation, mask, numeric)

    def ik_near(self, near: object | None = None) -> list[float]:
        """The configuration :meth:`ik` measures "nearest" from: ``near``, or by default the
        robot's ``home`` pose (zeros without one)."""
        return self._ik.near(near)

    def ik_numeric(
        self,
        target: object,
        pitch: object | None = None,
        *,
        near: object | None = None,
        q0: object | None = None,
        rotation: object | None = None,
        mask: Mask | None = None,
        **numeric: Unpack[NumericKeywords],
    ) -> NumericIKResult:
        """Numeric IK of one target (Levenberg-Marquardt inside the joint limits, seeded restarts).

        ``target``, ``pitch``, ``rotation`` and ``mask`` make the task as in :meth:`ik`: a 4x4 pose
        (or a position with a ``rotation``) is a ``"pose"``, a position with a ``pitch`` is
        ``"position+pitch"`` (yaw + three-pitch arms), a position alone is ``"position"``;
        ``tol``, ``tol_angle``, ``max_iterations``, ``restarts`` and ``seed`` are as in :meth:`ik`.

        The first start is ``q0``, else ``near``, else the configuration of the seeded start
        table whose pose is nearest the target; restarts take the next table rows, nearest first
        (:mod:`robokin.ik.starts`), until one succeeds. Circular joints (a whole turn of range)
        end on the turn nearest ``near`` (default: ``home``).

        Returns
        -------
        NumericIKResult
            ``q (n,)``, ``success``, ``iterations``, ``residual_position_m``,
            ``residual_orientation_rad``, ``reason``, ``restarts``. ``success`` is decided from
            ``fk(q)`` and the limits after the solve; on failure ``q`` is the closest
            configuration found (finite, within the limits) and ``reason`` says how far it is.
        """
        return self._ik.solve_numeric(target, pitch, near, q0, rotation, mask, numeric)

    def ik_numeric_batch(
        self,
        targets: object,
        pitches: object | None = None,
        *,
        near: object | None = None,
        q0: object | None = None,
        mask: Mask | None = None,
        **numeric: Unpack[NumericKeywords],
    ) -> NumericIKBatch:
        """Numeric IK of N targets in one vectorised call.

        Parameters
        ----------
        targets : (N, 4, 4) or (N, 3) array
            Poses, or positions (with ``pitches``: position + pitch targets).
        pitches : (N,) array or float, optional
        near, q0 : (n,) or (N, n) array, optional
            As in :meth:`ik_numeric`, one for all targets or one per target.
        mask, tol, tol_angle, max_iterations, restarts, seed
            As in :meth:`ik_numeric`.

        Returns
        -------
        NumericIKBatch
            ``q (N, n)``, ``success (N,)``, ``iterations (N,)``, ``residual_position_m (N,)``,
            ``residual_orientation_rad (N,)``, ``restarts (N,)``: row ``i`` is what
            :meth:`ik_numeric` returns for target ``i`` with the same arguments.
        """
        return self._ik.solve_numeric_batch(targets, pitches, near, q0, mask, numeric)

    def ik_batch(self, positions: object, pitches: object, *, near: object | None = None) -> IKBatch:
        """Closed-form IK of ``(N, 3)`` positions and ``(N,)`` (or one) pitches in one call."""
        return self._ik.solve_batch(positions, pitches, near)
