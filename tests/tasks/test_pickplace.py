"""Pick and place in MuJoCo's pick-place scene: contact physics (no weld), success judged by
MuJoCo's cube position, ``robokin demo pick-place``; every move collision-checked with the cube."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import mujoco
import numpy as np
import pytest

import robokin
from robokin.backends.sim import SimBackend
from robokin.tasks.pickplace import (
    HOVER,
    TOLERANCE,
    cube_position,
    grasp_height,
    pick_and_place,
    place_cube,
    sag_drop,
)
from robokin.tasks.scene import CUBE_HALF, pick_place_mjcf
from tests.support.servo_rest import FRICTION_BAND, rest

pytestmark = pytest.mark.slow


@pytest.fixture
def scene(omx, tmp_path):
    with robokin.connect("sim", omx, scene="pick-place", state_dir=tmp_path) as arm:
        yield arm


def test_the_cube_is_carried_by_friction_and_placed_within_a_centimetre(scene):
    model = scene.backend.model
    assert model.neq == 0  # no weld or other equality constraint holds the cube
    assert not model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT
    report = scene.pick_and_place((0.2, 0.1), (0.15, -0.12))
    assert report.success
    # it really was carried through the air: from the grasp (sent above the sag, so the fingertips rest at
    # the bare grasp height) to the hover the arm sags below
    hover = HOVER - sag_drop(scene.robot, [0.2, 0.1, HOVER])
    assert report.lifted > hover - grasp_height(scene.robot) - 0.005
    assert "fingers with the cube" in report.allowed
    assert report.held > scene.robot.gripper.lower + 0.005  # the fingers stopped on the cube
    end = cube_position(scene.backend)
    assert np.linalg.norm(end[:2] - [0.15, -0.12]) <= TOLERANCE
    assert end[2] == pytest.approx(CUBE_HALF, abs=1e-3)


def test_an_empty_grasp_is_reported(scene):
    place_cube(scene.backend, (0.1, -0.2))
    scene.gripper("open")
    scene.move_to([0.2, 0.1, 0.08], 1.5708)
    scene.line_to([0.2, 0.1, grasp_height(scene.robot, (0.2, 0.1))], 1.5708)  # above the sag
    assert scene.gripper("close") == pytest.approx(0.0, abs=2e-3)  # nothing between the fingers: they meet
    assert scene.gripper_position == pytest.approx(scene.robot.gripper.lower, abs=1e-3)


def test_an_unreachable_place_is_refused_before_anything_moves(scene):
    before = scene.joints
    with pytest.raises(robokin.UnreachableError, match=r"the cube cannot be reached at --to \(0.400, 0.000\) m"):
        pick_and_place(scene.backend, (0.2, 0.1), (0.4, 0.0))
    np.testing.assert_allclose(scene.joints, before)


def test_the_default_simulator_has_the_arms_contacts_on_and_no_cube(omx, tmp_path):
    with SimBackend(omx, state_dir=tmp_path) as sim:
        assert not sim.model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT
        assert sim.model.npair == omx.collision.pairs(omx.world).count
        assert "cube" not in [sim.model.body(i).name for i in range(sim.model.nbody)]
    with pytest.raises(robokin.InputError, match="unknown simulator scene 'kitchen'; known scenes: pick-place"):
        robokin.connect("sim", omx, scene="kitchen", state_dir=tmp_path)
    with pytest.raises(robokin.InputError, match="a simulator scene is a function"):
        SimBackend(omx, scene="pick-place")  # type: ignore[arg-type]


def test_the_task_hands_its_scene_to_the_simulator(omx, tmp_path):
    with SimBackend(omx, scene=pick_place_mjcf, state_dir=tmp_path) as sim:
        assert sim.model.joint("cube").qposadr[0] >= 0
        np.testing.assert_allclose(place_cube(sim, (0.15, 0.05))[:2], [0.15, 0.05])


def test_pick_and_place_needs_the_scene_with_the_cube(omx, tmp_path):
    with SimBackend(omx, state_dir=tmp_path) as sim, pytest.raises(robokin.BackendError, match="pick-place scene"):
        cube_position(sim)
    with (
        SimBackend(omx, scene=lambda robot, xml: xml, state_dir=tmp_path) as sim,
        pytest.raises(robokin.BackendError, match="pick-place scene"),
    ):
        cube_position(sim)


def test_a_saved_state_is_the_arms_whatever_the_scene(omx, tmp_path):
    q = np.array([0.3, -0.5, 0.6, 0.2])
    with robokin.connect("sim", omx, scene="pick-place", state_dir=tmp_path) as arm:
        arm.move_joints(q)
    with robokin.connect("sim", omx, state_dir=tmp_path) as arm:  # the next command, without the scene
        np.testing.assert_allclose(arm.commanded, q, rtol=0, atol=1e-12)
        np.testing.assert_allclose(arm.joints, rest(omx, q), atol=FRICTION_BAND)


def test_demo_pick_place_reports_mujocos_cube_position(tmp_path):
    env = dict(os.environ, ROBOKIN_STATE_DIR=str(tmp_path))
    cmd = [sys.executable, "-m", "robokin", "demo", "pick-place", "--from", "200", "-100", "--to", "150", "120"]
    r = subprocess.run([*cmd, "--mm", "--json"], capture_output=True, text=True, timeout=60, env=env)
    assert r.returncode == 0, r.stderr
    data = json.loads(r.stdout)
    assert data["success"] and data["error"] <= TOLERANCE
    np.testing.assert_allclose(data["end"][:2], [0.15, 0.12], atol=TOLERANCE)
