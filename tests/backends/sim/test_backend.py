"""The MuJoCo backend beyond the contract: its model, its own kinematics, its state between runs."""

from __future__ import annotations

import json
import math
import time

import mujoco
import numpy as np
import pytest

import robokin
from robokin import BackendError
from robokin.backends.base import open_backend
from robokin.backends.mjcf import mjcf, quaternion
from robokin.backends.sim import SimBackend, tuned_mjcf
from robokin.geometry import matrix_from_rpy
from robokin.locking import serial_lock
from robokin.motion import plan_joint_move, plan_pose_move
from robokin.motion.torque import predicted_sag
from robokin.paths import lock_dir, state_dir, state_path


@pytest.fixture
def omx():
    return robokin.load("omx")


@pytest.fixture
def sim(omx, tmp_path):
    with SimBackend(omx, state_dir=tmp_path) as b:
        yield b


@pytest.mark.parametrize("name", sorted(robokin.builtin_models()))
def test_mujoco_builds_the_generated_model_of_every_built_in_robot(name):
    robot = robokin.load(name)
    model = mujoco.MjModel.from_xml_string(mjcf(robot))
    assert model.njnt == robot.dof + (2 if robot.gripper is not None else 0)
    assert model.nu == 2 * robot.dof + (2 if robot.gripper is not None else 0)
    np.testing.assert_allclose(model.jnt_range[: robot.dof], np.stack([robot.lower, robot.upper], axis=1))
    assert np.all(model.opt.gravity == [0.0, 0.0, -9.81])


@pytest.mark.parametrize("name", ["omx", "ur5e"])
def test_mujocos_tool_site_agrees_with_robokin_fk_on_random_configurations(name):
    """MuJoCo's kinematics of the generated model is an independent check of our FK."""
    robot = robokin.load(name)
    model = mujoco.MjModel.from_xml_string(mjcf(robot))
    data = mujoco.MjData(model)
    site = model.site("tool").id
    for q in robot.random_configurations(200, rng=7):
        data.qpos[: robot.dof] = q
        mujoco.mj_kinematics(model, data)
        T = robot.fk(q)
        np.testing.assert_allclose(data.site_xpos[site], T[:3, 3], atol=1e-12)
        np.testing.assert_allclose(data.site_xmat[site].reshape(3, 3), T[:3, :3], atol=1e-12)


def test_the_quaternion_of_a_rotation_matrix_is_mujocos():
    for rpy in np.random.default_rng(3).uniform(-math.pi, math.pi, size=(200, 3)):
        R = matrix_from_rpy(rpy)
        expected = np.zeros(4)
        mujoco.mju_mat2Quat(expected, R.ravel())
        q = quaternion(R)
        assert min(np.abs(q - expected).max(), np.abs(q + expected).max()) < 1e-12


def test_a_robot_at_another_base_is_simulated_there(tmp_path):
    robot = robokin.load("omx", base=(0.5, -0.2, 0.1))
    with SimBackend(robot, state_dir=tmp_path) as b:
        np.testing.assert_allclose(b.tool_pose(), robot.fk(b.read_joints()), atol=1e-12)


@pytest.mark.parametrize("mode", ["servo", "ideal"])
@pytest.mark.parametrize(("target", "pitch", "line"), [((0.2, 0.0, 0.1), math.pi / 2, False),
                                                       ((0.22, -0.08, 0.06), 1.2, True),
                                                       ((0.15, 0.1, 0.2), 0.0, False)])  # fmt: skip
def test_after_a_move_mujocos_tool_site_is_where_the_servos_hold_it(omx, tmp_path, target, pitch, line, mode):
    """The ideal servo ends on the target; the servo model (the default) sags off it by what the
    servos' stiffness against robokin's Newton-Euler gravity torques predicts (predicted_sag), to
    within the friction band its servos rest in."""
    with SimBackend(omx, state_dir=tmp_path, mode=mode) as sim:
        assert sim.mode == mode
        plan = plan_pose_move(omx, sim.commanded_joints(), target, pitch, line=line)
        result = sim.execute(plan.trajectory)
        assert result.completed
        T = sim.tool_pose()  # MuJoCo's site, not robokin's FK
    rest = plan.goal + (predicted_sag(omx, plan.goal) if mode == "servo" else 0.0)
    expected = omx.fk(rest)
    assert np.linalg.norm(T[:3, 3] - expected[:3, 3]) < 1e-3
    if mode == "servo":
        assert np.linalg.norm(T[:3, 3] - np.array(target)) > 3e-3  # the sag is real: millimetres
    else:
        assert np.linalg.norm(T[:3, 3] - np.array(target)) < 1e-3
    # the OMX tool's x axis points along the tool; pitch is its downward tilt (past 90° it points back)
    tool_x, toward = T[:3, 0], np.array([math.cos(rest[0]), math.sin(rest[0]), 0.0])
    assert math.atan2(-tool_x[2], tool_x @ toward) == pytest.approx(
        omx.pitch(rest), abs=math.radians(0.1 if mode == "ideal" else 0.3)
    )


def test_the_ideal_arm_tracks_the_plan_closely_while_it_moves(omx, tmp_path):
    with SimBackend(omx, state_dir=tmp_path, mode="ideal") as sim:
        traj = plan_joint_move(omx, sim.read_joints(), [1.0, -0.5, 0.3, 1.0])
        lag = []

        def watch(fraction: float) -> None:
            planned, _ = traj.interpolate([fraction * traj.duration])
            lag.append(np.max(np.abs(sim.read_joints() - planned[0])))

        sim.execute(traj, progress=watch)
    assert max(lag) < 0.02  # rad, at the OMX's full speed


def test_the_servo_model_lags_the_plan_as_a_position_servo_does(sim, omx):
    """With P-only control a servo turning at speed v needs the duty v / v_no-load for its back-EMF
    (and tau / tau_stall for the load), which only an error of duty x 885 / K_P pulses makes; the
    goal itself reaches it 1 to 2 cycles of 100 Hz late. The lag stays within that, and is there."""
    assert sim.mode == "servo"
    traj = plan_joint_move(omx, sim.commanded_joints(), [1.0, -0.5, 0.3, 1.0])
    servo = omx.servos[0]
    assert servo is not None
    full_duty = servo.pwm_limit / (servo.p_gain / 128.0) * (2.0 * math.pi / servo.pulses_per_turn)  # rad
    lag, allowed = [], []

    def watch(fraction: float) -> None:
        planned, qd = traj.interpolate([fraction * traj.duration])
        lag.append(np.abs(sim.read_joints() - planned[0]))
        speed = np.abs(qd[0])
        allowed.append(full_duty * (speed / servo.no_load_speed + 0.35) + 0.02 * speed)

    sim.execute(traj, progress=watch)
    lag_a, allowed_a = np.array(lag), np.array(allowed)
    assert np.all(lag_a <= allowed_a), np.max(lag_a - allowed_a)
    assert lag_a.max() > 0.05  # rad: unlike the ideal servo, it does lag at full speed


def test_gravity_is_on_and_the_servos_hold_the_arm_still(sim, omx):
    assert sim.model.opt.gravity[2] == pytest.approx(-9.81)
    q = sim.commanded_joints()
    hold = plan_joint_move(omx, q, q)
    sim.execute(hold)
    rest = sim.read_joints()
    for _ in range(500):  # one second of simulated time, holding
        sim._control()
        mujoco.mj_step(sim.model, sim.data)
    # still to within the pulse its controller resolves (it may creep across the last one, held by friction)
    np.testing.assert_allclose(sim.read_joints(), rest, rtol=0, atol=2 * math.pi / 4096)
    assert np.max(np.abs(rest - q)) > 1e-2  # held, sagging under gravity (no gravity compensation)


def test_the_arm_keeps_its_joints_between_backends_through_the_state_file(omx, tmp_path):
    goal = np.array([0.4, 0.2, -0.3, 0.5])
    with SimBackend(omx, state_dir=tmp_path) as first:
        first.execute(plan_joint_move(omx, first.commanded_joints(), goal))
        first.gripper(0.012)
        rest = first.read_joints()
    np.testing.assert_allclose(rest, goal, atol=0.05)  # sagged, but near
    with SimBackend(omx, state_dir=tmp_path) as second:
        np.testing.assert_allclose(second.read_joints(), rest, rtol=0, atol=1e-9)
        np.testing.assert_allclose(second.commanded_joints(), goal, rtol=0, atol=1e-12)
        assert second.read_gripper() == pytest.approx(0.012, abs=1e-4)
    data = json.loads(state_path("omx", tmp_path).read_text())
    assert data["robot"] == "omx" and data["joints"] == list(omx.joint_names)
    np.testing.assert_allclose(data["q"], rest, rtol=0, atol=1e-9)
    np.testing.assert_allclose(data["goal"], goal, rtol=0, atol=1e-12)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["sim-omx.json"]  # no temporary file left


def test_a_fresh_simulator_stands_at_home_and_reset_starts_over(omx, tmp_path):
    with SimBackend(omx, state_dir=tmp_path) as b:
        np.testing.assert_allclose(b.read_joints(), omx.pose("home"))
        b.execute(plan_joint_move(omx, b.read_joints(), [0.3, 0.0, 0.0, 0.0]))
        b.reset()
        np.testing.assert_allclose(b.read_joints(), omx.pose("home"))
        assert not state_path("omx", tmp_path).exists()


def test_a_state_file_of_another_robot_is_refused_in_one_sentence(omx, tmp_path):
    path = state_path("omx", tmp_path)
    path.write_text(json.dumps({"format": 1, "robot": "omx", "joints": ["a", "b"], "q": [0, 0], "gripper": None}))
    with pytest.raises(BackendError, match="robokin sim reset"):
        SimBackend(omx, state_dir=tmp_path).connect()


def test_a_corrupt_state_file_is_a_backend_error(omx, tmp_path):
    state_path("omx", tmp_path).write_text("{not json")
    with pytest.raises(BackendError, match="not a robokin state file"):
        SimBackend(omx, state_dir=tmp_path).connect()


def test_the_state_directory_follows_robokin_state_dir(monkeypatch, tmp_path):
    monkeypatch.setenv("ROBOKIN_STATE_DIR", str(tmp_path / "s"))
    assert state_dir() == tmp_path / "s"
    assert lock_dir() == tmp_path / "s" / "locks"  # serial ports' and ROS controllers' locks
    assert serial_lock("/dev/ttyUSB9").path.parent == lock_dir()
    monkeypatch.delenv("ROBOKIN_STATE_DIR")
    monkeypatch.setenv("XDG_STATE_HOME", str(tmp_path / "x"))
    assert state_dir() == tmp_path / "x" / "robokin"
    monkeypatch.delenv("XDG_STATE_HOME")
    assert str(state_dir()).endswith(".local/state/robokin")


def test_open_backend_opens_the_simulator_by_name_and_refuses_unknown_names(omx, tmp_path):
    with open_backend("sim", omx, state_dir=tmp_path) as b:
        assert isinstance(b, SimBackend) and b.read_joints().shape == (4,)
    with pytest.raises(robokin.InputError, match=r"unknown backend .nope.; known backends: .*sim"):
        open_backend("nope", omx)


def test_headless_physics_runs_faster_than_real_time_and_realtime_mode_keeps_the_clock(omx, tmp_path):
    traj = plan_joint_move(omx, omx.pose("home"), [0.0, -0.9, 0.9, 0.0], duration=0.3)
    with SimBackend(omx, state_dir=tmp_path, realtime=True) as paced:
        t0 = time.perf_counter()
        paced.execute(traj)
        assert time.perf_counter() - t0 >= 0.3  # a lower bound only: never flaky
    with SimBackend(omx, state_dir=tmp_path / "fast") as fast:
        result = fast.execute(traj)
        assert result.real_time_factor > 1.0


def test_the_printed_mjcf_is_the_model_the_simulator_runs_with_its_tuned_servos(sim, omx):
    printed = mujoco.MjModel.from_xml_string(tuned_mjcf(omx))
    np.testing.assert_allclose(printed.actuator_gainprm, sim.model.actuator_gainprm)
    np.testing.assert_allclose(printed.actuator_biasprm, sim.model.actuator_biasprm)
    assert np.all(printed.actuator_gainprm[:, 0] != 1.0)  # no placeholder left
