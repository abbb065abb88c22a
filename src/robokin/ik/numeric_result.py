"""Named results of numeric IK: one target (:class:`NumericIKResult`) and a batch
(:class:`NumericIKBatch`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from robokin.errors import UnreachableError
from robokin.geometry import Array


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
    """

    q: Array
    success: np.ndarray
    iterations: np.ndarray
    residual_position_m: Array
    residual_orientation_rad: Array
    restarts: np.ndarray
    mask: str

    def __len__(self) -> int:
        return int(self.q.shape[0])

    def require(self) -> Array:
        """``q`` when every target succeeded, or raise naming the first that did not."""
        if not bool(np.all(self.success)):
            i = int(np.argmin(self.success))
            raise UnreachableError(
                f"target {i} was not reached: residual {self.residual_position_m[i] * 1000:.3g} mm, "
                f"{self.residual_orientation_rad[i]:.3g} rad"
            )
        return self.q
