"""The collision check every motion passes: sampling, what it guarantees, refusals, margins."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import robokin
from robokin import accel
from robokin.collision import check
from robokin.collision.model import clearances
from robokin.errors import CollisionError
from robokin.motion.plan import plan_joints, plan_pose_move
from robokin.motion.trajectory import Trajectory
from robokin.scene import TABLE, Scene
from robokin.shapes import Shape, box, sphere

OMX = robokin.load("omx")
#: the OMX on servos that rest on their goals: its plans are checked alone, with no predicted path
#: of sagging servos beside them (tests/motion/test_predicted_path.py checks that)
RIGID = dataclasses.replace(OMX, servos=())
HOME = np.array([0.0, -1.0, 1.0, 0.0])
DOWN = math.pi / 2


def extreme_points(shape: Shape, T: np.ndarray) -> np.ndarray:
    """``(..., m, 3)`` points of the shape whose motion bounds that of every point of it (a box's
    corners; for round shapes, points of their surface in 26 directions around their ends)."""
    h = shape.half
    if shape.kind == "box":
        local = np.array([[sx * h[0], sy * h[1], sz * h[2]] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    else:
        dirs = np.array(
            [[a, b, c] for a in (-1, 0, 1) for b in (-1, 0, 1) for c in (-1, 0, 1) if (a, b, c) != (0, 0, 0)]
        )
        dirs = dirs / np.linalg.norm(dirs, axis=1, keepdims=True)
        ends = [0.0] if shape.kind == "sphere" else [-h[1], h[1]]
        local = np.concatenate([dirs * h[0] + [0.0, 0.0, e] for e in ends])
    return np.einsum("...ij,mj->...mi", T[..., :3, :3], local) + T[..., None, :3, 3]


def random_moves(robot: robokin.Robot, count: int, seed: int) -> list[tuple[np.ndarray, np.ndarray]]:
    rng = np.random.default_rng(seed)
    qs = robot.random_configurations(2 * count, rng)
    return [(qs[2 * i], qs[2 * i + 1]) for i in range(count)]


def test_no_point_of_any_shape_moves_more_than_a_step_between_two_checked_configurations() -> None:
    model = OMX.collision
    for a, b in random_moves(OMX, 8, 1):
        t = np.array([0.0, 1.0])
        tt, qq = check.densify(OMX, t, np.stack([a, b]), check.MAX_STEP)
        assert np.all(np.diff(tt) > 0) and np.allclose(qq[0], a) and np.allclose(qq[-1], b)
        poses = model.world_poses(qq)
        worst = 0.0
        for s, shape in enumerate(model.shapes):
            P = extreme_points(shape, poses[:, s])
            worst = max(worst, float(np.linalg.norm(np.diff(P, axis=0), axis=-1).max()))
        assert worst <= check.MAX_STEP * (1 + 1e-9), worst


def _desk() -> Scene:
    return Scene(
        (
            box((0.04, 0.04, 0.12), _at(0.22, 0.08, 0.06), name="post"),
            sphere(0.03, _at(0.15, -0.18, 0.12), name="ball"),
            box((0.3, 0.02, 0.02), _at(0.2, 0.0, 0.32), name="bar"),
        )
    )


def _at(x: float, y: float, z: float) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = x, y, z
    return T


def test_a_move_the_check_lets_pass_keeps_the_margin_less_one_step_everywhere_along_it() -> None:
    robot = OMX.with_scene(_desk())
    scene = robot.world
    passed = refused = 0
    rng = np.random.default_rng(2)
    for a in robot.random_configurations(40, rng):
        b = np.clip(a + rng.uniform(-0.4, 0.4, 4), robot.lower, robot.upper)  # short moves: a dense grid stays small
        if check.in_collision(robot, np.stack([a, b])).any():
            continue
        traj = Trajectory(np.array([0.0, 1.0]), np.stack([a, b]), np.zeros((2, 4)))
        contact = check.first_contact(robot, traj.t, traj.q)
        # twice as dense as the check, every pair that may come within the margin measured exactly
        _, qq = check.densify(robot, traj.t, traj.q, check.MAX_STEP / 2)
        d = clearances(robot.collision, scene, robot.fk_frames(qq), scene.margin + check.MAX_STEP).distance
        if contact is None:
            passed += 1
            assert d.min() >= scene.margin - check.MAX_STEP - 1e-9
        else:
            refused += 1
            p = robot.collision.pairs(scene).names.index((contact.a, contact.b))
            assert d[:, p].min() < scene.margin + 1e-9
    assert passed > 5, (passed, refused)


@pytest.mark.parametrize("compiled", [False, True], ids=["numpy", "numba"])
def test_the_adaptive_check_decides_as_measuring_every_pair_at_every_step_would(compiled: bool) -> None:
    """first_contact against the brute force it stands for: every pair measured exactly at every
    configuration of densify, the start rule applied; same verdict, same first configuration.
    Both paths: the NumPy reference and the compiled accelerator (:mod:`robokin.accel`)."""
    accel.use(compiled)
    try:
        _adaptive_against_brute_force()
    finally:
        accel.use(None)


def _adaptive_against_brute_force() -> None:
    robot = OMX.with_scene(_desk())
    scene = robot.world
    s = check.step(scene.margin)
    rng = np.random.default_rng(7)
    refused = passed = 0
    for a in robot.random_configurations(24, rng):
        b = np.clip(a + rng.uniform(-0.4, 0.4, 4), robot.lower, robot.upper)
        t = np.array([0.0, 1.0])
        tt, qq = check.densify(robot, t, np.stack([a, b]), s)
        # exact wherever it could matter (a bound above the margin plus a step is not within it)
        d = clearances(robot.collision, scene, robot.fk_frames(qq), scene.margin + 2 * s).distance
        limit = check.start_limits(d[0], scene.margin, s)
        bad = d < limit
        contact = check.first_contact(robot, t, np.stack([a, b]))
        near_limit = np.abs(d - limit).min() < 1e-9  # a verdict a last bit could flip
        if near_limit:
            continue
        if not bad.any():
            passed += 1
            assert contact is None
            continue
        refused += 1
        assert contact is not None
        k = int(np.nonzero(bad.any(axis=1))[0][0])
        assert contact.first == pytest.approx(tt[k], abs=1e-12)
        p = robot.collision.pairs(scene).names.index((contact.a, contact.b))
        assert bad[k, p]
    assert passed >= 3 and refused >= 3, (passed, refused)


def test_a_refused_move_names_a_pair_that_an_independent_library_finds_too_close_then() -> None:
    import coal  # the test extra's independent reference (installed by scripts/check.sh)

    robot = OMX.with_scene(_desk())
    model, scene = robot.collision, robot.world
    refused = 0
    for a, b in random_moves(robot, 30, 4):
        if check.in_collision(robot, np.stack([a, b])).any():
            continue
        contact = check.first_contact(robot, np.array([0.0, 1.0]), np.stack([a, b]))
        if contact is None:
            continue
        refused += 1
        assert contact.first <= contact.time and contact.distance < scene.margin
        q = a + contact.time * (b - a)
        shapes = {s.name: (s, T) for s, T in zip(model.shapes, model.world_poses(q), strict=True)}
        shapes |= {o.name: (o, o.pose) for o in scene.fixed}
        if contact.b == TABLE:
            (s, T), other = shapes[contact.a], (coal.Halfspace(np.array([0.0, 0.0, 1.0]), 0.0), np.eye(4))
        else:
            (s, T), (o, To) = shapes[contact.a], shapes[contact.b]
            other = (_coal(coal, o), To)
        d = _coal_distance(coal, (_coal(coal, s), T), other)
        assert d == pytest.approx(contact.distance, abs=2e-4), (contact, d)
    assert refused > 3


def _coal(coal, s: Shape):  # type: ignore[no-untyped-def]
    h = s.half
    return {
        "box": lambda: coal.Box(*(2 * h)),
        "sphere": lambda: coal.Sphere(h[0]),
        "capsule": lambda: coal.Capsule(h[0], 2 * h[1]),
        "cylinder": lambda: coal.Cylinder(h[0], 2 * h[1]),
    }[s.kind]()


def _coal_distance(coal, a, b) -> float:  # type: ignore[no-untyped-def]
    def tf(T: np.ndarray):  # type: ignore[no-untyped-def]
        out = coal.Transform3s()
        out.setRotation(np.array(T[:3, :3]))
        out.setTranslation(np.array(T[:3, 3]))
        return out

    req = coal.DistanceRequest()
    req.enable_signed_distance = True
    return float(coal.distance(a[0], tf(a[1]), b[0], tf(b[1]), req, coal.DistanceResult()))


def test_the_tool_driven_into_the_table_is_refused_with_the_part_the_table_and_where() -> None:
    q = OMX.ik([0.2, 0.0, -0.05], DOWN).best
    assert q is not None
    with pytest.raises(CollisionError) as e:
        plan_joints(OMX, HOME, q)
    err = e.value
    assert err.b == TABLE and err.distance < -0.04 and err.exit_code == 9
    assert "into the table" in str(err) and "with the tool at" in str(err) and "\n" not in str(err)
    fields = err.fields()
    assert fields["collision"] == [err.a, TABLE] and fields["depth"] == pytest.approx(-err.distance)
    assert 0 < err.time <= float(plan_joints(OMX, HOME, HOME).trajectory.duration) + 10


def test_the_arm_folded_into_itself_is_refused() -> None:
    with pytest.raises(CollisionError):
        plan_joints(OMX, HOME, [0.0, 1.5, 1.4, 1.9])  # on the way it goes into the table first
    with pytest.raises(CollisionError) as e:
        plan_joints(OMX.with_scene(Scene(table=False)), HOME, [0.0, 1.5, 1.4, 1.9])
    assert TABLE not in (e.value.a, e.value.b), str(e.value)
    assert e.value.distance < 0


def test_a_clearance_margin_is_honoured_to_the_tenth_of_a_millimetre() -> None:
    from robokin.collision.distance import halfspace_distance

    goal = OMX.ik([0.2, 0.0, 0.1], DOWN, near=HOME).best
    assert goal is not None
    model = OMX.collision
    poses = model.world_poses(goal)
    low = [
        halfspace_distance(s.kind, s.half, T)
        for s, T in zip(model.shapes, poses, strict=True)
        if s.link.startswith("finger")
    ]
    lowest = min(low, key=lambda d: float(d.distance)).point_a  # the fingertips' lowest point at the goal
    assert lowest[0] > 0.15  # under the gripper, far from the base
    ball = sphere(0.01, _at(float(lowest[0]), float(lowest[1]), float(lowest[2]) - 0.006 - 0.01), name="ball")
    for margin, ok in ((0.005, True), (0.0065, False)):
        robot = RIGID.with_scene(Scene((ball,), table=False, margin=margin))
        d = check.measure(robot, goal[None]).distance.min()
        assert d == pytest.approx(0.006, abs=1e-6)
        if ok:
            plan_joints(robot, HOME, goal)
        else:
            with pytest.raises(CollisionError, match="ball"):
                plan_joints(robot, HOME, goal)


def test_a_start_within_the_margin_may_move_away_but_not_closer() -> None:
    near_table = OMX.ik([0.2, 0.0, 0.045], DOWN, near=HOME).best
    assert near_table is not None
    d0 = check.measure(OMX, near_table[None]).distance.min()
    up = OMX.ik([0.2, 0.0, 0.1], DOWN, near=near_table).best
    lower = OMX.ik([0.2, 0.0, 0.035], DOWN, near=near_table).best
    # pick a margin the start is inside
    robot = OMX.with_scene(Scene(margin=min(0.1, d0 + 0.004)))
    plan_joints(robot, near_table, up)  # away: fine
    with pytest.raises(CollisionError):
        plan_joints(robot, near_table, lower)


def test_a_box_on_a_straight_line_blocks_the_line_while_a_joint_move_goes_round_it() -> None:
    robot = OMX.with_scene(Scene((box((0.025, 0.025, 0.025), _at(0.15, 0.0, 0.1), name="block"),)))
    a = robot.ik([0.15, -0.1, 0.1], DOWN, near=HOME).best
    assert a is not None
    with pytest.raises(CollisionError, match=r"the line is blocked \d+% along it, with the tool at .*: .* block"):
        plan_pose_move(robot, a, [0.15, 0.1, 0.1], DOWN, line=True)
    plan = plan_pose_move(robot, a, [0.15, 0.1, 0.1], DOWN)
    assert plan.kind == "joint"


def test_ik_flags_a_self_colliding_solution_and_picks_a_clear_one() -> None:
    folded = np.array([0.0, 1.5, 1.4, 1.9])
    T = OMX.fk(folded)
    ik = OMX.ik(T[:3, 3], float(OMX.pitch(folded)), near=folded)
    flagged = check.collision_free(OMX, ik, folded)
    notes = {s.branch: s.collision for s in flagged.solutions}
    folded_branch = min(flagged.solutions, key=lambda s: float(np.abs(s.q - folded).max()))
    assert folded_branch.collision is not None, notes
    if flagged.best is not None:
        assert flagged.solutions[flagged.best_index].collision is None
        assert not check.in_collision(OMX, flagged.best)
    else:
        assert flagged.blocked and "collides" in (flagged.reason or "")
        with pytest.raises(CollisionError):
            flagged.require()


def test_the_check_of_many_configurations_matches_one_at_a_time() -> None:
    robot = OMX.with_scene(_desk())
    Q = robot.random_configurations(200, 3)
    batch = check.in_collision(robot, Q)
    one = np.array([check.collision_note(robot, q) is not None for q in Q])
    assert np.array_equal(batch, one)
    assert 0 < batch.sum() < len(Q)


def test_without_the_table_nothing_is_checked_against_it() -> None:
    q = OMX.ik([0.2, 0.0, -0.05], DOWN).best
    robot = OMX.with_scene(Scene(table=False))
    names = robot.collision.pairs(robot.world).names
    assert all(TABLE not in pair for pair in names)
    assert not check.in_collision(robot, q)


def test_checks_of_one_robot_in_several_scenes_each_see_their_own_obstacles() -> None:
    """A pair set keeps the scene's geometry from check to check (pairs._geometry): checks that
    alternate between scenes, with the scene given or the robot's own, each see that scene's
    obstacles, whatever was checked before."""
    a = OMX.ik([0.15, -0.1, 0.1], DOWN, near=HOME).best
    b = OMX.ik([0.15, 0.1, 0.1], DOWN, near=HOME).best
    assert a is not None and b is not None
    s = np.linspace(0.0, 1.0, 41)[:, None]
    t, q = s[:, 0] * 2.0, a + s * (b - a)
    x, y, z = OMX.fk(q[20])[:3, 3]  # the obstacles sit where the tool passes halfway
    block = Scene((box((0.02, 0.02, 0.02), _at(x, y, z), name="block"),))
    ball = Scene((sphere(0.02, _at(x, y, z), name="ball"),))
    free = OMX.with_scene(Scene())
    for _ in range(2):
        for scene, hit in ((block, "block"), (Scene(), None), (ball, "ball"), (block, "block")):
            c = check.first_contact(OMX, t, q, scene=scene)
            assert (c is None) == (hit is None) and (c is None or hit in (c.a, c.b)), (hit, c)
        assert check.first_contact(free, t, q) is None
        c = check.first_contact(OMX.with_scene(ball), t, q)
        assert c is not None and "ball" in (c.a, c.b)
