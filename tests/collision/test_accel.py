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
from robokin import accel
from robokin.collision import _numba as nb
from robokin.collision import _numba_cyl as nc
from robokin.collision import check, distance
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


def _cylinder_problems(kind_a: str, n: int, seed: int) -> tuple[np.ndarray, ...]:
    """Random box/cylinder - cylinder pairs (about half overlapping) and the edge cases: parallel
    axes, turned about a common axis, touching (a cap on a face or a cap, sides side by side, a rim
    on a rim), the same centre (deep), equal shapes at one pose, tiny and flat and needle sizes.
    Returns ``Ta, Tb, ha, hb`` and where the shapes are equal cylinders at one pose (``tied``)."""
    rng = np.random.default_rng(seed)
    Ta, Tb = _poses(rng, n)
    ha, hb = rng.uniform(0.005, 0.05, (n, 3)), rng.uniform(0.005, 0.05, (n, 3))
    if kind_a == "cylinder":
        ha[:, 2] = 0.0
    hb[:, 2] = 0.0
    ra, la = (ha[:, 0], ha[:, 1]) if kind_a == "cylinder" else (ha[:, 0], ha[:, 2])
    rb, lb = hb[:, 0], hb[:, 1]
    e = n // 16
    parts = [slice(k * e, (k + 1) * e) for k in range(10)]
    quarter = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    Tb[parts[0], :3, :3] = Ta[parts[0], :3, :3]  # parallel axes
    Tb[parts[1], :3, :3] = Ta[parts[1], :3, :3] @ quarter  # turned about A's z
    s = parts[2]  # B's cap on A's top (a face or a cap), touching, shifted sideways a little
    Tb[s, :3, :3] = Ta[s, :3, :3] @ quarter
    shift = rng.uniform(-0.5, 0.5, (e, 1)) * np.minimum(ra, rb)[s, None]
    Tb[s, :3, 3] = Ta[s, :3, 3] + Ta[s, :3, 2] * (la[s] + lb[s])[:, None] + Ta[s, :3, 0] * shift
    s = parts[3]  # side by side along A's x, parallel, touching (cylinders) or on a face (boxes)
    Tb[s, :3, :3] = Ta[s, :3, :3]
    Tb[s, :3, 3] = Ta[s, :3, 3] + Ta[s, :3, 0] * (ra[s] + rb[s])[:, None]
    s = parts[4]  # rim on rim: B's axis tilted, its rim at A's top rim
    Tb[s, :3, 3] = Ta[s, :3, 3] + Ta[s, :3, 2] * (la[s] + lb[s])[:, None] + Ta[s, :3, 0] * (ra[s] + rb[s])[:, None]
    s = parts[5]  # deep: the same centre
    Tb[s, :3, 3] = Ta[s, :3, 3]
    s = parts[6]  # slightly overlapping (the GJK check)
    Tb[s, :3, :3] = Ta[s, :3, :3]
    Tb[s, :3, 3] = Ta[s, :3, 3] + Ta[s, :3, 2] * (la[s] + lb[s] - 3e-6)[:, None]
    s = parts[7]  # tiny, flat and needle sizes
    hb[s, 0] = rng.choice([1e-5, 0.02], e)
    hb[s, 1] = rng.choice([1e-5, 0.03], e)
    ha[s, 0] = rng.choice([1e-5, 0.02], e)
    if kind_a == "cylinder":
        ha[s, 1] = rng.choice([1e-5, 0.03], e)
        ha[parts[8]], Ta[parts[8]] = hb[parts[8]], Tb[parts[8]]  # equal cylinders at one pose
    # two cylinders with parallel axes (and equal ones at one pose) have a continuum of equally
    # near (or deep) witness points: which one is named is decided by rounding-level ties between
    # candidates, and NumPy's own choice there changes with its CPU dispatch (np.arctan2 is SVML's
    # with AVX-512, the C library's without); the distances still agree to 1e-12
    tied = np.zeros(n, dtype=bool)
    if kind_a == "cylinder":
        tied = np.abs(np.einsum("ni,ni->n", Ta[:, :3, 2], Tb[:, :3, 2])) > 1.0 - 1e-9
    return Ta, Tb, ha, hb, tied


def _same_witnesses(got: tuple[np.ndarray, ...], want: tuple[np.ndarray, ...], problem: tuple[np.ndarray, ...]) -> None:
    """The same signed distances and points (1e-12); where tied (see :func:`_cylinder_problems`)
    the same distances, and each path's points are witnesses: ``|d|`` apart, each on or inside its
    own shape."""
    Ta, Tb, ha, hb, tied = problem
    kind_a = "cylinder" if (ha[:, 2] == 0.0).all() else "box"
    d, pa, pb = got
    np.testing.assert_allclose(d, want[0], atol=TOL, rtol=0, err_msg="distance")
    np.testing.assert_allclose(pa[~tied], want[1][~tied], atol=TOL, rtol=0, err_msg="point_a")
    np.testing.assert_allclose(pb[~tied], want[2][~tied], atol=TOL, rtol=0, err_msg="point_b")
    if not tied.any():
        return
    at = np.tile(np.eye(4), (int(tied.sum()), 1, 1))
    for p, q, w in ((pa, pb, d), (want[1], want[2], want[0])):
        np.testing.assert_allclose(np.linalg.norm(p - q, axis=-1)[tied], np.abs(w[tied]), atol=TOL, rtol=0)
        for kind, h, T, x in ((kind_a, ha, Ta, p), ("cylinder", hb, Tb, q)):
            at[:, :3, 3] = x[tied]
            inside = pair_distance(kind, h[tied], T[tied], "sphere", np.zeros(3), at).distance
            assert inside.max() < 1e-12, inside.max()


def _core_of(kind: str, half: np.ndarray, T: np.ndarray) -> distance._Core:
    n = len(T)
    flat = distance._flat
    return distance._core(
        kind, flat(half, (n,), n, (3,)), flat(T[:, :3, :3], (n,), n, (3, 3)), flat(T[:, :3, 3], (n,), n, (3,))
    )


@pytest.mark.parametrize(("kind_a", "seed"), [("box", 31), ("box", 33), ("cylinder", 32), ("cylinder", 34)])
def test_the_compiled_cylinder_pairs_give_numpys_distances_and_points(kind_a: str, seed: int) -> None:
    """The compiled box-cylinder and cylinder-cylinder cores against NumPy's ``_solve`` on the
    same cores: signed distance, both points and the direction (1e-12); then pair_distance both
    ways (the compiled path wherever it dispatches to these kernels)."""
    n = 4000
    Ta, Tb, ha, hb, tied = _cylinder_problems(kind_a, n, seed)
    A, B = _core_of(kind_a, ha, Ta), _core_of("cylinder", hb, Tb)
    accel.use(False)
    want = distance._core_pair(A, B)
    accel.use(None)
    fn = nc.box_cyl if kind_a == "box" else nc.cyl_cyl
    c = np.ascontiguousarray
    got = fn(c(A.c), c(A.R), c(A.h), c(B.c), c(B.R), c(B.h))
    problem = (Ta, Tb, ha, hb, tied)
    _same_witnesses((got[0], got[1].T, got[2].T), (want[0], want[1].T, want[2].T), problem)
    np.testing.assert_allclose(got[3][:, ~tied], want[3][:, ~tied], atol=1e-9, rtol=0, err_msg="direction")
    d = want[0]
    assert 0.2 < (d < 0).mean() < 0.8
    assert ((d > -1e-5) & (d < 0)).sum() > 10 and (np.abs(d) < 1e-9).sum() > 10  # GJK's and touching
    accel.use(False)
    ref = pair_distance(kind_a, ha, Ta, "cylinder", hb, Tb)
    accel.use(True)
    fast = pair_distance(kind_a, ha, Ta, "cylinder", hb, Tb)
    accel.use(None)
    _same_witnesses(tuple(fast), tuple(ref), problem)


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
