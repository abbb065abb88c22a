"""The compiled accelerator of the collision check (numba, the ``fast`` extra) against the NumPy
reference: the same answers (1e-12) on the same inputs, kernel by kernel and check by check; and
the switch that turns it on and off. CI installs the extra: nothing here is skipped without it."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import robokin
from robokin.collision import _numba as nb
from robokin.collision import accel, check
from robokin.collision.distance import pair_distance
from robokin.collision.pairs import Measure, box_gap
from robokin.motion.trajectory import Trajectory

ROOT = Path(__file__).resolve().parents[2]
OMX = robokin.load("omx")
TOL = 1e-12


def _rotations(rng: np.random.Generator, n: int) -> np.ndarray:
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    w, x, y, z = q.T
    return np.stack(
        (
            np.stack((1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)), -1),
            np.stack((2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)), -1),
            np.stack((2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)), -1),
        ),
        1,
    )


def _poses(rng: np.random.Generator, n: int, spread: float = 0.08) -> tuple[np.ndarray, np.ndarray]:
    Ta, Tb = np.tile(np.eye(4), (n, 1, 1)), np.tile(np.eye(4), (n, 1, 1))
    Ta[:, :3, :3], Tb[:, :3, :3] = _rotations(rng, n), _rotations(rng, n)
    Ta[:, :3, 3] = rng.uniform(-0.1, 0.1, (n, 3))
    Tb[:, :3, 3] = Ta[:, :3, 3] + rng.uniform(-spread, spread, (n, 3))
    return Ta, Tb


def _desk_robot() -> robokin.Robot:
    return OMX.with_scene(robokin.load_scene(ROOT / "examples" / "desk.toml"))


def _quintic(a: np.ndarray, b: np.ndarray, duration: float = 2.0) -> Trajectory:
    t = np.linspace(0.0, duration, int(duration * 100) + 1)
    s = t / duration
    f = 10 * s**3 - 15 * s**4 + 6 * s**5
    return Trajectory(t, a + f[:, None] * (b - a), np.zeros((len(t), len(a))))


def _same_contact(a: check.Contact | None, b: check.Contact | None) -> None:
    assert (a is None) == (b is None), (a, b)
    if a is None or b is None:
        return
    assert (a.a, a.b) == (b.a, b.b)
    assert a.first == b.first and a.time == b.time
    assert a.distance == pytest.approx(b.distance, abs=TOL)
    np.testing.assert_allclose(a.tool, b.tool, atol=TOL)
    np.testing.assert_allclose(a.point, b.point, atol=TOL)


def test_the_compiled_check_reaches_the_numpy_checks_verdict_on_every_move() -> None:
    """Clear and refused moves on the desk (the benchmark's and random ones): the same contact,
    the same configuration, the same depth."""
    robot = _desk_robot()
    home = robot.pose("home")
    rng = np.random.default_rng(11)
    ends = [np.array([1.1, 0.5, 0.1, 0.9]), np.array([0.0, 0.9, 0.0, 0.9])]
    ends += list(robot.random_configurations(30, rng))
    refused = 0
    for b in ends:
        traj = _quintic(home, b)
        accel.use(False)
        want = check.first_contact(robot, traj.t, traj.q)
        accel.use(True)
        got = check.first_contact(robot, traj.t, traj.q)
        accel.use(None)
        _same_contact(want, got)
        refused += want is not None
    assert 5 <= refused <= len(ends) - 5, refused


def test_the_compiled_check_of_one_configuration_and_of_a_start_within_the_margin() -> None:
    robot = _desk_robot()
    for q in robot.random_configurations(40, np.random.default_rng(3)):
        accel.use(False)
        want = check.first_contact(robot, np.zeros(1), q[None])
        accel.use(True)
        got = check.first_contact(robot, np.zeros(1), q[None])
        accel.use(None)
        _same_contact(want, got)
    # a start 2 mm above the table: it may rise, not sink
    q0 = np.array([0.0, 0.9, 0.0, 0.9])
    for b in (np.array([0.0, 0.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0, 1.0])):
        traj = _quintic(q0, b)
        accel.use(False)
        want = check.first_contact(robot, traj.t, traj.q)
        accel.use(True)
        got = check.first_contact(robot, traj.t, traj.q)
        accel.use(None)
        _same_contact(want, got)


def test_the_compiled_frames_are_fk_frames_and_the_shape_poses_world_poses() -> None:
    for robot in (OMX, robokin.load("ur5e")):
        q = robot.random_configurations(50, np.random.default_rng(5))
        m = Measure(robot.collision, robot.world, q)
        chain, shapes, buf, _ = check._fast_args(m)
        for k in range(len(q)):
            nb.shape_poses(k, m.q, chain, shapes, buf)
            nb.shape_centres(k, m.q, chain, shapes, buf)
        F, poses, centres = buf[0], buf[5], buf[3]
        np.testing.assert_allclose(F[:, : robot.dof + 2], robot.fk_frames(q), atol=TOL, rtol=0)
        want = robot.collision.world_poses(q)
        np.testing.assert_allclose(poses, want, atol=TOL, rtol=0)
        np.testing.assert_allclose(centres, want[:, :, :3, 3], atol=TOL, rtol=0)


def test_the_compiled_box_gap_and_box_distance_are_numpys() -> None:
    rng = np.random.default_rng(8)
    n = 3000
    Ta, Tb = _poses(rng, n)
    ha, hb = rng.uniform(0.005, 0.05, (n, 3)), rng.uniform(0.005, 0.05, (n, 3))
    # some pairs turned about a common axis (parallel edges: the tie path), some touching faces
    Tb[: n // 10, :3, :3] = Ta[: n // 10, :3, :3]
    want_gap = box_gap(Ta, ha, Tb, hb)
    want = pair_distance("box", ha, Ta, "box", hb, Tb).distance
    got_gap = np.array([nb.box_gap(Ta[i], ha[i], Tb[i], hb[i]) for i in range(n)])
    got = np.array([nb.box_box(Ta[i], ha[i], Tb[i], hb[i]) for i in range(n)])
    np.testing.assert_allclose(got_gap, want_gap, atol=TOL, rtol=0)
    np.testing.assert_allclose(got, want, atol=TOL, rtol=0)
    assert 0.2 < (want < 0).mean() < 0.8


def test_the_compiled_table_distance_is_measures() -> None:
    robot = _desk_robot()
    q = robot.random_configurations(30, np.random.default_rng(4))
    m = Measure(robot.collision, robot.world, q)
    pr = m.pairs
    p = np.flatnonzero(pr.type == 2)
    k = np.repeat(np.arange(len(q)), len(p))
    pp = np.tile(p, len(q))
    want = m.table(k, pp)
    e, rc, rs = m.low_terms
    got = [nb.table_distance(m.poses[kk, pr.a[j]], e[pr.a[j]], rc[pr.a[j]], rs[pr.a[j]], robot.world.table_z)
           for kk, j in zip(k, pp, strict=True)]  # fmt: skip
    np.testing.assert_allclose(got, want, atol=TOL, rtol=0)


def test_the_switch_follows_use_then_the_environment_then_the_time_spent(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv(accel.ENV, raising=False)
    monkeypatch.setattr(accel, "_spent", 0.0)
    assert not accel.enabled()  # a fresh process checks with NumPy first
    accel.spent(accel.SWITCH_AFTER)
    assert accel.enabled()  # then switches (numba is installed: the fast extra)
    monkeypatch.setattr(accel, "_spent", 0.0)
    monkeypatch.setenv(accel.ENV, "1")
    assert accel.enabled()
    try:
        accel.use(False)
        assert not accel.enabled()
        monkeypatch.setenv(accel.ENV, "0")
        accel.use(True)
        assert accel.enabled()
    finally:
        accel.use(None)
    assert not accel.enabled()


def test_numpy_checks_count_towards_the_switch(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv(accel.ENV, raising=False)
    monkeypatch.setattr(accel, "_spent", 0.0)
    robot = _desk_robot()
    traj = _quintic(robot.pose("home"), np.array([0.2, -0.3, 0.3, 0.2]))
    check.first_contact(robot, traj.t, traj.q)
    assert 0.0 < accel._spent < accel.SWITCH_AFTER


def test_import_robokin_fk_and_one_check_do_not_import_numba() -> None:
    code = (
        "import sys, robokin\n"
        "robokin.load('omx').fk([0, -1, 1, 0])\n"
        "assert 'numba' not in sys.modules, 'numba imported'\n"
        "import numpy as np\n"
        "from robokin.collision import check\n"
        "robot = robokin.load('omx')\n"
        "c = check.first_contact(robot, np.array([0.0, 1.0]), np.array([[0, -1, 1, 0], [0, 0.9, 0, 0.9]]))\n"
        "assert 'numba' not in sys.modules, 'numba imported by one check'\n"
    )
    env = {k: v for k, v in os.environ.items() if k != accel.ENV}
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, env=env)
    assert r.returncode == 0, r.stderr


def test_with_the_accelerator_off_a_check_does_not_import_numba() -> None:
    code = (
        "import sys, numpy as np, robokin\n"
        "from robokin.collision import check\n"
        "robot = robokin.load('omx')\n"
        "c = check.first_contact(robot, np.array([0.0, 1.0]), np.array([[0, -1, 1, 0], [0, 0.9, 0, 0.9]]))\n"
        "assert c is not None and c.b == 'table', c\n"
        "assert 'numba' not in sys.modules, 'numba imported'\n"
    )
    env = {**os.environ, accel.ENV: "0"}
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, env=env)
    assert r.returncode == 0, r.stderr


def test_the_compiled_box_pairs_give_numpys_distances_and_points() -> None:
    """pair_distance of boxes, both paths, on random poses: overlapping, apart, turned about a common
    axis (tied cross axes: the edge fallback), face on face, a box on the other's corner."""
    rng = np.random.default_rng(12)
    n = 4000
    Ta, Tb = _poses(rng, n)
    ha, hb = rng.uniform(0.005, 0.05, (n, 3)), rng.uniform(0.005, 0.05, (n, 3))
    Tb[: n // 8, :3, :3] = Ta[: n // 8, :3, :3]  # parallel
    quarter = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    Tb[n // 8 : n // 4, :3, :3] = Ta[n // 8 : n // 4, :3, :3] @ quarter  # turned about a common axis
    ha[:10], hb[:10] = 0.02, 0.02  # equal boxes: the order of A and B is by their keys
    Tb[:5, :3, 3] = Ta[:5, :3, 3] + Ta[:5, :3, 0] * 0.04  # face on face, touching
    accel.use(False)
    want = pair_distance("box", ha, Ta, "box", hb, Tb)
    accel.use(True)
    got = pair_distance("box", ha, Ta, "box", hb, Tb)
    accel.use(None)
    for name in ("distance", "point_a", "point_b"):
        np.testing.assert_allclose(getattr(got, name), getattr(want, name), atol=TOL, rtol=0, err_msg=name)
    assert 0.2 < (want.distance < 0).mean() < 0.8


def test_the_compiled_check_with_a_carried_cube_an_opening_and_another_robot() -> None:
    """Shapes the tool carries (after the robot's own), a given gripper opening, the UR5e."""
    from robokin.shapes import TOOL, box

    T = np.eye(4)
    T[0, 3] = 0.03
    cube = box((0.02, 0.02, 0.02), T, link=TOOL, name="cube")
    desk = robokin.load_scene(ROOT / "examples" / "desk.toml")
    cases = [
        (OMX.with_scene(desk.with_obstacles(cube)), None),
        (OMX.with_scene(desk), 0.01),
        (robokin.load("ur5e"), None),
    ]
    rng = np.random.default_rng(21)
    for robot, opening in cases:
        for b in robot.random_configurations(8, rng):
            traj = _quintic(robot.pose("home"), b)
            accel.use(False)
            want = check.first_contact(robot, traj.t, traj.q, opening=opening)
            accel.use(True)
            got = check.first_contact(robot, traj.t, traj.q, opening=opening)
            accel.use(None)
            _same_contact(want, got)
