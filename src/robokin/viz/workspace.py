"""Where the tool can go: a side view and a top view of the reachable region, with and without
limits, and where the arm would collide.

Two ways to map it:

* **closed-form arms** (a yaw joint + three parallel pitch joints, :attr:`Robot.planar`): the arm's
  plane is covered by a grid of targets and :meth:`Robot.ik_batch` solves all of them at once, at one
  pitch or at many pitches (a cell counts when some pitch works). The yaw joint's own limit is applied
  per direction afterwards, so the top view and the volume are exact up to the grid.
* **any other arm**: forward kinematics of random configurations (uniform within the limits, and
  uniform over a full turn for "ignoring limits"), binned into cells.

Cells are coded 0 = unreachable, 1 = reachable only when the joint limits are ignored, 2 = reachable
within every limit but only in collision, 3 = reachable within every limit by a configuration clear
of everything (``collisions=False``: 2 = within every limit, and no 3).

**Collisions** are those of every check robokin makes (:mod:`robokin.collision`): the robot's world
(:attr:`Robot.world`: the table, unless ``--no-table``; the scene's obstacles; the clearance margin)
and the arm itself. A cell is clear when one of the configurations that reach it within the limits
(each pitch tried, each IK branch; or each random configuration that lands in it) is farther than
the margin from everything: cells are searched until one is found, so a clear cell costs a check or
two and a blocked one a check of every candidate.

On the closed-form path the grid is in the arm's plane and joint 1 turns it about a vertical axis.
That turn changes nothing for the table (heights stay) nor for two parts of the arm that both turn
with it, so those pairs are checked once per candidate. Pairs with a shape that stays put (the
scene's obstacles, the shapes on the base) are bounded first for every turn at once (the rings the
two shapes sweep about the axis); only candidates that bound cannot clear are checked again in each of
:data:`YAW_DIRECTIONS` directions. The side view is exact in its plane; the top view and the volumes
use the nearest of those directions for those pairs.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from robokin import validate
from robokin.chain import LIMIT_TOLERANCE
from robokin.errors import InputError
from robokin.geometry import Array, wrap_angle
from robokin.model import Robot
from robokin.viz.figure import IGNORING_COLOR, LINK_COLOR, WITHIN_COLOR, new_figure, require_matplotlib, save

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

Mask = NDArray[np.bool_]
Indices = NDArray[np.intp]

DEFAULT_SAMPLES = 1_000_000
#: pitches tried per cell when no pitch is given (closed form): every 4°
PITCH_STEPS = 90
_CHUNK = 200_000
#: bins per full turn when the yaw joint's limit is integrated into the volume
_AZIMUTH_BINS = 720
#: closed form: directions (every 5°, the arm's q = 0 direction the first) in which the pairs that
#: depend on joint 1's angle (obstacles, shapes on the base) are checked where their bound is not enough
YAW_DIRECTIONS = 72
#: closed form, away from the side view's two directions: candidates (pitches x branches, spread over
#: the pitches) tried per cell in a direction where an obstacle or the base may be in the way
TURN_TRIES = 12
#: closed form: the most cells of the arm's plane searched for collisions; a finer grid (one pitch
#: with many samples) takes the collision layer of a grid this size, cell by cell
COLLISION_CELLS = 12_000
#: FK path: the samples within limits the collision layer is mapped from, at most (on its own cells)
FK_COLLISION_SAMPLES = 100_000
#: the colour of cells reachable within the limits only in collision
COLLISION_COLOR = "#b2abd2"
#: candidates checked for collisions per round of the search (a round checks each cell's next ones)
_ROUND = 16_384
#: configurations measured at once (bounds the memory of the shape poses)
_MEASURE = 4096


@dataclass(frozen=True)
class WorkspaceMap:
    """A mapped workspace; the images are coded 0 unreachable, 1 only ignoring limits, 2 within
    limits but only in collision, 3 within limits and clear of everything (without the collision
    check: 2 within limits, and no 3).

    Attributes
    ----------
    side, top : (rows, cols) int8 arrays
        Side view (horizontal ``side_label``, vertical world z) and top view (world x, y); row 0 is
        the bottom (``imshow(origin="lower")``). A top-view cell takes the best code of its column.
    side_extent, top_extent : (left, right, bottom, top) in metres
    side_label : str
        What the side view's horizontal axis is.
    method : str
        ``"closed-form IK on a grid"`` or ``"FK of random configurations"``.
    pitch : float or None
        The pitch (rad) mapped, or None for every pitch.
    samples : int
        IK targets or FK configurations evaluated.
    cell : float
        Cell size (m) of the side view.
    max_reach, max_reach_ignoring : float
        Largest horizontal distance (m) of the tool from joint 1's axis (closed form) or from the
        base's z axis, within limits / ignoring them.
    z_range : (float, float)
        Lowest and highest tool height (m) within limits (NaN when nothing is reachable).
    volume, volume_ignoring : float
        Reachable volume estimates (m^3): within limits (clear or not) / ignoring limits.
    volume_clear : float
        The part of ``volume`` reached by some configuration clear of everything (NaN unchecked).
    collisions : str
        What was checked ("" when nothing was): the table, the arm itself, the obstacles, the margin.
    collision_checks : int
        Configurations checked for collisions.
    collision_samples : int
        FK: how many of the samples within limits the collision layer was mapped from (on cells
        sized for them, about 8 a cell; the limits layer's cells take the code of the one their
        centre is in); 0 on the closed-form path (every cell is searched).
    collision_cell : float
        Closed form, when the grid is finer than :data:`COLLISION_CELLS`: the cell size (m) of the
        collision layer (a cell within limits is clear when that layer's cell its centre is in is;
        ``side_solutions`` are then all NaN); 0: the collision layer is the grid itself.
    yaw_directions : int
        Closed form: in how many directions the pairs that depend on joint 1's angle were checked
        (0: none needed it, or FK).
    side_solutions : (rows, cols, n) float array
        For each clear cell of ``side``, the configuration found clear there (its tool point is the
        cell's centre on the closed-form path, somewhere in the cell on the FK path); NaN elsewhere.
    """

    side: NDArray[np.int8]
    top: NDArray[np.int8]
    side_extent: tuple[float, float, float, float]
    top_extent: tuple[float, float, float, float]
    side_label: str
    method: str
    pitch: float | None
    samples: int
    cell: float
    max_reach: float
    max_reach_ignoring: float
    z_range: tuple[float, float]
    volume: float
    volume_ignoring: float
    volume_clear: float = math.nan
    collisions: str = ""
    collision_checks: int = 0
    yaw_directions: int = 0
    collision_samples: int = 0
    collision_cell: float = 0.0
    side_solutions: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 0, 0)))

    @property
    def checked(self) -> bool:
        """Whether collisions were checked (codes 0..3) or not (codes 0..2)."""
        return bool(self.collisions)

    def summary(self) -> str:
        """The numbers in a few lines, for a terminal or a caption."""
        z0, z1 = self.z_range
        how = (
            f"{self.samples:,} closed-form IK targets ({self.cell * 1000:.1f} mm grid"
            + ("" if self.pitch is not None else f" x {PITCH_STEPS} pitches")
            + ")"
            if self.method.startswith("closed")
            else f"{self.samples:,} random configurations (FK), {self.cell * 1000:.1f} mm cells"
        )
        lines = [
            f"max reach {self.max_reach:.3f} m within limits, {self.max_reach_ignoring:.3f} m ignoring limits"
            " (horizontal distance of the tool point)",
            f"height within limits from z = {z0:.3f} to {z1:.3f} m",
        ]
        if self.checked:
            blocked = max(self.volume - self.volume_clear, 0.0)
            lines += [
                f"reachable volume ≈ {self.volume_clear:.4f} m³ ({self.volume_clear * 1e3:.1f} L) clear of collisions, "
                f"{self.volume:.4f} m³ within limits, {self.volume_ignoring:.4f} m³ ignoring limits",
                f"  within limits but only in collision: {blocked:.4f} m³ ({blocked * 1e3:.1f} L)",
                f"collisions checked: {self.collisions}",
            ]
            if self.yaw_directions:
                lines.append(
                    f"obstacles and the base's shapes, where bounds were not enough: checked every"
                    f" {360.0 / self.yaw_directions:g}° of joint 1 (side view exact; top view, volumes: the nearest)"
                )
            if self.collision_cell:
                lines.append(
                    f"collision layer on a {self.collision_cell * 1000:.1f} mm grid"
                    " (a finer cell takes the code of the one it is in)"
                )
            if self.collision_samples and self.collision_samples < self.samples:
                lines.append(
                    f"collision layer from the first {self.collision_samples:,} configurations within limits,"
                    " on cells sized for them (the volume clear: their clear share of the voxels)"
                )
            how += f"; {self.collision_checks:,} configurations checked for collisions"
        else:
            lines.append(
                f"reachable volume ≈ {self.volume:.4f} m³ ({self.volume * 1e3:.1f} L) within limits, "
                f"{self.volume_ignoring:.4f} m³ ignoring limits (collisions not checked)"
            )
        lines.append(f"from {how}")
        return "\n".join(lines)


def _code(within: Mask, ignoring: Mask, clear: Mask | None = None) -> NDArray[np.int8]:
    out = np.where(within, 2, np.where(ignoring | within, 1, 0)).astype(np.int8)
    if clear is not None:
        out[clear & within] = 3
    return out


def _described(robot: Robot) -> str:
    """What the collision check covers, in a few words."""
    world = robot.world
    parts = [f"the table (z = {world.table_z * 1000:.1f} mm)" if world.table else "no table", "the arm itself"]
    names = [s.name for s in world.obstacles]
    if names:
        parts.append(("obstacle " if len(names) == 1 else f"{len(names)} obstacles ") + ", ".join(names))
    return ", ".join(parts) + f"; clearance margin {world.margin * 1000:g} mm"


class _Collider:
    """Which configurations come within the clearance margin of something in ``robot.world``.

    The same decision as :func:`robokin.collision.check.in_collision`, staged to be cheaper on
    many configurations: the table first (a closed form), then for the configurations still clear
    bounding spheres, bounding boxes and exact distances of only the entries each bound could not
    clear. ``turning`` marks the pairs whose distance depends on joint 1's angle on a yaw arm (a
    shape that does not turn with it: an obstacle or a shape on the base).
    """

    def __init__(self, robot: Robot) -> None:
        from robokin.collision.pairs import FIXED, SELF, TABLE_PAIR

        self.robot = robot
        self.world = robot.world
        self.model = robot.collision
        self.pairs = self.model.pairs(self.world)
        pr = self.pairs
        bodies = np.concatenate(
            [np.asarray(self.model.bodies, dtype=int), np.full(len(self.world.carried), robot.dof, dtype=int)]
        )
        on_base = bodies == 0
        a = np.asarray(pr.a, dtype=int)
        b = np.maximum(np.asarray(pr.b, dtype=int), 0)
        is_self = pr.type == SELF
        based = is_self & (on_base[a] | on_base[b]) if len(on_base) else np.zeros(pr.count, dtype=bool)
        self.turning: Mask = np.asarray((pr.type == FIXED) | based, dtype=bool)
        self.table: Mask = np.asarray(pr.type == TABLE_PAIR, dtype=bool)
        self.every: Mask = np.ones(pr.count, dtype=bool)
        # the turning pairs as (moving shape, the one that stays: a moving index on the base or a fixed one)
        t = np.nonzero(self.turning)[0]
        base_first = is_self[t] & on_base[a[t]]
        self._u = np.where(base_first, b[t], a[t])
        self._v = np.where(base_first, a[t], b[t])
        self._v_fixed = pr.type[t] == FIXED
        self.checked = 0

    def hits(self, q: Array, which: Mask) -> Mask:
        """``(K,)``: configurations ``q`` ``(K, n)`` within the margin of something, over the pairs ``which``."""
        from robokin.collision.pairs import Measure

        K = len(q)
        out = np.zeros(K, dtype=bool)
        self.checked += K
        pt, po = np.nonzero(which & self.table)[0], np.nonzero(which & ~self.table)[0]
        if not (len(pt) or len(po)):
            return out
        margin = self.world.margin
        for lo in range(0, K, _MEASURE):
            qq = q[lo : lo + _MEASURE]
            n = len(qq)
            m = Measure(self.model, self.world, qq, pairs=self.pairs)
            hit = np.zeros(n, dtype=bool)
            if len(pt):
                k, p = np.repeat(np.arange(n), len(pt)), np.tile(pt, n)
                hit[k[m.exact(k, p) < margin]] = True
            alive = np.nonzero(~hit)[0]
            if len(po) and len(alive):
                k, p = np.repeat(alive, len(po)), np.tile(po, len(alive))
                for stage in (m.spheres, m.boxes, m.exact):  # each only where the one before was not enough
                    near = stage(k, p) < margin
                    k, p = k[near], p[near]
                    if not len(k):
                        break
                hit[k] = True
            out[lo : lo + n] = hit
        return out

    def _ring_gaps(self, m: Any, axis: tuple[float, float]) -> Array:
        """``(K, T)`` lower bounds of the turning pairs' distances at every angle of joint 1, from a
        :class:`~robokin.collision.pairs.Measure` whose poses are computed. Turning about joint 1's
        vertical axis (at ``axis``, world x y) keeps each point's distance ``rho`` from the axis and
        its height ``z``, and two points are at least as far apart as their ``(rho, z)`` are: so a
        shape's ``(rho, z)`` rectangle (``rho`` within its bounding sphere's, ``z`` within its
        bounding box's) against the other's bounds the pair for every turn."""
        f, v, u = self._v_fixed, self._v, self._u

        def extent(T: Array, half: Array, r: Array) -> tuple[Array, Array, Array, Array]:
            rho = np.hypot(T[..., 0, 3] - axis[0], T[..., 1, 3] - axis[1])
            dz = (np.abs(T[..., 2, :3]) * half).sum(axis=-1)  # the bounding box's half height
            return np.maximum(rho - r, 0.0), rho + r, T[..., 2, 3] - dz, T[..., 2, 3] + dz

        a0, a1, az0, az1 = extent(m.poses[:, u], m.boxes_[u], m.radii[u])
        b0, b1, bz0, bz1 = (np.empty_like(a0) for _ in range(4))
        if f.any():
            e = extent(m.fixed_T[v[f]], m.fixed_box[v[f]], m.fixed_r[v[f]])
            for target, value in zip((b0, b1, bz0, bz1), e, strict=True):
                target[:, f] = value[None]
        if (~f).any():
            e = extent(m.poses[:, v[~f]], m.boxes_[v[~f]], m.radii[v[~f]])
            for target, value in zip((b0, b1, bz0, bz1), e, strict=True):
                target[:, ~f] = value
        gap_rho = np.maximum(0.0, np.maximum(a0 - b1, b0 - a1))
        gap_z = np.maximum(0.0, np.maximum(az0 - bz1, bz0 - az1))
        out: Array = np.hypot(gap_rho, gap_z)
        return out

    def clear_at_every_turn(self, q: Array, axis: tuple[float, float]) -> Mask:
        """``(K,)``: the turning pairs are farther than the margin apart at ``q`` with joint 1 at any
        angle (:meth:`_ring_gaps`)."""
        from robokin.collision.pairs import Measure

        K = len(q)
        if not len(self._u):
            return np.ones(K, dtype=bool)
        out = np.ones(K, dtype=bool)
        for lo in range(0, K, _MEASURE):
            m = Measure(self.model, self.world, q[lo : lo + _MEASURE], pairs=self.pairs)
            m.ensure(np.arange(len(m.q)))
            out[lo : lo + len(m.q)] = np.all(self._ring_gaps(m, axis) >= self.world.margin, axis=-1)
        return out

    def turning_spheres(self, q: Array, axis: tuple[float, float]) -> tuple[Array, Array, Array, Mask]:
        """For the turning pairs at ``q`` ``(K, n)``: the centres of the bounding spheres of the shapes
        that turn ``(K, T, 3)``, of those that stay ``(K, T, 3)``, the two radii summed ``(T,)``, and
        which pairs :meth:`_ring_gaps` already clears at every turn ``(K, T)``."""
        from robokin.collision.pairs import Measure

        m = Measure(self.model, self.world, q, pairs=self.pairs)
        m.ensure(np.arange(len(m.q)))
        f, v, u = self._v_fixed, self._v, self._u
        cu = m.poses[:, u][..., :3, 3]
        cv, rv = np.empty_like(cu), np.empty(len(u))
        if f.any():
            cv[:, f], rv[f] = m.fixed_T[v[f], :3, 3][None], m.fixed_r[v[f]]
        if (~f).any():
            cv[:, ~f], rv[~f] = m.poses[:, v[~f]][..., :3, 3], m.radii[v[~f]]
        ring: Mask = self._ring_gaps(m, axis) >= self.world.margin
        return cu, cv, m.radii[u] + rv, ring

    def clear_turned(self, spheres: tuple[Array, Array, Array, Mask], axis: tuple[float, float], turn: float) -> Mask:
        """``(K,)``: every turning pair of :meth:`turning_spheres` is cleared by its ring bound or by
        the bounding spheres once the shapes that turn are turned by ``turn`` (rad) about the axis."""
        cu, cv, r, ring = spheres
        c, s = math.cos(turn), math.sin(turn)
        x, y = cu[..., 0] - axis[0], cu[..., 1] - axis[1]
        turned = np.stack([axis[0] + c * x - s * y, axis[1] + s * x + c * y, cu[..., 2]], axis=-1)
        out: Mask = np.all(ring | (np.linalg.norm(turned - cv, axis=-1) - r >= self.world.margin), axis=-1)
        return out


def _first_clear(group: Indices, clear: Callable[[Indices], Mask], limit: int | None = None) -> tuple[Indices, Indices]:
    """The groups of candidates that have a clear one, and its index: ``group`` ``(E,)`` gives each
    candidate's group, ascending (candidates of a group in the order they are to be tried); with
    ``limit``, only the first ``limit`` candidates of each group are tried.

    Searched in rounds: each round checks the next candidates of every group still searching (one
    each at first, more as fewer groups are left), so a group stops at its first clear candidate
    and only a group without one has all of its candidates checked."""
    E = len(group)
    if E == 0:
        return np.zeros(0, dtype=np.intp), np.zeros(0, dtype=np.intp)
    starts = np.flatnonzero(np.r_[True, group[1:] != group[:-1]])
    counts = np.diff(np.r_[starts, E])
    if limit is not None:
        counts = np.minimum(counts, limit)
    found = np.full(len(starts), -1, dtype=np.intp)
    pending = np.arange(len(starts))
    r = 0
    while len(pending):
        width = max(1, _ROUND // len(pending))
        take = np.clip(counts[pending] - r, 0, width)
        g = np.repeat(pending, take)
        first = np.cumsum(take) - take
        idx = starts[g] + r + (np.arange(len(g)) - np.repeat(first, take))
        ok = clear(idx)
        gi, at = np.unique(g[ok], return_index=True)  # idx ascends within each group: the first clear one
        found[gi] = idx[ok][at]
        r += width
        pending = pending[(found[pending] < 0) & (counts[pending] > r)]
    have = np.nonzero(found >= 0)[0]
    return np.asarray(group[starts[have]], dtype=np.intp), found[have]


def _yaw_ok(robot: Robot, q1: Array) -> Mask:
    """Joint 1 can take the value ``q1`` (or the same angle a whole turn away)."""
    lo, hi = robot.lower[0] - LIMIT_TOLERANCE, robot.upper[0] + LIMIT_TOLERANCE
    q = wrap_angle(q1)
    tau = 2.0 * math.pi
    out: Mask = ((q >= lo) & (q <= hi)) | ((q + tau >= lo) & (q + tau <= hi)) | ((q - tau >= lo) & (q - tau <= hi))
    return out


def _yaw_value(robot: Robot, q1: Array) -> Array:
    """``q1`` wrapped, or a whole turn away, to where joint 1's limits allow it (wrapped if nowhere)."""
    lo, hi = robot.lower[0] - LIMIT_TOLERANCE, robot.upper[0] + LIMIT_TOLERANCE
    q = wrap_angle(q1)
    tau = 2.0 * math.pi
    out: Array = np.where((q < lo) & (q + tau <= hi), q + tau, np.where((q > hi) & (q - tau >= lo), q - tau, q))
    return out


def _spread(n: int) -> Indices:
    """``0..n-1`` in an order that spreads over the range early (a step near the golden ratio)."""
    step = max(1, round(n * 0.618))
    while math.gcd(step, n) != 1:
        step += 1
    return np.asarray((np.arange(n) * step) % n, dtype=np.intp)


def _closed_form(robot: Robot, pitch: float | None, samples: int, collisions: bool) -> WorkspaceMap:
    arm = robot.planar
    assert arm is not None
    L = arm.L2 + arm.L3 + arm.L4
    R = (abs(arm.r2) + L) * 1.04
    z_lo, z_hi = arm.z2 - L * 1.04, arm.z2 + L * 1.04
    pitches = np.array([pitch]) if pitch is not None else np.linspace(-math.pi, math.pi, PITCH_STEPS, endpoint=False)
    cells = max(samples // len(pitches), 64)
    h = math.sqrt(R * (z_hi - z_lo) / cells)
    ns, nz = max(math.ceil(R / h), 4), max(math.ceil((z_hi - z_lo) / h), 4)
    ds, dz = R / ns, (z_hi - z_lo) / nz
    s = (np.arange(ns) + 0.5) * ds
    z = z_lo + (np.arange(nz) + 0.5) * dz
    S, Z = np.meshgrid(s, z)  # (nz, ns)
    fwd = np.array([math.cos(arm.psi0), math.sin(arm.psi0)])
    P = np.stack([arm.x1 + S.ravel() * fwd[0], arm.y1 + S.ravel() * fwd[1], Z.ravel()], axis=1)
    C = P.shape[0]
    lo = robot.lower[1:] - LIMIT_TOLERANCE
    hi = robot.upper[1:] + LIMIT_TOLERANCE
    # candidates within limits (joints 2..4) per cell: (pitch, branch); branches 0, 1 face the cell
    # (plane coordinate +s), 2, 3 reach back over the base (-s)
    ok_all = np.zeros((C, len(pitches), 4), dtype=bool)
    reach = np.zeros(C, dtype=bool)
    for i, w in enumerate(pitches):
        for a in range(0, C, _CHUNK):
            b = robot.ik_batch(P[a : a + _CHUNK], w)
            ok_all[a : a + _CHUNK, i] = b.reachable & np.all((b.q[..., 1:] >= lo) & (b.q[..., 1:] <= hi), axis=-1)
            reach[a : a + _CHUNK] |= np.any(b.reachable, axis=1)
    front, back = ok_all[:, :, :2].any(axis=(1, 2)), ok_all[:, :, 2:].any(axis=(1, 2))
    Pf, Pb, Re = front.reshape(nz, ns), back.reshape(nz, ns), reach.reshape(nz, ns)
    s1 = arm.sigma[0]
    N = YAW_DIRECTIONS
    directions: Array = np.asarray(arm.psi0 + np.arange(N) * (2.0 * math.pi / N), dtype=float)  # 0: side view right

    def yaw(phi: Array) -> tuple[Mask, Mask]:
        """Joint 1 allows facing azimuth ``phi`` (front) / turning its back to it (back)."""
        return _yaw_ok(robot, s1 * (phi - arm.psi0)), _yaw_ok(robot, s1 * (phi + math.pi - arm.psi0))

    # clear[side]: (N or 1, nz, ns) cells with a clear candidate of that side in each direction;
    # found[side][d]: (cell, candidate column) of it, for the side view's two directions
    checker = _Collider(robot) if collisions else None
    order = _spread(len(pitches))
    clear: list[Mask] = []
    found: list[dict[int, tuple[Indices, Indices]]] = []
    turned = False
    for sd in (0, 1):
        cand = ok_all[:, order, 2 * sd : 2 * sd + 2].reshape(C, -1)  # columns: (pitch in order, branch)
        if checker is None:
            clear.append(np.zeros((1, nz, ns), dtype=bool))
            found.append({})
            continue

        def plane_q(ci: Indices, col: Indices, sd: int = sd) -> Array:
            b = robot.ik_batch(P[ci], pitches[order[col // 2]])
            out: Array = b.q[np.arange(len(ci)), 2 * sd + col % 2]
            return out

        ci, col = np.nonzero(cand)
        # each candidate's check against the pairs that turn with joint 1: 0 not yet, 1 clear, 2 not
        state = np.zeros(len(ci), dtype=np.int8)

        def plane_clear(
            idx: Indices, state: NDArray[np.int8] = state, ci: Indices = ci, col: Indices = col, plane_q: Any = plane_q
        ) -> Mask:
            new = idx[state[idx] == 0]
            if len(new):
                state[new] = np.where(checker.hits(plane_q(ci[new], col[new]), ~checker.turning), 2, 1)
            out: Mask = state[idx] == 1
            return out

        # the first candidate of each cell clear of those pairs, then whether the ring bound clears
        # it of the others at every turn
        with_lead, lead = _first_clear(ci, plane_clear)
        q_lead = plane_q(with_lead, col[lead])
        ring = checker.clear_at_every_turn(q_lead, (arm.x1, arm.y1))
        every = np.zeros(C, dtype=bool)
        every[with_lead[ring]] = True
        hits = {0: (with_lead[ring], col[lead[ring]]), N // 2: (with_lead[ring], col[lead[ring]])}
        if ring.all():
            clear.append(every.reshape(1, nz, ns))
            found.append(hits)
            continue
        # the other cells, direction by direction: clear where the lead's bounding spheres are,
        # turned there; where not, the cell's candidates are searched at that direction
        turned = True
        rest_cells, rest_lead = with_lead[~ring], lead[~ring]
        spheres = checker.turning_spheres(q_lead[~ring], (arm.x1, arm.y1))
        per = np.repeat(every.reshape(1, nz, ns), N, axis=0)
        allowed = yaw(directions)[sd]
        for d in range(N):
            if not allowed[d]:
                continue
            turn = directions[d] - arm.psi0
            easy = checker.clear_turned(spheres, (arm.x1, arm.y1), turn)
            sub = np.nonzero(np.isin(ci, rest_cells[~easy]))[0]

            def at(
                idx: Indices,
                sub: Indices = sub,
                turn: float = turn,
                ci: Indices = ci,
                col: Indices = col,
                plane_q: Any = plane_q,
                plane_clear: Any = plane_clear,
            ) -> Mask:
                k = sub[idx]
                ok: Mask = plane_clear(k)
                if ok.any():
                    q = plane_q(ci[k[ok]], col[k[ok]])
                    q[:, 0] += s1 * turn
                    ok[ok] = ~checker.hits(q, checker.turning)
                return ok

            got, where = _first_clear(ci[sub], at, None if d in hits else TURN_TRIES)
            got = np.concatenate([rest_cells[easy], got])
            picked = np.concatenate([col[rest_lead[easy]], col[sub[where]]])
            per[d].reshape(-1)[got] = True
            if d in hits:
                c0, k0 = hits[d]
                hits[d] = (np.concatenate([c0, got]), np.concatenate([k0, picked]))
        clear.append(per)
        found.append(hits)
    Cf, Cb = clear
    # side view: the vertical plane through joint 1's axis along the arm's q = 0 direction
    f_here, b_here = yaw(np.array([arm.psi0]))
    f_behind, b_behind = yaw(np.array([arm.psi0 + math.pi]))
    right = (Pf & f_here[0]) | (Pb & b_here[0])
    left = (Pf & f_behind[0]) | (Pb & b_behind[0])
    hN = N // 2
    clear_right = (Cf[0] & f_here[0]) | (Cb[0] & b_here[0])
    clear_left = (Cf[min(hN, len(Cf) - 1)] & f_behind[0]) | (Cb[min(hN, len(Cb) - 1)] & b_behind[0])
    checked = checker is not None
    side = np.concatenate(
        [
            _code(left, Re, clear_left if checked else None)[:, ::-1],
            _code(right, Re, clear_right if checked else None),
        ],
        axis=1,
    )
    solutions = np.full((nz, 2 * ns, robot.dof), np.nan)
    if checked:
        halves = ((0, True, arm.psi0, f_here[0], b_here[0]), (hN, False, arm.psi0 + math.pi, f_behind[0], b_behind[0]))
        for d, is_right, facing, ok_f, ok_b in halves:
            for sd, allowed_here in ((0, ok_f), (1, ok_b)):
                if not allowed_here:
                    continue
                cells_d, cols_d = found[sd].get(d, (np.zeros(0, dtype=np.intp),) * 2)
                if not len(cells_d):
                    continue
                b = robot.ik_batch(P[cells_d], pitches[order[cols_d // 2]])
                q = b.q[np.arange(len(cells_d)), 2 * sd + cols_d % 2].copy()
                q[:, 0] = _yaw_value(robot, q[:, 0] + s1 * (facing - arm.psi0))
                iz, js = np.divmod(cells_d, ns)
                jj = ns + js if is_right else ns - 1 - js
                empty = np.isnan(solutions[iz, jj, 0])
                solutions[iz[empty], jj[empty]] = q[empty]
    off = arm.x1 * fwd[0] + arm.y1 * fwd[1]
    side_extent = (off - R, off + R, z_lo, z_hi)
    along_x = abs(fwd[0] - 1.0) < 1e-9
    side_label = "x (m)" if along_x else "horizontal (m), along the arm's q = 0 direction"

    # top view: a cell at (rho, phi) needs the plane column at rho and joint 1 facing (or backing) phi
    Fz: Mask = np.any(Pf, axis=0)
    Bz: Mask = np.any(Pb, axis=0)
    Rz: Mask = np.any(Re, axis=0)
    CFz: Mask = np.any(Cf, axis=1)  # (N or 1, ns)
    CBz: Mask = np.any(Cb, axis=1)
    nt = min(2 * ns, 500)
    g = np.linspace(-R, R, nt + 1)
    g = (g[:-1] + g[1:]) / 2.0
    X, Y = np.meshgrid(arm.x1 + g, arm.y1 + g)
    rho = np.hypot(X - arm.x1, Y - arm.y1)
    phi = np.arctan2(Y - arm.y1, X - arm.x1)
    idx = np.minimum((rho / ds).astype(int), ns - 1)
    inside = rho < R
    fy, by = yaw(phi)
    nearest = np.rint((phi - arm.psi0) / (2.0 * math.pi / N)).astype(int) % N
    top_clear = inside & (
        (CFz[np.minimum(nearest, len(CFz) - 1), idx] & fy) | (CBz[np.minimum(nearest, len(CBz) - 1), idx] & by)
    )
    top = _code(inside & ((Fz[idx] & fy) | (Bz[idx] & by)), inside & Rz[idx], top_clear if checked else None)
    top_extent = (arm.x1 - R, arm.x1 + R, arm.y1 - R, arm.y1 + R)

    # volume: integrate the plane over the azimuths joint 1 allows, front and back separately
    wgt = S * ds * dz
    az = np.linspace(0.0, 2.0 * math.pi, _AZIMUTH_BINS, endpoint=False) + math.pi / _AZIMUTH_BINS
    A, B = yaw(az)

    def integrate(F: Mask, Bk: Mask, d: Indices | None = None) -> float:
        """The volume of ``F`` (front) / ``Bk`` (back) cells ``(D, nz, ns)`` over the allowed azimuths,
        direction ``d[i]`` (default 0) of them at azimuth bin ``i``."""
        vf, vb, vfb = (np.sum(wgt * x, axis=(1, 2)) for x in (F, Bk, F | Bk))
        k = np.zeros(len(az), dtype=int) if d is None else d
        kf, kb, kfb = (np.minimum(k, len(v) - 1) for v in (vf, vb, vfb))
        per = np.where(A & B, vfb[kfb], np.where(A, vf[kf], np.where(B, vb[kb], 0.0)))
        return float(np.sum(per)) * 2.0 * math.pi / _AZIMUTH_BINS

    volume = integrate(Pf[None], Pb[None])
    nearest_az = np.rint((az - arm.psi0) / (2.0 * math.pi / N)).astype(int) % N
    volume_clear = integrate(Cf, Cb, nearest_az) if checked else math.nan
    volume_ignoring = float(np.sum(wgt * Re)) * 2.0 * math.pi
    reach_any = (Pf & bool(A.any())) | (Pb & bool(B.any()))
    return WorkspaceMap(
        side=side,
        top=top,
        side_extent=side_extent,
        top_extent=top_extent,
        side_label=side_label,
        method="closed-form IK on a grid",
        pitch=pitch,
        samples=int(P.shape[0] * len(pitches)),
        cell=ds,
        max_reach=float(S[reach_any].max()) if reach_any.any() else 0.0,
        max_reach_ignoring=float(S[Re].max()) if Re.any() else 0.0,
        z_range=(float(Z[reach_any].min()), float(Z[reach_any].max())) if reach_any.any() else (math.nan,) * 2,
        volume=volume,
        volume_ignoring=volume_ignoring,
        volume_clear=volume_clear,
        collisions=_described(robot) if checked else "",
        collision_checks=0 if checker is None else checker.checked,
        yaw_directions=N if turned else 0,
        side_solutions=solutions,
    )


def _coarse_collisions(fine: WorkspaceMap, coarse: WorkspaceMap) -> WorkspaceMap:
    """``fine`` (mapped without collisions) with the collision layer of ``coarse`` (the same arm on
    a coarser grid): a fine cell within limits is clear when the coarse cell its centre is in is."""

    def layer(img: NDArray[np.int8], ext: tuple[float, float, float, float], ref: NDArray[np.int8]) -> Mask:
        rows, cols = img.shape
        crow, ccol = ref.shape
        x = ext[0] + (np.arange(cols) + 0.5) * (ext[1] - ext[0]) / cols
        y = ext[2] + (np.arange(rows) + 0.5) * (ext[3] - ext[2]) / rows
        out: Mask = (ref == 3)[_bins(y, ext[2], ext[3], crow)][:, _bins(x, ext[0], ext[1], ccol)]
        return out

    side = _code(fine.side == 2, fine.side >= 1, layer(fine.side, fine.side_extent, coarse.side))
    top = _code(fine.top == 2, fine.top >= 1, layer(fine.top, fine.top_extent, coarse.top))
    share = coarse.volume_clear / coarse.volume if coarse.volume > 0.0 else 0.0
    return replace(
        fine,
        side=side,
        top=top,
        volume_clear=fine.volume * share,
        collisions=coarse.collisions,
        collision_checks=coarse.collision_checks,
        yaw_directions=coarse.yaw_directions,
        collision_cell=coarse.cell,
        side_solutions=np.full(fine.side.shape + (coarse.side_solutions.shape[-1],), np.nan),
    )


def _positions(robot: Robot, q: Array) -> Array:
    return np.concatenate([robot.fk(q[a : a + _CHUNK])[:, :3, 3] for a in range(0, len(q), _CHUNK)])


def _bins(x: Array, lo: float, hi: float, n: int) -> Indices:
    """The bin of each ``x`` among ``n`` equal bins from ``lo`` to ``hi`` (the ends clipped in)."""
    out: Indices = np.clip(np.floor((x - lo) / (hi - lo) * n).astype(np.intp), 0, n - 1)
    return out


def _sampled(robot: Robot, samples: int, seed: int, collisions: bool) -> WorkspaceMap:
    rng = np.random.default_rng(seed)
    q_within = robot.random_configurations(samples, rng)
    within = _positions(robot, q_within)
    revolute = np.array([j.kind == "revolute" for j in robot.chain.joints])
    free = np.where(revolute[None, :], rng.uniform(-math.pi, math.pi, (samples, robot.dof)), 0.0)
    free = np.where(revolute[None, :], free, robot.random_configurations(samples, rng))
    ignoring = _positions(robot, free)
    base = robot.chain.base[:3, 3]
    both = np.concatenate([within, ignoring])
    r_w = np.hypot(within[:, 0] - base[0], within[:, 1] - base[1])
    r_i = np.hypot(ignoring[:, 0] - base[0], ignoring[:, 1] - base[1])
    R = float(max(r_w.max(), r_i.max())) * 1.05 + 1e-6
    z_lo, z_hi = float(both[:, 2].min()), float(both[:, 2].max())
    pad = 0.03 * (z_hi - z_lo) + 1e-6
    z_lo, z_hi = z_lo - pad, z_hi + pad

    def grid(n: int) -> tuple[float, int, int, int]:
        """Cell size and counts (side r, side z, top) for ``n`` samples."""
        # about 8 samples per side-view cell on average keeps the region solid
        h = max(math.sqrt(R * (z_hi - z_lo) / max(n / 8.0, 1.0)), max(R, z_hi - z_lo) / 400.0)
        # the top view spreads the samples over a disc: cells sized for about 8 samples each as well
        nt = int(min(max(2.0 * R / math.sqrt(math.pi * R * R / max(n / 8.0, 1.0)), 8.0), 500.0))
        return h, max(int(R / h), 4), max(int((z_hi - z_lo) / h), 4), nt

    h, nr, nz, nt = grid(samples)
    ex, ey = (base[0] - R, base[0] + R), (base[1] - R, base[1] + R)
    # volume: cubic voxels hit at least once (an underestimate where samples are sparse)
    lo, hi = both.min(axis=0), both.max(axis=0)
    v = float(np.max(hi - lo)) / 60.0 + 1e-9

    def side_key(r: Array, p: Array, nr: int = nr, nz: int = nz) -> Indices:
        return _bins(p[:, 2], z_lo, z_hi, nz) * nr + _bins(r, 0.0, R, nr)

    def top_key(p: Array, nt: int = nt) -> Indices:
        return _bins(p[:, 1], ey[0], ey[1], nt) * nt + _bins(p[:, 0], ex[0], ex[1], nt)

    def voxel_key(p: Array) -> Indices:
        k = np.floor((p - lo) / v).astype(np.int64)
        out: Indices = (k[:, 0] * 100_003 + k[:, 1]) * 100_003 + k[:, 2]
        return out

    def hit(keys: Indices, n: int) -> Mask:
        out: Mask = np.bincount(keys, minlength=n) > 0
        return out

    def voxels(p: Array) -> float:
        return float(np.unique(voxel_key(p)).size) * v**3

    keys_w = (side_key(r_w, within), top_key(within), voxel_key(within))
    side_w, top_w = hit(keys_w[0], nz * nr).reshape(nz, nr), hit(keys_w[1], nt * nt).reshape(nt, nt)
    side_i = hit(side_key(r_i, ignoring), nz * nr).reshape(nz, nr)
    top_i = hit(top_key(ignoring), nt * nt).reshape(nt, nt)
    solutions = np.full((nz, nr, robot.dof), np.nan)
    side_c: Mask | None = None
    top_c: Mask | None = None
    volume_clear = math.nan
    checker = _Collider(robot) if collisions else None
    budget = min(samples, FK_COLLISION_SAMPLES)
    if checker is not None:
        # the collision layer: the first `budget` samples within limits (all of them by default), on
        # cells sized for them; every side cell, top cell and voxel they reach is searched for a
        # sample clear of everything (each sample checked at most once)
        _, cr, cz, ct = grid(budget)
        qs, ps, rs = q_within[:budget], within[:budget], r_w[:budget]
        keys_c = (side_key(rs, ps, cr, cz), top_key(ps, ct), voxel_key(ps))
        state = np.zeros(budget, dtype=np.int8)  # 0 not checked, 1 clear, 2 in collision

        def clear_of(i: Indices) -> Mask:
            new = np.unique(i[state[i] == 0])
            if len(new):
                state[new] = np.where(checker.hits(qs[new], checker.every), 2, 1)
            out: Mask = state[i] == 1
            return out

        for n_key, keys in enumerate(keys_c):
            order = np.argsort(keys, kind="stable")

            def clear_sorted(i: Indices, order: Indices = order) -> Mask:
                return clear_of(order[i])

            bins_found, first = _first_clear(keys[order], clear_sorted)
            if n_key == 0 and budget == samples:
                iz, jr = np.divmod(bins_found, nr)
                solutions[iz, jr] = qs[order[first]]
        ok = state == 1
        side_cc = hit(keys_c[0][ok], cz * cr).reshape(cz, cr)
        top_cc = hit(keys_c[1][ok], ct * ct).reshape(ct, ct)
        # each cell takes the collision cell its centre is in (the same cells unless budget < samples)
        zc = z_lo + (np.arange(nz) + 0.5) * (z_hi - z_lo) / nz
        rc = (np.arange(nr) + 0.5) * R / nr
        side_c = side_cc[_bins(zc, z_lo, z_hi, cz)][:, _bins(rc, 0.0, R, cr)]
        xc = ex[0] + (np.arange(nt) + 0.5) * (ex[1] - ex[0]) / nt
        yc = ey[0] + (np.arange(nt) + 0.5) * (ey[1] - ey[0]) / nt
        top_c = top_cc[_bins(yc, ey[0], ey[1], ct)][:, _bins(xc, ex[0], ex[1], ct)]
        # the clear share of the voxels the collision layer's samples reach, of the volume within limits
        share = np.unique(keys_c[2][ok]).size / max(np.unique(keys_c[2]).size, 1)
        volume_clear = voxels(within) * share

    return WorkspaceMap(
        side=_code(side_w, side_i, side_c),
        top=_code(top_w, top_i, top_c),
        side_extent=(0.0, R, z_lo, z_hi),
        top_extent=(ex[0], ex[1], ey[0], ey[1]),
        side_label="horizontal distance from the base's z axis (m)",
        method="FK of random configurations",
        pitch=None,
        samples=samples,
        cell=h,
        max_reach=float(r_w.max()),
        max_reach_ignoring=float(max(r_i.max(), r_w.max())),
        z_range=(float(within[:, 2].min()), float(within[:, 2].max())),
        volume=voxels(within),
        volume_ignoring=voxels(np.concatenate([within, ignoring])),
        volume_clear=volume_clear,
        collisions=_described(robot) if checker is not None else "",
        collision_checks=0 if checker is None else checker.checked,
        collision_samples=budget if checker is not None else 0,
        side_solutions=solutions,
    )


def workspace_map(
    robot: Robot,
    *,
    pitch: float | None = None,
    samples: int = DEFAULT_SAMPLES,
    seed: int = 0,
    collisions: bool = True,
) -> WorkspaceMap:
    """Map where ``robot``'s tool point can go, within its joint limits and ignoring them, and where
    it can go clear of collisions.

    Parameters
    ----------
    robot : Robot
        Its :attr:`~Robot.world` (table, obstacles, clearance margin; :meth:`Robot.with_scene`) is
        what the collision check covers, with the arm's own parts.
    pitch : float, optional
        Tool pitch (rad, +pi/2 = pointing down) to map; None maps every pitch (the union over
        ``PITCH_STEPS`` pitches). Only for closed-form arms.
    samples : int
        How many IK targets (closed form: grid cells x pitches) or random configurations (other arms)
        to evaluate; the grid and cell size follow from it.
    seed : int
        Random seed of the sampled method (the grid method is deterministic).
    collisions : bool
        Split the cells within limits into clear (3) and only in collision (2); False: the old
        three codes (2 = within limits), faster.

    Returns
    -------
    WorkspaceMap
    """
    if isinstance(samples, bool) or not isinstance(samples, int | np.integer) or samples < 1000:
        raise InputError(f"samples must be a whole number of at least 1000, got {samples!r}")
    if samples > 50_000_000:
        raise InputError(f"samples must be at most 50,000,000 (memory and time), got {samples:,}")
    if not isinstance(collisions, bool):
        raise InputError(f"collisions must be True or False, got {collisions!r}")
    if robot.has_closed_form:
        w = None if pitch is None else validate.finite_scalar(pitch, "pitch")
        steps = 1 if w is not None else PITCH_STEPS
        if not collisions or int(samples) // steps <= COLLISION_CELLS:
            return _closed_form(robot, w, int(samples), collisions)
        return _coarse_collisions(
            _closed_form(robot, w, int(samples), False), _closed_form(robot, w, COLLISION_CELLS * steps, True)
        )
    if pitch is not None:
        robot.ik([0.0, 0.0, 0.0], 0.0)  # raises the one-sentence "no closed-form IK" error
    return _sampled(robot, int(samples), seed, collisions)


def _draw_arm_side(ax: Axes, robot: Robot, q: Array, closed_form: bool) -> None:
    P = robot.fk_frames(q)[:, :3, 3]
    if closed_form and robot.planar is not None:
        arm = robot.planar
        h = P[:, 0] * math.cos(arm.psi0) + P[:, 1] * math.sin(arm.psi0)
    else:
        b = robot.chain.base[:3, 3]
        h = np.hypot(P[:, 0] - b[0], P[:, 1] - b[1])
    ax.plot(h, P[:, 2], "-o", color=LINK_COLOR, lw=2.5, ms=4, mfc="white", zorder=5, label="arm at home")


def plot_workspace(
    robot: Robot,
    path: str | os.PathLike[str] | None = None,
    *,
    pitch: float | None = None,
    samples: int = DEFAULT_SAMPLES,
    seed: int = 0,
    dpi: float = 100.0,
    data: WorkspaceMap | None = None,
    collisions: bool = True,
) -> Figure:
    """Picture of the workspace: side and top views in three colours (two without the collision
    check), and the numbers.

    Parameters
    ----------
    robot : Robot
    path : str or PathLike, optional
        Where to write the picture (.png, .svg, .pdf, ...); None only returns the figure.
    pitch, samples, seed, collisions
        As for :func:`workspace_map` (ignored when ``data`` is given).
    dpi : float
        Pixels per inch (the figure is 12 x 6.4 inches).
    data : WorkspaceMap, optional
        A map computed before, to draw without computing again.

    Returns
    -------
    matplotlib.figure.Figure
        Panels labelled ``"side"`` and ``"top"``; the map is attached as ``fig.robokin_workspace``.
    """
    require_matplotlib()  # before the imports below: one message and exit code 7 without matplotlib
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Patch

    ws = (
        data
        if data is not None
        else workspace_map(robot, pitch=pitch, samples=samples, seed=seed, collisions=collisions)
    )
    colours = (
        ["#ffffff", IGNORING_COLOR, COLLISION_COLOR, WITHIN_COLOR]
        if ws.checked
        else ["#ffffff", IGNORING_COLOR, WITHIN_COLOR]
    )
    cmap = ListedColormap(colours)
    fig = new_figure(12.0, 6.4, dpi)
    gs = fig.add_gridspec(
        1, 2, width_ratios=(1.0, 1.0), left=0.06, right=0.98, top=0.83, bottom=0.29 if ws.checked else 0.25, wspace=0.18
    )
    closed = ws.method.startswith("closed")
    home = robot.poses.get("home", np.zeros(robot.dof))
    views = (
        ("side", ws.side, ws.side_extent, ws.side_label, "z (m)"),
        ("top", ws.top, ws.top_extent, "x (m)", "y (m)"),
    )
    for col, (name, img, ext, xl, yl) in enumerate(views):
        ax: Any = fig.add_subplot(gs[0, col], label=name)
        ax.imshow(
            img,
            origin="lower",
            extent=ext,
            cmap=cmap,
            vmin=0,
            vmax=len(colours) - 1,
            interpolation="nearest",
            aspect="equal",
        )
        ax.set_xlabel(xl)
        ax.set_ylabel(yl)
        ax.grid(True, color="#d0d0d0", lw=0.6, alpha=0.7)
        if name == "side":
            _draw_arm_side(ax, robot, np.asarray(home, dtype=float), closed)
            what = "arm's plane (through joint 1's axis)" if closed else "all directions folded onto r ≥ 0"
            ax.set_title(f"side view: {what}", fontsize=10)
        else:
            ax.plot([robot.chain.base[0, 3]], [robot.chain.base[1, 3]], "s", color="black", ms=6)
            ax.set_title("top view: the tool point at some height", fontsize=10)
    where = "every pitch" if ws.pitch is None else f"pitch {math.degrees(ws.pitch):.1f}° (+90° = pointing down)"
    fig.suptitle(f"{robot.name} workspace of the tool point, {where if closed else 'any orientation'}", fontsize=13)
    handles = [Patch(color=WITHIN_COLOR, label="reachable within the joint limits")]
    if ws.checked:
        handles = [
            Patch(color=WITHIN_COLOR, label="within the joint limits, clear of collisions"),
            Patch(color=COLLISION_COLOR, label="within the limits, but every way there collides"),
        ]
    handles.append(Patch(color=IGNORING_COLOR, label="only if the joint limits are ignored"))
    fig.legend(
        handles=handles,
        loc="upper center",
        bbox_to_anchor=(0.5, 0.935),
        ncol=len(handles),
        frameon=False,
        fontsize=10,
    )
    fig.text(0.06, 0.02, ws.summary(), fontsize=8.5 if ws.checked else 9.5, family="monospace", va="bottom")
    fig.robokin_workspace = ws  # type: ignore[attr-defined]
    fig.canvas.draw()
    if path is not None:
        save(fig, path)
    return fig
