"""The simulator collides what robokin checks: the generated MJCF (:mod:`robokin.backends.mjcf`)
puts every collision shape where robokin's collision model does, has contacts between exactly the
pairs robokin checks, and MuJoCo, driven directly (qpos set, ``mj_forward``, ``data.contact``),
finds the same penetrations as robokin's own distances (:func:`robokin.collision.model.clearances`)
on hundreds of configurations, the arm folded into itself and the tool under the table among them."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

import robokin
from robokin import gripper as gripper_
from robokin.backends.mjcf import FINGERS, TABLE, body_name, mjcf
from robokin.backends.sim import SimBackend
from robokin.collision.model import clearances
from robokin.geometry import matrix_from_rpy
from robokin.scene import Scene
from robokin.shapes import TOOL, box, capsule, cylinder, sphere

#: a penetration deeper than this (m) must be seen by both
DEEP = 0.0005
#: how far (m) the two depths of one pair may differ
AGREE = 0.001
#: up to this depth (m) MuJoCo's contact depth itself is compared (see the agreement test)
SHALLOW = 0.005
#: the arm folded into itself
FOLDED = (0.0, 1.5, 1.4, 1.9)


def _at(xyz: tuple[float, float, float], rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = matrix_from_rpy(np.array(rpy))
    T[:3, 3] = xyz
    return T


def cluttered(robot: robokin.Robot) -> robokin.Robot:
    """The robot among one obstacle of each kind where the arm reaches, carrying a small box."""
    scene = Scene().with_obstacles(
        box((0.06, 0.04, 0.08), _at((0.2, 0.0, 0.04), (0.0, 0.0, 0.4)), name="crate"),
        sphere(0.03, _at((0.12, 0.15, 0.12)), name="ball"),
        cylinder(0.025, 0.12, _at((0.05, -0.2, 0.06)), name="mug"),
        capsule(0.015, 0.2, _at((0.15, -0.05, 0.25), (1.2, 0.3, 0.0)), name="rail"),
        box((0.02, 0.02, 0.02), _at((0.01, 0.0, 0.0)), link=TOOL, name="parcel"),
    )
    return robot.with_scene(scene)


@pytest.fixture(scope="module")
def omx() -> robokin.Robot:
    return robokin.load("omx")


class Sim:
    """The generated model of ``robot``, driven directly."""

    def __init__(self, robot: robokin.Robot) -> None:
        self.robot = robot
        self.model = mujoco.MjModel.from_xml_string(mjcf(robot))
        self.data = mujoco.MjData(self.model)
        self.qadr = [self.model.joint(n).qposadr[0] for n in robot.joint_names]
        self.fadr = [self.model.joint(f).qposadr[0] for f in FINGERS] if robot.gripper is not None else []

    def put(self, q: np.ndarray, g: float | None) -> None:
        self.data.qpos[self.qadr] = q
        if g is not None:
            self.data.qpos[self.fadr] = g
        mujoco.mj_forward(self.model, self.data)

    def contacts(self) -> dict[frozenset[str], float]:
        """The deepest contact of each pair of geoms in contact (signed, m)."""
        out: dict[frozenset[str], float] = {}
        for c in self.data.contact[: self.data.ncon]:
            key = frozenset((self.model.geom(c.geom1).name, self.model.geom(c.geom2).name))
            out[key] = min(out.get(key, math.inf), float(c.dist))
        return out


def configurations(robot: robokin.Robot, n: int, seed: int) -> list[tuple[np.ndarray, float | None]]:
    """``n`` random joints within the limits, each with a random gripper value, then the known bad
    ones: folded into itself, the tool 50 mm under the table top (both gripper ends)."""
    rng = np.random.default_rng(seed)
    g = robot.gripper
    out: list[tuple[np.ndarray, float | None]] = [
        (q, None if g is None else float(rng.uniform(g.lower, g.upper)))
        for q in robot.random_configurations(n, rng=rng)
    ]
    under = next(q for q, ok, _ in robot.ik([0.2, 0.0, -0.05], math.pi / 2).candidates if ok)
    for q in (np.array(FOLDED), np.asarray(under, dtype=float)):
        out += [(q, None if g is None else v) for v in ((g.lower, g.upper) if g is not None else (None,))]
    return out


def test_every_shape_is_a_geom_named_after_it_where_robokins_collision_model_puts_it(omx):
    for robot in (omx, cluttered(omx)):
        sim = Sim(robot)
        shapes = robot.collision.shapes
        for q, g in configurations(robot, 60, seed=1):
            sim.put(q, g)
            w = gripper_.width(robot.gripper, g)
            poses = robot.collision.world_poses(q, opening=w)
            for s, T in zip(shapes, poses, strict=True):
                gid = sim.model.geom(s.name).id
                np.testing.assert_allclose(sim.data.geom_xpos[gid], T[:3, 3], atol=1e-9, err_msg=s.name)
                np.testing.assert_allclose(sim.data.geom_xmat[gid].reshape(3, 3), T[:3, :3], atol=1e-9)
            tool = robot.fk(q)
            for s in robot.world.carried:
                T = tool @ s.pose
                np.testing.assert_allclose(sim.data.geom_xpos[sim.model.geom(s.name).id], T[:3, 3], atol=1e-9)
            for s in robot.world.fixed:
                np.testing.assert_allclose(sim.data.geom_xpos[sim.model.geom(s.name).id], s.pose[:3, 3], atol=1e-12)


def test_the_finger_bodies_are_robokins_finger_frames(omx):
    sim = Sim(omx)
    g = omx.gripper
    for q, v in configurations(omx, 40, seed=2):
        sim.put(q, v)
        frames = omx.collision.finger_frames(omx.fk(q), gripper_.width(g, v))
        for name, T in zip(FINGERS, frames, strict=True):
            b = sim.model.body(name).id
            np.testing.assert_allclose(sim.data.xpos[b], T[:3, 3], atol=1e-12)
            np.testing.assert_allclose(sim.data.xmat[b].reshape(3, 3), T[:3, :3], atol=1e-12)
    # closed, the fingers' frames meet on the tool point; open, they are the widest opening apart
    sim.put(omx.pose("home"), g.lower)
    left, right = (sim.data.xpos[sim.model.body(f).id] for f in FINGERS)
    assert np.linalg.norm(left - right) == pytest.approx(0.0, abs=1e-12)
    sim.put(omx.pose("home"), g.upper)
    left, right = (sim.data.xpos[sim.model.body(f).id] for f in FINGERS)
    assert np.linalg.norm(left - right) == pytest.approx(gripper_.max_width(g), abs=1e-12)


@pytest.mark.parametrize("world", ["default", "cluttered", "no table"])
def test_contacts_are_exactly_the_pairs_robokin_checks(omx, world):
    robot = {"default": omx, "cluttered": cluttered(omx), "no table": omx.with_scene(Scene(table=False))}[world]
    m = mujoco.MjModel.from_xml_string(mjcf(robot))
    pairs = {frozenset((m.geom(a).name, m.geom(b).name)) for a, b in zip(m.pair_geom1, m.pair_geom2, strict=True)}
    assert pairs == {frozenset(p) for p in robot.collision.pairs(robot.world).names}
    assert len(pairs) == m.npair  # each once
    assert np.all(m.pair_margin == 0.0) and np.all(m.pair_gap == 0.0)
    assert np.all(m.geom_contype == 0)  # no pair of robokin's geoms touches but through those pairs
    assert not m.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT
    assert (TABLE in [m.geom(i).name for i in range(m.ngeom)]) == robot.world.table


def test_pairs_the_scene_allows_are_not_in_contact(omx):
    robot = cluttered(omx)
    a, b = robot.collision.pairs(robot.world).names[0]
    allowed = robot.with_scene(robot.world.allowing([(a, b), ("crate", TABLE)]))
    m = mujoco.MjModel.from_xml_string(mjcf(allowed))
    pairs = {frozenset((m.geom(x).name, m.geom(y).name)) for x, y in zip(m.pair_geom1, m.pair_geom2, strict=True)}
    assert frozenset((a, b)) not in pairs
    assert pairs == {frozenset(p) for p in allowed.collision.pairs(allowed.world).names}


def test_the_table_top_is_at_the_scenes_height(omx):
    robot = omx.with_scene(Scene(table_z=-0.03))
    m = mujoco.MjModel.from_xml_string(mjcf(robot))
    assert m.geom(TABLE).pos[2] == pytest.approx(-0.03)
    assert m.geom_type[m.geom(TABLE).id] == mujoco.mjtGeom.mjGEOM_PLANE


def test_the_collision_shapes_carry_no_mass_and_the_mass_geoms_never_collide(omx):
    m = mujoco.MjModel.from_xml_string(mjcf(cluttered(omx)))
    named = {s.name for s in cluttered(omx).collision.shapes} | {s.name for s in cluttered(omx).world.obstacles}
    for i in range(m.ngeom):
        if m.geom(i).name in named:
            assert m.geom_group[i] < 3  # drawn
        elif m.geom(i).name != TABLE:
            assert m.geom_group[i] == 3 and m.geom_contype[i] == 0 and m.geom_conaffinity[i] == 0
    bare = mujoco.MjModel.from_xml_string(mjcf(omx))
    np.testing.assert_allclose(m.body_mass, bare.body_mass)  # a carried object or obstacle weighs nothing
    assert m.body_mass[m.body(body_name(omx.joint_names[-1])).id] > 0.0


def _distance(sim: Sim, pair: frozenset[str]) -> float:
    """MuJoCo's own signed distance of two geoms (``mj_geomDistance``, m)."""
    a, b = sorted(pair)
    m = sim.model
    return float(mujoco.mj_geomDistance(m, sim.data, m.geom(a).id, m.geom(b).id, 0.05, np.zeros(6)))


@pytest.mark.parametrize("world", ["default", "cluttered"])
def test_mujoco_sees_the_penetrations_robokin_predicts_and_no_others(omx, world):
    """Every pair robokin sees more than 0.5 mm deep is a MuJoCo contact, and every MuJoCo contact
    more than 0.5 mm deep a pair robokin sees penetrating; their depths agree within 1 mm (MuJoCo's
    contact depth up to :data:`SHALLOW` deep; beyond, MuJoCo's contact point of a box on a
    cylinder may be a millimetre off its exact depth, and the depth is compared with MuJoCo's
    exact signed distance, ``mj_geomDistance``, which is compared at every depth)."""
    robot = omx if world == "default" else cluttered(omx)
    sim = Sim(robot)
    names = robot.collision.pairs(robot.world).names
    agreed: dict[frozenset[str], float] = {}  # each pair seen penetrating: the largest depth difference
    wrong: list[str] = []
    bad = configurations(robot, 300, seed=3)
    known: list[float] = []
    for k, (q, g) in enumerate(bad):
        w = gripper_.width(robot.gripper, g)
        c = clearances(robot.collision, robot.world, robot.fk_frames(q)[None], 0.01, opening=w)
        predicted = {frozenset(names[p]): float(c.distance[0, p]) for p in np.nonzero(c.distance[0] < 0.0)[0]}
        sim.put(q, g)
        seen = sim.contacts()
        if k >= len(bad) - 4:
            known.append(min(predicted.values(), default=0.0))
        at = f"q={np.round(q, 4).tolist()} gripper={g:.4f}"
        pairs = {p for p, d in predicted.items() if d < -DEEP} | {p for p, d in seen.items() if d < -DEEP}
        for pair in pairs:
            ours, contact = predicted.get(pair), seen.get(pair)
            if ours is None or contact is None:
                wrong.append(
                    f"{at}: {' / '.join(sorted(pair))}: robokin "
                    + ("no penetration" if ours is None else f"{ours * 1000:.2f} mm")
                    + ", MuJoCo "
                    + ("no contact" if contact is None else f"{contact * 1000:.2f} mm")
                )
                continue
            exact = _distance(sim, pair)
            diff = abs(exact - ours)
            if ours > -SHALLOW or contact > -SHALLOW:
                diff = max(diff, abs(contact - ours))
            if diff > AGREE:
                wrong.append(
                    f"{at}: {' / '.join(sorted(pair))}: robokin {ours * 1000:.2f} mm, MuJoCo contact "
                    f"{contact * 1000:.2f} mm, mj_geomDistance {exact * 1000:.2f} mm"
                )
            else:
                agreed[pair] = max(agreed.get(pair, 0.0), diff)
    assert not wrong, f"{len(wrong)} disagreements:\n" + "\n".join(wrong[:25])
    assert max(known) < -0.005  # the folded arm and the tool under the table do penetrate
    assert any(TABLE in p for p in agreed)  # the table, and pairs of links, were among those compared
    assert any(TABLE not in p for p in agreed)
    print(f"\n{world}: {len(agreed)} pairs agree, max depth difference {max(agreed.values()) * 1000:.3f} mm")
    for pair, diff in sorted(agreed.items(), key=lambda kv: sorted(kv[0])):
        print(f"  {' / '.join(sorted(pair))}: {diff * 1000:.3f} mm")


def test_the_simulator_builds_the_robots_world_and_a_task_world_changes_only_the_check(tmp_path, omx):
    robot = cluttered(omx)
    with SimBackend(robot, state_dir=tmp_path) as sim:
        m = sim.model
        for s in robot.world.obstacles:
            assert m.geom(s.name).id >= 0
        assert m.geom_bodyid[m.geom("crate").id] == 0  # fixed obstacles are static
        assert m.npair == robot.collision.pairs(robot.world).count
        with sim.world(Scene()):
            assert sim.model is m and sim.robot.world.obstacles == ()
        assert sim.robot is robot


@pytest.mark.parametrize("mode", ["servo", "ideal"])
def test_the_table_holds_an_arm_driven_into_it_past_robokins_check(tmp_path, omx, mode):
    """Physics, not the check: a goal sent straight to the simulated servos presses the arm into the
    table, and the table stops it (no contact deeper than a few millimetres)."""
    with SimBackend(omx, state_dir=tmp_path, mode=mode) as sim:
        m, d = sim.model, sim.data
        under = next(q for q, ok, _ in omx.ik([0.2, 0.0, -0.05], math.pi / 2).candidates if ok)
        table = m.geom(TABLE).id
        deepest = 0.0
        sim._command(under)  # the servos pull towards 50 mm below the table top, past every check
        for k in range(1500):  # 3 s
            sim._control()
            mujoco.mj_step(m, d)
            if k % 10 == 0:
                for c in d.contact[: d.ncon]:
                    if table in (c.geom1, c.geom2):
                        deepest = min(deepest, float(c.dist))
        assert deepest < 0.0  # it did press on the table
        assert deepest > -0.005
        assert sim.tool_pose()[2, 3] > 0.0  # the tool stayed above the table top
