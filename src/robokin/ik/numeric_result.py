"""Named results of numeric IK: one target (:class:`NumericIKResult`) and a batch
(:class:`NumericIKBatch`)."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from robokin.errors import UnreachableError
from robokin.geometry import Array


def not_found(
    mask: str,
    tol: float,
    tol_angle: float,
    starts: int,
    iterations: int,
    ep: float,
    eo: float,
    at_limit: Sequence[str] = (),
    which: str = "the target",
) -> str:
    """Why a search that ran out of starts has no answer, in one sentence: the tolerances, the
    starts made, how far the closest configuration is (and which joints it leaves on a limit).
    A search from finitely many starts proves nothing, so it says that more may find one."""
    want = f"{tol:.3g} m" + ("" if mask == "position" else f" and {tol_angle:.3g} rad")
    miss = f"{ep * 1000:.3g} mm" + ("" if mask == "position" else f" and {math.degrees(eo):.3g}°")
    tail = f", with {', '.join(at_limit)} at a limit" if at_limit else ""
    return (
        f"no configuration found within the joint limits that reaches {which} to {want} in {starts} "
        f"start{'s' if starts != 1 else ''} "
        f"({iterations} iterations): the closest misses it by {miss}{tail}; more restarts may find one"
    )


@dataclass(eq=False, slots=True)
class NumericIKResult:
    """The outcome of a numeric (or closed-form pose) solve for one target.

    ``success`` is decided after the solve, from ``robot.fk(q)``: both residuals are within the
    tolerances asked for and every joint is within its limits. It is never True otherwise.

    Attributes
    ----------
    q : (n,) array
        The solution; when ``success`` is False, the closest configuration found (always finite
        and within the joint limits).
    success : bool
    iterations : int
        Levenberg-Marquardt steps taken, over every start (0 for the closed form).
    residual_position_m : float
        ``|p_target - p(q)|`` (m).
    residual_orientation_rad : float
        The angle of ``R_target R(q)^T`` for a pose target, ``|pitch error|`` for a
        position + pitch target, 0 for a position-only target (rad).
    reason : str or None
        Why there is no solution, in one sentence; None on success.
    restarts : int
        Random restarts used after the first start (0 when the first start succeeded).
    mask : str
        The task solved: ``"pose"``, ``"position"`` or ``"position+pitch"``.
    solver : str
        ``"numeric"`` or ``"closed-form"``.
    """

    q: Array
    success: bool
    iterations: int
    residual_position_m: float
    residual_orientation_rad: float
    reason: str | None
    restarts: int
    mask: str
    solver: str = "numeric"

    @property
    def best(self) -> Array | None:
        """``q`` on success, else None (as :attr:`robokin.IKResult.best`)."""
        return self.q if self.success else None

    def require(self) -> Array:
        """``q``, or raise :class:`UnreachableError` with the reason."""
        if not self.success:
            raise UnreachableError(self.reason or "no solution found")
        return self.q

    def __repr__(self) -> str:
        return (
            f"NumericIKResult(q={self.q.round(6).tolist()}, success={self.success}, iterations={self.iterations}, "
            f"residual_position_m={self.residual_position_m:.3g}, "
            f"residual_orientation_rad={self.residual_orientation_rad:.3g}, restarts={self.restarts}, "
            f"mask={self.mask!r}, solver={self.solver!r}, reason={self.reason!r})"
        )

    def as_dict(self) -> dict[str, object]:
        return {
            "q": [float(v) for v in self.q],
            "success": self.success,
            "best": None if not self.success else [float(v) for v in self.q],
            "iterations": self.iterations,
            "residual_position_m": self.residual_position_m,
            "residual_orientation_rad": self.residual_orientation_rad,
            "restarts": self.restarts,
            "mask": self.mask,
            "solver": self.solver,
            "reason": self.reason,
        }


@dataclass(frozen=True, eq=False)
class NumericIKBatch:
    """Numeric IK of N targets in one call; row ``i`` is what the single solve of target ``i``
    with the same options returns.

    Attributes
    ----------
    q : (N, n) array
        Solutions; the closest configuration found where ``success`` is False (finite, in limits).
    success : (N,) bool
    iterations : (N,) int
    residual_position_m : (N,) array
    residual_orientation_rad : (N,) array
    restarts : (N,) int
    mask : str
    tol, tol_angle : float
        The tolerances the solve was asked for (m, rad).
    beyond_reach : dict of int to str
        The rows whose target is farther than the arm reaches, with the reason (see
        :meth:`reason`); they were not searched.
    """

    q: Array
    success: np.ndarray
    iterations: np.ndarray
    residual_position_m: Array
    residual_orientation_rad: Array
    restarts: np.ndarray
    mask: str
    tol: float = 1e-9
    tol_angle: float = 1e-9
    beyond_reach: Mapping[int, str] = field(default_factory=dict)

    def __len__(self) -> int:
        return int(self.q.shape[0])

    def reason(self, i: int) -> str | None:
        """Why target ``i`` has no solution, in one sentence (None when it has one)."""
        if bool(self.success[i]):
            return None
        far = self.beyond_reach.get(i)
        if far is not None:
            return far
        return not_found(
            self.mask,
            self.tol,
            self.tol_angle,
            int(self.restarts[i]) + 1,
            int(self.iterations[i]),
            float(self.residual_position_m[i]),
            float(self.residual_orientation_rad[i]),
            which=f"target {i}",
        )

    def require(self) -> Array:
        """``q`` when every target succeeded, or raise :class:`UnreachableError` with the reason
        of the first that did not."""
        if not bool(np.all(self.success)):
            i = int(np.argmin(self.success))
            raise UnreachableError(self.reason(i) or f"target {i} was not reached")
        return self.q
