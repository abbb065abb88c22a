"""Where the numeric solver starts: a seeded table of random configurations, ordered by how close
their tool poses are to the target.

The table holds ``max(TABLE_SIZE, restarts + 1)`` configurations drawn uniformly within the
joint limits by ``numpy.random.default_rng(seed)``, with their tool poses. For a target, its rows
are ranked by the task-space distance ``|p - p_t|^2 / L^2`` (plus ``3 - trace(R^T R_t)``, about the
squared angle, for a pose; plus ``2 - 2 cos(pitch error)`` for position + pitch). Without ``near``
or ``q0`` the first start is the nearest row; restarts alternate between the next nearest row and
the next row in table order (:func:`restart_order`). The same
seed gives the same table, hence the same answers, and one target of a batch gets the same starts
as the same target alone.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property, lru_cache

import numpy as np

from robokin.geometry import Array
from robokin.ik.problem import NumericModel
from robokin.ik.targets import Mask

#: the least number of configurations in a start table
TABLE_SIZE = 1024


@dataclass(frozen=True, eq=False)
class StartTable:
    """Seeded random configurations and their tool poses.

    Attributes
    ----------
    rows : tuple of list of float
        ``(K, n)`` configurations, as lists (for the single-target path).
    Q : (K, n) array
    P : (K, 3) array
        Tool positions.
    R : (K, 9) array
        Tool rotations, row-major.
    pitch : (K,) array
        ``pitch0 + pitch_row . q`` (zeros for arms without a pitch).
    """

    rows: tuple[list[float], ...]
    Q: Array
    P: Array
    R: Array
    pitch: Array

    @cached_property
    def _linear(self) -> dict[tuple[str, float], tuple[Array, Array]]:
        return {}

    @cached_property
    def _stacked(self) -> dict[tuple[str, float], Array]:
        return {}

    def _terms(self, mask: Mask, scale: float) -> tuple[Array, Array]:
        """``(c (K,), F (k, K))`` with ``distance - w |p_t|^2 = c + x_t @ F`` (see :meth:`distances`)."""
        key = (mask, scale)
        hit = self._linear.get(key)
        if hit is None:
            w = 1.0 / (scale * scale)
            c = w * np.sum(self.P * self.P, axis=1)
            F = [-2.0 * w * self.P]
            if mask == "pose":
                c = c + 3.0
                F.append(-self.R)
            elif mask == "position+pitch":
                c = c + 2.0
                F.append(-2.0 * np.stack([np.cos(self.pitch), np.sin(self.pitch)], axis=1))
            hit = self._linear[key] = (c, np.ascontiguousarray(np.concatenate(F, axis=1).T))
        return hit

    def distances(self, mask: Mask, targets: Array, scale: float) -> Array:
        """``(N, K)`` task-space distance from each of ``targets (N, k)`` to each row, less the
        same constant ``|p_t|^2 / L^2`` per target (which does not change the order).

        The distance is ``|p - p_t|^2 / L^2``, plus ``3 - trace(R^T R_t)`` for a pose, plus the
        chordal pitch distance ``2 - 2 cos(pitch - pitch_t)`` for position + pitch: all linear in
        the target's features, so one matrix product ranks the table.
        """
        c, F = self._terms(mask, scale)
        if mask == "pose":
            x = targets[:, :12]
        elif mask == "position":
            x = targets[:, :3]
        else:
            x = np.concatenate([targets[:, :3], np.cos(targets[:, 3:4]), np.sin(targets[:, 3:4])], axis=1)
        d: Array = x @ F
        d += c
        return d

    def distances_one(self, mask: Mask, target: Sequence[float], scale: float) -> Array:
        """:meth:`distances` of one target ``(K,)``, with as few NumPy calls as possible: the
        features and a trailing 1 times ``[F; c]``."""
        key = (mask, scale)
        Fc = self._stacked.get(key)
        if Fc is None:
            c, F = self._terms(mask, scale)
            Fc = self._stacked[key] = np.ascontiguousarray(np.vstack([F, c]))
        if mask == "position+pitch":
            x = [target[0], target[1], target[2], math.cos(target[3]), math.sin(target[3]), 1.0]
        else:
            x = [*target[: Fc.shape[0] - 1], 1.0]
        d: Array = np.array(x) @ Fc
        return d


def restart_order(dist: Array, skip: int, count: int) -> list[int]:
    """The ``count`` table rows restarts take, in order: alternately the next nearest (by
    ``dist``) and the next in table order (random), each row once, never ``skip``.

    Nearest rows usually converge fastest, but where many starts fall into the same trap (a joint
    limit in the way), rows from all over the table get out of it.
    """
    m = min(count + 1, dist.shape[0])
    near = np.argpartition(dist, m - 1)[:m] if m < dist.shape[0] else np.arange(dist.shape[0])
    nearest = near[np.lexsort((near, dist[near]))].tolist()  # by distance, then by row
    seen = {skip}
    out: list[int] = []
    for a, b in zip(nearest, range(len(nearest)), strict=False):
        for r in (a, b):
            if r not in seen:
                seen.add(r)
                out.append(r)
        if len(out) >= count:
            return out[:count]
    return out


@lru_cache(maxsize=32)
def _build(model: NumericModel, size: int, seed: int) -> StartTable:
    g = np.random.default_rng(seed)
    Q = g.uniform(model.lower, model.upper, size=(size, model.n))
    out = model.fk([Q[:, i] for i in range(model.n)], np.cos, np.sin)
    T = np.empty((size, 16))
    for k in range(16):
        T[:, k] = out[k]
    row = model.pitch_row
    pitch = np.zeros(size) if row is None else model.pitch0 + Q @ np.array(row)
    return StartTable(tuple(Q.tolist()), Q, T[:, [3, 7, 11]].copy(), T[:, [0, 1, 2, 4, 5, 6, 8, 9, 10]].copy(), pitch)


def start_table(model: NumericModel, restarts: int, seed: int) -> StartTable:
    """The start table of ``seed`` with room for ``restarts`` restarts after a table start."""
    return _build(model, max(TABLE_SIZE, restarts + 1), seed)
