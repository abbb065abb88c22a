"""Named results of inverse kinematics: every solution, whether it is allowed, and why not."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from robokin.chain import LIMIT_TOLERANCE
from robokin.errors import CollisionError, JointLimitError, UnreachableError
from robokin.geometry import Array


class Violation(NamedTuple):
    """Joint ``joint`` has ``value``, beyond its ``side`` ("lower" or "upper") limit ``limit`` by
    ``excess`` (all in rad, or m for a prismatic joint)."""

    joint: str
    value: float
    side: str
    limit: float
    excess: float

    def describe(self, degrees: bool = True) -> str:
        if not abs(self.value) < 1e9:  # huge: 4 significant digits in the joint's own unit
            return (
                f"{self.joint} = {self.value:.4g} is {'below' if self.side == 'lower' else 'above'} its "
                f"{self.side} limit {self.limit:.4f}"
            )
        if degrees:
            f = math.degrees
            return (
                f"{self.joint} = {f(self.value):.1f}° is {'below' if self.side == 'lower' else 'above'} its "
                f"{self.side} limit {f(self.limit):.1f}° by {f(self.excess):.1f}°"
            )
        return (
            f"{self.joint} = {self.value:.4f} is {'below' if self.side == 'lower' else 'above'} its "
            f"{self.side} limit {self.limit:.4f} by {self.excess:.4f}"
        )

    def as_dict(self) -> dict[str, object]:
        return {
            "joint": self.joint,
            "value": self.value,
            "side": self.side,
            "limit": self.limit,
            "excess": self.excess,
        }


class IKSolution(NamedTuple):
    """One joint configuration that puts the tool on the target.

    ``branch`` names it: ``"front"`` / ``"back"`` (reaching back over the base) and
    ``"elbow up"`` / ``"elbow down"`` for the closed form.
    """

    q: Array
    within_limits: bool
    violations: tuple[Violation, ...]
    branch: str = ""
    #: what it would hit ("finger_left 3.2 mm into the table"), when checked against a scene
    collision: str | None = None

    def as_dict(self) -> dict[str, object]:
        return {
            "q": [float(v) for v in self.q],
            "branch": self.branch,
            "within_limits": self.within_limits,
            "violations": [v.as_dict() for v in self.violations],
            "collision": self.collision,
        }


def violations_of(q: Sequence[float], joints: Sequence[Any], tol: float) -> tuple[Violation, ...]:
    """The limits configuration ``q`` breaks; ``joints`` have ``name``, ``lower`` and ``upper``."""
    out = []
    for j, v in zip(joints, q, strict=True):
        if v < j.lower - tol:
            out.append(Violation(j.name, v, "lower", j.lower, j.lower - v))
        elif v > j.upper + tol:
            out.append(Violation(j.name, v, "upper", j.upper, v - j.upper))
    return tuple(out)


class IKResult:
    """Every solution found for one target.

    Attributes
    ----------
    solutions : tuple of IKSolution
        All of them, allowed or not, in a fixed branch order (built on first access).
    best : (n,) array or None
        The solution within limits nearest to ``near``; None when there is none.
    best_index : int or None
        Index of ``best`` in ``solutions``.
    reachable : bool
        The target is inside the workspace (ignoring joint limits).
    reason : str or None
        Why there is no ``best``, in one sentence.
    """

    __slots__ = ("_collisions", "_joints", "_raw", "_solutions", "best", "best_index", "blocked", "reachable", "reason")

    def __init__(
        self,
        raw: Sequence[tuple[list[float], bool, str]],
        joints: Sequence[Any],
        best_index: int | None,
        reachable: bool,
        reason: str | None,
    ) -> None:
        self._raw = raw
        self._joints = joints
        self._solutions: tuple[IKSolution, ...] | None = None
        self.best_index = best_index
        self.best: Array | None = None if best_index is None else np.array(raw[best_index][0])
        self.reachable = reachable
        self.reason = reason
        #: a collision rules out every solution within the joint limits
        self.blocked = False
        self._collisions: tuple[str | None, ...] | None = None

    def with_collisions(self, notes: Sequence[str | None], near: Sequence[float]) -> IKResult:
        """This result with each solution's collision note (None: clear) and ``best`` the solution
        within limits and clear of everything nearest ``near``."""
        out = IKResult(self._raw, self._joints, None, self.reachable, self.reason)
        out._collisions = tuple(notes)
        n = np.asarray(near, dtype=float)
        free = [i for i, (q, ok, _) in enumerate(self._raw) if ok and notes[i] is None]
        if free:
            out.best_index = min(free, key=lambda i: float(np.sum((np.asarray(self._raw[i][0]) - n) ** 2)))
            out.best = np.array(self._raw[out.best_index][0])
            out.reason = None
        elif any(ok for _, ok, _ in self._raw):
            out.blocked = True
            hits = [f"{branch}: {notes[i]}" for i, (_, ok, branch) in enumerate(self._raw) if ok and notes[i]]
            out.reason = "every solution within the joint limits collides (" + "; ".join(hits) + ")"
        return out

    @property
    def candidates(self) -> Sequence[tuple[list[float], bool, str]]:
        """The solutions as the solver made them, ``(q, within limits, branch)``, in the order of
        :attr:`solutions` (cheaper than those when only the allowed ``q`` are wanted)."""
        return self._raw

    @property
    def solutions(self) -> tuple[IKSolution, ...]:
        if self._solutions is None:
            notes = self._collisions or (None,) * len(self._raw)
            self._solutions = tuple(
                IKSolution(np.array(q), ok, () if ok else violations_of(q, self._joints, LIMIT_TOLERANCE), branch, note)
                for (q, ok, branch), note in zip(self._raw, notes, strict=True)
            )
        return self._solutions

    def __repr__(self) -> str:
        best = None if self.best is None else self.best.round(6).tolist()
        return f"IKResult(best={best}, solutions={len(self._raw)}, reachable={self.reachable}, reason={self.reason!r})"

    def require(self) -> Array:
        """``best``, or raise :class:`UnreachableError` / :class:`JointLimitError` with the reason."""
        if self.best is not None:
            return self.best
        if self.blocked:
            raise CollisionError(self.reason or "every solution collides")
        if not self.reachable:
            raise UnreachableError(self.reason or "the target is out of reach")
        raise JointLimitError(self.reason or "every solution breaks a joint limit")

    def as_dict(self) -> dict[str, object]:
        return {
            "solutions": [s.as_dict() for s in self.solutions],
            "best": None if self.best is None else [float(v) for v in self.best],
            "reason": self.reason,
        }


@dataclass(frozen=True, eq=False)
class IKBatch:
    """Closed-form IK of N targets at once.

    Attributes
    ----------
    q : (N, k, n) array
        Candidate solutions per target (k branches); NaN where a branch does not reach.
    reachable : (N, k) bool
    within_limits : (N, k) bool
        Reachable and within every joint limit.
    best : (N, n) array
        The allowed candidate nearest to ``near``; NaN rows where there is none.
    has_best : (N,) bool
    miss : (N,) array
        How far (m) the target is outside the workspace; 0 when reachable.
    """

    q: Array
    reachable: Array
    within_limits: Array
    best: Array
    has_best: Array
    miss: Array

    def __len__(self) -> int:
        return int(self.q.shape[0])

    def require(self) -> Array:
        """``best`` for every target, or raise naming the first target that has none."""
        if not bool(np.all(self.has_best)):
            i = int(np.argmin(self.has_best))
            if not bool(np.any(self.reachable[i])):
                m = float(self.miss[i])
                by = f"{m * 1000:.1f} mm" if m < 1e6 else f"{m:.4g} m"
                raise UnreachableError(f"target {i} is {by} beyond reach")
            raise JointLimitError(f"target {i} can only be reached by breaking a joint limit")
        return self.best
