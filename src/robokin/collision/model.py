"""The robot's collision model: where each of its shapes is at a configuration, and which pairs of
shapes (with each other, the obstacles and the table) a check measures.

Rigid bodies: the base (0), the link each joint moves (1..n; the tool is fixed to the last one),
and, with a gripper, the two fingers (n + 1, n + 2), children of the last link. Shapes on the same
body, on a parent and its child, or on the two fingers are never checked against each other: they
touch by construction (a servo and the bracket it turns). The robot file's ``[collision] allow``
and the scene's ``allow`` name more pairs that may touch. Everything else is checked.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from robokin.geometry import Array
from robokin.scene import Scene
from robokin.shapes import BASE, FINGER_LEFT, FINGER_RIGHT, TOOL, Shape

if TYPE_CHECKING:
    from robokin.collision.distance import Distance
    from robokin.collision.pairs import Pairs
    from robokin.model import Robot

#: frame indices standing for the finger frames (fk_frames has no such frames)
_LEFT, _RIGHT = -1, -2
_FLIP = np.diag([1.0, -1.0, -1.0, 1.0])  # Rx(pi)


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

    @property
    def frame_index(self) -> Array:
        """``(S,)``: the ``fk_frames`` index each shape rides on (-1 the left finger, -2 the right)."""
        return self._frames

    @property
    def local_poses(self) -> Array:
        """``(S, 4, 4)``: each shape's pose in the frame it rides on."""
        return self._local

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
        F = frames.shape[-3]
        if np.any(f < 0):
            left, right = self.finger_frames(frames[..., -1, :, :], w)
            frames = np.concatenate([frames, left[..., None, :, :], right[..., None, :, :]], axis=-3)
        index = np.where(f == _LEFT, F, np.where(f == _RIGHT, F + 1, f))
        lead = frames.shape[:-3]
        K = int(np.prod(lead, dtype=np.int64))
        flat = frames.reshape(K, -1, 4, 4)
        out = np.empty((K, len(f), 4, 4))
        # one GEMM per frame: the frame's 4x4s stacked (4K, 4) times its shapes' local poses side by
        # side (4, 4 s); a batched matmul of 4x4s is several times slower
        for j, cols, local in self._by_frame(tuple(index.tolist())):
            prod = flat[:, j].reshape(4 * K, 4) @ local
            out[:, cols] = prod.reshape(K, 4, len(cols), 4).transpose(0, 2, 1, 3)
        res: Array = out.reshape(lead + (len(f), 4, 4))
        return res

    def _by_frame(self, index: tuple[int, ...]) -> list[tuple[int, NDArray[np.intp], Array]]:
        """Per frame the shapes on it and their local poses side by side ``(4, 4 s)`` (cached)."""
        hit = self._frame_groups.get(index)
        if hit is None:
            idx = np.array(index, dtype=int)
            hit = []
            for j in np.unique(idx):
                cols = np.flatnonzero(idx == j)
                hit.append((int(j), cols, np.ascontiguousarray(self._local[cols].transpose(1, 0, 2).reshape(4, -1))))
            self._frame_groups[index] = hit
        return hit

    @cached_property
    def _frame_groups(self) -> dict[tuple[int, ...], list[tuple[int, NDArray[np.intp], Array]]]:
        return {}

    @cached_property
    def levers(self) -> Array:
        """``(n,)``: how far (m) a point of any shape moves at most per radian (or metre) of each
        joint: the largest row of :attr:`shape_levers`."""
        out: Array = self.shape_levers.max(axis=0) if len(self.shapes) else np.zeros(self.robot.dof)
        return out

    @cached_property
    def shape_levers(self) -> Array:
        """``(S, n)``: how far (m) a point of each shape moves at most per radian (or metre) of each
        joint (:meth:`lever_rows`)."""
        return self.lever_rows(self._frames, self._local, self.radii)

    def lever_rows(self, frames: Array, local: Array, radii: Array) -> Array:
        """``(S, n)`` lever arms of shapes on frames ``frames`` (fk_frames indices; -1, -2 the fingers)
        at poses ``local`` ``(S, 4, 4)`` in them, of radius ``radii``.

        A revolute joint ``j`` moves the bodies after it by turning them about its axis, so a point
        moves at most its distance from joint ``j``'s origin per radian; that distance is at most
        the offsets of the later joints, the tool's, the shape's own offset and radius (and the
        finger travel). A prismatic joint moves them one metre per metre. Shapes on the base, and
        on links before a joint, do not move with it (0).
        """
        chain = self.robot.chain
        n = chain.dof
        offsets = [float(np.linalg.norm(j.origin[:3, 3])) for j in chain.joints] + [
            float(np.linalg.norm(chain.tool[:3, 3]))
        ]
        travel = [max(abs(j.lower), abs(j.upper)) if j.kind == "prismatic" else 0.0 for j in chain.joints]
        finger = self.default_opening() / 2.0
        out = np.zeros((len(frames), n))
        for row, (frame, T, radius) in enumerate(zip(frames, local, radii, strict=True)):
            extra = float(np.linalg.norm(T[:3, 3])) + float(radius)
            last = n + 1 if frame < 0 else int(frame)  # fingers ride on the tool
            if frame < 0:
                extra += finger
            for j in range(min(last, n)):
                if chain.joints[j].kind == "prismatic":
                    out[row, j] = 1.0
                    continue
                # from joint j's origin (frame j + 1) out to this shape's frame
                out[row, j] = sum(offsets[k] for k in range(j + 1, last)) + sum(travel[j + 1 : last]) + extra
        return out

    def step_bound(self, dq: Array) -> Array:
        """How far (m) any point of any shape can move when the joints change by ``dq`` ``(..., n)``."""
        out: Array = np.abs(dq) @ self.levers
        return out

    # ------------------------------------------------------------------ pairs
    def pairs(self, scene: Scene) -> Pairs:
        """The pairs a check of ``scene`` measures (see the module docstring), built once per scene."""
        key = id(scene)
        hit = self._pairs_cache.get(key)
        if hit is None or hit[0] is not scene:
            from robokin.collision.pairs import build

            hit = (scene, build(self, scene))
            self._pairs_cache.clear()  # one scene at a time is the common case; keep memory flat
            self._pairs_cache[key] = hit
        return hit[1]

    @cached_property
    def _pairs_cache(self) -> dict[int, tuple[Scene, Pairs]]:
        return {}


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


@dataclass(frozen=True, eq=False)
class Clearances:
    """Signed distances of every pair at every configuration (``(K, P)``, m).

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
    q: Array | None = None,
) -> Clearances:
    """Signed distances ``(K, P)`` of ``pairs`` (default: all of ``scene``'s) at the configurations
    whose frames are ``frames = robot.fk_frames(q)`` ``(K, n + 2, 4, 4)`` (or at ``q`` ``(K, n)``
    when given), exact wherever they may be below ``threshold`` (m)."""
    from robokin.collision.pairs import Measure

    m = Measure(model, scene, q, frames=None if q is not None else frames, opening=opening, pairs=pairs)
    D, exact = m.grid(threshold)
    return Clearances(D, exact, m.pairs)


def witness(model: CollisionModel, scene: Scene, frames: Array, pair: int, *, opening: float | None = None) -> Distance:
    """The exact distance and nearest points of one pair at one configuration (frames ``(n + 2, 4, 4)``)."""
    from robokin.collision.distance import Distance
    from robokin.collision.pairs import Measure

    m = Measure(model, scene, frames=frames, opening=opening)
    r = m.witness(np.zeros(1, dtype=int), np.array([pair]))
    return Distance(r.distance[0], r.point_a[0], r.point_b[0])
