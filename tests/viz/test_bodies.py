"""The collision shapes drawn as solids: meshes, the pictures' 3D and 2D drawings, the GIF, the viewer.

Every check compares what was drawn with ``robot.collision.world_poses`` (and a scene's obstacle
poses): a box's drawn vertices are its world corners (within 1e-9), a round shape's lie on its
surface, and two configurations draw the arm in two places.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

import robokin
from robokin import shapes
from robokin.scene import Scene
from robokin.viz import animate, plot_pose
from robokin.viz.bodies import Bodies, mesh, outline_2d, support, transform
from robokin.viz.scene import rotation

pytestmark = pytest.mark.slow

#: viser sends mesh vertices as float32: a few 1e-9 m on a 5 cm shape
F32 = 1e-7
Q1 = np.array([0.0, -1.0, 1.0, 0.0])
Q2 = np.array([0.7, 0.3, -0.4, 0.9])


def pose(x: float, y: float, z: float, yaw: float = 0.0) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0, x], [s, c, 0, y], [0, 0, 1, z], [0, 0, 0, 1.0]])


def corners(shape: shapes.Shape, T: np.ndarray) -> np.ndarray:
    h = shape.half
    local = np.array([[sx * h[0], sy * h[1], sz * h[2]] for sx, sy, sz in itertools.product((-1, 1), repeat=3)])
    return transform(T, local)


def matched(drawn: np.ndarray, expected: np.ndarray, tol: float = 1e-9) -> bool:
    """Every drawn point is one of ``expected`` and every expected one is drawn (as sets)."""
    d = np.linalg.norm(drawn[:, None, :] - expected[None, :, :], axis=-1)
    return bool(np.all(d.min(axis=1) < tol) and np.all(d.min(axis=0) < tol))


@pytest.fixture(scope="module")
def omx() -> robokin.Robot:
    return robokin.load("omx")


@pytest.fixture(scope="module")
def scene(omx) -> Scene:
    block = shapes.box((0.04, 0.06, 0.08), pose(0.22, -0.12, 0.04, 0.3), name="block")
    cube = shapes.box((0.025, 0.025, 0.025), name="held")  # carried: centred on the tool point
    cube = shapes.Shape("box", cube.half, np.eye(4), "tool", "held")
    return omx.world.with_obstacles(block, cube)


def first_box(robot: robokin.Robot) -> int:
    """A box that moves with the arm (the OMX's robot file has them; the test needs one)."""
    found = [i for i, s in enumerate(robot.collision.shapes) if s.kind == "box" and s.link != "base"]
    assert found, f"{robot.name} has no box shape off its base"
    return found[0]


# ------------------------------------------------------------------------------------ geometry
@pytest.mark.parametrize(
    ("shape", "volume"),
    [
        (shapes.box((0.1, 0.2, 0.3)), 0.006),
        (shapes.sphere(0.1), 4 / 3 * math.pi * 1e-3),
        (shapes.capsule(0.1, 0.2), math.pi * 0.01 * 0.2 + 4 / 3 * math.pi * 1e-3),
        (shapes.cylinder(0.1, 0.2), math.pi * 0.01 * 0.2),
    ],
)
def test_meshes_are_closed_outward_and_on_the_surface(shape, volume):
    V, F = mesh(shape)
    a, b, c = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    signed = float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)
    assert 0.96 * volume < signed <= volume * (1 + 1e-12)  # inscribed, outward faces
    # closed: every edge shared by two triangles (a cylinder's rims are two vertices at one place)
    _, same = np.unique(np.round(V, 12), axis=0, return_inverse=True)
    G = same.reshape(-1)[F]
    edges = np.sort(np.concatenate([G[:, [0, 1]], G[:, [1, 2]], G[:, [2, 0]]]), axis=1)
    _, counts = np.unique(edges, axis=0, return_counts=True)
    assert np.all(counts == 2)
    r, h = shape.half[0], shape.half[1]
    if shape.kind == "sphere":
        np.testing.assert_allclose(np.linalg.norm(V, axis=1), r)
    elif shape.kind == "capsule":
        axis = np.clip(V[:, 2], -h, h)
        np.testing.assert_allclose(np.linalg.norm(V - np.c_[0 * axis, 0 * axis, axis], axis=1), r)


def test_support_points_are_exact():
    T = pose(0.1, -0.2, 0.3, 0.7) @ np.array([[1, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 0], [0, 0, 0, 1.0]])
    u = np.array([[0.6, 0.0, 0.8]])
    cap = shapes.capsule(0.02, 0.1)
    p = support(cap, T, u)[0]
    a = T[:3, 2]
    ends = T[:3, 3] + np.array([[1], [-1]]) * 0.05 * a
    best = ends[np.argmax(ends @ u[0])]
    np.testing.assert_allclose(p, best + 0.02 * u[0], atol=1e-12)
    box = shapes.box((0.02, 0.04, 0.06))
    outline = outline_2d(box, T, (0, 2))
    hull_corners = corners(box, T)[:, [0, 2]]
    assert np.all(np.min(np.linalg.norm(outline[:, None] - hull_corners[None], axis=-1), axis=1) < 1e-12)


# ------------------------------------------------------------------------------------ the pose picture
def collections(fig, prefix: str = ""):
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    ax = next(a for a in fig.axes if a.get_label() == "3d")
    return {
        c.get_gid(): c for c in ax.collections if isinstance(c, Poly3DCollection) and c.get_gid().startswith(prefix)
    }


def projected(fig, points: np.ndarray) -> np.ndarray:
    from mpl_toolkits.mplot3d import proj3d

    ax = next(a for a in fig.axes if a.get_label() == "3d")
    x, y, _ = proj3d.proj_transform(*points.T, ax.get_proj())
    return np.c_[x, y]


def patches(fig, panel: str):
    ax = next(a for a in fig.axes if a.get_label() == panel)
    return {p.get_gid(): p for p in ax.patches if p.get_gid()}


def test_pose_picture_draws_every_shape_where_world_poses_puts_it(omx, scene, tmp_path):
    shapes_ = omx.collision.shapes
    b = first_box(omx)
    box = shapes_[b]
    drawn = {}
    for q in (Q1, Q2):
        fig = plot_pose(omx, q, tmp_path / "pose.png", scene=scene)
        robot = collections(fig, "robot:")
        assert len(robot) == len(shapes_)  # one Poly3DCollection per robot shape
        T = omx.collision.world_poses(q)[b]
        coll = robot[f"robot:{box.name}"]
        paths = np.concatenate([p.vertices for p in coll.get_paths()])
        assert matched(paths, projected(fig, corners(box, T)))  # the box's drawn corners, projected
        # side and top panels: the box's outline is made of its world corners, projected
        for panel, plane in (("side", [0, 2]), ("top", [0, 1])):
            outline = patches(fig, panel)[f"robot:{box.name}"].get_xy()
            d = np.linalg.norm(outline[:, None] - corners(box, T)[None, :, plane], axis=-1)
            assert np.all(d.min(axis=1) < 1e-9)
        drawn[tuple(q)] = paths
        # the table and the obstacle are drawn; the carried cube rides on the tool
        assert "table" in {c.get_gid() for c in fig.axes[0].collections}
        assert "table" in {p.get_gid() for p in next(a for a in fig.axes if a.get_label() == "side").patches}
        block = scene.fixed[0]
        coll = collections(fig, "obstacle:")["obstacle:block"]
        paths_b = np.concatenate([p.vertices for p in coll.get_paths()])
        assert matched(paths_b, projected(fig, corners(block, block.pose)))
        held = scene.carried[0]
        coll = collections(fig, "carried:")["carried:held"]
        paths_h = np.concatenate([p.vertices for p in coll.get_paths()])
        assert matched(paths_h, projected(fig, corners(held, omx.fk(q) @ held.pose)))
    a, c = drawn.values()
    assert a.shape != c.shape or not np.allclose(a, c)  # the arm moved


def test_pose_picture_extra_objects_and_no_table(omx, tmp_path):
    cube = shapes.box((0.025, 0.025, 0.025), name="cube")
    T = pose(0.2, 0.1, 0.0125, 0.4)
    fig = plot_pose(omx, Q1, None, scene=Scene(table=False), objects=[(cube, T)])
    coll = collections(fig, "object:")["object:cube"]
    paths = np.concatenate([p.vertices for p in coll.get_paths()])
    assert matched(paths, projected(fig, corners(cube, T)))
    assert "table" not in {c.get_gid() for c in fig.axes[0].collections}


# ------------------------------------------------------------------------------------ the GIF
def test_gif_draws_the_shapes_at_the_last_frame_with_the_opening_and_objects(omx, tmp_path):
    t = np.linspace(0.0, 1.0, 11)
    q = Q1 + (Q2 - Q1) * t[:, None]
    cube = shapes.box((0.025, 0.025, 0.025), name="cube")
    T = omx.fk(q)  # the cube rides at the tool point, as when carried
    opening = np.linspace(0.05, 0.025, 11)
    fig = animate(omx, t, q, tmp_path / "m.gif", fps=10, objects=[(cube, T)], opening=opening)
    poses = omx.collision.world_poses(Q2, opening=0.025)
    for panel, plane in (("side", (0, 2)), ("top", (0, 1))):
        drawn = patches(fig, panel)
        assert sum(g.startswith("robot:") for g in drawn) == len(omx.collision.shapes)
        for i, s in enumerate(omx.collision.shapes):
            assert matched(drawn[f"robot:{s.name}"].get_xy(), outline_2d(s, poses[i], plane)), s.name
        assert matched(drawn["object:cube"].get_xy(), outline_2d(cube, T[-1], plane))
        # the held cube is drawn over the fingers and the gripper around it, under the skeleton
        robot_z = max(p.get_zorder() for g, p in drawn.items() if g.startswith("robot:"))
        assert robot_z < drawn["object:cube"].get_zorder() < 2.0
    assert "table" in patches(fig, "side")
    with pytest.raises(robokin.InputError, match=r"shape \(11, 4, 4\)"):
        animate(omx, t, q, tmp_path / "m.gif", objects=[(cube, T[:3])])
    with pytest.raises(robokin.InputError, match="opening"):
        animate(omx, t, q, tmp_path / "m.gif", opening=[0.01, 0.02])


# ------------------------------------------------------------------------------------ the viewer
def drawn_vertices(node) -> np.ndarray:
    """A viser mesh's vertices in the world (viser keeps vertices as float32: ~1e-9 m off)."""
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = rotation(node.wxyz), node.position
    return transform(T, np.asarray(node.vertices, dtype=float))


def test_viewer_draws_every_shape_the_table_and_the_obstacles_and_moves_them(omx, scene):
    from robokin.viz.viewer import Viewer

    robot = omx.with_scene(scene)
    v = Viewer(robot, port=0, q=Q1)
    try:
        S = len(omx.collision.shapes)
        assert len(v.solids.nodes) == S + 2  # the robot's shapes, the block, the carried cube
        assert v.solids.table is not None
        top = v.solids.table.position[2] + v.solids.table.dimensions[2] / 2
        assert top == pytest.approx(scene.table_z, abs=1e-3)
        b = first_box(omx)
        box = omx.collision.shapes[b]
        before = drawn_vertices(v.solids.nodes[b])
        for q in (Q1, Q2):
            v.set_joints(q)
            poses = omx.collision.world_poses(q)
            for node, T in zip(v.solids.nodes[:S], poses, strict=True):
                np.testing.assert_allclose(node.position, T[:3, 3], atol=1e-9)
                np.testing.assert_allclose(rotation(node.wxyz), T[:3, :3], atol=1e-9)
            assert matched(drawn_vertices(v.solids.nodes[b]), corners(box, poses[b]), F32)
            block, held = v.solids.nodes[S], v.solids.nodes[S + 1]
            assert matched(drawn_vertices(block), corners(scene.fixed[0], scene.fixed[0].pose), F32)
            assert matched(drawn_vertices(held), corners(scene.carried[0], omx.fk(q) @ scene.carried[0].pose), F32)
        assert not np.allclose(drawn_vertices(v.solids.nodes[b]), before)  # moved with the arm
        v.show_solids.value = False
        assert not any(n.visible for n in v.solids.nodes)
        v.show_solids.value = True
        v.solid_opacity.value = 0.4
        assert v.solids.nodes[0].opacity == pytest.approx(0.4) and v.solids.nodes[S].opacity is None
    finally:
        v.stop()
    v = Viewer(omx.with_scene(Scene(table=False)), port=0)
    try:
        assert v.solids.table is None and len(v.solids.nodes) == len(omx.collision.shapes)
    finally:
        v.stop()


def test_bodies_order_and_roles(omx, scene):
    cube = shapes.box((0.02, 0.02, 0.02), name="cube")
    bodies = Bodies(omx, scene, [(cube, pose(0.1, 0, 0))])
    roles = [b.role for b in bodies.items]
    S = len(omx.collision.shapes)
    assert roles == ["robot"] * S + ["obstacle", "carried", "object"]
    P = bodies.poses(omx.fk_frames(Q1))
    assert P.shape == (S + 3, 4, 4)
    np.testing.assert_allclose(P[:S], omx.collision.world_poses(Q1), atol=1e-12)
