from __future__ import annotations

import numpy as np
import pytest

import robokin
from robokin.geometry import matrix_from_axis_angle
from tests.conftest import DATA


def numeric_jacobian(arm: robokin.Robot, q: np.ndarray, h: float = 1e-6) -> np.ndarray:
    """Central differences: linear velocity of the tool point, and the angular velocity from
    the rotation difference R(q + h e_i) R(q - h e_i)^T."""
    J = np.zeros((6, arm.dof))
    for i in range(arm.dof):
        dq = np.zeros(arm.dof)
        dq[i] = h
        Tp, Tm = arm.fk(q + dq), arm.fk(q - dq)
        J[:3, i] = (Tp[:3, 3] - Tm[:3, 3]) / (2 * h)
        dR = Tp[:3, :3] @ Tm[:3, :3].T
        J[3:, i] = np.array([dR[2, 1] - dR[1, 2], dR[0, 2] - dR[2, 0], dR[1, 0] - dR[0, 1]]) / (4 * h)
    return J


@pytest.mark.parametrize("source", ["omx", "ur5e", str(DATA / "omx_x.urdf")])
def test_jacobian_matches_finite_differences(source):
    arm = robokin.load(source)
    for q in arm.random_configurations(25, rng=11):
        np.testing.assert_allclose(arm.jacobian(q), numeric_jacobian(arm, q), atol=1e-8)


def test_batched_jacobian_equals_looped(ur5e):
    q = ur5e.random_configurations(12, rng=12).reshape(3, 4, 6)
    J = ur5e.jacobian(q)
    assert J.shape == (3, 4, 6, 6)
    for idx in np.ndindex(3, 4):
        np.testing.assert_allclose(J[idx], ur5e.jacobian(q[idx]), atol=1e-15)


def test_jacobian_of_a_tilted_general_axis_joint(tmp_path):
    axis = np.array([1.0, 2.0, 2.0]) / 3.0
    path = tmp_path / "tilted.toml"
    path.write_text(
        f"""
[robot]
name = "tilted"
[[joint]]
name = "a"
axis = {axis.tolist()}
rpy = [0.1, 0.2, 0.3]
lower = -3
upper = 3
velocity = 1
[[joint]]
name = "b"
type = "prismatic"
xyz = [0.1, 0, 0]
axis = [0, 1, 0]
lower = 0
upper = 1
velocity = 1
[tool]
xyz = [0.0, 0.05, 0.2]
"""
    )
    arm = robokin.load(path)
    for q in arm.random_configurations(10, rng=13):
        np.testing.assert_allclose(arm.jacobian(q), numeric_jacobian(arm, q), atol=1e-8)
    # and the rotation about the general axis is Rodrigues' rotation
    R0 = arm.fk([0.0, 0.0])[:3, :3]
    R1 = arm.fk([0.7, 0.0])[:3, :3]
    origin_R = arm.chain.joints[0].origin[:3, :3]
    np.testing.assert_allclose(R1, origin_R @ matrix_from_axis_angle(axis, 0.7) @ origin_R.T @ R0, atol=1e-14)
