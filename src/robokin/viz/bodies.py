"""The arm's collision shapes, the table and the obstacles as solids: meshes, where they are, colours.

Everything drawn here is a :class:`~robokin.shapes.Shape`: the robot's own (``robot.collision.shapes``,
the stand-in capsules for a robot file without shapes), the scene's obstacles (``scene.fixed`` in
the world, ``scene.carried`` on the tool frame) and any extra objects a caller passes with their
poses (a cube the pick-and-place task moves). :func:`mesh` gives each a triangle mesh in its own
frame (NumPy only; boxes exactly, spheres, capsules and cylinders as surfaces of revolution), and
:class:`Bodies` puts every mesh at its world pose for one or many configurations.

Three drawings use them: the live viewer (:class:`SolidDrawing`, one viser mesh per shape whose
pose alone is updated as the arm moves), and the pictures (:func:`draw_bodies_3d` in a
matplotlib 3D panel, :class:`Outlines2D` in the side and top panels: the convex hull of each mesh's
projected vertices, filled). Nothing here imports viser or matplotlib at module level.

Extra objects are ``(shape, poses)``: ``poses`` is ``T_world_link`` ``(4, 4)`` for a still
picture, ``(K, 4, 4)`` for a move (one per time), and the shape is drawn at ``poses @ shape.pose``;
with the shape's default identity pose, ``poses`` is where its centre is.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from robokin.geometry import Array
from robokin.model import Robot
from robokin.scene import Scene
from robokin.shapes import Shape

if TYPE_CHECKING:
    from matplotlib.axes import Axes

#: an extra object to draw: a shape and ``T_world_link`` (4, 4), or one per time (K, 4, 4)
Extra = tuple[Shape, Any]

ROBOT = "robot"
OBSTACLE = "obstacle"
CARRIED = "carried"
OBJECT = "object"

#: colours (RGB 0-255) by role; a robot shape whose name holds "servo" is drawn as the servo it is (black)
COLORS: dict[str, tuple[int, int, int]] = {
    ROBOT: (170, 178, 190),
    "servo": (52, 54, 60),
    OBSTACLE: (178, 74, 62),
    CARRIED: (52, 112, 196),
    OBJECT: (52, 112, 196),
}
TABLE_COLOR = (214, 190, 150)
TABLE_OPACITY = 0.5
#: segments around a round shape in the viewer and the 3D picture, and in the 2D outlines
SEGMENTS = 24
OUTLINE_SEGMENTS = 16
PICTURE_SEGMENTS = 16


def hex_color(rgb: tuple[int, int, int]) -> str:
    return "#" + "".join(f"{c:02x}" for c in rgb)


# ------------------------------------------------------------------------------------ meshes
def mesh(shape: Shape, segments: int = SEGMENTS) -> tuple[Array, Array]:
    """A closed triangle mesh of ``shape`` in its own frame: vertices ``(V, 3)`` (m) and faces
    ``(F, 3)`` (vertex indices, counter-clockwise seen from outside).

    A box is exact (8 corners, 12 triangles). Round shapes are surfaces of revolution about z with
    ``segments`` around; their vertices lie on the true surface (the mesh is inscribed).
    """
    kind, h = shape.kind, shape.half
    if kind == "box":
        return _box(h)
    r = float(h[0])
    rings = max(2, segments // 4)  # latitude steps per quarter circle
    if kind == "sphere":
        theta = np.linspace(0.0, math.pi, 2 * rings + 1)
        profile = [(r * math.sin(a), r * math.cos(a)) for a in theta]
    elif kind == "capsule":
        top = np.linspace(0.0, math.pi / 2, rings + 1)
        bottom = np.linspace(math.pi / 2, math.pi, rings + 1)
        half = float(h[1])
        profile = [(r * math.sin(a), half + r * math.cos(a)) for a in top]
        profile += [(r * math.sin(a), -half + r * math.cos(a)) for a in bottom]
    else:  # cylinder: flat caps, kept apart from the side (a seam) so each is shaded flat
        half = float(h[1])
        profile = [(0.0, half), (r, half), (r, half), (r, -half), (r, -half), (0.0, -half)]
    return _lathe(profile, segments)


def _box(h: Array) -> tuple[Array, Array]:
    s = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=float)
    # corner index = 4 * (x > 0) + 2 * (y > 0) + (z > 0); two triangles per face, outward
    faces = [
        (0, 1, 3), (0, 3, 2),  # -x
        (4, 6, 7), (4, 7, 5),  # +x
        (0, 4, 5), (0, 5, 1),  # -y
        (2, 3, 7), (2, 7, 6),  # +y
        (0, 2, 6), (0, 6, 4),  # -z
        (1, 5, 7), (1, 7, 3),  # +z
    ]  # fmt: skip
    return s * np.asarray(h, dtype=float), np.array(faces, dtype=np.int32)


def _lathe(profile: Sequence[tuple[float, float]], segments: int) -> tuple[Array, Array]:
    """The surface swept by ``profile`` ((radius, z) from top to bottom) turned about z. A radius
    of 0 is a pole (one vertex); two equal consecutive points are a seam (a sharp edge)."""
    phi = 2.0 * math.pi * np.arange(segments) / segments
    c, s = np.cos(phi), np.sin(phi)
    verts: list[Array] = []
    rows: list[Any] = []  # vertex indices of each profile point
    count = 0
    for rho, z in profile:
        if rho <= 1e-12:  # sin(pi) is 1e-16, not 0
            verts.append(np.array([[0.0, 0.0, z]]))
            rows.append(np.array([count]))
            count += 1
        else:
            verts.append(np.stack([rho * c, rho * s, np.full(segments, z)], axis=1))
            rows.append(count + np.arange(segments))
            count += segments
    faces: list[Array] = []
    nxt = (np.arange(segments) + 1) % segments
    for i in range(len(profile) - 1):
        a, b = rows[i], rows[i + 1]
        if profile[i] == profile[i + 1]:
            continue  # a seam: the same circle twice
        if len(a) == 1:  # fan from the top pole
            faces.append(np.stack([np.full(segments, a[0]), b, b[nxt]], axis=1))
        elif len(b) == 1:  # fan to the bottom pole
            faces.append(np.stack([a, np.full(segments, b[0]), a[nxt]], axis=1))
        else:
            faces.append(np.stack([a, b, b[nxt]], axis=1))
            faces.append(np.stack([a, b[nxt], a[nxt]], axis=1))
    return np.concatenate(verts), np.concatenate(faces).astype(np.int32)


def box_quads(shape: Shape) -> Array:
    """The 6 faces ``(6, 4, 3)`` of a box in its own frame (for a picture: quads, not triangles)."""
    V, _ = _box(shape.half)
    idx = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    out: Array = V[np.array(idx)]
    return out


def transform(T: Array, V: Array) -> Array:
    """Points ``V (..., P, 3)`` of a frame at ``T (..., 4, 4)`` in world coordinates."""
    out: Array = V @ np.swapaxes(T[..., :3, :3], -1, -2) + T[..., None, :3, 3]
    return out


def support(shape: Shape, T: Array, u: Array) -> Array:
    """The points ``(..., M, 3)`` of ``shape`` at poses ``T (..., 4, 4)`` farthest along each world
    direction ``u (M, 3)`` (its support points: exact, from the primitive, not from a mesh)."""
    R, c = T[..., :3, :3], T[..., None, :3, 3]
    local = u @ R  # (..., M, 3): each direction in the shape's frame (R^T u)
    h = shape.half
    if shape.kind == "box":
        d = np.where(local >= 0.0, 1.0, -1.0) * h
    else:
        d = np.zeros(local.shape)
        if shape.kind in ("capsule", "cylinder"):
            d[..., 2] = np.where(local[..., 2] >= 0.0, h[1], -h[1])
        if shape.kind == "cylinder":
            radial = local.copy()
            radial[..., 2] = 0.0
        else:
            radial = local
        n = np.linalg.norm(radial, axis=-1, keepdims=True)
        d = d + h[0] * np.divide(radial, n, out=np.zeros_like(radial), where=n > 1e-12)
    out: Array = c + d @ np.swapaxes(R, -1, -2)
    return out


def plane_directions(plane: tuple[int, int], count: int = 2 * OUTLINE_SEGMENTS) -> Array:
    """``count`` unit world directions ``(count, 3)`` turning counter-clockwise in the view ``plane``."""
    phi = 2.0 * math.pi * np.arange(count) / count
    u = np.zeros((count, 3))
    u[:, plane[0]], u[:, plane[1]] = np.cos(phi), np.sin(phi)
    return u


def outline_2d(shape: Shape, T: Array, plane: tuple[int, int], count: int = 2 * OUTLINE_SEGMENTS) -> Array:
    """The outline ``(..., count, 2)`` of ``shape`` at ``T (..., 4, 4)`` seen along the world axis
    off ``plane``: its support points in ``count`` directions of the plane, projected. The points
    lie on the true outline (a box's are its projected corners, repeated); joined in order they
    are its convex outline, inscribed."""
    return support(shape, T, plane_directions(plane, count))[..., list(plane)]


# ------------------------------------------------------------------------------------ where
@dataclass(frozen=True)
class Body:
    shape: Shape
    role: str  # ROBOT, OBSTACLE, CARRIED or OBJECT

    @property
    def color(self) -> tuple[int, int, int]:
        if self.role == ROBOT and "servo" in self.shape.name.lower():
            return COLORS["servo"]
        return COLORS[self.role]

    @property
    def label(self) -> str:
        return f"{self.role}:{self.shape.name}"


class Bodies:
    """Everything drawn as a solid for ``robot`` in ``scene``: the robot's shapes, then the fixed
    obstacles, the carried objects and the ``extra`` objects, in that order (:attr:`items`)."""

    def __init__(self, robot: Robot, scene: Scene | None = None, extra: Sequence[Extra] = ()) -> None:
        self.robot = robot
        self.scene = robot.world if scene is None else scene
        model = robot.collision
        items = [Body(s, ROBOT) for s in model.shapes]
        items += [Body(s, OBSTACLE) for s in self.scene.fixed]
        items += [Body(s, CARRIED) for s in self.scene.carried]
        self.extra_poses: list[Array] = []
        for k, pair in enumerate(extra):
            shape, poses = pair
            if not isinstance(shape, Shape):
                raise TypeError(f"extra object {k} must be (Shape, poses), got {type(shape).__name__}")
            items.append(Body(shape, OBJECT))
            self.extra_poses.append(np.asarray(poses, dtype=float) @ shape.pose)
        self.items: tuple[Body, ...] = tuple(items)
        self.robot_count = len(model.shapes)
        self._fixed = np.array([s.pose for s in self.scene.fixed]).reshape(-1, 4, 4)
        self._carried = np.array([s.pose for s in self.scene.carried]).reshape(-1, 4, 4)

    def poses(self, frames: Array, opening: float | None = None, index: Any = None) -> Array:
        """``T_world_shape`` ``(..., B, 4, 4)`` of every body at the robot frames ``(..., n + 2, 4, 4)``
        (``robot.fk_frames(q)``) and gripper ``opening`` (m; None: fully open). ``index`` picks
        the extra objects' poses (their time index, matching the leading axes of ``frames``)."""
        robot = self.robot.collision.poses_from_frames(frames, opening)
        lead = frames.shape[:-3]
        fixed = np.broadcast_to(self._fixed, lead + self._fixed.shape)
        carried = frames[..., -1:, :, :] @ self._carried
        parts = [robot, fixed, carried]
        for P in self.extra_poses:
            if P.ndim == 2:
                parts.append(np.broadcast_to(P, lead + (1, 4, 4)))
            else:
                parts.append(np.broadcast_to((P if index is None else P[index])[..., None, :, :], lead + (1, 4, 4)))
        return np.concatenate(parts, axis=-3)

    def points(self, poses: Array) -> Array:
        """Every body's extreme points ``(P, 3)`` along the world axes at ``poses (..., B, 4, 4)``
        (what a picture's extent must hold)."""
        u = np.concatenate([np.eye(3), -np.eye(3)])  # the extreme points along each world axis
        out = [support(b.shape, poses[..., i, :, :], u).reshape(-1, 3) for i, b in enumerate(self.items)]
        return np.concatenate(out) if out else np.zeros((0, 3))


# ------------------------------------------------------------------------------------ viewer
class SolidDrawing:
    """Each body as a viser mesh and the table as a large thin translucent box. The meshes are
    made once; :meth:`update` sets each one's pose (``nodes[i].position``, ``.wxyz``)."""

    def __init__(
        self,
        scene: Any,
        prefix: str,
        bodies: Bodies,
        frames: Array,
        *,
        size: float,
        opening: float | None = None,
    ) -> None:
        from robokin.viz.scene import node_pose

        self.bodies, self.opening = bodies, opening
        self.nodes: list[Any] = []
        poses = bodies.poses(frames, opening)
        for i, (b, T) in enumerate(zip(bodies.items, poses, strict=True)):
            V, F = mesh(b.shape)
            self.nodes.append(
                scene.add_mesh_simple(
                    f"{prefix}/{i}",
                    V,
                    F,
                    color=b.color,
                    flat_shading=b.shape.kind == "box",
                    cast_shadow=False,
                    receive_shadow=False,
                    **node_pose(T),
                )
            )
        self.table: Any = None
        world = bodies.scene
        if world.table:
            side, thick = 3.0 * size, 0.004
            base = bodies.robot.chain.base[:2, 3]
            self.table = scene.add_box(
                f"{prefix}/table",
                color=TABLE_COLOR,
                dimensions=(side, side, thick),
                opacity=TABLE_OPACITY,
                cast_shadow=False,
                receive_shadow=False,
                # the top 0.5 mm under table_z: under the ground grid, so the two do not flicker
                position=(float(base[0]), float(base[1]), world.table_z - 5e-4 - thick / 2.0),
            )

    def update(self, frames: Array) -> None:
        """Move every body to the robot frames ``(n + 2, 4, 4)`` of one configuration."""
        from robokin.viz.scene import move_nodes

        move_nodes(self.nodes, self.bodies.poses(frames, self.opening))

    def set_visible(self, visible: bool) -> None:
        for n in self.nodes:
            n.visible = visible

    def set_opacity(self, opacity: float) -> None:
        """Robot shapes' opacity (1: solid); obstacles and objects stay solid."""
        for b, n in zip(self.bodies.items, self.nodes, strict=True):
            if b.role == ROBOT:
                n.opacity = None if opacity >= 1.0 else float(opacity)


# ------------------------------------------------------------------------------------ pictures
def eye_direction(elev: float, azim: float) -> Array:
    """Unit vector from the scene towards a matplotlib 3D camera at ``elev``, ``azim`` (degrees)."""
    e, a = math.radians(elev), math.radians(azim)
    return np.array([math.cos(e) * math.cos(a), math.cos(e) * math.sin(a), math.sin(e)])


def draw_bodies_3d(
    ax: Any, bodies: Bodies, poses: Array, *, eye: Array, zorder: tuple[float, float] = (0.5, 1.5)
) -> list[Any]:
    """Each body as a shaded ``Poly3DCollection`` (gid ``"<role>:<name>"``) at ``poses (B, 4, 4)``.

    The panel draws artists in zorder (``computed_zorder`` is off so that markers stay on top), so
    the bodies get zorders within ``zorder``, farthest from the ``eye`` first, and the objects the
    tool carries or the caller moves (:func:`in_front`) over the rest: a held cube shows between
    the fingers.
    """
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection  # type: ignore[import-untyped]

    out = []
    depth = -(poses[:, :3, 3] @ eye)
    rank = np.argsort(np.argsort(-depth))  # 0 = farthest
    lo, hi = zorder
    for i, (b, T) in enumerate(zip(bodies.items, poses, strict=True)):
        if b.shape.kind == "box":
            polys = transform(T, box_quads(b.shape))
        else:
            V, F = mesh(b.shape, PICTURE_SEGMENTS)
            polys = transform(T, V)[F]
        edges: dict[str, Any] = {"edgecolors": "#202020", "linewidths": 0.4} if b.shape.kind == "box" else {}
        coll = Poly3DCollection(
            list(polys),
            facecolors=hex_color(b.color),
            shade=True,
            **edges,
            gid=b.label,
            zorder=_zorder(lo, hi, float(rank[i]) / max(len(bodies.items), 1), b),
        )
        ax.add_collection3d(coll, autolim=False)
        out.append(coll)
    return out


def in_front(body: Body) -> bool:
    """Whether a picture draws ``body`` over the others whatever its depth: the objects the tool
    carries or a caller moves, which would otherwise hide between the fingers they are held in."""
    return body.role in (CARRIED, OBJECT)


def _zorder(lo: float, hi: float, rank: float, body: Body) -> float:
    """Depth ``rank`` (0 farthest, below 1) as a zorder: robot and obstacles in the lower 3/4 of
    ``(lo, hi)``, :func:`in_front` bodies in the top quarter."""
    split = lo + 0.75 * (hi - lo)
    return split + (hi - split) * rank if in_front(body) else lo + (split - lo) * rank


def draw_table_3d(ax: Any, scene: Scene, centre: Array, half: float) -> Any:
    """The table's top as a translucent square (gid ``"table"``) filling the panel's x-y extent."""
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    if not scene.table:
        return None
    x0, x1, y0, y1 = centre[0] - half, centre[0] + half, centre[1] - half, centre[1] + half
    z = scene.table_z
    quad = [[(x0, y0, z), (x1, y0, z), (x1, y1, z), (x0, y1, z)]]
    coll = Poly3DCollection(
        quad, facecolors=hex_color(TABLE_COLOR), edgecolors="#a08a60", alpha=0.45, gid="table", zorder=0.1
    )
    ax.add_collection3d(coll, autolim=False)
    return coll


def draw_table_2d(ax: Axes, scene: Scene, plane: tuple[int, int]) -> Any:
    """In a view with world z upright (the side view): the table as a band below ``table_z`` (gid ``"table"``)."""
    if not scene.table or plane[1] != 2:
        return None
    return ax.axhspan(
        scene.table_z - 1e3, scene.table_z, color=hex_color(TABLE_COLOR), alpha=0.45, lw=0, zorder=0.2, gid="table"
    )


class Outlines2D:
    """Each body's outline in a 2D view (the world axes ``plane``), a filled polygon (gid
    ``"<role>:<name>"``, vertices from :func:`outline_2d`); :meth:`update` moves them, nearer bodies
    drawn over farther ones (zorders within ``zorder``: over the grid, under the skeleton's lines),
    carried and moved objects over everything else (:func:`in_front`)."""

    def __init__(self, ax: Axes, bodies: Bodies, plane: tuple[int, int], *, zorder: tuple[float, float] = (1.6, 1.9)):
        from matplotlib.patches import Polygon

        self.bodies, self.plane, self.zorder = bodies, plane, zorder
        self.patches = []
        for b in bodies.items:
            p = Polygon(
                np.zeros((3, 2)), closed=True, facecolor=hex_color(b.color), edgecolor="#202020", lw=0.6, gid=b.label
            )
            ax.add_patch(p)
            self.patches.append(p)
        #: the depth axis (larger = farther) and its sign: the side view looks along +y, the top down -z
        axis = ({0, 1, 2} - set(plane)).pop()
        self._depth = (axis, 1.0 if axis == 1 else -1.0)

    def artists(self) -> list[Any]:
        return list(self.patches)

    def outlines(self, poses: Array) -> list[Array]:
        """Each body's outline ``(..., M, 2)`` at ``poses (..., B, 4, 4)`` (all frames of a move at once)."""
        return [outline_2d(b.shape, poses[..., i, :, :], self.plane) for i, b in enumerate(self.bodies.items)]

    def update(self, poses: Array, outlines: Sequence[Array] | None = None) -> None:
        """Draw the bodies at ``poses (B, 4, 4)`` (``outlines``: their :meth:`outlines`, if known)."""
        axis, sign = self._depth
        rank = np.argsort(np.argsort(-sign * poses[:, axis, 3]))
        lo, hi = self.zorder
        n = max(len(self.patches), 1)
        for i, (p, xy) in enumerate(zip(self.patches, outlines or self.outlines(poses), strict=True)):
            p.set_xy(xy)
            p.set_zorder(_zorder(lo, hi, float(rank[i]) / n, self.bodies.items[i]))
