"""robokin.dynamics: recursive Newton-Euler against pinocchio's rnea (on the project's copy of
ROBOTIS's URDF) and MuJoCo's mj_inverse (on the MJCF robokin writes), and checks by hand."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import robokin
from robokin.dynamics import GRAVITY, gravity_torques, inverse_dynamics, link_bodies
from robokin.geometry import matrix_from_rpy, transform_from
from tests.conftest import DATA

URDF = DATA / "omx_x.urdf"
N = 3000


def random_motion(robot: robokin.Robot, count: int, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    q = robot.random_configurations(count, rng)
    return q, rng.uniform(-5.0, 5.0, (count, robot.dof)), rng.uniform(-30.0, 30.0, (count, robot.dof))


def close(tau: np.ndarray, ref: np.ndarray, rel: float = 1e-9) -> float:
    """The largest difference relative to the largest torque of its sample."""
    scale = np.maximum(np.abs(ref).max(axis=-1, keepdims=True), 1e-12)
    worst = float(np.max(np.abs(tau - ref) / scale))
    assert worst < rel, worst
    return worst


def test_the_urdf_carries_robotis_inertials():
    text = URDF.read_text()
    assert text.count("<inertial>") == 5 and "1.3850917e-01" in text


def test_rnea_agrees_with_pinocchio_on_thousands_of_motions():
    import pinocchio as pin  # the test extra installs it

    robot = robokin.load(URDF)
    model = pin.buildModelFromUrdf(str(URDF))
    data = model.createData()
    q, qd, qdd = random_motion(robot, N, 1)
    tau = inverse_dynamics(robot, q, qd, qdd)
    ref = np.array([pin.rnea(model, data, *m) for m in zip(q, qd, qdd, strict=True)])
    close(tau, ref)
    assert np.abs(ref).max() > 0.5  # the motions are not trivially small
    g = gravity_torques(robot, q[:200])
    close(g, np.array([pin.computeGeneralizedGravity(model, data, x) for x in q[:200]]))


def test_the_robot_file_and_a_payload_agree_with_pinocchio():
    import pinocchio as pin  # the test extra installs it

    omx = robokin.load("omx")  # its own frames (base 17 mm up) and the fingers lumped into joint4
    model = pin.buildModelFromUrdf(str(URDF))
    tool = np.array([0.126, 0.0, 0.0])
    extra = [(0.001, [0.0817, 0.021, 0.0]), (0.001, [0.0817, -0.021, 0.0]), (0.3, tool)]
    for m, c in extra:
        inertia = np.eye(3) * 1e-6 if m == 0.001 else np.zeros((3, 3))
        model.inertias[4] += pin.Inertia(m, np.array(c), inertia)
    data = model.createData()
    q, qd, qdd = random_motion(omx, N, 2)
    tau = inverse_dynamics(omx, q, qd, qdd, payload=0.3, armature=False)
    ref = np.array([pin.rnea(model, data, *m) for m in zip(q, qd, qdd, strict=True)])
    close(tau, ref)
    close(inverse_dynamics(omx.with_payload(0.3), q, qd, qdd, armature=False), ref)


def test_a_payload_at_the_outstretched_tool_costs_m_g_r_at_joint2():
    omx = robokin.load("omx")
    # q = 0: the tool is 0.024 + 0.124 + 0.126 = 0.274 m in front of joint 2's axis
    extra = gravity_torques(omx, [0, 0, 0, 0], payload=0.5) - gravity_torques(omx, [0, 0, 0, 0])
    assert extra == pytest.approx([0.0, -0.5 * 9.81 * 0.274, -0.5 * 9.81 * 0.25, -0.5 * 9.81 * 0.126], abs=1e-12)
    # the arm's own weight at q = 0, by hand from the link masses: sum of m g x about joint 2
    b = link_bodies(omx)
    F = omx.fk_frames(np.zeros(4))
    x2 = F[2, 0, 3]
    own = sum(b.mass[i] * 9.81 * (F[i + 1, :3, :3] @ b.com[i] + F[i + 1, :3, 3])[0] for i in (1, 2, 3))
    assert gravity_torques(omx, np.zeros(4))[1] == pytest.approx(-(own - 9.81 * b.mass[1:].sum() * x2), rel=1e-12)


def test_armature_adds_rotor_inertia_times_acceleration():
    omx = robokin.load("omx")
    q, qd, qdd = random_motion(omx, 50, 3)
    arm = np.array([s.armature for s in omx.servos if s is not None])
    assert len(arm) == 4
    diff = inverse_dynamics(omx, q, qd, qdd) - inverse_dynamics(omx, q, qd, qdd, armature=False)
    assert np.allclose(diff, arm * qdd, rtol=1e-12, atol=1e-15)


def test_a_tilted_base_with_gravity_turned_the_same_way_changes_nothing():
    omx = robokin.load("omx")
    R = matrix_from_rpy(np.array([0.3, -0.4, 1.1]))
    tilted = omx.with_base(transform_from(R, np.array([0.2, -0.1, 0.5])) @ omx.chain.base)
    q, qd, qdd = random_motion(omx, 200, 4)
    tau = inverse_dynamics(omx, q, qd, qdd)
    close(inverse_dynamics(tilted, q, qd, qdd, gravity=R @ np.array(GRAVITY)), tau, 1e-12)


def test_shapes_broadcast_and_bad_input_is_one_input_error():
    omx = robokin.load("omx")
    q, qd, qdd = random_motion(omx, 6, 5)
    full = inverse_dynamics(omx, q, qd, qdd)
    assert inverse_dynamics(omx, q.reshape(2, 3, 4), qd.reshape(2, 3, 4), qdd.reshape(2, 3, 4)).shape == (2, 3, 4)
    assert np.allclose(inverse_dynamics(omx, q[0], qd[0], qdd[0]), full[0], rtol=1e-14)
    assert inverse_dynamics(omx, q, 0.0 * qd[0], qdd).shape == (6, 4)  # one velocity for every sample
    assert gravity_torques(omx, q).shape == (6, 4)
    for args in ((q, qd[:, :3], qdd), (q, qd, [np.nan] * 4), (q[:4], qd, qdd), ([0, 0, 0], 0, 0)):
        with pytest.raises(robokin.InputError):
            inverse_dynamics(omx, *args)
    with pytest.raises(robokin.InputError, match="a payload"):
        inverse_dynamics(omx, q, qd, qdd, payload=-1.0)
    with pytest.raises(robokin.InputError, match="gravity"):
        inverse_dynamics(omx, q, qd, qdd, gravity=[0, 0])
    ur = robokin.load("ur5e")  # no inertials: no torques but a payload's
    assert np.all(gravity_torques(ur, ur.pose("home")) == 0.0)
    assert np.abs(gravity_torques(ur, np.zeros(6), payload=1.0)).max() > 1.0  # arm out flat


def _without_fingers(robot: robokin.Robot) -> robokin.Robot:
    """The OMX with no gripper (so MuJoCo's model has only the arm's four joints) and without the
    fingers' 2 g (which the MJCF would not carry on the last link)."""
    keep = tuple(s for s in robot.shapes if not s.link.startswith("finger"))
    inertials = tuple(i for i in robot.inertials if "gripper_" not in i.source)
    return dataclasses.replace(robot, gripper=None, gripper_servo=None, shapes=keep, inertials=inertials)


@pytest.mark.parametrize("servos", [False, True])
def test_rnea_agrees_with_mujoco_inverse_on_robokins_mjcf(servos):
    """robokin.backends.mjcf writes each link's <inertial> from robot.inertials: MuJoCo agrees."""
    import mujoco  # the test extra installs it

    from robokin.backends.mjcf import mjcf

    omx = _without_fingers(robokin.load("omx"))
    xml = mjcf(omx, servos=[s for s in omx.servos if s is not None]) if servos else mjcf(omx)
    model = mujoco.MjModel.from_xml_string(xml)
    off = mujoco.mjtDisableBit
    for bit in (off.mjDSBL_CONSTRAINT, off.mjDSBL_DAMPER, off.mjDSBL_SPRING, off.mjDSBL_FRICTIONLOSS):
        model.opt.disableflags |= int(bit)  # rigid bodies only: no joint damping, friction, limits, contacts
    model.body_gravcomp[:] = 0.0
    data = mujoco.MjData(model)
    q, qd, qdd = random_motion(omx, 500, 6)
    adr = [model.jnt_dofadr[model.joint(name).id] for name in omx.joint_names]
    assert model.nv == 4
    ref = np.zeros((len(q), 4))
    for k in range(len(q)):
        data.qpos[:] = q[k]
        data.qvel[:] = qd[k]
        data.qacc[:] = qdd[k]
        mujoco.mj_inverse(model, data)
        ref[k] = data.qfrc_inverse[adr]
    close(inverse_dynamics(omx, q, qd, qdd, armature=servos), ref)
