"""IK dispatch: which solver answers a target, with which options; the one fast path of a common call.

:class:`IKSolver` is the inverse kinematics of one robot (``Robot`` makes one, on first use, and
its ``ik``, ``ik_numeric``, ``ik_numeric_batch`` and ``ik_batch`` call it). What it does:

* a position + pitch target goes to the closed form (:mod:`robokin.ik.analytic`) unless
  ``solver="numeric"``; the common single call (a list of 3 floats and a float pitch in
  ``(-pi, pi]``) is recognised first, by :meth:`IKSolver.fast_closed_form` (``Robot.ik`` calls it
  before anything else), with no conversion;
* the names of the numeric options are checked first, as Python checks keywords;
* any other target is parsed by :mod:`robokin.ik.targets` into a task (``mask``) and flat numbers;
  a 4x4 pose on a yaw + three-pitch arm tries the pose closed form first
  (:mod:`robokin.ik.pose_closed_form`), everything else goes to the numeric solver
  (:mod:`robokin.ik.numeric`, :mod:`robokin.ik.numeric_batch`);
* the numeric options a user passed as keywords become one
  :class:`~robokin.ik.settings.NumericOptions` (after the target is parsed, as always: a target's
  error comes first, and the closed form of position + pitch never reads them), and that one
  object travels on to the solvers.

The numeric solver and its code generation are imported on first use: ``import robokin`` stays light.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING, Literal

import numpy as np

from robokin import validate
from robokin.chain import Chain
from robokin.chain_codegen import WARM_CALLS
from robokin.errors import InputError, UnsupportedError
from robokin.geometry import Array
from robokin.ik.analytic import PlanarArm
from robokin.ik.result import IKBatch, IKResult
from robokin.ik.settings import NumericOptions, check_keywords, numeric_options
from robokin.ik.targets import Mask, batch_targets, looks_like_pose, single_target

if TYPE_CHECKING:
    from robokin.ik.numeric_result import NumericIKBatch, NumericIKResult
    from robokin.ik.pose_closed_form import PoseClosedForm
    from robokin.ik.problem import NumericModel

Solver = Literal["auto", "closed-form", "numeric"]
SOLVERS: tuple[Solver, ...] = ("auto", "closed-form", "numeric")


def parse_solver(solver: object) -> Solver:
    """``solver`` as one of :data:`SOLVERS`, or InputError naming the valid ones."""
    for s in SOLVERS:
        if solver == s:
            return s
    raise InputError(f"solver must be one of {', '.join(repr(s) for s in SOLVERS)}, got {solver!r}")


@dataclass(frozen=True, eq=False)
class IKSolver:
    """The inverse kinematics of one robot.

    Attributes
    ----------
    name : str
        The robot's name, for messages.
    chain : Chain
    planar : PlanarArm or None
        The closed-form geometry of a yaw + three-pitch arm; None for other arms ...
    no_closed_form : str
        ... and then why not (empty otherwise).
    home : list of float
        The configuration answers are near when no ``near`` is given (the ``home`` pose, else 0).
    """

    name: str
    chain: Chain
    planar: PlanarArm | None
    no_closed_form: str
    home: list[float]

    # ------------------------------------------------------------------ what the solvers need
    @cached_property
    def numeric(self) -> NumericModel:
        """The robot prepared for the numeric solver (its kernel generated on first use)."""
        from robokin.ik.problem import NumericModel

        return NumericModel.from_chain(self.chain, self.chain.kernels.fk, self.planar)

    @cached_property
    def _solve_one(self) -> Callable[[float, float, float, float, list[float]], IKResult]:
        """``planar.solve`` of this chain: :meth:`_solve_first` for the first :data:`WARM_CALLS`
        calls, then generated (:meth:`PlanarArm.fast_solver`: faster, but its code takes some
        milliseconds to compile; a process that solves a few targets never pays for it)."""
        return self._solve_first

    def _solve_first(self, x: float, y: float, z: float, pitch: float, near: list[float]) -> IKResult:
        assert self.planar is not None
        calls = self.__dict__.get("_calls", 0) + 1
        self.__dict__["_calls"] = calls
        if calls >= WARM_CALLS:
            self.__dict__["_solve_one"] = self.planar.fast_solver(self.chain)
        return self.planar.solve(self.chain, x, y, z, pitch, near)

    @cached_property
    def pose_shape(self) -> PoseClosedForm:
        from robokin.ik.pose_closed_form import PoseClosedForm

        return PoseClosedForm.from_chain(self.chain)

    def require_planar(self) -> PlanarArm:
        """The closed-form geometry, or RobokinError saying why the arm has none."""
        if self.planar is None:
            raise UnsupportedError(
                f"{self.name} has no closed-form IK ({self.no_closed_form}); position + pitch targets need an arm "
                "with one yaw joint followed by three parallel pitch joints"
            )
        return self.planar

    def near(self, near: object | None) -> list[float]:
        """``near`` as one configuration (default :attr:`home`), or InputError."""
        if near is None:
            return self.home
        v = validate.joint_values(near, self.chain.names)
        if not isinstance(v, list):
            if v.ndim != 1:
                raise InputError(f"near is one configuration of {self.chain.dof} values, got shape {v.shape}")
            return [float(x) for x in v]
        return v

    def configurations(self, q: object, count: int, what: str) -> Array:
        """``q`` as ``(count, n)``: one configuration for every target, or one per target."""
        n = self.chain.dof
        a = np.asarray(validate.joint_values(q, self.chain.names), dtype=float)
        if a.ndim == 1:
            return np.broadcast_to(a, (count, n))
        if a.shape != (count, n):
            raise InputError(f"{what} is one configuration or one per target ({count}, {n}), got {a.shape}")
        return a

    # ------------------------------------------------------------------ one target
    def fast_closed_form(
        self,
        target: object,
        pitch: object,
        near: object | None,
        solver: object = "auto",
        rotation: object | None = None,
        mask: object | None = None,
    ) -> IKResult | None:
        """The closed form of the common single call, checked inline for speed (as
        ``validate.position`` and :meth:`near` would): a list of 3 finite numbers, a float pitch
        in ``(-pi, pi]`` and ``near`` None (then :attr:`home`) or a list of 4 finite numbers, on a
        closed-form arm, with no rotation or mask and a solver that may be the closed form. None
        for anything else: :meth:`solve` then says what is wrong, if anything."""
        if type(target) is not list or type(pitch) is not float or len(target) != 3:
            return None
        if rotation is not None or mask is not None or not (solver == "auto" or solver == "closed-form"):
            return None
        if not -math.pi < pitch <= math.pi or self.planar is None:
            return None
        try:
            if near is None:
                nr = self.home  # 4 finite numbers: the arm has the closed form
            elif type(near) is list and len(near) == 4 and math.isfinite(math.fsum(near)):
                nr = near
            else:
                return None
            x, y, z = target
            if math.isfinite(x + y + z):  # a finite sum => every value is a finite number
                return self._solve_one(float(x), float(y), float(z), pitch, nr)
        except (TypeError, ValueError, OverflowError):
            pass
        return None

    def solve(
        self,
        target: object,
        pitch: object | None,
        near: object | None,
        q0: object | None,
        solver: object,
        rotation: object | None,
        mask: object | None,
        numeric: Mapping[str, object],
    ) -> IKResult | NumericIKResult:
        """What ``Robot.ik`` returns (see its docstring); ``numeric`` are the keywords of
        :class:`NumericOptions` the user passed. Without them ``Robot.ik`` has tried
        :meth:`fast_closed_form` already; with them it is tried here, once their names are checked."""
        if numeric:
            check_keywords(numeric, "Robot.ik")  # as Python would, before anything else
            done = self.fast_closed_form(target, pitch, near, solver, rotation, mask)
            if done is not None:
                return done
        how = solver if solver == "auto" else parse_solver(solver)
        if (
            pitch is not None
            and rotation is None
            and how != "numeric"
            and (mask is None or mask == "position+pitch")
            and not looks_like_pose(target)
        ):  # the closed form of position + pitch, as it always was
            arm = self.require_planar()
            p = validate.position(target)
            w = validate.angle(pitch, "pitch")
            return arm.solve(self.chain, p[0], p[1], p[2], w, self.near(near))
        task, flat = single_target(target, pitch, rotation, mask)
        opts = numeric_options(numeric)
        if how != "numeric" and task == "pose" and self.planar is not None:
            from robokin.ik import pose_closed_form

            closed = pose_closed_form.solve(self.pose_shape, self.planar, self.numeric, flat, self.near(near), opts)
            if closed.success or how == "closed-form":
                return closed
        elif how == "closed-form":
            raise UnsupportedError(
                f"the closed form solves position + pitch targets and 4x4 poses of yaw + three-pitch arms; "
                f"{self.name} {'has none' if self.planar is None else f'cannot solve a {task!r} target with it'}: "
                "use solver='numeric'"
            )
        return self._numeric(task, flat, opts, near, q0)

    def solve_numeric(
        self,
        target: object,
        pitch: object | None,
        near: object | None,
        q0: object | None,
        rotation: object | None,
        mask: object | None,
        numeric: Mapping[str, object],
    ) -> NumericIKResult:
        """What ``Robot.ik_numeric`` returns."""
        check_keywords(numeric, "Robot.ik_numeric")
        task, flat = single_target(target, pitch, rotation, mask)
        return self._numeric(task, flat, numeric_options(numeric), near, q0)

    def _numeric(
        self, task: Mask, flat: list[float], opts: NumericOptions, near: object | None, q0: object | None
    ) -> NumericIKResult:
        nr = None if near is None else self.near(near)
        s0 = None if q0 is None else self.near(q0)
        from robokin.ik import numeric

        return numeric.solve(self.numeric, task, flat, opts, q0=s0, near=nr, home=self.home)

    # ------------------------------------------------------------------ many targets
    def solve_numeric_batch(
        self,
        targets: object,
        pitches: object | None,
        near: object | None,
        q0: object | None,
        mask: object | None,
        numeric: Mapping[str, object],
    ) -> NumericIKBatch:
        """What ``Robot.ik_numeric_batch`` returns."""
        from robokin.ik.numeric_batch import solve_batch

        check_keywords(numeric, "Robot.ik_numeric_batch")
        task, flat = batch_targets(targets, pitches, mask)
        opts = numeric_options(numeric)
        N = flat.shape[0]
        nr = None if near is None else self.configurations(near, N, "near")
        s0 = None if q0 is None else self.configurations(q0, N, "q0")
        return solve_batch(self.numeric, task, flat, opts, q0=s0, near=nr, home=self.home)

    def solve_batch(self, positions: object, pitches: object, near: object | None) -> IKBatch:
        """What ``Robot.ik_batch`` returns: the closed form of ``(N, 3)`` positions and ``(N,)``
        (or one) pitches."""
        arm = self.require_planar()
        P = validate.finite_array(positions, "target positions")
        if P.ndim != 2 or P.shape[1] != 3:
            raise InputError(f"target positions are an (N, 3) array in metres, got shape {P.shape}")
        W0 = validate.finite_array(pitches, "pitches")
        if W0.shape not in ((), (P.shape[0],)):
            raise InputError(f"pitches are one number or one per target ({P.shape[0]},), got shape {W0.shape}")
        W = validate.angles(np.broadcast_to(W0, (P.shape[0],)).astype(float))
        n = self.chain.dof
        if near is None:
            nr = np.broadcast_to(np.array(self.near(None)), (P.shape[0], n))
        else:
            nr = np.broadcast_to(np.asarray(validate.joint_values(near, self.chain.names)), (P.shape[0], n))
        return arm.solve_batch(self.chain, P, W, nr)
