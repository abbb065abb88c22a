"""The robot's collision model: where each of its shapes is at a configuration, and which pairs of
shapes (with each other, the obstacles and the table) a check measures.

Rigid bodies: the base (0), the link each joint moves (1..n; the tool is fixed to the last one),
and, with a gripper, the two fingers (n + 1, n + 2), children of the last link. Shapes on the same
body, on a parent and its child, or on the two fingers are never checked against each other: they
touch by construction (a servo and the bracket it turns). The robot file's ``[collision] allow``
and the scene's ``allow`` name more pairs that may touch. Everything else is checked.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np

from robokin.geometry import Array
from robokin.scene import TABLE, Scene
from robokin.shapes import BASE, FINGER_LEFT, FINGER_RIGHT, TOOL, Shape

if TYPE_CHECKING:
    from robokin.collision.distance import Distance
    from robokin.model import Robot

#: frame indices standing for the finger frames (fk_frames has no such frames)
_LEFT, _RIGHT = -1, -2
_FLIP = np.diag([1.0, -1.0, -1.0, 1.0])  # Rx(pi)


@dataclass(frozen=True, eq=False)
class Pairs:
    """The pairs a check measures, grouped by kind so each group is one vectorised call.

    ``moving`` are the robot's shapes followed by the objects the tool carries; ``fixed`` the
    obstacles in the world. Pair ``p`` is ``names[p] = (a, b)``; ``groups`` maps a kind pair to the
    ``(pair index, index of a in moving, index of b in moving or fixed, b is fixed)`` arrays.
    """

    names: tuple[tuple[str, str], ...]
    self_groups: tuple[tuple[str, str, Array, Array, Array], ...]
    fixed_groups: tuple[tuple[str, str, Array, Array, Array], ...]
    table_groups: tuple[tuple[str, Array, Array], ...]
    table_z: float

    @property
    def count(self) -> int:
        return len(self.names)


@dataclass(frozen=True, eq=False)
class CollisionModel:
    """Where a robot's shapes are, built once per robot (:attr:`robokin.model.Robot.collision`)."""

    robot: Robot

    @cached_property
    def shapes(self) -> tuple[Shape, ...]:
        """The robot's shapes, or for a robot file without any, :func:`stick_shapes`."""
        return self.robot.shapes or stick_shapes(self.robot)

    @property
    def sticks(self) -> bool:
        """Whether :attr:`shapes` are the stand-in capsules of a robot without shapes."""
        return not self.robot.shapes

    @cached_property
    def _frames(self) -> Array:
        n = self.robot.dof
        index = {BASE: 0, TOOL: n + 1, FINGER_LEFT: _LEFT, FINGER_RIGHT: _RIGHT}
        index.update({name: i + 1 for i, name in enumerate(self.robot.joint_names)})
        return np.array([index[s.link] for s in self.shapes], dtype=int)

    @cached_property
    def bodies(self) -> Array:
        """The rigid body of each shape (see the module docstring)."""
        n = self.robot.dof
        f = self._frames
        return np.where(f == _LEFT, n + 1, np.where(f == _RIGHT, n + 2, np.minimum(f, n)))

    @cached_property
    def _local(self) -> Array:
        return np.array([s.pose for s in self.shapes]).reshape(-1, 4, 4)

    @cached_property
    def halves(self) -> Array:
        return np.array([s.half for s in self.shapes]).reshape(-1, 3)

    @cached_property
    def radii(self) -> Array:
        return np.array([s.radius for s in self.shapes])

    def finger_frames(self, tool: Array, opening: float) -> tuple[Array, Array]:
        """``T_world_finger_left`` and ``T_world_finger_right`` from ``T_world_tool`` (..., 4, 4)."""
        left = np.eye(4)
        left[1, 3] = opening / 2.0
        right = np.eye(4)
        right[1, 3] = -opening / 2.0
        return tool @ left, tool @ right @ _FLIP

    def default_opening(self) -> float:
        """The opening a check assumes when none is given: fully open (the widest the fingers take)."""
        g = self.robot.gripper
        return 0.0 if g is None else 2.0 * (g.upper - g.lower)

    def world_poses(self, q: object, opening: float | None = None) -> Array:
        """``T_world_shape`` of every shape ``(..., S, 4, 4)`` at joints ``q`` ``(..., n)`` and the
        gripper ``opening`` (m; default fully open)."""
        frames = self.robot.fk_frames(q)
        return self.poses_from_frames(frames, opening)

    def poses_from_frames(self, frames: Array, opening: float | None = None) -> Array:
        """:meth:`world_poses` from ``robot.fk_frames(q)`` ``(..., n + 2, 4, 4)``."""
        w = self.default_opening() if opening is None else float(opening)
        f = self._frames
        tool = frames[..., -1, :, :]
        left, right = self.finger_frames(tool, w)
        src = frames[..., np.maximum(f, 0), :, :]
        src = np.where((f == _LEFT)[:, None, None], left[..., None, :, :], src)
        src = np.where((f == _RIGHT)[:, None, None], right[..., None, :, :], src)
        out: Array = src @ self._local
        return out

    @cached_property
    def levers(self) -> Array:
        """``(n,)``: how far (m) a point of any shape moves at most per radian (or metre) of each joint.

        A revolute joint ``j`` moves the bodies after it by turning them about its axis, so a point
        moves at most its distance from joint ``j``'s origin per radian; that distance is at most
        the offsets of the later joints, the tool's, the shape's own offset and radius (and the
        finger travel). A prismatic joint moves them one metre per metre.
        """
        chain = self.robot.chain
        n = chain.dof
        offsets = [float(np.linalg.norm(j.origin[:3, 3])) for j in chain.joints] + [
            float(np.linalg.norm(chain.tool[:3, 3]))
        ]
        travel = [max(abs(j.lower), abs(j.upper)) if j.kind == "prismatic" else 0.0 for j in chain.joints]
        finger = self.default_opening() / 2.0
        out = np.zeros(n)
        f = self._frames
        for s, frame, local in zip(self.shapes, f, self._local, strict=True):
            extra = float(np.linalg.norm(local[:3, 3])) + s.radius
            last = n + 1 if frame < 0 else int(frame)  # fingers ride on the tool
            if frame < 0:
                extra += finger
            for j in range(min(last, n)):
                if chain.joints[j].kind == "prismatic":
                    out[j] = max(out[j], 1.0)
                    continue
                # from joint j's origin (frame j + 1) out to this shape's frame
                r = sum(offsets[k] for k in range(j + 1, last)) + sum(travel[j + 1 : last]) + extra
                out[j] = max(out[j], r)
        return out

    def step_bound(self, dq: Array) -> Array:
        """How far (m) any point of any shape can move when the joints change by ``dq`` ``(..., n)``."""
        out: Array = np.abs(dq) @ self.levers
        return out

    # ------------------------------------------------------------------ pairs
    def pairs(self, scene: Scene) -> Pairs:
        """The pairs a check of ``scene`` measures (see the module docstring)."""
        return _pairs(self, scene)


#: the radius (m) of the stand-in capsules of a robot whose file gives no shapes
STICK_RADIUS = 0.01


def stick_shapes(robot: Robot) -> tuple[Shape, ...]:
    """Stand-ins for a robot without collision shapes: a capsule of radius :data:`STICK_RADIUS`
    along each link, from each joint's origin to the next one's (the last to the tool point), on
    the link that joint moves. Enough to keep the arm off the table and out of obstacles; the
    real arm is thicker, so give its shapes in its robot file (``docs/robot-files.md``)."""
    chain = robot.chain
    ends = [j.origin[:3, 3] for j in chain.joints[1:]] + [chain.tool[:3, 3]]
    out: list[Shape] = []
    for joint, end in zip(chain.joints, ends, strict=True):
        length = float(np.linalg.norm(end))
        if length < 1e-6:
            continue
        z = end / length
        x = np.cross(z, [1.0, 0.0, 0.0] if abs(z[0]) < 0.9 else [0.0, 1.0, 0.0])
        x /= np.linalg.norm(x)
        T = np.eye(4)
        T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = x, np.cross(z, x), z, end / 2.0
        out.append(
            Shape(
                "capsule",
                np.array([STICK_RADIUS, length / 2.0, 0.0]),
                T,
                joint.name,
                f"link_{joint.name}",
                "stand-in: no shapes in the robot file",
            )
        )
    return tuple(out)


def _adjacent(a: int, b: int, n: int) -> bool:
    if a == b:
        return True
    lo, hi = min(a, b), max(a, b)
    if hi <= n:
        return hi - lo == 1
    # fingers: children of body n, siblings of each other
    return lo == n or lo > n


def _allowed(robot: Robot, scene: Scene, a: str, b: str) -> bool:
    for x, y, *_ in robot.allowed_pairs:
        if {x, y} == {a, b}:
            return True
    return scene.allows(a, b)


def _group(
    rows: Sequence[tuple[str, str, int, int, int]],
) -> tuple[tuple[str, str, Array, Array, Array], ...]:
    out: dict[tuple[str, str], list[tuple[int, int, int]]] = {}
    for ka, kb, p, i, j in rows:
        out.setdefault((ka, kb), []).append((p, i, j))
    return tuple(
        (ka, kb, np.array([r[0] for r in v]), np.array([r[1] for r in v]), np.array([r[2] for r in v]))
        for (ka, kb), v in out.items()
    )


def _pairs(model: CollisionModel, scene: Scene) -> Pairs:
    robot = model.robot
    n = robot.dof
    moving = list(model.shapes) + list(scene.carried)
    bodies = list(model.bodies) + [n] * len(scene.carried)
    names: list[tuple[str, str]] = []
    self_rows: list[tuple[str, str, int, int, int]] = []
    for i, a in enumerate(moving):
        for j in range(i + 1, len(moving)):
            b = moving[j]
            if _adjacent(int(bodies[i]), int(bodies[j]), n) or _allowed(robot, scene, a.name, b.name):
                continue
            self_rows.append((a.kind, b.kind, len(names), i, j))
            names.append((a.name, b.name))
    fixed_rows: list[tuple[str, str, int, int, int]] = []
    for i, a in enumerate(moving):
        for j, b in enumerate(scene.fixed):
            if _allowed(robot, scene, a.name, b.name):
                continue
            fixed_rows.append((a.kind, b.kind, len(names), i, j))
            names.append((a.name, b.name))
    table: dict[str, list[tuple[int, int]]] = {}
    if scene.table:
        for i, a in enumerate(moving):
            if (i < len(model.shapes) and int(bodies[i]) == 0) or _allowed(robot, scene, a.name, TABLE):
                continue  # the base stands on the table
            table.setdefault(a.kind, []).append((len(names), i))
            names.append((a.name, TABLE))
    table_groups = tuple((k, np.array([r[0] for r in v]), np.array([r[1] for r in v])) for k, v in table.items())
    return Pairs(tuple(names), _group(self_rows), _group(fixed_rows), table_groups, scene.table_z)


@dataclass(frozen=True, eq=False)
class Clearances:
    """Signed distances of every pair at every configuration (``(..., P)``, m).

    Where the bounding spheres alone show a pair farther apart than ``threshold`` the value is
    that lower bound (``exact`` is False there); everywhere else it is the exact signed distance.
    """

    distance: Array
    exact: Array
    pairs: Pairs


def clearances(
    model: CollisionModel,
    scene: Scene,
    frames: Array,
    threshold: float,
    *,
    opening: float | None = None,
    pairs: Pairs | None = None,
) -> Clearances:
    """Signed distances ``(K, P)`` of ``pairs`` (default: all of ``scene``'s) at the robot frames
    ``(K, n + 2, 4, 4)`` (``robot.fk_frames(q)``), exact wherever they may be below ``threshold`` (m)."""
    from robokin.collision.distance import halfspace_distance, pair_distance

    pairs = model.pairs(scene) if pairs is None else pairs
    poses = model.poses_from_frames(frames, opening)
    K = poses.shape[0]
    carried = scene.carried
    if carried:
        extra = frames[:, -1][:, None] @ np.array([s.pose for s in carried])[None]
        poses = np.concatenate([poses, extra], axis=1)
    halves = np.concatenate([model.halves, np.array([s.half for s in carried]).reshape(-1, 3)])
    radii = np.concatenate([model.radii, np.array([s.radius for s in carried])])
    fixed = scene.fixed
    fixed_T = np.array([s.pose for s in fixed]).reshape(-1, 4, 4)
    fixed_h = np.array([s.half for s in fixed]).reshape(-1, 3)
    fixed_r = np.array([s.radius for s in fixed])
    D = np.full((K, pairs.count), np.inf)
    exact = np.zeros((K, pairs.count), dtype=bool)
    centres = poses[..., :3, 3]
    for ka, kb, p, i, j in pairs.self_groups:
        lb = np.linalg.norm(centres[:, i] - centres[:, j], axis=-1) - radii[i] - radii[j]
        k, c = _near(D, p, lb, threshold)
        if len(k):
            d = pair_distance(ka, halves[i[c]], poses[k, i[c]], kb, halves[j[c]], poses[k, j[c]])
            D[k, p[c]], exact[k, p[c]] = d.distance, True
    for ka, kb, p, i, j in pairs.fixed_groups:
        lb = np.linalg.norm(centres[:, i] - fixed_T[j, :3, 3][None], axis=-1) - radii[i] - fixed_r[j]
        k, c = _near(D, p, lb, threshold)
        if len(k):
            d = pair_distance(ka, halves[i[c]], poses[k, i[c]], kb, fixed_h[j[c]], fixed_T[j[c]])
            D[k, p[c]], exact[k, p[c]] = d.distance, True
    for kind, p, i in pairs.table_groups:
        lb = centres[:, i, 2] - pairs.table_z - radii[i]
        k, c = _near(D, p, lb, threshold)
        if len(k):
            d = halfspace_distance(kind, halves[i[c]], poses[k, i[c]], (0.0, 0.0, 1.0), pairs.table_z)
            D[k, p[c]], exact[k, p[c]] = d.distance, True
    return Clearances(D, exact, pairs)


def witness(model: CollisionModel, scene: Scene, frames: Array, pair: int, *, opening: float | None = None) -> Distance:
    """The exact distance and nearest points of one pair at one configuration (frames ``(n + 2, 4, 4)``)."""
    from robokin.collision.distance import halfspace_distance, pair_distance

    pairs = model.pairs(scene)
    poses = model.poses_from_frames(frames, opening)
    carried = scene.carried
    moving = list(model.shapes) + list(carried)
    if carried:
        poses = np.concatenate([poses, frames[-1][None] @ np.array([s.pose for s in carried])], axis=0)
    for ka, kb, p, i, j in pairs.self_groups:
        hit = np.nonzero(p == pair)[0]
        if len(hit):
            a, b = int(i[hit[0]]), int(j[hit[0]])
            return pair_distance(ka, moving[a].half, poses[a], kb, moving[b].half, poses[b])
    for ka, kb, p, i, j in pairs.fixed_groups:
        hit = np.nonzero(p == pair)[0]
        if len(hit):
            a, b = int(i[hit[0]]), int(j[hit[0]])
            o = scene.fixed[b]
            return pair_distance(ka, moving[a].half, poses[a], kb, o.half, o.pose)
    for kind, p, i in pairs.table_groups:
        hit = np.nonzero(p == pair)[0]
        if len(hit):
            a = int(i[hit[0]])
            return halfspace_distance(kind, moving[a].half, poses[a], (0.0, 0.0, 1.0), pairs.table_z)
    raise IndexError(pair)


def _near(D: Array, p: Array, lb: Array, threshold: float) -> tuple[Array, Array]:
    """Store the lower bounds ``lb`` ``(K, G)`` of pairs ``p``; the (sample, pair) entries below ``threshold``."""
    D[:, p] = lb
    k, c = np.nonzero(lb < threshold)
    return k, c
