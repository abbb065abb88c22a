"""The pairs a check measures, and measuring them at any (configuration, pair) entries.

``moving`` shapes are the robot's (:attr:`~robokin.collision.model.CollisionModel.shapes`)
followed by the objects the tool carries; ``fixed`` are the scene's obstacles in the world. Pair
``p`` is of one of three types: two moving shapes (:data:`SELF`), a moving shape and a fixed
obstacle (:data:`FIXED`), a moving shape and the table (:data:`TABLE_PAIR`).

:class:`Measure` evaluates entries ``(k, p)``: configuration ``k`` of a batch, pair ``p``. A
cheap lower bound first (bounding spheres; the height above the table), the exact signed
distance (:mod:`robokin.collision.distance`) where asked. Shape poses are computed for a
configuration only when one of its entries is first measured.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from robokin.geometry import Array
from robokin.scene import TABLE, Scene

if TYPE_CHECKING:
    from robokin.collision.distance import Distance
    from robokin.collision.model import CollisionModel
    from robokin.model import Robot

SELF, FIXED, TABLE_PAIR = 0, 1, 2
#: an array of indices (configurations or pairs)
Indices = NDArray[np.integer[Any]]
#: entries measured at once by :meth:`Measure.grid`
GRID_ENTRIES = 20_000


@dataclass(frozen=True, eq=False)
class Pairs:
    """Every checked pair, as flat arrays over pairs ``(P,)``.

    Attributes
    ----------
    names : tuple of (str, str)
        ``(a, b)``; ``b`` is ``"table"`` for the table.
    type : (P,) int
        :data:`SELF`, :data:`FIXED` or :data:`TABLE_PAIR`.
    a, b : (P,) int
        ``a`` indexes the moving shapes; ``b`` the moving shapes (self), the fixed ones, or -1.
    group : (P,) int
        Which entry of ``groups`` (kind of a, kind of b, type) the pair belongs to.
    levers : (P, n) float
        The two shapes' lever arms summed (:attr:`~robokin.collision.model.CollisionModel.shape_levers`;
        the world's are 0): the pair's distance changes by at most ``levers @ |dq|`` when the
        joints move by ``dq``.
    """

    names: tuple[tuple[str, str], ...]
    type: Array
    a: Array
    b: Array
    group: Array
    groups: tuple[tuple[str, str, int], ...]
    levers: Array

    @property
    def count(self) -> int:
        return len(self.names)


def _adjacent(a: int, b: int, n: int) -> bool:
    """Bodies that touch by construction: the same, parent and child, or the two fingers."""
    if a == b:
        return True
    lo, hi = min(a, b), max(a, b)
    if hi <= n:
        return hi - lo == 1
    return lo >= n  # a finger and the last link, or the two fingers


def _allowed(robot: Robot, scene: Scene, a: str, b: str) -> bool:
    return any({x, y} == {a, b} for x, y, *_ in robot.allowed_pairs) or scene.allows(a, b)


def build(model: CollisionModel, scene: Scene) -> Pairs:
    """The pairs a check of ``scene`` measures (see :mod:`robokin.collision.model`)."""
    robot = model.robot
    n = robot.dof
    moving = list(model.shapes) + list(scene.carried)
    bodies = [int(b) for b in model.bodies] + [n] * len(scene.carried)
    rows: list[tuple[str, str, int, int, int, str, str]] = []  # kind a, kind b, type, a, b, names
    for i, sa in enumerate(moving):
        for j in range(i + 1, len(moving)):
            sb = moving[j]
            if not (_adjacent(bodies[i], bodies[j], n) or _allowed(robot, scene, sa.name, sb.name)):
                rows.append((sa.kind, sb.kind, SELF, i, j, sa.name, sb.name))
    for i, sa in enumerate(moving):
        for j, sb in enumerate(scene.fixed):
            if not _allowed(robot, scene, sa.name, sb.name):
                rows.append((sa.kind, sb.kind, FIXED, i, j, sa.name, sb.name))
    if scene.table:
        for i, sa in enumerate(moving):
            on_base = i < len(model.shapes) and bodies[i] == 0  # the base stands on the table
            if not (on_base or _allowed(robot, scene, sa.name, TABLE)):
                rows.append((sa.kind, "", TABLE_PAIR, i, -1, sa.name, TABLE))
    keys: dict[tuple[str, str, int], int] = {}
    group = [keys.setdefault((r[0], r[1], r[2]), len(keys)) for r in rows]
    types = np.array([r[2] for r in rows], dtype=int).reshape(-1)
    a = np.array([r[3] for r in rows], dtype=int).reshape(-1)
    b = np.array([r[4] for r in rows], dtype=int).reshape(-1)
    tool = robot.dof + 1
    carried = model.lever_rows(
        np.full(len(scene.carried), tool),
        np.array([s.pose for s in scene.carried]).reshape(-1, 4, 4),
        np.array([s.radius for s in scene.carried]),
    )
    L = np.concatenate([model.shape_levers.reshape(-1, robot.dof), carried])
    levers = L[a] + np.where((types == SELF)[:, None], L[np.maximum(b, 0)], 0.0)
    return Pairs(tuple((r[5], r[6]) for r in rows), types, a, b, np.array(group, dtype=int), tuple(keys), levers)


class _Geometry(NamedTuple):
    """What :class:`Measure` reads of a robot's shapes and a scene's, whatever the configurations:
    the same for every check of one pair set (read, never written)."""

    carried_poses: Array
    halves: Array
    radii: Array
    fixed_poses: Array
    fixed_h: Array
    fixed_r: Array
    boxes: Array
    low_terms: tuple[Array, Array, Array]
    fixed_box: Array


#: per pair set (one robot's model and one scene): the scene it was made for and its geometry
_GEOMETRY: weakref.WeakKeyDictionary[Pairs, tuple[Scene, _Geometry]] = weakref.WeakKeyDictionary()


def _geometry(model: CollisionModel, scene: Scene, pairs: Pairs) -> _Geometry:
    """:class:`_Geometry` of ``model`` in ``scene``, made once per pair set (a third of a planned
    move's check when it was made at every check)."""
    hit = _GEOMETRY.get(pairs)
    if hit is not None and hit[0] is scene:
        return hit[1]
    carried, fixed = scene.carried, scene.fixed
    halves = np.concatenate([model.halves, np.array([s.half for s in carried]).reshape(-1, 3)])
    kinds = np.array([s.kind for s in (*model.shapes, *carried)])
    fixed_h = np.array([s.half for s in fixed]).reshape(-1, 3)
    g = _Geometry(
        np.array([s.pose for s in carried]).reshape(-1, 4, 4),
        halves,
        np.concatenate([model.radii, np.array([s.radius for s in carried])]),
        np.array([s.pose for s in fixed]).reshape(-1, 4, 4),
        fixed_h,
        np.array([s.radius for s in fixed]),
        bounding_box(kinds, halves),
        lowest_point_terms(kinds, halves),
        bounding_box(np.array([s.kind for s in fixed]), fixed_h),
    )
    _GEOMETRY[pairs] = (scene, g)
    return g


class Measure:
    """Signed distances of chosen entries at the configurations ``q`` ``(K, n)`` of one batch."""

    def __init__(
        self,
        model: CollisionModel,
        scene: Scene,
        q: Array | None = None,
        *,
        frames: Array | None = None,
        opening: float | None = None,
        pairs: Pairs | None = None,
    ) -> None:
        self.model, self.scene, self.opening = model, scene, opening
        self.pairs = model.pairs(scene) if pairs is None else pairs
        n = model.robot.dof
        #: the robot's frames (K, n + 2, 4, 4) when given instead of the joints
        self.frames = None if frames is None else np.asarray(frames, dtype=float).reshape(-1, n + 2, 4, 4)
        if q is not None:
            self.q = np.asarray(q, dtype=float).reshape(-1, n)
        elif self.frames is not None:
            self.q = np.zeros((len(self.frames), n))
        else:
            raise ValueError("Measure needs the joints q or their frames")
        g = _geometry(model, scene, self.pairs)
        #: the carried objects' poses in the tool frame (C, 4, 4)
        self.carried_poses = g.carried_poses
        self.halves, self.radii = g.halves, g.radii
        self.fixed_T, self.fixed_h, self.fixed_r = g.fixed_poses, g.fixed_h, g.fixed_r
        self.boxes_ = g.boxes
        #: :func:`lowest_point_terms` of every moving shape
        self.low_terms = g.low_terms
        self.fixed_box = g.fixed_box
        K, S = len(self.q), len(self.halves)
        self.poses = np.empty((K, S, 4, 4))
        self.tool = np.empty((K, 4, 4))
        self._have = np.zeros(K, dtype=bool)

    def ensure(self, k: Indices) -> None:
        """Compute the shape poses of configurations ``k`` not yet computed."""
        need = np.unique(k[~self._have[k]])
        if len(need) == 0:
            return
        frames = self.model.robot.fk_frames(self.q[need]) if self.frames is None else self.frames[need]
        poses = self.model.poses_from_frames(frames, self.opening)
        tool = frames[:, -1]
        if len(self.carried_poses):
            poses = np.concatenate([poses, tool[:, None] @ self.carried_poses[None]], axis=1)
        self.poses[need] = poses
        self.tool[need] = tool
        self._have[need] = True

    def lower(self, k: Indices, p: Indices) -> Array:
        """Lower bounds of the signed distances of entries ``(k, p)``: the larger of
        :meth:`spheres` and :meth:`boxes`; for the table, the exact distance (a closed form, as
        cheap as a bound)."""
        out = self.spheres(k, p)
        m = self.pairs.type[p] == TABLE_PAIR
        if m.any():
            out[m] = self.exact(k[m], p[m])
        m = ~m
        if m.any():
            out[m] = np.maximum(out[m], self.boxes(k[m], p[m]))
        return out

    def table(self, k: Indices, p: Indices) -> Array:
        """The exact signed distances of table entries ``(k, p)``: the height of each shape's
        lowest point above the table (:func:`lowest_point_terms`)."""
        self.ensure(k)
        a = self.pairs.a[p]
        T = self.poses[k, a]
        z = T[:, 2, :3]  # the world z axis in the shape's frame
        e, rc, rs = self.low_terms
        side = np.sqrt(np.maximum(0.0, 1.0 - z[:, 2] * z[:, 2]))
        out: Array = T[:, 2, 3] - self.scene.table_z - (np.abs(z) * e[a]).sum(axis=-1) - rc[a] * side - rs[a]
        return out

    def spheres(self, k: Indices, p: Indices) -> Array:
        """The gap between the entries' bounding spheres (for the table: the lowest point of the
        bounding sphere's height above it): at most their distance."""
        self.ensure(k)
        pr = self.pairs
        t, a, b = pr.type[p], pr.a[p], pr.b[p]
        ca = self.poses[k, a, :3, 3]
        out = np.empty(len(p))
        m = t == SELF
        out[m] = np.linalg.norm(ca[m] - self.poses[k[m], b[m], :3, 3], axis=-1) - self.radii[a[m]] - self.radii[b[m]]
        m = t == FIXED
        out[m] = np.linalg.norm(ca[m] - self.fixed_T[b[m], :3, 3], axis=-1) - self.radii[a[m]] - self.fixed_r[b[m]]
        m = t == TABLE_PAIR
        out[m] = ca[m, 2] - self.scene.table_z - self.radii[a[m]]
        return out

    def boxes(self, k: Indices, p: Indices) -> Array:
        """The separating-axis gap of the entries' bounding boxes (:func:`box_gap`): at most their
        distance. Not for table pairs."""
        self.ensure(k)
        pr = self.pairs
        t, a, b = pr.type[p], pr.a[p], pr.b[p]
        out = np.full(len(p), -np.inf)
        m = t == SELF
        if m.any():
            out[m] = box_gap(self.poses[k[m], a[m]], self.boxes_[a[m]], self.poses[k[m], b[m]], self.boxes_[b[m]])
        m = t == FIXED
        if m.any():
            out[m] = box_gap(self.poses[k[m], a[m]], self.boxes_[a[m]], self.fixed_T[b[m]], self.fixed_box[b[m]])
        return out

    def exact(self, k: Indices, p: Indices) -> Array:
        """The exact signed distances (m) of entries ``(k, p)`` (for the table: :meth:`table`)."""
        t = self.pairs.type[p] == TABLE_PAIR
        if t.all():
            return self.table(k, p)
        if not t.any():
            return self.witness(k, p).distance
        out = np.empty(len(p))
        out[t] = self.table(k[t], p[t])
        out[~t] = self.witness(k[~t], p[~t]).distance
        return out

    def witness(self, k: Indices, p: Indices) -> Distance:
        """The exact signed distances and nearest points of entries ``(k, p)``."""
        from robokin.collision.distance import Distance, halfspace_distance, pair_distance

        self.ensure(k)
        pr = self.pairs
        d, pa, pb = np.empty(len(p)), np.empty((len(p), 3)), np.empty((len(p), 3))
        g = pr.group[p]
        for gid in np.unique(g):
            sel = np.nonzero(g == gid)[0]
            ka, kb, kind = pr.groups[int(gid)]
            kk, a, b = k[sel], pr.a[p[sel]], pr.b[p[sel]]
            Ta, ha = self.poses[kk, a], self.halves[a]
            if kind == SELF:
                r = pair_distance(ka, ha, Ta, kb, self.halves[b], self.poses[kk, b])
            elif kind == FIXED:
                r = pair_distance(ka, ha, Ta, kb, self.fixed_h[b], self.fixed_T[b])
            else:
                r = halfspace_distance(ka, ha, Ta, (0.0, 0.0, 1.0), self.scene.table_z)
            d[sel], pa[sel], pb[sel] = r.distance, r.point_a, r.point_b
        return Distance(d, pa, pb)

    def grid(self, threshold: float) -> tuple[Array, Array]:
        """Every pair at every configuration ``(K, P)``: exact where the bound is below
        ``threshold``, the bound elsewhere; and where it is exact."""
        K, P = len(self.q), self.pairs.count
        D, exact = np.empty((K, P)), np.zeros((K, P), dtype=bool)
        rows = max(1, GRID_ENTRIES // max(P, 1))
        for lo in range(0, K, rows):  # in blocks: bounded memory for long batches
            k = np.repeat(np.arange(lo, min(K, lo + rows)), P)
            p = np.tile(np.arange(P), len(k) // P)
            d = self.lower(k, p)
            near = threshold > d
            if near.any():
                d[near] = self.exact(k[near], p[near])
            D[lo : lo + rows], exact[lo : lo + rows] = d.reshape(-1, P), near.reshape(-1, P)
        return D, exact


def bounding_box(kinds: Array, halves: Array) -> Array:
    """``(S, 3)`` half extents of the box around each shape, in the shape's own frame."""
    out = np.array(halves, dtype=float).reshape(-1, 3).copy()
    r, h = out[:, 0].copy(), out[:, 1].copy()
    sphere, capsule, cylinder = kinds == "sphere", kinds == "capsule", kinds == "cylinder"
    out[sphere] = np.stack([r, r, r], axis=-1)[sphere]
    out[capsule] = np.stack([r, r, h + r], axis=-1)[capsule]
    out[cylinder] = np.stack([r, r, h], axis=-1)[cylinder]
    return out


def lowest_point_terms(kinds: Array, halves: Array) -> tuple[Array, Array, Array]:
    """Per shape, the terms of its lowest point's depth below its centre along a unit vector ``u``
    (the world's z in the shape's frame): ``sum_i |u_i| e_i + rc sqrt(1 - u_z^2) + rs``. A box
    has ``e`` = its half extents; a cylinder ``e = (0, 0, half length)`` and ``rc`` = its radius
    (the rim); a capsule the same ``e`` and ``rs`` = its radius; a sphere only ``rs``."""
    h = np.array(halves, dtype=float).reshape(-1, 3)
    e = np.zeros_like(h)
    rc, rs = np.zeros(len(h)), np.zeros(len(h))
    box, cyl, cap, sph = kinds == "box", kinds == "cylinder", kinds == "capsule", kinds == "sphere"
    e[box] = h[box]
    e[cyl | cap, 2] = h[cyl | cap, 1]
    rc[cyl] = h[cyl, 0]
    rs[cap | sph] = h[cap | sph, 0]
    return e, rc, rs


def box_gap(Ta: Array, ha: Array, Tb: Array, hb: Array) -> Array:
    """``(N,)``: the widest gap between two boxes (poses ``(N, 4, 4)``, half extents ``(N, 3)``)
    over the 15 separating axes (the faces of each, the cross products of their edges): at most
    their distance, and positive only when they are apart. Negative values mean nothing."""
    Ra, Rb = Ta[:, :3, :3], Tb[:, :3, :3]
    C = np.swapaxes(Ra, -1, -2) @ Rb  # C_ij = a_i . b_j
    d = Tb[:, :3, 3] - Ta[:, :3, 3]
    t = (Ra * d[:, :, None]).sum(axis=1)  # d in A's frame
    A = np.abs(C) + 1e-12
    gaps = [
        np.abs(t) - ha - (A * hb[:, None, :]).sum(axis=-1),  # A's faces
        np.abs((C * t[:, :, None]).sum(axis=1)) - (A * ha[:, :, None]).sum(axis=1) - hb,  # B's faces
    ]
    for i in range(3):  # the axes a_i x b_j, in A's frame (0 on component i)
        i1, i2 = (i + 1) % 3, (i + 2) % 3
        l1, l2 = -C[:, i2], C[:, i1]  # (N, 3 over j): components i1 and i2 of a_i x b_j
        norm = np.sqrt(l1 * l1 + l2 * l2)
        proj = np.abs(t[:, i1, None] * l1 + t[:, i2, None] * l2)
        ra = ha[:, i1, None] * np.abs(l1) + ha[:, i2, None] * np.abs(l2)
        # (a_i x b_j) . b_n = l1 C[i1, n] + l2 C[i2, n]
        LB = l1[:, :, None] * C[:, i1, None, :] + l2[:, :, None] * C[:, i2, None, :]
        rb = (np.abs(LB) * hb[:, None, :]).sum(axis=-1)
        ok = norm > 1e-6
        gaps.append(np.where(ok, (proj - ra - rb) / np.where(ok, norm, 1.0), -np.inf))
    out: Array = np.max(np.concatenate(gaps, axis=-1), axis=-1)
    return out
