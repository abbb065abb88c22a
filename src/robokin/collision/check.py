"""The collision check every planned motion passes before anything moves.

:func:`check_trajectory` decides as if the motion were sampled densely enough that no point of
any shape moves more than :func:`step` (at most 1 mm) between two checked configurations, using
each joint's lever arm (:attr:`~robokin.collision.model.CollisionModel.levers`), and every checked
pair (:mod:`robokin.collision.model`) measured at every sample; :func:`first_contact` reaches the
same decision with far fewer measurements. A pair closer than the margin at a sample is refused.

What that guarantees: between two samples each body moves at most ``s`` (the step), so the
distance of a pair changes by at most ``2 s`` over the interval and stays at least
``margin - s`` in it. With the default 5 mm margin and 1 mm steps, two bodies the check lets
pass never come closer than 4 mm; with any margin of at least the step, they never touch.
"""

from __future__ import annotations

import math
import threading
import time
import weakref
from collections.abc import Callable
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from robokin import accel
from robokin.collision.model import Clearances, clearances, witness
from robokin.collision.pairs import TABLE_PAIR, Indices, Measure, Pairs
from robokin.errors import CollisionError
from robokin.geometry import Array
from robokin.scene import TABLE, Scene

if TYPE_CHECKING:
    from robokin.ik.result import IKResult
    from robokin.model import Robot
    from robokin.motion.trajectory import Trajectory

#: the most (m) any point of the arm moves between two checked configurations
MAX_STEP = 0.001
#: the least: a margin below this is checked at this step (contact to within it)
MIN_STEP = 0.00025
#: configurations measured per batch (bounds the memory of a long move)
CHUNK = 4096


def step(margin: float) -> float:
    """The sampling step (m) for a clearance ``margin``: 1 mm, finer for margins under 1 mm."""
    return min(MAX_STEP, max(margin, MIN_STEP))


class Contact(NamedTuple):
    """The worst moment of the first pair that comes too close along a motion.

    ``distance`` is the signed distance (m; negative = depth) at ``time`` (s), where the tool was
    at ``tool`` (world, m); ``first`` is when the pair first came within the margin, with the
    tool at ``first_tool``.
    """

    a: str
    b: str
    distance: float
    time: float
    first: float
    tool: tuple[float, float, float]
    point: tuple[float, float, float]
    margin: float
    first_tool: tuple[float, float, float] = (math.nan, math.nan, math.nan)


def densify(robot: Robot, t: Array, q: Array, s: float) -> tuple[Array, Array]:
    """Times ``(M,)`` and joints ``(M, n)`` along the piecewise-linear ``q(t)`` ``(K, n)`` such that no
    point of any shape moves more than ``s`` (m) between consecutive samples."""
    if len(t) < 2:
        return t, q
    pieces = _pieces(robot, q, s)
    k = np.repeat(np.arange(len(t) - 1), pieces)
    first = np.cumsum(pieces) - pieces
    f = (np.arange(int(pieces.sum())) - first[k]) / pieces[k]
    tt = np.append(t[k] + f * (t[k + 1] - t[k]), t[-1])
    qq = np.concatenate([q[k] + f[:, None] * (q[k + 1] - q[k]), q[-1:]])
    return tt, qq


def _pieces(robot: Robot, q: Array, s: float) -> NDArray[np.int64]:
    """How many steps :func:`densify` cuts each piece of ``q`` ``(K, n)`` into ``(K - 1,)``."""
    if len(q) < 2:
        return np.zeros(0, dtype=np.int64)
    bound = robot.collision.step_bound(np.diff(q, axis=0))
    out: NDArray[np.int64] = np.maximum(1, np.ceil(bound / s)).astype(np.int64)
    return out


def measure(robot: Robot, q: Array, *, opening: float | None = None, scene: Scene | None = None) -> Clearances:
    """Every checked pair's signed distance at configurations ``q`` ``(K, n)``, exact wherever it is
    below the margin (plus a step)."""
    world = robot.world if scene is None else scene
    frames = robot.fk_frames(q)
    return clearances(robot.collision, world, frames, world.margin + step(world.margin), opening=opening)


def start_limits(d0: Array, margin: float, s: float) -> Array:
    """The least distance each pair may reach along a motion, from its (exact) distances ``d0`` at
    the start: the margin; a pair already within it may move away or keep its distance to within
    a step ``s``, not come closer."""
    out: Array = np.where(d0 < margin, d0 - s, margin)
    return out


#: each interval still in doubt is split into this many parts
SPLIT = 4


def first_contact(
    robot: Robot,
    t: Array,
    q: Array,
    *,
    opening: float | None = None,
    scene: Scene | None = None,
) -> Contact | None:
    """The first pair to come within the margin along ``q(t)`` (linear between samples), or None.

    The decision is that of measuring every pair at every configuration of :func:`densify` (no
    point moving more than :func:`step` between two), made with far fewer measurements. Each
    pair starts with the whole motion as one interval, and an interval is split (in
    :data:`SPLIT` parts) only while the pair may come within the margin in it: over an interval
    in which its two shapes move at most ``S`` (their lever arms times the joints' travel), a
    pair at distances ``d0`` and ``d1`` at the ends stays at least ``(d0 + d1 - S) / 2`` apart,
    and where that is at least the margin no configuration inside would have been refused.
    Distances are bounded cheaply (bounding spheres), and an end whose bound falls below the
    margin is bounded better (bounding boxes by separating axes), then measured exactly; the
    two ends of an interval that cannot be split are measured exactly. Intervals that begin
    after the earliest configuration already refused are dropped. The contact reported is that
    configuration's nearest pair, at its deepest over the stretch it stays within the margin
    (:func:`_deepest`).

    Two paths reach the same decision: the NumPy reference (level by level, :func:`_refine`) and
    the compiled kernels of the ``fast`` extra (pair by pair, :func:`_refine_fast`), chosen by
    :mod:`robokin.accel`.
    """
    fast = accel.enabled()
    start = time.perf_counter()
    try:
        return _first_contact(robot, t, q, opening, scene, fast)
    finally:
        if not fast:  # towards the automatic switch to the compiled kernels
            accel.spent(time.perf_counter() - start)


def _first_contact(
    robot: Robot, t: Array, q: Array, opening: float | None, scene: Scene | None, fast: bool
) -> Contact | None:
    world = robot.world if scene is None else scene
    model = robot.collision
    pairs = model.pairs(world)
    if pairs.count == 0:
        return None
    s = step(world.margin)
    t_, q_ = np.asarray(t, dtype=float), np.asarray(q, dtype=float)
    if fast:  # the same samples, expanded compiled, and the joints' travel with them
        tt, qq, travel = accel.kernels().densify(t_, q_, _pieces(robot, q_, s))
    else:
        tt, qq = densify(robot, t_, q_, s)
        travel = np.concatenate([np.zeros((1, robot.dof)), np.cumsum(np.abs(np.diff(qq, axis=0)), axis=0)])
    M, P = len(tt), pairs.count
    m = Measure(model, world, qq, opening=opening, pairs=pairs)
    # D is read only where tier > 0; tier: what D holds, 0 nothing, 1 spheres, 2 boxes, 3 exact
    if fast:  # pair-major (P, M), seen as (M, P), in memory kept from call to call (fresh pages
        # cost more than the check itself): the compiled refinement runs pair by pair
        D = _scratch("D", (P, M), np.float64).T
        tier = _scratch("tier", (P, M), np.int8).T
        tier[...] = 0
    else:
        D, tier = np.empty((M, P)), np.zeros((M, P), dtype=np.int8)
    table = pairs.type == TABLE_PAIR

    def measure(k: Indices, p: Indices, level: int) -> None:
        """Bring entries (k, p) up to ``level``: 1 bounding spheres, 2 bounding boxes, 3 exact."""
        low = tier[k, p] < level
        k, p = k[low], p[low]
        if not len(k):
            return
        t = table[p]  # the table's distance is a closed form: exact at once
        if t.any():
            D[k[t], p[t]], tier[k[t], p[t]] = m.table(k[t], p[t]), 3
            k, p = k[~t], p[~t]
        if level == 1:
            D[k, p], tier[k, p] = m.spheres(k, p), 1
        elif level == 2:
            D[k, p], tier[k, p] = np.maximum(D[k, p], m.boxes(k, p)), 2
        else:
            D[k, p], tier[k, p] = m.exact(k, p), 3

    if fast:
        limit, first = _refine_fast(m, D, tier, travel, world.margin, s)
    else:
        limit, first = _refine(m, D, tier, travel, world.margin, s, measure)
    if first == M:
        return None
    # every pair at that configuration, exactly where close: the nearest one within its limit
    p_all = np.arange(P)
    row = np.full(P, first)
    measure(row, p_all, 1)
    for level in (2, 3):
        close = D[first] < limit
        measure(row[close], p_all[close], level)
    at = np.nonzero((tier[first] == 3) & (D[first] < limit))[0]
    p = int(at[np.argmin(D[first, at])])
    k, depth, point = _deepest(m, p, first, float(limit[p]), M)
    m.ensure(np.array([first]))
    tool, start = m.tool[k, :3, 3], m.tool[first, :3, 3]
    a, b = pairs.names[p]
    return Contact(
        a,
        b,
        depth,
        float(tt[k]),
        float(tt[first]),
        (float(tool[0]), float(tool[1]), float(tool[2])),
        (float(point[0]), float(point[1]), float(point[2])),
        world.margin,
        (float(start[0]), float(start[1]), float(start[2])),
    )


def _refine(
    m: Measure,
    D: Array,
    tier: NDArray[np.int8],
    travel: Array,
    margin: float,
    s: float,
    measure: Callable[[Indices, Indices, int], None],
) -> tuple[Array, int]:
    """The NumPy refinement of :func:`first_contact`: each pair's least allowed distance and the
    earliest configuration refused (``M`` when none)."""
    M, P = D.shape
    pairs = m.pairs
    # the start: a pair already within the margin may keep its distance, not come closer by a step
    p_all = np.arange(P)
    k0 = np.zeros(P, dtype=int)
    measure(k0, p_all, 1)
    for level in (2, 3):
        close = D[0] < margin + s
        measure(k0[close], p_all[close], level)
    limit = start_limits(D[0], margin, s) if M > 1 else np.full(P, margin)
    first = M  # the earliest configuration known to be refused
    if M == 1:
        if (D[0] < limit).any():
            first = 0
        i0 = i1 = ip = np.zeros(0, dtype=int)
    else:  # the whole motion is the first interval of every pair
        measure(np.full(P, M - 1), p_all, 1)
        i0, i1, ip = np.zeros(P, dtype=int), np.full(P, M - 1), p_all
    while len(ip):
        # how far the pair's two shapes move (m) over each interval, at most
        sweep = ((travel[i1] - travel[i0]) * pairs.levers[ip]).sum(axis=-1)
        unsure = (D[i0, ip] + D[i1, ip] - sweep) / 2.0 < limit[ip]
        for level in (2, 3):  # an end whose bound is below its limit: bound it better
            low = [unsure & (tier[e, ip] < level) & (D[e, ip] < limit[ip]) for e in (i0, i1)]
            if low[0].any() or low[1].any():
                measure(np.concatenate([i0[low[0]], i1[low[1]]]), np.concatenate([ip[low[0]], ip[low[1]]]), level)
                unsure = (D[i0, ip] + D[i1, ip] - sweep) / 2.0 < limit[ip]
        last = unsure & (i1 - i0 == 1)
        if last.any():  # finest: both ends are checked configurations, measured exactly
            for k in (i0[last], i1[last]):
                measure(k, ip[last], 3)
        for k in (i0, i1):  # an end measured exactly within its limit is refused
            hit = (tier[k, ip] == 3) & (D[k, ip] < limit[ip])
            if hit.any():
                first = min(first, int(k[hit].min()))
        # only what comes before the first refusal matters
        go = unsure & ~last & (i0 < first)
        i0, i1, ip = i0[go], i1[go], ip[go]
        # split each interval into up to SPLIT parts (fewer levels: fewer, larger measurements)
        span = i1 - i0
        parts = np.minimum(SPLIT, span)
        j = np.arange(int(parts.sum())) - np.repeat(np.cumsum(parts) - parts, parts)  # 0 .. parts-1
        lo = np.repeat(i0, parts) + (np.repeat(span, parts) * j) // np.repeat(parts, parts)
        hi = np.append(lo[1:], 0)
        ends = np.cumsum(parts) - 1
        hi[ends] = i1
        ip = np.repeat(ip, parts)
        measure(lo[j > 0], ip[j > 0], 1)
        i0, i1 = lo, hi
    return limit, first


def _refine_fast(
    m: Measure, D: Array, tier: NDArray[np.int8], travel: Array, margin: float, s: float
) -> tuple[Array, int]:
    """:func:`_refine` by the compiled kernels (:mod:`robokin.collision._numba`): the same limits
    and the same configuration; exact distances still by :meth:`Measure.exact`, asked for in rounds."""
    nb = accel.kernels()
    M, P = D.shape
    pr = m.pairs
    args = _fast_args(m)

    def exact(req: Indices, cols: int) -> None:
        if len(req):
            key = np.unique(req[:, 0] * P + req[:, 1]) if cols == 2 else req
            k, p = (key // P, key % P) if cols == 2 else (np.zeros(len(req), dtype=np.int64), req)
            D[k, p], tier[k, p] = m.exact(k, p), 3

    DT, tierT = D.T, tier.T  # (P, M), C-contiguous
    work = np.stack([np.zeros(P, dtype=np.int64), np.full(P, M - 1, dtype=np.int64), np.arange(P, dtype=np.int64)], 1)
    limit = np.full(P, margin)

    def run(row: int, threshold: float = -np.inf) -> tuple[int, Array, int]:
        first, out, n, req, nr = nb.refine(
            work, P, M, SPLIT, DT, tierT, travel, pr.levers, limit, row, threshold, m.q, *args
        )
        exact(req[:nr, :2], 2)
        return int(first), out, int(n)

    run(0, margin + s)
    limit = start_limits(D[0], margin, s) if M > 1 else limit
    if M == 1:
        return limit, 0 if (D[0] < limit).any() else M
    run(M - 1)
    first, n = M, P
    while n:
        first, work, n, req, nr = nb.refine(
            work, n, first, SPLIT, DT, tierT, travel, pr.levers, limit, -1, 0.0, m.q, *args
        )
        exact(req[:nr, :2], 2)
    return limit, first


_SCRATCH = threading.local()
#: the most memory (bytes) one scratch buffer keeps between calls
SCRATCH_BYTES = 16 * 2**20


def _scratch(name: str, shape: tuple[int, ...], dtype: type[np.generic]) -> NDArray[Any]:
    """A C-contiguous ``shape`` array of this thread's memory named ``name``, uninitialised, kept
    for the next call (grown as needed) up to :data:`SCRATCH_BYTES`: the compiled check's buffers,
    a few MB for a 2 s move, whose first touch (page faults) would cost more than the refinement.
    Longer motions get fresh arrays, not kept."""
    size = math.prod(shape)
    if size * np.dtype(dtype).itemsize > SCRATCH_BYTES:
        return np.empty(shape, dtype=dtype)
    flat = getattr(_SCRATCH, name, None)
    if flat is None or flat.size < size or flat.dtype != dtype:
        grown = max(size, int(1.5 * (0 if flat is None else flat.size)))
        flat = np.empty(min(grown, SCRATCH_BYTES // np.dtype(dtype).itemsize), dtype=dtype)
        setattr(_SCRATCH, name, flat)
    out: NDArray[Any] = flat[:size].reshape(shape)
    return out


def _fast_args(m: Measure) -> tuple[object, ...]:
    """What the compiled kernels read after ``q``: the chain, the shapes, their own frame buffers
    (filled lazily) and the world (see :func:`robokin.collision._numba.refine`)."""
    per_pairs = _STATIC.setdefault(m.pairs, {})
    static = per_pairs.get(m.opening)
    if static is None:
        static = per_pairs[m.opening] = _static_args(m)
    chain_args, shapes, world = static
    n = m.model.robot.dof
    K = len(m.q)
    S = len(m.halves)
    have = _scratch("have", (3, K), np.bool_)
    have[...] = False
    buf = (
        _scratch("frames", (K, n + 4, 4, 4), np.float64),
        have[0],
        np.empty((2, 4, 4)),
        _scratch("centres", (K, S, 3), np.float64),
        have[1],
        _scratch("poses", (K, S, 4, 4), np.float64),
        have[2],
    )
    return chain_args, shapes, buf, world


#: per pair set (a robot and a scene), per opening: the kernels' constant arguments
_STATIC: weakref.WeakKeyDictionary[Pairs, dict[float | None, tuple[object, object, object]]] = (
    weakref.WeakKeyDictionary()
)


def _static_args(m: Measure) -> tuple[object, object, object]:
    """The chain, the shapes and the world as the kernels take them (:func:`_fast_args`)."""
    model, pr = m.model, m.pairs
    codes = accel.kernels().KIND_CODES
    chain = model.robot.chain
    n = chain.dof
    chain_args = (
        np.ascontiguousarray(chain.base, dtype=float),
        np.array([j.origin for j in chain.joints], dtype=float).reshape(n, 4, 4),
        np.array([j.axis for j in chain.joints], dtype=float).reshape(n, 3),
        np.array([j.kind == "prismatic" for j in chain.joints], dtype=np.bool_),
        np.ascontiguousarray(chain.tool, dtype=float),
    )
    f = model.frame_index
    w = model.default_opening() if m.opening is None else float(m.opening)
    shape_frame = np.where(f == -1, n + 2, np.where(f == -2, n + 3, f)).astype(np.int64)
    shapes = (w, shape_frame, np.ascontiguousarray(model.local_poses), np.ascontiguousarray(m.carried_poses))
    e, rc, rs = m.low_terms
    geo = np.concatenate([m.radii[:, None], e, rc[:, None], rs[:, None]], axis=1)
    world = (
        np.stack([pr.type, pr.a, pr.b], axis=1).astype(np.int64),
        geo,
        np.ascontiguousarray(m.boxes_),
        np.ascontiguousarray(m.fixed_T),
        np.asarray(m.fixed_r, dtype=float),
        np.ascontiguousarray(m.fixed_box),
        float(m.scene.table_z),
        np.array([codes[s.kind] for s in (*model.shapes, *m.scene.carried)], dtype=np.int64),
        np.array([codes[s.kind] for s in m.scene.fixed], dtype=np.int64).reshape(-1),
    )
    return chain_args, shapes, world


#: the worst moment of a refused pair is looked for at every this many configurations, then refined
SCAN_STRIDE = 16


def _deepest(m: Measure, p: int, first: int, limit: float, M: int) -> tuple[int, float, Array]:
    """The configuration where pair ``p`` is deepest (nearest) over its stretch within ``limit``
    from ``first``: every :data:`SCAN_STRIDE`-th configuration, then each one around the best;
    and there the pair's signed distance and the point of its first shape nearest the second."""
    c = SCAN_STRIDE
    best_k, best_d = first, math.inf
    lo = first
    while lo < M:
        kk = np.arange(lo, min(M, lo + CHUNK * c), c)
        d = m.exact(kk, np.full(len(kk), p))
        out = np.nonzero(d >= limit)[0]
        seg = d if len(out) == 0 else d[: int(out[0])]
        if len(seg) and seg.min() < best_d:
            best_k, best_d = int(kk[int(np.argmin(seg))]), float(seg.min())
        if len(out):
            break
        lo = int(kk[-1]) + c
    kk = np.arange(max(first, best_k - c + 1), min(M, best_k + c))
    w = m.witness(kk, np.full(len(kk), p))
    i = int(np.argmin(w.distance))
    return int(kk[i]), float(w.distance[i]), w.point_a[i]


def closeness(a: str, b: str, distance: float, margin: float, *, terse: bool = False) -> str:
    """How close ``a`` comes to ``b``: "finger_left would go 3.2 mm into the table", "servo4 would
    pass 2.1 mm from mug, inside the 5 mm clearance margin"; ``terse`` drops "would go"/"would
    pass" ("finger_left 3.2 mm into the table") for tables."""
    other = "the table" if b == TABLE else b
    mm = 1000.0
    if distance < 0.0:
        return f"{a} {'' if terse else 'would go '}{-distance * mm:.1f} mm into {other}"
    if terse:
        return f"{a} {distance * mm:.1f} mm from {other} (margin {margin * mm:g} mm)"
    return f"{a} would pass {distance * mm:.1f} mm from {other}, inside the {margin * mm:g} mm clearance margin"


def _mm(p: tuple[float, float, float]) -> str:
    return f"({p[0] * 1000:.1f}, {p[1] * 1000:.1f}, {p[2] * 1000:.1f}) mm"


def contact_text(c: Contact, duration: float | None = None) -> str:
    """One sentence: which two bodies, how deep (or how close), when and where the tool was."""
    where = _mm(c.tool)
    what = closeness(c.a, c.b, c.distance, c.margin)
    if math.isnan(c.time):
        return f"{what} there, with the tool at {where}"
    when = f"{c.time:.2f} s" if duration is None else f"{c.time:.2f} s of the {duration:.2f} s move"
    first = f" (first within the margin at {c.first:.2f} s)" if c.first < c.time - 0.005 else ""
    return f"{what} at {when}{first}, with the tool at {where}"


def blocked_line_error(c: Contact) -> CollisionError:
    """For a Cartesian line whose dense path (``time`` = the fraction along it) comes too close:
    where along the line it is first blocked, and how deep it would go."""
    at = _mm(c.first_tool)
    what = closeness(c.a, c.b, c.distance, c.margin)
    deepest = "" if c.time - c.first < 0.005 else f" by {c.time * 100:.0f}% along it"
    return CollisionError(
        f"the line is blocked {c.first * 100:.0f}% along it, with the tool at {at}: {what}{deepest}",
        a=c.a,
        b=c.b,
        time=math.nan,
        tool=c.first_tool,
        distance=c.distance,
        margin=c.margin,
    )


def collision_error(
    c: Contact, duration: float | None = None, prefix: str = "collision: ", *, predicted: bool = False
) -> CollisionError:
    return CollisionError(
        prefix + contact_text(c, duration),
        a=c.a,
        b=c.b,
        time=c.time,
        tool=c.tool,
        distance=c.distance,
        margin=c.margin,
        predicted=predicted,
    )


#: how a refusal on the servos' predicted path begins (:func:`check_trajectory`)
PREDICTED = "collision: the plan clears everything, but its servos would carry the arm behind it (their sag and lag): "


def check_trajectory(
    robot: Robot,
    traj: Trajectory,
    *,
    opening: float | None = None,
    scene: Scene | None = None,
    predicted: bool = False,
) -> None:
    """Raise :class:`~robokin.errors.CollisionError` when any checked pair comes within the margin
    anywhere along ``traj`` (see the module docstring for what is guaranteed between samples);
    ``predicted``: ``traj`` is where the servos would carry the arm along a plan
    (:func:`robokin.motion.torque.predicted_path`), and the refusal says so."""
    t = np.asarray(traj.t, dtype=float)
    c = first_contact(robot, t, np.asarray(traj.q, dtype=float), opening=opening, scene=scene)
    if c is not None:
        duration = float(t[-1]) if len(t) > 1 else None
        raise collision_error(c, duration, PREDICTED if predicted else "collision: ", predicted=predicted)


def check_configuration(robot: Robot, q: object, *, opening: float | None = None, scene: Scene | None = None) -> None:
    """Raise :class:`~robokin.errors.CollisionError` when the arm at ``q`` ``(n,)`` is within the margin
    of something."""
    qq = np.asarray(q, dtype=float).reshape(1, -1)
    c = first_contact(robot, np.zeros(1), qq, opening=opening, scene=scene)
    if c is not None:
        raise collision_error(c._replace(time=math.nan, first=math.nan))


def check_opening(robot: Robot, q: object, now: float, new: float, *, scene: Scene | None = None) -> None:
    """Raise :class:`~robokin.errors.CollisionError` when opening the gripper from ``now`` to ``new``
    (m) at joints ``q`` would push a finger within the margin of something it was not already
    that close to (closing on an object is the gripper's job, and never refused)."""
    if new <= now:
        return
    world = robot.world if scene is None else scene
    model = robot.collision
    pairs = model.pairs(world)
    if pairs.count == 0:
        return
    frames = robot.fk_frames(np.asarray(q, dtype=float).reshape(1, -1))
    threshold = world.margin + step(world.margin)
    # the fingers sweep from now to new: check the openings in between at the step
    openings = np.linspace(now, new, max(2, int(np.ceil((new - now) / 2.0 / step(world.margin))) + 1))
    d0 = clearances(model, world, frames, threshold, opening=now, pairs=pairs).distance[0]
    limit = start_limits(d0, world.margin, step(world.margin))
    for w in openings[1:]:
        d = clearances(model, world, frames, threshold, opening=float(w), pairs=pairs).distance[0]
        bad = d < limit
        if bad.any():
            p = int(np.argmin(np.where(bad, d, np.inf)))
            a, b = pairs.names[p]
            hit = witness(model, world, frames[0], p, opening=float(w))
            depth = float(hit.distance)
            tool = frames[0, -1, :3, 3]
            raise CollisionError(
                f"collision: opening the gripper to {w * 1000:.1f} mm, {closeness(a, b, depth, world.margin)}; "
                f"it stays at {now * 1000:.1f} mm",
                a=a,
                b=b,
                time=math.nan,
                tool=(float(tool[0]), float(tool[1]), float(tool[2])),
                distance=depth,
                margin=world.margin,
            )


def in_collision(
    robot: Robot, q: object, *, opening: float | None = None, scene: Scene | None = None
) -> NDArray[np.bool_]:
    """``(...)`` bool: whether each configuration ``q`` ``(..., n)`` is within the margin of something."""
    qq = np.asarray(q, dtype=float)
    flat = qq.reshape(-1, robot.dof)
    world = robot.world if scene is None else scene
    if robot.collision.pairs(world).count == 0:
        return np.zeros(qq.shape[:-1], dtype=bool)
    d = measure(robot, flat, opening=opening, scene=world).distance
    out: NDArray[np.bool_] = np.asarray((d < world.margin).any(axis=-1)).reshape(qq.shape[:-1])
    return out


#: what :func:`collision_note` adds when the arm is clear at a configuration but not where it settles
SETTLED = " where its servos' sag settles it"


def collision_note(
    robot: Robot,
    q: object,
    *,
    opening: float | None = None,
    scene: Scene | None = None,
    rest: Callable[[Array], Array | None] | None = None,
) -> str | None:
    """For one configuration: None if clear, else "finger_left 3.2 mm into the table"-like words.
    ``rest(q)``: where the arm settles while its servos hold ``q`` (None: on ``q``); the way from
    ``q`` to it is checked too (:func:`robokin.motion.torque.rest_configuration`)."""
    qq = np.asarray(q, dtype=float).reshape(1, -1)
    c = first_contact(robot, np.zeros(1), qq, opening=opening, scene=scene)
    if c is None and rest is not None:
        settled = rest(qq[0])
        if settled is not None:
            c = first_contact(robot, np.array([0.0, 1.0]), np.stack([qq[0], settled]), opening=opening, scene=scene)
            if c is not None:
                return closeness(c.a, c.b, c.distance, c.margin, terse=True) + SETTLED
    if c is None:
        return None
    return closeness(c.a, c.b, c.distance, c.margin, terse=True)


def collision_free(
    robot: Robot,
    ik: IKResult,
    near: object,
    *,
    opening: float | None = None,
    scene: Scene | None = None,
    rest: Callable[[Array], Array | None] | None = None,
) -> IKResult:
    """``ik`` with each solution flagged when it collides (or, given ``rest``, where the arm settles
    holding it: :func:`collision_note`), and ``best`` the solution within limits and clear of
    everything nearest ``near`` (``blocked`` and a reason when every one collides)."""
    cands = ik.candidates
    if not cands:
        return ik
    notes = [collision_note(robot, q, opening=opening, scene=scene, rest=rest) for q, _, _ in cands]
    return ik.with_collisions(notes, np.asarray(near, dtype=float).reshape(-1).tolist())
