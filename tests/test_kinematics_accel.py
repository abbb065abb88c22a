"""The compiled kinematics (numba, robokin.ik._numba_kin) against the NumPy reference: batched FK of
the OMX, the UR5e and a robot with prismatic joints and a tilted axis, and the batched closed-form
IK of the OMX, every branch, unreachable targets, targets on joint 1's axis, huge ones and a joint
range wider than a turn; the same answers to 1e-12. Also the single-call fast paths (``fk`` of a
list or a 1-D array, ``ik`` of one target) against the general paths and against a product of the
chain's matrices written here, the same errors with the accelerator on and off, and the switch
(robokin.accel). CI installs the fast extra: nothing here is skipped without it."""

from __future__ import annotations

import dataclasses
import math
import os
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

import robokin
from robokin import accel
from robokin.chain import Chain
from robokin.chain_codegen import REDUCE_BEYOND
from robokin.errors import InputError
from robokin.geometry import wrap_angle
from robokin.ik import _numba_kin as nk
from robokin.ik.result import IKBatch
from robokin.model import WARM_CALLS, Robot

TOL = 1e-12

TRACK = """
[robot]
name = "track"

[[joint]]
name = "rail"
type = "prismatic"
xyz = [0.1, 0.0, 0.05]
axis = [1, 0, 0]
lower = -0.5
upper = 0.5
velocity = 1.0
acceleration = 2.0

[[joint]]
name = "yaw"
xyz = [0.0, 0.02, 0.1]
rpy = [0.1, -0.2, 0.3]
axis = [0, 0, -1]
lower = -3
upper = 3
velocity = 3.0
acceleration = 6.0

[[joint]]
name = "lift"
type = "prismatic"
xyz = [0.05, 0.0, 0.0]
axis = [0, 0.6, 0.8]
lower = -0.2
upper = 0.2
velocity = 1.0
acceleration = 2.0

[[joint]]
name = "tilt"
xyz = [0.1, 0.0, 0.0]
axis = [0.48, 0.6, 0.64]
lower = -2
upper = 2
velocity = 3.0
acceleration = 6.0

[tool]
name = "tip"
xyz = [0.08, 0.01, 0.0]
rpy = [0.0, 0.5, 0.0]
"""


@pytest.fixture(params=[False, True], ids=["numpy", "compiled"])
def path(request: pytest.FixtureRequest) -> Iterator[bool]:
    accel.enabled()  # the switch reads the environment; the test sets it
    accel.use(request.param)
    try:
        yield request.param
    finally:
        accel.use(None)


def both(fn, *args, **kw):  # type: ignore[no-untyped-def]
    """``fn(*args, **kw)`` on NumPy, then compiled."""
    try:
        accel.use(False)
        ref = fn(*args, **kw)
        accel.use(True)
        got = fn(*args, **kw)
    finally:
        accel.use(None)
    return ref, got


def track(tmp_path: Path) -> robokin.Robot:
    p = tmp_path / "track.toml"
    p.write_text(TRACK, encoding="utf-8")
    robot = robokin.load(p)
    assert [j.kind for j in robot.chain.joints] == ["prismatic", "revolute", "prismatic", "revolute"]
    return robot


def rodrigues(axis: np.ndarray, angle: float) -> np.ndarray:
    u = np.asarray(axis, dtype=float)
    K = np.array([[0.0, -u[2], u[1]], [u[2], 0.0, -u[0]], [-u[1], u[0], 0.0]])
    return np.eye(3) + math.sin(angle) * K + (1.0 - math.cos(angle)) * (K @ K)


def product(chain: Chain, q: np.ndarray) -> np.ndarray:
    """``base @ prod(origin_i @ M_i(q_i)) @ tool``, the chain's definition, matrix by matrix."""
    T = chain.base.copy()
    for j, v in zip(chain.joints, q, strict=True):
        M = np.eye(4)
        if j.kind == "prismatic":
            M[:3, 3] = j.axis * v
        else:
            M[:3, :3] = rodrigues(j.axis, float(v))
        T = T @ j.origin @ M
    return T @ chain.tool


def robots(tmp_path: Path) -> list[robokin.Robot]:
    omx = robokin.load("omx")
    return [omx, omx.with_base([0.1, -0.2, 0.3]), robokin.load("ur5e"), track(tmp_path)]


# ---------------------------------------------------------------------------------- batched FK
def test_batched_fk_is_the_same_compiled_and_on_numpy(tmp_path: Path) -> None:
    for robot in robots(tmp_path):
        Q = robot.random_configurations(5000, rng=1)  # above the parallel threshold
        ref, got = both(robot.fk, Q)
        assert got.shape == (5000, 4, 4)
        assert np.abs(got - ref).max() < TOL
        for i in range(0, 5000, 500):  # and both are the chain's definition
            assert np.abs(got[i] - product(robot.chain, Q[i])).max() < TOL
        small, big = both(robot.fk, Q[:7])  # the serial kernel
        assert np.abs(big - small).max() < TOL
        assert np.abs(big - ref[:7]).max() < TOL


def test_batched_fk_keeps_the_shape_of_the_batch(path: bool) -> None:
    omx = robokin.load("omx")
    Q = omx.random_configurations(24, rng=2).reshape(2, 3, 4, 4)
    T = omx.fk(Q)
    assert T.shape == (2, 3, 4, 4, 4)
    assert np.abs(T[1, 2, 3] - product(omx.chain, Q[1, 2, 3])).max() < TOL
    assert omx.fk(np.zeros((0, 4))).shape == (0, 4, 4)
    assert omx.fk(np.zeros((1, 4))).shape == (1, 4, 4)


def test_huge_angles_give_the_same_poses_on_both_paths() -> None:
    """Angles of 1e300 rad and more, and pairs whose sum overflows on NumPy's merged parallel
    joints (which then reduces them exactly): both paths give the pose of the reduced angles."""
    omx = robokin.load("omx")
    Q = np.array(
        [
            [1e300, 0.1, 0.2, 0.3],
            [0.1, 1e308, 1e308, 0.3],
            [-1e308, -1e308, -1e308, -1e308],
            [0.0, 1e300, -1e300, 2.0],
        ]
    )
    reduced = np.arctan2(np.sin(Q), np.cos(Q))
    ref, got = both(omx.fk, Q)
    assert np.isfinite(got).all() and np.isfinite(ref).all()
    for i in range(len(Q)):
        want = product(omx.chain, reduced[i])
        assert np.abs(ref[i] - want).max() < 1e-9
        assert np.abs(got[i] - want).max() < 1e-9
        assert np.abs(omx.fk(Q[i].tolist()) - want).max() < 1e-9  # the single call
        assert np.abs(omx.fk(Q[i]) - want).max() < 1e-9


@pytest.mark.parametrize(
    "bad, message",
    [
        ([0.0, math.nan, 0.0, 0.0], "joint2 = nan is not a finite number"),
        ([0.0, 0.0, math.inf, 0.0], "joint3 = inf is not a finite number"),
        ([0.0, 0.0, 0.0], "expected 4 joint values"),
        (["a", 0.0, 0.0, 0.0], "joint values must be numbers"),
        ([0.0, 0.0, 0.0, 10**400], "too large for a float"),
        ([[0.0, 0.0, 0.0, 0.0], [0.0, -math.inf, 0.0, 0.0]], "joint2 = -inf is not a finite number"),
    ],
)
def test_fk_refuses_what_it_refused_on_both_paths(path: bool, bad: object, message: str) -> None:
    fresh = Robot("omx", robokin.load("omx").chain)  # the first calls: Robot.fk
    warm = Robot("omx", robokin.load("omx").chain)
    for _ in range(WARM_CALLS):
        warm.fk([0.0] * 4)
    assert "fk" in vars(warm) and "fk" not in vars(fresh)  # the generated one, set on the instance
    for omx in (fresh, warm):
        with pytest.raises(InputError, match=message):
            omx.fk(bad)
        if isinstance(bad, list) and all(isinstance(v, float) for v in bad):
            with pytest.raises(InputError, match=message):
                omx.fk(np.array(bad))
        for shape in ((4, 1), (1, 4), (2, 2), (4, 4), (4, 0), ()):  # float arrays of other shapes
            a = np.zeros(shape)
            if a.shape[-1:] == (4,):
                assert np.abs(omx.fk(a) - omx.fk([0.0] * 4)).max() < TOL
            else:
                with pytest.raises(InputError):
                    omx.fk(a)


def test_single_fk_of_a_list_or_an_array_is_the_batch_row(tmp_path: Path) -> None:
    for robot in robots(tmp_path):
        Q = robot.random_configurations(200, rng=3)
        T = robot.fk(Q)
        for i in range(200):
            a = robot.fk(Q[i].tolist())
            b = robot.fk(Q[i])
            assert a.shape == b.shape == (4, 4) and a.dtype == b.dtype == np.float64
            assert np.abs(a - T[i]).max() < TOL and np.abs(b - T[i]).max() < TOL
            assert np.abs(a - product(robot.chain, Q[i])).max() < TOL
        # past the first calls: the robot's generated fk, set on the instance
        assert "fk" in vars(robot) and robot.fk.__code__.co_filename == "<robokin fk>"
        # other element types take the general path or the fast one: the same pose either way
        q = Q[0]
        for other in (tuple(q), q.astype(np.float32), [np.float64(v) for v in q], list(q.astype(np.float32))):
            want = product(robot.chain, np.asarray(other, dtype=float))
            assert np.abs(robot.fk(other) - want).max() < 1e-6
        ints = [0, 1, 0, 1][: robot.dof] + [0] * (robot.dof - 4)
        assert np.abs(robot.fk(ints) - product(robot.chain, np.array(ints, dtype=float))).max() < TOL
        out = robot.fk(Q[0].tolist())
        out[0, 0] = 5.0  # a fresh, writable array every call
        assert robot.fk(Q[0].tolist())[0, 0] != 5.0


# ---------------------------------------------------------------------------------- batched IK
def compare_batches(ref: IKBatch, got: IKBatch) -> None:
    for name in ("reachable", "within_limits", "has_best"):
        np.testing.assert_array_equal(getattr(got, name), getattr(ref, name), err_msg=name)
    for name in ("q", "best"):
        a, b = getattr(ref, name), getattr(got, name)
        np.testing.assert_array_equal(np.isnan(a), np.isnan(b), err_msg=name)
        ok = ~np.isnan(a)
        assert np.abs(wrap_angle(a[ok] - b[ok])).max(initial=0.0) < TOL, name
        assert np.abs(a[ok] - b[ok]).max(initial=0.0) < TOL, name  # the same turn, too
    scale = np.maximum(np.abs(ref.miss), 1.0)
    assert np.max(np.abs(got.miss - ref.miss) / scale, initial=0.0) < TOL


def test_batched_ik_of_reachable_targets_is_the_same_compiled() -> None:
    omx = robokin.load("omx")
    Q = omx.random_configurations(20000, rng=4)
    P = omx.fk(Q)[:, :3, 3]
    W = omx.pitch(Q)
    near = omx.random_configurations(20000, rng=5)
    for kw in ({}, {"near": near}, {"near": Q}, {"near": [1e200, -1e200, 0.0, 3.0]}):
        ref, got = both(omx.ik_batch, P, W, **kw)
        compare_batches(ref, got)
    ref, got = both(omx.ik_batch, P, W, near=Q)
    # every branch occurs, the reach-back ones too, and one of them is the configuration
    assert got.reachable.all(axis=1).any() and got.reachable[:, 2:].any() and got.reachable[:, :2].any()
    hit = np.nan_to_num(np.abs(wrap_angle(got.q - Q[:, None, :])).max(axis=-1), nan=np.inf) < 1e-6
    assert hit.any(axis=1).all()
    assert hit[:, 2:].any() and hit[:, :2].any()
    small_ref, small = both(omx.ik_batch, P[:9], W[:9], near=near[:9])  # the serial kernel
    compare_batches(small_ref, small)


def test_batched_ik_of_every_kind_of_target_is_the_same_compiled() -> None:
    """Unreachable (too far, too close), on joint 1's axis, huge, fully stretched, pitch +-pi."""
    omx = robokin.load("omx")
    rng = np.random.default_rng(6)
    P = rng.uniform(-0.5, 0.5, (6000, 3))
    W = rng.uniform(-math.pi, math.pi, 6000)
    arm = omx.planar
    assert arm is not None
    extra = [
        ([arm.x1, arm.y1, 0.2], 0.3),  # on joint 1's axis: q1 = near's
        ([arm.x1, arm.y1, 0.1], math.pi),
        ([1e200, -1e200, 3e200], 0.1),  # far beyond reach: only the miss
        ([1e300, 1e300, 1e300], -1.0),
        ([0.0, 0.0, 0.0], math.pi),
        ([0.012 + 0.024 + 0.124 + 0.126, 0.0, 0.0765 + 0.128], 0.0),  # joint 2's stretch line
    ]
    P = np.vstack([P, [p for p, _ in extra]])
    W = np.concatenate([W, [w for _, w in extra]])
    near = omx.random_configurations(len(W), rng=7)
    ref, got = both(omx.ik_batch, P, W, near=near)
    compare_batches(ref, got)
    assert (~got.reachable.any(axis=1)).sum() > 100 and (got.miss > 0).sum() > 100
    assert got.has_best.sum() > 100 and (got.reachable.any(axis=1) & ~got.has_best).sum() > 10
    assert got.miss[-3] > 1e299  # huge targets: a finite, huge miss


def test_batched_ik_of_an_arm_whose_yaw_passes_a_turn_is_the_same_compiled() -> None:
    omx = robokin.load("omx")
    j1 = dataclasses.replace(omx.chain.joints[0], lower=-0.5, upper=2.0 * math.pi)
    j4 = dataclasses.replace(omx.chain.joints[3], lower=-4.0, upper=2.5)
    chain = Chain((j1, *omx.chain.joints[1:3], j4), omx.chain.base, omx.chain.tool, omx.chain.tool_name)
    wide = dataclasses.replace(omx, chain=chain)
    assert wide.chain.wide_range
    Q = wide.random_configurations(8000, rng=8)
    P = wide.fk(Q)[:, :3, 3]
    W = wide.pitch(Q)
    ref, got = both(wide.ik_batch, P, W, near=Q)
    compare_batches(ref, got)
    assert (np.abs(got.best[got.has_best, 0]) > math.pi).any()  # a turn away, within the range
    for i in range(0, 8000, 400):  # the single target agrees
        one = wide.ik(P[i].tolist(), float(W[i]), near=Q[i].tolist())
        assert (one.best is None) == (not got.has_best[i])
        if one.best is not None:
            assert np.abs(one.best - got.best[i]).max() < TOL


def test_one_target_gets_what_the_compiled_batch_gets() -> None:
    """Every branch and its limit flags, best and reasons of the single-target solver (pure
    Python, whatever the switch says) against the compiled batch."""
    omx = robokin.load("omx")
    Q = omx.random_configurations(3000, rng=9)
    rng = np.random.default_rng(10)
    P = np.vstack([omx.fk(Q)[:, :3, 3], rng.uniform(-0.45, 0.45, (1000, 3))])
    W = np.concatenate([omx.pitch(Q), rng.uniform(-math.pi, math.pi, 1000)])
    near = omx.random_configurations(len(W), rng=11)
    accel.use(True)
    try:
        b = omx.ik_batch(P, W, near=near)
    finally:
        accel.use(None)
    kinds = set()
    for i in range(len(W)):
        one = omx.ik(P[i].tolist(), float(W[i]), near=near[i].tolist())
        assert (one.best is None) == (not b.has_best[i])
        assert one.reachable == bool(b.reachable[i].any())
        for s in one.solutions:
            k = ("front, elbow up", "front, elbow down", "back, elbow up", "back, elbow down").index(s.branch)
            assert b.reachable[i, k]
            assert np.abs(s.q - b.q[i, k]).max() < TOL, (i, s.branch)
            assert s.within_limits == bool(b.within_limits[i, k])
            kinds.add((s.branch, s.within_limits))
        if one.best is not None:
            assert np.abs(one.best - b.best[i]).max() < TOL
        elif not one.reachable:
            assert "beyond reach" in (one.reason or "") or "inner reach" in (one.reason or "")
            assert f"{b.miss[i] * 1000:.1f} mm" in (one.reason or "")
        else:
            assert "break joint limits" in (one.reason or "")
    assert len(kinds) == 8  # every branch, within and beyond the limits
    assert omx._ik._solve_one.__name__ == "solve1"  # past the first calls: the generated solver


# ---------------------------------------------------------------------------------- the switch
def run(code: str, **env: str) -> str:
    e = {k: v for k, v in os.environ.items() if k != accel.ENV}
    e.update(env)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=e, timeout=300, check=False)
    assert out.returncode == 0, out.stderr
    return out.stdout.strip()


def test_numba_is_loaded_only_when_the_accelerator_is_on() -> None:
    code = (
        "import sys, numpy as np, robokin\n"
        "arm = robokin.load('omx')\n"
        "arm.fk([0.1, 0.2, 0.3, 0.4]); arm.fk(np.zeros(4)); arm.ik([0.2, 0.0, 0.1], 1.5)\n"
        "arm.fk(np.zeros((50, 4))); arm.ik_batch(np.array([[0.2, 0.0, 0.1]]), 1.5)\n"
        "print('numba' in sys.modules)\n"
    )
    assert run(code) == "False"  # auto: far below the switch's time
    assert run(code, ROBOKIN_ACCEL="0") == "False"
    assert run(code, ROBOKIN_ACCEL="1") == "True"


def test_numpy_batches_count_towards_the_automatic_switch() -> None:
    code = (
        "import numpy as np, robokin\n"
        "from robokin import accel\n"
        "arm = robokin.load('omx')\n"
        "a = accel._spent; arm.fk(np.zeros((2000, 4))); b = accel._spent\n"
        "arm.ik_batch(np.full((2000, 3), 0.2), 0.5); c = accel._spent\n"
        "print(b > a, c > b)\n"
    )
    assert run(code, ROBOKIN_ACCEL="0") == "True True"


def test_the_chain_data_names_every_kind_of_joint(tmp_path: Path) -> None:
    robot = track(tmp_path)
    C, plain, kind, index, axes = nk.chain_data(robot.chain)
    assert kind.tolist() == [nk.PRISMATIC, nk.REVOLUTE_AXIS, nk.PRISMATIC, nk.REVOLUTE]
    assert index[1] == 2 and axes[1, 3] == -1.0  # about -z
    assert C.shape == (5, 3, 4) and plain.shape == (5,)
    assert plain[1] & 8 and not plain[2] & 8  # the yaw's origin rotates, the lift's does not


def test_the_generated_single_target_solver_is_planar_arm_solve() -> None:
    """``Robot.ik``'s generated solver (``PlanarArm.fast_solver``) against the written-out
    ``PlanarArm.solve``: the same branches, flags, best and reasons, reachable or not, targets on
    joint 1's axis."""
    omx = robokin.load("omx")
    arm, chain = omx.planar, omx.chain
    assert arm is not None
    fast = arm.fast_solver(chain)
    rng = np.random.default_rng(12)
    Q = omx.random_configurations(2000, rng)
    P = np.vstack([omx.fk(Q)[:, :3, 3], rng.uniform(-0.4, 0.4, (2000, 3)), [[0.012, 0.0, 0.2], [0.012, 0.0, 0.33]]])
    W = np.concatenate([omx.pitch(Q), rng.uniform(-math.pi, math.pi, 2000), [0.3, math.pi / 2]])
    near = omx.random_configurations(len(W), rng)
    missing = 0
    for i in range(len(W)):
        args = (*P[i].tolist(), float(W[i]), near[i].tolist())
        a, b = arm.solve(chain, *args), fast(*args)
        assert (a.best_index, a.reachable, a.reason) == (b.best_index, b.reachable, b.reason), i
        assert [(ok, name) for _, ok, name in a.candidates] == [(ok, name) for _, ok, name in b.candidates], i
        for (qa, _, _), (qb, _, _) in zip(a.candidates, b.candidates, strict=True):
            assert np.abs(np.array(qa) - np.array(qb)).max() < TOL
        missing += a.best is None
    assert 500 < missing < len(W) - 500


def outcome(fn, *args, **kw):  # type: ignore[no-untyped-def]
    """What ``fn`` answers: the result's solver-independent fields, or the exception."""
    try:
        r = fn(*args, **kw)
    except Exception as e:  # compared, not swallowed
        return (type(e), str(e))
    best = None if r.best is None else np.round(np.asarray(r.best), 9).tolist()
    return (type(r), best, getattr(r, "reason", None), getattr(r, "success", None))


def test_the_generated_ik_answers_as_robot_ik() -> None:
    """After WARM_CALLS single calls ``robot.ik`` is the robot's generated entry
    (``PlanarArm.fast_entry``): the common call answered inline, everything else by ``Robot.ik``:
    the same answers, reasons and errors as a robot that has not warmed up."""
    omx = robokin.load("omx")
    fresh, warm = Robot("omx", omx.chain, poses=omx.poses), Robot("omx", omx.chain, poses=omx.poses)
    for _ in range(WARM_CALLS):
        warm.ik([0.2, 0.0, 0.1], 0.5)
    assert "ik" in vars(warm) and warm.ik.__code__.co_filename == "<robokin ik>"
    rng = np.random.default_rng(21)
    Q = omx.random_configurations(300, rng)
    P = np.vstack([omx.fk(Q)[:, :3, 3], rng.uniform(-0.4, 0.4, (300, 3))])
    W = np.concatenate([omx.pitch(Q), rng.uniform(-math.pi, math.pi, 300)])
    near = omx.random_configurations(len(W), rng)
    for i in range(len(W)):
        p, w = P[i].tolist(), float(W[i])
        for kw in ({}, {"near": near[i].tolist()}, {"near": None}):
            a = warm.ik(p, w, **kw)
            b = omx.planar.solve(omx.chain, *p, w, kw.get("near") or fresh.ik_near())  # type: ignore[union-attr]
            assert (a.best_index, a.reachable, a.reason) == (b.best_index, b.reachable, b.reason), i
            if a.best is not None:
                assert np.abs(a.best - b.best).max() < TOL
    T = omx.fk(Q[0])
    p0, w0 = T[:3, 3].tolist(), float(omx.pitch(Q[0]))
    calls = [  # every argument the entry hands on, and bad ones
        ((p0, w0), {"solver": "numeric"}),
        ((p0, w0), {"solver": "closed-form"}),
        ((p0, w0), {"tol": 1e-6}),
        ((p0, w0), {"q0": [0.0] * 4}),
        ((p0, w0), {"mask": "position+pitch"}),
        ((np.array(p0), w0), {}),
        ((tuple(p0), w0), {}),
        ((p0, np.float64(w0)), {}),
        ((p0, 1), {}),
        ((p0, w0 + 2 * math.pi), {}),
        ((p0, w0), {"near": np.array(Q[1])}),
        ((p0, w0), {"near": [0.0, 0.0, 0.0]}),
        ((p0, w0), {"near": [0.0, math.nan, 0.0, 0.0]}),
        ((p0, w0), {"near": ["a", 0, 0, 0]}),
        (([p0[0], math.nan, p0[2]], w0), {}),
        (([p0[0], math.inf, p0[2]], w0), {}),
        ((["x", 0.0, 0.0], w0), {}),
        (([0.1, 0.2], w0), {}),
        (([1, 0, 0], w0), {}),
        ((p0, math.nan), {}),
        ((p0,), {}),
        ((T,), {}),
        ((p0, w0), {"rotation": T[:3, :3]}),
        ((p0, w0), {"solver": "fast"}),
        ((p0, w0), {"bogus": 1}),
    ]
    for args, kw in calls:
        assert outcome(warm.ik, *args, **kw) == outcome(fresh.ik, *args, **kw), (args, kw)
    assert "ik" not in vars(fresh)


def test_large_angles_are_reduced_the_same_way_on_every_path(path: bool) -> None:
    """Revolute angles from REDUCE_BEYOND on are reduced before any kernel adds them: the single
    call (before and after warming up), the batch (NumPy or compiled), fk_frames, the Jacobian
    and the pitch give the pose of the reduced angles (a sum of angles near 2**53 rounds by whole
    radians: hypothesis found 4 x 3.0024e15, where the batch and fk_frames disagreed by 0.96)."""
    omx = robokin.load("omx")
    warm = Robot("omx", omx.chain, poses=omx.poses)
    for _ in range(WARM_CALLS):
        warm.fk([0.0] * 4)
    cases = [
        [3.00239975e15] * 4,
        [1e5, -1e5, 2e5, 3.3e4],
        [1e300, 1e300, -1e300, 5.0],
        [2e4, 0.1, 0.2, 0.3],
        [9999.0, 9999.0, 9999.0, 9999.0],  # below the bound: added as they are
    ]
    for q in cases:
        reduced = [math.atan2(math.sin(v), math.cos(v)) if abs(v) >= REDUCE_BEYOND else v for v in q]
        want = product(omx.chain, np.array(reduced))
        tol = 1e-12 if max(map(abs, q)) >= REDUCE_BEYOND else 1e-10  # 4 x 9999 rad: their sum rounds
        a = np.array([q, q])
        for got in (omx.fk(q), warm.fk(q), warm.fk(np.array(q)), *omx.fk(a), *omx.fk_frames(a)[:, -1]):
            assert np.abs(got - want).max() < tol, q
        J = omx.jacobian(a)
        assert np.abs(J - omx.jacobian(np.array([reduced] * 2))).max() < tol
        assert abs(wrap_angle(float(omx.pitch(q)) - float(omx.pitch(reduced)))) < tol


def test_a_batch_never_takes_the_single_call_path() -> None:
    """A (..., n) batch goes straight to the batched kernels: not counted as a single call, and
    never turned into Python lists on the way (which took 140 ms for 100k rows)."""
    omx = robokin.load("omx")
    fresh = Robot("omx", omx.chain)
    Q = omx.random_configurations(64, rng=8)
    for batch in (Q, Q[:4], Q[:1], Q.reshape(4, 16, 4)):
        fresh.fk(batch)
    assert fresh.__dict__.get("_fk_calls", 0) == 0 and "fk" not in vars(fresh)


FLIPPED = """
[robot]
name = "flipped"
[[joint]]
name = "yaw"
xyz = [0.05, 0.02, 0.1]
axis = [0, 0, -1]
lower = -2.8
upper = 2.8
velocity = 1
[[joint]]
name = "shoulder"
xyz = [0.03, 0, 0.2]
axis = [0, 1, 0]
lower = -2.0
upper = 2.0
velocity = 1
[[joint]]
name = "elbow"
xyz = [0.3, 0, 0.05]
axis = [0, -1, 0]
lower = -2.5
upper = 2.5
velocity = 1
[[joint]]
name = "wrist"
xyz = [0.25, 0, 0]
axis = [0, -1, 0]
lower = -2.2
upper = 1.9
velocity = 1
[tool]
xyz = [0.1, 0, -0.02]
"""


def test_the_generated_solvers_of_an_arm_with_flipped_axes_are_planar_arm_solve(tmp_path: Path) -> None:
    """Joints 3 and 4 turning the other way (their signs in the code), joint 1 about -z, limits
    inside (-pi, pi]: the generated solver and the generated ik entry against PlanarArm.solve."""
    path = tmp_path / "flipped.toml"
    path.write_text(FLIPPED)
    robot = robokin.load(path)
    arm, chain = robot.planar, robot.chain
    assert arm is not None and arm._c[1:3] == (-1.0, -1.0) and not chain.wide_range
    fast = arm.fast_solver(chain)
    entry = arm.fast_entry(chain, [0.0] * 4, lambda *a, **k: pytest.fail("the entry handed on a plain call"))
    rng = np.random.default_rng(31)
    Q = robot.random_configurations(1500, rng)
    P = np.vstack([robot.fk(Q)[:, :3, 3], rng.uniform(-0.7, 0.7, (500, 3))])
    W = np.concatenate([robot.pitch(Q), rng.uniform(-math.pi, math.pi, 500)])
    near = robot.random_configurations(len(W), rng)
    found = 0
    for i in range(len(W)):
        p, w, n = P[i].tolist(), float(W[i]), near[i].tolist()
        ref = arm.solve(chain, *p, w, n)
        for got in (fast(*p, w, n), entry(p, w, near=n)):
            assert (got.best_index, got.reachable, got.reason) == (ref.best_index, ref.reachable, ref.reason), i
            for (qa, oka, na), (qb, okb, nb) in zip(ref.candidates, got.candidates, strict=True):
                assert (oka, na) == (okb, nb) and np.abs(np.array(qa) - np.array(qb)).max() < TOL, i
        found += ref.best is not None
    assert 500 < found < len(W)
