from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import robokin
from robokin.geometry import wrap_angle

OMX_LOWER = np.array([-math.pi, -1.5, -1.5, -1.7])
OMX_UPPER = np.array([math.pi, 1.5, 1.4, 1.97])


def in_limit_q():
    return st.tuples(
        *(st.floats(float(lo), float(hi), allow_nan=False) for lo, hi in zip(OMX_LOWER, OMX_UPPER, strict=True))
    ).map(np.array)


def target_of(arm, q):
    T = arm.fk(q)
    return T[:3, 3], float(arm.pitch(q))


def recovered(res, q, tol=1e-6):
    return any(np.max(np.abs(wrap_angle(s.q - q))) < tol for s in res.solutions)


@settings(max_examples=400, deadline=None)
@given(q=in_limit_q())
def test_ik_of_fk_contains_the_original_configuration(omx, q):
    p, w = target_of(omx, q)
    near = q if np.hypot(p[0] - 0.012, p[1]) < 1e-9 else None  # on joint 1's axis, ik keeps near's q1
    res = omx.ik(p, w, near=near)
    assert recovered(res, q)


@settings(max_examples=300, deadline=None)
@given(q=in_limit_q())
def test_every_returned_solution_puts_the_tool_on_the_target(omx, q):
    p, w = target_of(omx, q)
    res = omx.ik(p, w)
    assert res.solutions
    for s in res.solutions:
        np.testing.assert_allclose(omx.fk(s.q)[:3, 3], p, atol=1e-9)
        assert abs(wrap_angle(float(omx.pitch(s.q)) - w)) < 1e-9
        assert np.all((s.q > -math.pi) & (s.q <= math.pi + 1e-12))


def reaches_back(arm, q):
    """The tool point is behind joint 1's axis, seen along the arm's facing direction q1."""
    p = arm.fk(q)[..., :3, 3]
    return (p[..., 0] - 0.012) * np.cos(q[..., 0]) + p[..., 1] * np.sin(q[..., 0]) < 0


def test_ik_recovers_configurations_that_reach_back_over_the_base(omx):
    q_all = omx.random_configurations(2000, rng=20)
    back_q = q_all[reaches_back(omx, q_all)][:50]
    assert len(back_q) == 50
    for q in back_q:
        p, w = target_of(omx, q)
        res = omx.ik(p, w, near=q)
        back = [s for s in res.solutions if s.branch.startswith("back")]
        assert any(np.max(np.abs(wrap_angle(s.q - q))) < 1e-6 for s in back)
        np.testing.assert_allclose(res.best, q, atol=1e-6)


def test_the_front_branches_alone_miss_exactly_the_reach_back_configurations(omx):
    """The paper's q1 = atan2(y, x) alone misses every configuration that reaches back."""
    q = omx.random_configurations(20000, rng=21)
    T = omx.fk(q)
    b = omx.ik_batch(T[:, :3, 3], omx.pitch(q), near=q)
    err = np.abs(wrap_angle(b.q - q[:, None, :])).max(axis=-1)
    hit = np.nan_to_num(err, nan=np.inf) < 1e-6
    assert hit.any(axis=1).all(), "all four branches recover every configuration"
    front_only = hit[:, :2].any(axis=1)
    back = reaches_back(omx, q)
    assert back.mean() > 0.05
    np.testing.assert_array_equal(front_only, ~back)


def test_batched_ik_equals_one_target_at_a_time(omx):
    q = omx.random_configurations(300, rng=22)
    P = omx.fk(q)[:, :3, 3]
    W = omx.pitch(q)
    near = omx.random_configurations(300, rng=23)
    b = omx.ik_batch(P, W, near=near)
    assert b.q.shape == (300, 4, 4)
    for i in range(300):
        one = omx.ik(P[i], W[i], near=near[i])
        assert b.has_best[i] == (one.best is not None)
        if one.best is not None:
            np.testing.assert_allclose(b.best[i], one.best, atol=1e-12)
        assert int(b.reachable[i].sum()) >= len(one.solutions)


def test_best_is_the_allowed_solution_nearest_to_near(omx):
    q = np.array([0.3, -0.4, 0.6, 0.9])
    p, w = target_of(omx, q)
    res = omx.ik(p, w, near=q)
    allowed = [s for s in res.solutions if s.within_limits]
    d = [np.sum((s.q - q) ** 2) for s in allowed]
    np.testing.assert_allclose(res.best, allowed[int(np.argmin(d))].q)


def test_pointing_down_at_200_0_100_mm_has_an_allowed_elbow_up_solution(omx):
    res = omx.ik([0.2, 0.0, 0.1], math.pi / 2, near=[0, -1, 1, 0])
    assert res.best is not None
    assert res.solutions[res.best_index].branch == "front, elbow up"
    np.testing.assert_allclose(omx.fk(res.best)[:3, 3], [0.2, 0.0, 0.1], atol=1e-12)
    # pitch +90 degrees means the tool's x axis points straight down
    np.testing.assert_allclose(omx.fk(res.best)[:3, 0], [0, 0, -1], atol=1e-12)
    assert len(res.solutions) == 4


def test_unreachable_target_says_how_far_beyond_reach(omx):
    res = omx.ik([0.5, 0.0, 0.1], math.pi / 2)
    assert res.best is None and not res.reachable and res.solutions == ()
    # wrist point (0.5 - 0.012, 0.1 + 0.126) from joint 2 at height 0.0765; reach L2 + L3
    D = math.hypot(0.5 - 0.012, 0.1 + 0.126 - 0.0765)
    expected = (D - (math.hypot(0.128, 0.024) + 0.124)) * 1000
    assert f"{expected:.1f} mm beyond reach at pitch 90.0°" in res.reason
    with pytest.raises(robokin.UnreachableError, match="beyond reach"):
        res.require()


def test_targets_too_close_to_the_shoulder_are_reported_as_such(omx):
    res = omx.ik([0.012, 0.0, 0.0765 - 0.126 + 0.001], math.pi / 2)  # wrist 1 mm from joint 2
    assert res.best is None and "too close to joint 2" in res.reason


def test_limit_breaking_solutions_are_kept_and_explained(omx):
    res = omx.ik([0.2, 0.0, 0.1], -math.pi / 2)  # pointing up from below: joint 4 cannot
    assert res.reachable and res.best is None
    assert all(not s.within_limits and s.violations for s in res.solutions)
    v = res.solutions[0].violations[0]
    assert v.joint in omx.joint_names and v.excess > 0
    limit = omx.lower if v.side == "lower" else omx.upper
    assert v.limit == limit[omx.joint_names.index(v.joint)]
    assert "break joint limits" in res.reason
    with pytest.raises(robokin.JointLimitError):
        res.require()


def test_target_on_joint1_axis_keeps_the_current_q1(omx):
    near = np.array([0.8, -0.5, 0.5, 0.0])
    res = omx.ik([0.012, 0.0, 0.25], -math.pi / 2, near=near)
    assert res.solutions
    assert any(abs(s.q[0] - near[0]) < 1e-12 for s in res.solutions)
    for s in res.solutions:
        np.testing.assert_allclose(omx.fk(s.q)[:3, 3], [0.012, 0.0, 0.25], atol=1e-9)


def test_stretched_arm_at_the_edge_of_reach_is_solved_without_nan(omx):
    # joint 3 chosen so that links 2 and 3 are collinear: the elbow is straight
    q = np.array([0.4, 0.3, math.atan2(0.128, 0.024) - math.pi / 2, 0.2])
    p, w = target_of(omx, q)
    res = omx.ik(p, w, near=q)
    assert res.best is not None and np.all(np.isfinite(res.best))
    np.testing.assert_allclose(omx.fk(res.best)[:3, 3], p, atol=1e-9)


def test_ik_rejects_bad_targets_with_input_errors(omx):
    for pos, pitch, words in [
        ([0.2, 0.0], 0.0, "3 numbers"),
        ([0.2, float("nan"), 0.1], 0.0, "finite"),
        ([0.2, 0.0, 0.1], float("inf"), "finite"),
        ("abc", 0.0, "numbers"),
    ]:
        with pytest.raises(robokin.InputError, match=words):
            omx.ik(pos, pitch)


def test_arms_outside_the_family_say_why_they_have_no_closed_form(ur5e):
    assert not ur5e.has_closed_form
    with pytest.raises(robokin.RobokinError, match="no closed-form IK"):
        ur5e.ik([0.3, 0.1, 0.4], 0.0)


def test_the_closed_form_is_read_from_the_model_not_the_omx_numbers(tmp_path):
    # a different arm of the family: longer links, joint 3 axis flipped, shoulder offset
    path = tmp_path / "other.toml"
    path.write_text(
        """
[robot]
name = "other"
[[joint]]
name = "yaw"
xyz = [0.05, 0.02, 0.1]
axis = [0, 0, 1]
lower = "-pi"
upper = "pi"
velocity = 1
[[joint]]
name = "shoulder"
xyz = [0.03, 0, 0.2]
axis = [0, 1, 0]
lower = "-pi"
upper = "pi"
velocity = 1
[[joint]]
name = "elbow"
xyz = [0.3, 0, 0.05]
axis = [0, -1, 0]
lower = "-pi"
upper = "pi"
velocity = 1
[[joint]]
name = "wrist"
xyz = [0.25, 0, 0]
axis = [0, 1, 0]
lower = "-pi"
upper = "pi"
velocity = 1
[tool]
xyz = [0.1, 0, -0.02]
"""
    )
    arm = robokin.load(path)
    assert arm.has_closed_form
    q = arm.random_configurations(5000, rng=24)
    T = arm.fk(q)
    b = arm.ik_batch(T[:, :3, 3], arm.pitch(q), near=q)
    err = np.nan_to_num(np.abs(wrap_angle(b.q - q[:, None, :])).max(axis=-1), nan=np.inf)
    assert (err.min(axis=1) < 1e-6).mean() > 0.9999


def test_a_huge_target_is_beyond_reach_in_a_short_sentence(omx):
    """Found by fuzzing the viewer: squares of 1e305 overflowed, and the target was called
    "inf mm too close to joint 2" with 300-digit coordinates."""
    targets = np.array([[1e305, 1e305, 0.0], [0.0, 0.0, -1e305], [0.4, 1e300, 0.1], [1e154, 1e154, 1e154]])
    for p in targets:
        r = omx.ik(p, 0.3)
        assert r.best is None and not r.solutions
        assert "beyond reach" in r.reason and len(r.reason) < 120, r.reason
    with np.errstate(all="raise"):
        b = omx.ik_batch(targets, np.full(len(targets), 0.3))
    assert not b.has_best.any()
    far = np.hypot(np.hypot(targets[:, 0], targets[:, 1]), targets[:, 2])  # the arm is < 1 m: miss ~ distance
    np.testing.assert_allclose(b.miss, far, rtol=1e-6)


def test_a_huge_near_still_gives_a_best_solution_in_one_call_and_in_a_batch(omx):
    """Found by fuzzing the viewer: (q - near) ** 2 overflowed for near = 1e306."""
    near = [1e306, -1e306, 0.0, 0.0]
    one = omx.ik([0.2, 0.0, 0.1], math.pi / 2, near=near)
    with np.errstate(all="raise"):
        many = omx.ik_batch(np.array([[0.2, 0.0, 0.1]]), np.array([math.pi / 2]), near=np.array([near]))
    assert one.best is not None and bool(many.has_best[0])
    np.testing.assert_allclose(one.best, many.best[0], atol=1e-12)
    np.testing.assert_allclose(omx.fk(one.best)[:3, 3], [0.2, 0.0, 0.1], atol=1e-12)
