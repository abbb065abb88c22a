"""Numeric IK: success that is real, batches that equal single solves, honest failures.

Every success claimed by the solver is checked here independently: ``robot.fk`` of the answer,
the position error, the rotation angle ``2 asin(|R_t - R|_F / sqrt(8))`` (exact for small angles)
and ``robot.check_limits``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import robokin
from robokin.geometry import matrix_from_axis_angle, wrap_angle
from robokin.ik import numeric_batch
from robokin.ik.numeric_result import NumericIKBatch, NumericIKResult
from robokin.ik.problem import NumericModel
from tests.conftest import DATA


def errors(arm: robokin.Robot, q: np.ndarray, T: np.ndarray) -> tuple[float, float]:
    """Position error (m) and rotation angle (rad) between ``fk(q)`` and ``T``."""
    F = arm.fk(q)
    angle = 2.0 * math.asin(min(1.0, float(np.linalg.norm(F[:3, :3] - T[:3, :3])) / math.sqrt(8.0)))
    return float(np.linalg.norm(F[:3, 3] - T[:3, 3])), angle


def assert_really_solved(arm: robokin.Robot, res: NumericIKResult, T: np.ndarray, tol: float = 1e-9,
                         position_only: bool = False) -> None:  # fmt: skip
    assert np.all(np.isfinite(res.q)) and res.q.shape == (arm.dof,)
    assert arm.check_limits(res.q) == ()
    ep, eo = errors(arm, res.q, T)
    assert ep <= tol
    if not position_only:
        assert eo <= tol
    assert abs(ep - res.residual_position_m) < 1e-12


def solve_all(arm: robokin.Robot, Ts: np.ndarray, **kw: object) -> list[NumericIKResult]:
    return [arm.ik_numeric(T, **kw) for T in Ts]


def assert_same_solves(batch: NumericIKBatch, singles: list[NumericIKResult]) -> None:
    """The batch and the looped single solves agree: the same success flags and answers within 1e-12.

    Not bit for bit: NumPy's SIMD kernels (``np.arctan2``, ``np.sin``, ... on AVX-512 and others) and
    ``math.*`` may differ in the last bit, and a solve amplifies that to ~1e-13. What holds on every
    CPU is the same outcome and the same answer to far below any tolerance the solver works to.
    """
    np.testing.assert_array_equal(batch.success, [s.success for s in singles])
    np.testing.assert_allclose(batch.q, np.array([s.q for s in singles]), rtol=0.0, atol=1e-12)
    np.testing.assert_allclose(batch.residual_position_m, [s.residual_position_m for s in singles], rtol=0, atol=1e-12)
    np.testing.assert_allclose(
        batch.residual_orientation_rad, [s.residual_orientation_rad for s in singles], rtol=0.0, atol=1e-12
    )


# ------------------------------------------------------------------------ reachable targets
@pytest.mark.parametrize(
    ("name", "mask"), [("omx", "pose"), ("omx", "position"), ("ur5e", "pose"), ("ur5e", "position")]
)
def test_random_reachable_targets_are_reached_and_every_success_is_real(name, mask):
    arm = robokin.load(name)
    Q = arm.random_configurations(1000, rng=20260101)
    Ts = arm.fk(Q)
    results = solve_all(arm, Ts, mask=mask)
    wins = [r for r in results if r.success]
    assert len(wins) >= 999
    for r, T in zip(results, Ts, strict=True):
        assert r.mask == mask and r.solver == "numeric"
        if r.success:
            assert_really_solved(arm, r, T, position_only=mask == "position")
        else:
            assert r.reason and np.all(np.isfinite(r.q)) and arm.check_limits(r.q) == ()


def test_targets_start_from_near_and_are_still_all_reached(omx, ur5e):
    for arm in (omx, ur5e):
        Q = arm.random_configurations(300, rng=5)
        Ts = arm.fk(Q)
        for r, T in zip(solve_all(arm, Ts, near=arm.pose("home")), Ts, strict=True):
            assert r.success
            assert_really_solved(arm, r, T)


def test_the_numeric_and_closed_form_solvers_agree_on_omx_position_pitch_targets(omx):
    rng = np.random.default_rng(7)
    for q in omx.random_configurations(500, rng):
        T = omx.fk(q)
        p, w = T[:3, 3], float(omx.pitch(q))
        near = np.clip(q + rng.normal(0.0, 0.01, 4), omx.lower, omx.upper)  # picks q's branch
        closed = omx.ik(p, w, near=near)
        num = omx.ik(p, w, near=near, solver="numeric")
        assert closed.best is not None and num.success and num.mask == "position+pitch"
        assert np.max(np.abs(wrap_angle(num.q - closed.best))) < 1e-6
        assert np.max(np.abs(wrap_angle(closed.best - q))) < 1e-6


def test_near_keeps_the_solution_on_its_branch(ur5e, omx):
    rng = np.random.default_rng(3)
    found = 0
    for q_a in ur5e.random_configurations(40, rng):
        T = ur5e.fk(q_a)
        other = ur5e.ik_numeric(T, q0=ur5e.random_configurations(1, rng)[0])
        if not other.success or np.max(np.abs(wrap_angle(other.q - q_a))) < 0.5:
            continue
        found += 1
        for q in (q_a, other.q):
            r = ur5e.ik(T, near=q + 0.02)
            assert r.success and r.restarts == 0
            np.testing.assert_allclose(r.q, q, atol=1e-6)
    assert found >= 10
    # the OMX's elbow up and elbow down, chosen by near
    res = omx.ik([0.2, 0.05, 0.12], 0.6)
    assert len(res.solutions) >= 2
    for s in res.solutions:
        if s.within_limits:
            r = omx.ik([0.2, 0.05, 0.12], 0.6, near=s.q + 0.02, solver="numeric")
            np.testing.assert_allclose(r.q, s.q, atol=1e-6)


@pytest.mark.parametrize("name", ["omx", "ur5e", str(DATA / "omx_x.urdf")])
def test_the_solvers_own_kernel_agrees_with_fk_and_the_jacobian(name):
    arm = robokin.load(name)
    model = NumericModel.from_chain(arm.chain, arm.chain.kernels.fk, arm.planar)
    rng = np.random.default_rng(0)
    masks = ["pose", "position"] + (["position+pitch"] if arm.has_closed_form else [])
    w = 1.0 / model.scale
    for q in arm.random_configurations(50, rng):
        T = arm.fk(q + rng.normal(0.0, 0.3, arm.dof))
        J = arm.jacobian(q)
        for mask in masks:
            extra = {"pose": T[:3, :3].ravel().tolist(), "position": [], "position+pitch": [0.4]}[mask]
            target = T[:3, 3].tolist() + extra
            r = model.evaluator(mask)(q.tolist(), target)
            rows = [w * J[0], w * J[1], w * J[2]]
            if mask == "pose":
                rows += [J[3], J[4], J[5]]
            elif mask == "position+pitch":
                rows.append(np.array(model.pitch_row))
            Jw = np.array(rows)
            A = Jw.T @ Jw
            upper = [A[i, j] for i in range(arm.dof) for j in range(i, arm.dof)]
            np.testing.assert_allclose(r[3 : 3 + len(upper)], upper, atol=1e-12)
            ep = float(np.linalg.norm(T[:3, 3] - arm.fk(q)[:3, 3]))
            assert abs(r[1] - ep) < 1e-12


# ------------------------------------------------------------------------ batches
@pytest.mark.parametrize(
    ("name", "mask", "seeded"),
    [
        ("omx", "pose", None),
        ("omx", "pose", "near"),
        ("omx", "position+pitch", None),
        ("omx", "position", "q0"),
        ("ur5e", "pose", None),
        ("ur5e", "position", "near"),
    ],
)
def test_a_batch_gives_the_looped_single_solves_to_within_1e_12(name, mask, seeded):
    arm = robokin.load(name)
    Q = arm.random_configurations(300, rng=42)
    Ts = arm.fk(Q)
    seeds = np.clip(Q + 0.3, arm.lower, arm.upper)
    kw = {} if seeded is None else {seeded: seeds}
    if mask == "position+pitch":
        P, W = Ts[:, :3, 3], arm.pitch(Q)
        batch = arm.ik_numeric_batch(P, W, **kw)
        singles = [arm.ik_numeric(p, float(w)) for p, w in zip(P, W, strict=True)]
    else:
        batch = arm.ik_numeric_batch(Ts, mask=mask, **kw)
        singles = [
            arm.ik_numeric(T, mask=mask, **({} if seeded is None else {seeded: seeds[i]})) for i, T in enumerate(Ts)
        ]
    assert len(batch) == 300 and batch.mask == mask and batch.success.mean() >= 0.99
    assert_same_solves(batch, singles)


def test_a_batch_of_failing_targets_gives_the_looped_single_solves_to_within_1e_12(omx):
    Q = omx.random_configurations(60, rng=8)
    T = omx.fk(Q)
    T[::2, :3, 3] += [0.3, 0.0, 0.0]  # half of them out of reach: every restart runs
    batch = omx.ik_numeric_batch(T, restarts=5)
    singles = [omx.ik_numeric(t, restarts=5) for t in T]
    assert not batch.success[::2].any()
    assert_same_solves(batch, singles)


def test_a_batch_keeps_every_iterate_within_the_joint_limits(omx, monkeypatch):
    seen: list[np.ndarray] = []
    evaluate = numeric_batch._evaluate

    def spy(fn, X, T):
        seen.append(X.copy())
        return evaluate(fn, X, T)

    monkeypatch.setattr(numeric_batch, "_evaluate", spy)
    monkeypatch.setattr(numeric_batch, "HANDOFF", 0)  # every step on the vector path
    Q = omx.random_configurations(500, rng=9)
    Q[:, 1] = np.clip(Q[:, 1] * 1.2, -1.5, 1.5)  # many solutions on or near a limit
    b = omx.ik_numeric_batch(omx.fk(Q))
    assert b.success.mean() >= 0.998
    X = np.concatenate(seen, axis=1)  # (n, all evaluations)
    boxed = [1, 2, 3]  # joint 1 spans a whole turn: it runs free and is wrapped at the end
    assert np.all(X[boxed] >= omx.lower[boxed, None]) and np.all(X[boxed] <= omx.upper[boxed, None])
    assert np.all(omx.within_limits(b.q))


def test_a_batch_of_reachable_and_unreachable_targets_flags_each(ur5e):
    Q = ur5e.random_configurations(40, rng=1)
    T = ur5e.fk(Q)
    T[::4, :3, 3] += [1.5, 1.5, 0.0]  # out of reach
    b = ur5e.ik_numeric_batch(T)
    assert not b.success[::4].any() and b.success[1::4].all()
    assert np.all(np.isfinite(b.q)) and np.all(np.isfinite(b.residual_position_m))
    assert np.all(b.residual_position_m[::4] > 0.1)
    with pytest.raises(robokin.UnreachableError, match="target 0"):
        b.require()


def test_an_empty_batch_returns_empty_arrays(omx):
    b = omx.ik_numeric_batch(np.zeros((0, 4, 4)))
    assert b.q.shape == (0, 4) and b.success.shape == (0,) and len(b) == 0


# ------------------------------------------------------------------------ no false success
def unreachable_cases(omx, ur5e):
    far = np.eye(4)
    far[:3, 3] = [0.5, 0.1, 0.2]
    up_from_below = omx.fk([0.0, 0.0, 0.0, 0.0])
    up_from_below[:3, :3] = matrix_from_axis_angle([0.0, 1.0, 0.0], -math.pi / 2)  # tool pointing up
    up_from_below[:3, 3] = [0.2, 0.0, 0.05]
    rolled = omx.fk([0.3, 0.2, 0.1, 0.4])
    rolled[:3, :3] = rolled[:3, :3] @ matrix_from_axis_angle([1.0, 0.0, 0.0], 0.3)  # a 4-joint arm cannot roll
    ur_far = np.eye(4)
    ur_far[:3, 3] = [1.5, 0.5, 0.3]
    return [
        (omx, far, {}),
        (omx, far[:3, 3], {}),
        (omx, [0.2, 0.0, 0.05], {"pitch": -math.pi / 2, "solver": "numeric"}),
        (omx, up_from_below, {}),
        (omx, rolled, {}),
        (ur5e, ur_far, {}),
        (ur5e, ur_far[:3, 3], {}),
    ]


def test_unreachable_targets_fail_with_a_reason_and_finite_numbers(omx, ur5e):
    for arm, target, kw in unreachable_cases(omx, ur5e):
        r = arm.ik(target, **kw)
        assert isinstance(r, NumericIKResult)
        assert not r.success and r.best is None
        assert isinstance(r.reason, str) and "misses it by" in r.reason
        assert np.all(np.isfinite(r.q)) and arm.check_limits(r.q) == ()
        assert math.isfinite(r.residual_position_m) and math.isfinite(r.residual_orientation_rad)
        assert max(r.residual_position_m, r.residual_orientation_rad) > 1e-9
        with pytest.raises(robokin.UnreachableError):
            r.require()


def test_the_closed_form_says_which_orientation_the_omx_cannot_take(omx):
    T = omx.fk([0.3, 0.2, 0.1, 0.4])
    T[:3, :3] = T[:3, :3] @ matrix_from_axis_angle([1.0, 0.0, 0.0], 0.3)
    r = omx.ik(T, solver="closed-form")
    assert not r.success and r.solver == "closed-form"
    assert "vertical plane through joint 1" in (r.reason or "")
    assert 0.1 < r.residual_orientation_rad < 0.31


def test_a_target_only_reached_beyond_a_joint_limit_fails_and_names_the_joint(omx):
    q = np.array([0.4, 1.5, 0.8, 0.3])
    T = omx.fk(q + np.array([0.0, 0.15, 0.0, 0.0]))  # joint2 0.15 rad past its upper limit
    r = omx.ik_numeric(T)
    assert not r.success
    assert "joint2" in (r.reason or "")
    assert omx.check_limits(r.q) == () and r.q[1] <= 1.5


def test_success_means_the_tolerance_that_was_asked_for(ur5e):
    Q = ur5e.random_configurations(100, rng=77)
    for tol in (1e-4, 1e-12):
        for T in ur5e.fk(Q):
            r = ur5e.ik_numeric(T, tol=tol, tol_angle=tol)
            if r.success:
                ep, eo = errors(ur5e, r.q, T)
                assert ep <= tol and eo <= tol and r.residual_position_m <= tol


# ------------------------------------------------------------------------ boundary and singularities
def stretched_omx(omx, rng, count):
    arm = omx.planar
    Q = omx.random_configurations(count, rng)
    Q[:, 2] = arm.a3 - arm.a2  # links 2 and 3 in line: the edge of the workspace
    return Q


def test_omx_targets_on_the_workspace_boundary_are_reached(omx):
    for q in stretched_omx(omx, np.random.default_rng(4), 60):
        T = omx.fk(q)
        for mask in ("pose", "position"):
            r = omx.ik_numeric(T, mask=mask)
            assert r.success
            assert_really_solved(omx, r, T, position_only=mask == "position")


def test_omx_targets_just_beyond_the_boundary_fail_by_the_gap(omx):
    arm = omx.planar
    for q in stretched_omx(omx, np.random.default_rng(6), 5):
        q[3] = arm.a4 - arm.a3  # link 4 in line too: the tool point as far from joint 2 as it gets
        F = omx.fk_frames(q)
        p = omx.fk(q)[:3, 3]
        out = (p - F[2][:3, 3]) / np.linalg.norm(p - F[2][:3, 3])
        r = omx.ik_numeric(p + 0.001 * out)  # 1 mm further out along the stretched arm
        assert not r.success
        assert 0.999e-3 < r.residual_position_m < 1.0e-3 + 1e-9
        assert np.all(np.isfinite(r.q)) and omx.check_limits(r.q) == ()


def test_omx_targets_over_the_base_axis_are_reached(omx):
    res = omx.ik([0.012, 0.0, 0.25], -math.pi / 2, near=[0.7, -0.2, 0.1, -1.5])  # pointing up over joint 1
    q = res.require()
    T = omx.fk(q)
    for kw in ({}, {"near": [0.0, -1.0, 1.0, 0.0]}, {"mask": "position"}, {"solver": "numeric"}):
        r = omx.ik(T, **kw)
        assert r.success
        assert_really_solved(omx, r, T, position_only=kw.get("mask") == "position")


def shoulder_singular_ur5e(ur5e):
    """A UR5e configuration with the wrist centre on the shoulder axis (found by golden search on
    the smallest singular value over joint 2)."""
    base = np.array([0.3, 0.85, 1.2, -0.7, 1.1, 0.4])
    lo, hi = 0.80, 0.90

    def smallest(x):
        q = base.copy()
        q[1] = x
        return np.linalg.svd(ur5e.jacobian(q), compute_uv=False)[-1]

    g = (math.sqrt(5.0) - 1.0) / 2.0
    for _ in range(80):
        a, b = hi - g * (hi - lo), lo + g * (hi - lo)
        if smallest(a) < smallest(b):
            hi = b
        else:
            lo = a
    base[1] = (lo + hi) / 2
    assert smallest(base[1]) < 1e-8
    return base


def test_ur5e_singular_configurations_are_reached(ur5e):
    rng = np.random.default_rng(12)
    cases = []
    for q in ur5e.random_configurations(20, rng):
        stretched, wrist = q.copy(), q.copy()
        stretched[2] = 0.0  # elbow straight
        wrist[4] = 0.0  # wrist 1 and wrist 3 axes in line
        cases += [stretched, wrist]
    cases.append(shoulder_singular_ur5e(ur5e))
    for q in cases:
        T = ur5e.fk(q)
        for kw in ({}, {"near": q + 0.3}):
            r = ur5e.ik_numeric(T, **kw)
            assert r.success
            assert_really_solved(ur5e, r, T)


def test_ur5e_targets_beyond_its_reach_fail_by_at_least_the_gap(ur5e):
    links = 0.425 + 0.3922 + 0.1333 + 0.0997 + 0.0996  # more than the UR5e can reach from its shoulder
    shoulder = np.array([0.0, 0.0, 0.1625])
    for direction in ([1.0, 0.0, 0.0], [0.0, 0.6, 0.8], [-0.6, 0.0, -0.8]):
        r = ur5e.ik_numeric(shoulder + (links + 0.01) * np.array(direction))
        assert not r.success
        assert r.residual_position_m >= 0.01
        assert np.all(np.isfinite(r.q)) and ur5e.check_limits(r.q) == ()


# ------------------------------------------------------------------------ starts and seeds
def test_the_seed_makes_the_restarts_deterministic(omx):
    T = omx.fk([0.4, 1.5, 0.95, 0.3])
    T[:3, 3] = [0.4, 0.1, 0.2]  # out of reach: every restart runs
    a, b = omx.ik_numeric(T, seed=5), omx.ik_numeric(T, seed=5)
    assert not a.success and a.restarts == 30
    np.testing.assert_array_equal(a.q, b.q)
    assert (a.iterations, a.reason) == (b.iterations, b.reason)
    c = omx.ik_numeric(T, seed=6, restarts=3)
    assert c.restarts == 3 and c.iterations < a.iterations


def test_circular_joints_end_on_the_turn_nearest_near(ur5e):
    q = np.array([-2.5, -1.2, 1.0, 1.8, 1.3, -0.4])
    T = ur5e.fk(q)
    near = q + np.array([2 * math.pi, 0.0, 0.0, -2 * math.pi, 0.0, 2 * math.pi]) + 0.05
    r = ur5e.ik(T, near=near)
    assert r.success
    np.testing.assert_allclose(r.q, q + [2 * math.pi, 0.0, 0.0, -2 * math.pi, 0.0, 2 * math.pi], atol=1e-6)


# ------------------------------------------------------------------------ one interface
def test_ik_takes_the_closed_form_where_the_model_has_one(omx, ur5e):
    q = np.array([0.3, -0.4, 0.5, 0.2])
    T = omx.fk(q)
    assert isinstance(omx.ik(T[:3, 3], float(omx.pitch(q))), robokin.IKResult)  # unchanged
    auto = omx.ik(T)
    assert auto.solver == "closed-form" and auto.success and auto.iterations == 0
    np.testing.assert_allclose(auto.q, q, atol=1e-9)
    forced = omx.ik(T, solver="numeric")
    assert forced.solver == "numeric" and forced.success
    assert omx.ik(T[:3, 3]).mask == "position"
    assert omx.ik(T[:3, 3], rotation=T[:3, :3]).mask == "pose"
    assert omx.ik(T, mask="position").mask == "position"
    Tu = ur5e.fk([0.3, -1.2, 1.0, -0.5, 0.8, 0.2])
    assert ur5e.ik(Tu).solver == "numeric"
    with pytest.raises(robokin.RobokinError, match="no closed-form IK"):
        ur5e.ik([0.3, 0.1, 0.4], 0.0)
    with pytest.raises(robokin.RobokinError, match="solver='numeric'"):
        ur5e.ik(Tu, solver="closed-form")
    with pytest.raises(robokin.RobokinError, match="yaw joint followed by three parallel pitch"):
        ur5e.ik([0.3, 0.1, 0.4], 0.0, solver="numeric")


def test_bad_numeric_inputs_raise_input_errors(omx):
    T = omx.fk([0.1, 0.2, 0.3, 0.4])
    skewed = T.copy()
    skewed[:3, :3] *= 1.1
    for args, kw, words in [
        ((skewed,), {}, "not a rotation"),
        ((T,), {"solver": "fast"}, "solver must be"),
        ((T,), {"mask": "orientation"}, "mask must be"),
        ((T,), {"tol": -1.0}, "tol must be a positive"),
        ((T,), {"restarts": 2.5}, "restarts must be a whole number"),
        ((T,), {"pitch": 0.3}, "already holds the orientation"),
        ((T[:3, 3],), {"mask": "pose"}, "needs a 4x4 pose"),
        (([0.2, 0.0],), {}, "4x4 pose or a position"),
        (([0.2, float("nan"), 0.1],), {}, "finite"),
    ]:
        with pytest.raises(robokin.InputError, match=words):
            omx.ik(*args, **kw)
    with pytest.raises(robokin.InputError, match="one configuration or one per target"):
        omx.ik_numeric_batch(np.stack([T, T]), near=np.zeros((3, 4)))


def test_any_serial_arm_is_solved_including_a_prismatic_joint(tmp_path):
    path = tmp_path / "slider.toml"
    path.write_text(
        """
[robot]
name = "slider"
[[joint]]
name = "turn"
axis = [0, 0, 1]
lower = -2
upper = 2
velocity = 1
[[joint]]
name = "lift"
type = "prismatic"
xyz = [0.1, 0, 0.2]
axis = [0, 0, 1]
lower = 0
upper = 0.5
velocity = 1
[[joint]]
name = "tilt"
xyz = [0.2, 0, 0]
axis = [0, 1, 0]
lower = -1.5
upper = 1.5
velocity = 1
[tool]
xyz = [0.15, 0, 0]
"""
    )
    arm = robokin.load(path)
    assert not arm.has_closed_form
    Q = arm.random_configurations(200, rng=2)
    for T in arm.fk(Q):
        r = arm.ik(T[:3, 3])
        assert r.success
        assert_really_solved(arm, r, T, position_only=True)
