from __future__ import annotations

import math

import numpy as np
import pytest

import robokin
from tests.conftest import DATA, golden


def test_omx_zero_pose_puts_the_tool_at_the_published_point(omx):
    T = omx.fk([0, 0, 0, 0])
    np.testing.assert_allclose(T[:3, 3], [0.286, 0.0, 0.2045], atol=1e-12)
    np.testing.assert_allclose(T[:3, :3], np.eye(3), atol=1e-12)


@pytest.mark.parametrize(
    ("base", "csv"),
    [(None, "omx_x_fk_golden.csv"), ((0.0, 0.0, 0.0), "omx_x_jazzy_fk_golden.csv")],
)
def test_omx_fk_matches_pinocchio_on_1000_configurations(base, csv):
    arm = robokin.load("omx", base=base)
    q, T_ref = golden(csv)
    np.testing.assert_allclose(arm.fk(q), T_ref, atol=1e-12)


def test_the_papers_dh_chain_gives_the_same_fk_as_the_urdf_chain(omx):
    q = omx.random_configurations(2000, rng=1)
    dh = robokin.Robot("omx-dh", omx.dh_chain())
    np.testing.assert_allclose(dh.fk(q), omx.fk(q), atol=1e-12)


def test_urdf_loader_gives_the_same_fk_as_the_robot_file(omx):
    arm = robokin.load(DATA / "omx_x.urdf", tool="end_effector_link")
    assert arm.joint_names == ("joint1", "joint2", "joint3", "joint4")
    q = omx.random_configurations(500, rng=2)
    np.testing.assert_allclose(arm.fk(q), omx.fk(q), atol=1e-12)
    np.testing.assert_allclose(arm.lower, omx.lower)
    np.testing.assert_allclose(arm.upper, omx.upper)


@pytest.mark.parametrize("name", ["omx", "ur5e"])
def test_batched_fk_equals_looped_fk_for_any_batch_shape(name):
    arm = robokin.load(name)
    q = arm.random_configurations(3 * 5, rng=3).reshape(3, 5, arm.dof)
    T = arm.fk(q)
    assert T.shape == (3, 5, 4, 4)
    for i in range(3):
        for j in range(5):
            np.testing.assert_allclose(T[i, j], arm.fk(list(q[i, j])), atol=1e-15)
            np.testing.assert_allclose(T[i, j], arm.fk(q[i, j]), atol=1e-15)


def test_batches_larger_than_one_chunk_are_computed_whole(omx):
    q = omx.random_configurations(20000, rng=4)
    T = omx.fk(q)
    np.testing.assert_allclose(T[-5:], np.array([omx.fk(x) for x in q[-5:]]), atol=1e-15)


@pytest.mark.parametrize("name", ["omx", "ur5e"])
def test_fk_frames_end_with_the_tool_and_match_fk(name):
    arm = robokin.load(name)
    q = arm.random_configurations(50, rng=5)
    F = arm.fk_frames(q)
    assert F.shape == (50, arm.dof + 2, 4, 4)
    np.testing.assert_allclose(F[:, -1], arm.fk(q), atol=1e-14)
    np.testing.assert_allclose(F[:, 0], np.broadcast_to(arm.chain.base, (50, 4, 4)), atol=1e-15)


def test_fk_frames_follow_the_urdf_joint_origins(omx):
    F = omx.fk_frames([0, 0, 0, 0])
    np.testing.assert_allclose(F[1][:3, 3], [0.012, 0, 0.017], atol=1e-15)
    np.testing.assert_allclose(F[2][:3, 3], [0.012, 0, 0.0765], atol=1e-15)
    np.testing.assert_allclose(F[3][:3, 3], [0.036, 0, 0.2045], atol=1e-15)
    np.testing.assert_allclose(F[4][:3, 3], [0.160, 0, 0.2045], atol=1e-15)


def test_ur5e_has_six_joints_and_its_published_zero_pose(ur5e):
    assert ur5e.dof == 6
    T = ur5e.fk([0.0] * 6)
    # at q = 0 the UR5e is stretched along -x: x = a2 + a3, y = -(d4 + d6), z = d1 - d5
    np.testing.assert_allclose(T[:3, 3], [-0.425 - 0.3922, -(0.1333 + 0.0996), 0.1625 - 0.0997], atol=1e-12)


def test_fk_accepts_a_prismatic_joint_from_a_robot_file(tmp_path):
    path = tmp_path / "slide.toml"
    path.write_text(
        """
[robot]
name = "slide"
[[joint]]
name = "rail"
type = "prismatic"
axis = [1, 0, 0]
lower = 0
upper = 1
velocity = 0.5
[[joint]]
name = "turn"
xyz = [0, 0, 0.1]
axis = [0, 0, 1]
lower = "-pi"
upper = "pi"
velocity = 1
[tool]
xyz = [0.2, 0, 0]
"""
    )
    arm = robokin.load(path)
    np.testing.assert_allclose(arm.fk([0.3, math.pi / 2])[:3, 3], [0.3, 0.2, 0.1], atol=1e-15)


@pytest.mark.parametrize(
    ("offsets", "q4", "expected"),
    [
        ((0, 0, 0, 0), 0.0, (2.5, 0, 0.5)),
        ((0, -math.pi / 2, math.pi / 2, 0), 0.0, (1.5, 0, 1.5)),
        ((0, -math.pi / 2, math.pi / 2, 0), math.pi / 2, (1.0, 0, 1.0)),
    ],
)
def test_a_dh_robot_file_expresses_the_original_projects_test_chains(tmp_path, offsets, q4, expected):
    rows = "".join(
        f"[[dh.row]]\njoint = 'j{i + 1}'\ntheta = {off!r}\nd = {d}\na = {a}\nalpha = {al!r}\n"
        for i, (off, d, a, al) in enumerate(
            zip(offsets, (0.5, 0, 0, 0), (0, 1, 1, 0.5), (-math.pi / 2, 0, 0, 0), strict=True)
        )
    )
    joints = "".join(f"[[joint]]\nname = 'j{i}'\nlower = -4\nupper = 4\nvelocity = 1\n" for i in range(1, 5))
    path = tmp_path / "four.toml"
    path.write_text(f"[robot]\nname = 'four'\nkinematics = 'dh'\n{joints}{rows}")
    arm = robokin.load(path)
    np.testing.assert_allclose(arm.fk([0, 0, 0, q4])[:3, 3], expected, atol=1e-12)


def test_fk_rejects_bad_joint_values_with_one_sentence(omx):
    for bad, words in [
        ([0, 0, 0], "expected 4 joint values"),
        ([0, float("nan"), 0, 0], "joint2 = nan"),
        ([0, 0, float("inf"), 0], "joint3 = inf"),
        (["a", 0, 0, 0], "must be numbers"),
        ("0 0 0 0", "must be numbers"),
        (np.zeros((3, 5)), "expected 4 joint values"),
        (1.0, "a single number"),
    ]:
        with pytest.raises(robokin.InputError, match=words):
            omx.fk(bad)


def test_base_override_moves_every_pose_by_the_base(omx):
    lifted = omx.with_base([0.1, -0.2, 0.3])
    q = omx.random_configurations(10, rng=6)
    d = lifted.fk(q)[:, :3, 3] - omx.fk(q)[:, :3, 3]
    np.testing.assert_allclose(d, np.broadcast_to([0.1, -0.2, 0.3 - 0.017], (10, 3)), atol=1e-15)


def test_huge_angles_give_the_pose_of_the_same_direction_not_nan_or_an_error(omx):
    """Found by fuzzing: q3 = q4 = 9e307 overflowed in the sum of parallel joints (NaN in a batch,
    'math domain error' for one call). Angles are periodic: reduced exactly, they give the pose."""
    q = [0.1, -0.2, 8.988465674311579e307, 8.98846567431158e307]
    same = [q[0], q[1], *(math.atan2(math.sin(v), math.cos(v)) for v in q[2:])]
    np.testing.assert_allclose(omx.fk(q), omx.fk(same), atol=1e-12)
    np.testing.assert_allclose(omx.fk(np.array([q, q])), omx.fk(np.array([same, same])), atol=1e-12)
    np.testing.assert_allclose(omx.fk_frames(q), omx.fk_frames(same), atol=1e-12)
    np.testing.assert_allclose(omx.jacobian(q), omx.jacobian(same), atol=1e-12)
