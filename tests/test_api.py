"""The scripting API: ``robokin.connect`` and the Arm's moves, readings and errors (the same as
the CLI's), and ``import robokin`` staying light."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

import robokin
from robokin.api import Arm
from tests.support.servo_rest import FRICTION_BAND, rest

DOWN = math.pi / 2


@pytest.fixture
def arm(omx, tmp_path):
    with robokin.connect("sim", omx, state_dir=tmp_path) as a:
        yield a


def test_connect_gives_an_arm_on_the_simulator_at_home(arm, omx):
    assert isinstance(arm, Arm) and arm.backend.name == "sim"
    np.testing.assert_allclose(arm.joints, omx.pose("home"))
    np.testing.assert_allclose(arm.tool_pose, omx.fk(omx.pose("home")), atol=1e-9)
    assert "omx on sim" in repr(arm)


def test_move_to_line_to_move_joints_and_home_end_where_they_should(arm, omx):
    r = arm.move_to([0.2, 0.0, 0.1], DOWN)
    assert r.completed and r.plan.kind == "joint"
    np.testing.assert_allclose(omx.fk(r.plan.goal)[:3, 3], [0.2, 0.0, 0.1], rtol=0, atol=1e-9)
    np.testing.assert_allclose(arm.commanded, r.plan.goal, rtol=0, atol=1e-12)  # the servos hold the goal
    sagged = omx.fk(rest(omx, r.plan.goal))[:3, 3]
    np.testing.assert_allclose(arm.position, sagged, atol=1e-3)  # and the arm rests sagged off it
    assert r.error == pytest.approx(np.linalg.norm(sagged - [0.2, 0.0, 0.1]), abs=1e-3) and r.error > 3e-3
    r = arm.line_to([0.2, 0.05, 0.1], DOWN)
    assert r.plan.kind == "line"
    np.testing.assert_allclose(r.tool_pose[:3, 3], omx.fk(rest(omx, r.plan.goal))[:3, 3], atol=1e-3)
    arm.move_joints([0.3, -0.2, 0.4, 0.1], duration=2.0, profile="trapezoid")
    np.testing.assert_allclose(arm.commanded, [0.3, -0.2, 0.4, 0.1], rtol=0, atol=1e-12)
    np.testing.assert_allclose(arm.joints, rest(omx, [0.3, -0.2, 0.4, 0.1]), atol=FRICTION_BAND)
    arm.home("zero")
    np.testing.assert_allclose(arm.joints, rest(omx, [0, 0, 0, 0]), atol=FRICTION_BAND)


def test_with_ideal_servos_moves_end_on_their_targets(omx, tmp_path):
    with robokin.connect("sim", omx, state_dir=tmp_path, mode="ideal") as ideal:
        r = ideal.move_to([0.2, 0.0, 0.1], DOWN)
        assert r.completed and r.error < 1e-3
        np.testing.assert_allclose(ideal.position, [0.2, 0.0, 0.1], atol=1e-3)
        ideal.move_joints([0.3, -0.2, 0.4, 0.1], duration=2.0, profile="trapezoid")
        np.testing.assert_allclose(ideal.joints, [0.3, -0.2, 0.4, 0.1], atol=1e-4)


def test_the_gripper_takes_words_and_widths(arm, omx):
    """Widths are the opening between the fingers: 0 closed, 2 x (upper - lower) open; each finger
    sits at lower + width / 2 on the gripper joint."""
    g = omx.gripper
    assert arm.gripper("open") == pytest.approx(2 * (g.upper - g.lower), abs=2e-4)
    assert arm.gripper("close") == pytest.approx(0.0, abs=2e-4)
    assert arm.gripper(0.03) == pytest.approx(0.03, abs=2e-4)
    assert arm.gripper_width == pytest.approx(0.03, abs=2e-4)
    assert arm.gripper_position == pytest.approx(g.lower + 0.015, abs=1e-4)
    with pytest.raises(robokin.InputError, match="'open', 'close' or a width in metres, got 'wide'"):
        arm.gripper("wide")
    with pytest.raises(robokin.InputError, match="outside its range"):
        arm.gripper(0.07)
    assert arm.gripper_width == pytest.approx(0.03, abs=2e-4)  # a refused width moves nothing


@pytest.mark.parametrize(
    ("call", "error", "words"),
    [
        (lambda a: a.move_to([0.6, 0, 0.1], DOWN), robokin.UnreachableError, "mm beyond reach"),
        (lambda a: a.move_to([0.2, 0, 0.1], -DOWN), robokin.JointLimitError, "break joint limits"),
        (lambda a: a.line_to([0.4, 0, 0.1], DOWN), robokin.UnreachableError, "the line leaves the workspace 53% along"),
        (lambda a: a.move_joints([0, 2, 0, 0]), robokin.JointLimitError, "joint2 = 2.0000 rad (114.6°) is above"),
        (lambda a: a.move_to([0.2, 0, 0.1], DOWN, duration=0.05), robokin.JointLimitError, "too fast"),
        (lambda a: a.home("nowhere"), robokin.InputError, "no pose named 'nowhere'"),
        (lambda a: a.move_to([0.2, 0, "x"], DOWN), robokin.InputError, "must be numbers"),
    ],
)
def test_errors_are_the_clis_and_the_arm_does_not_move(arm, call, error, words):
    arm.move_joints([0.1, -0.9, 0.8, 0.2])
    before = arm.joints
    with pytest.raises(error) as e:
        call(arm)
    assert words in str(e.value)
    np.testing.assert_allclose(arm.joints, before)


def test_connect_refuses_an_unknown_backend_or_robot(tmp_path):
    with pytest.raises(robokin.InputError, match="unknown backend 'moon'; known backends: sim"):
        robokin.connect("moon")
    with pytest.raises(robokin.UnknownRobotError):
        robokin.connect("sim", "no-such-arm")


def test_the_arm_closes_its_backend_and_a_closed_arm_refuses_to_move(omx, tmp_path):
    arm = robokin.connect("sim", omx, state_dir=tmp_path)
    arm.close()
    with pytest.raises(robokin.BackendError, match="closed"):
        arm.move_joints([0, 0, 0, 0])


def test_import_robokin_and_connect_stay_free_of_mujoco_and_matplotlib():
    code = (
        "import sys, robokin, robokin.api\n"
        "assert callable(robokin.connect)\n"
        "bad = [m for m in ('mujoco', 'matplotlib', 'prompt_toolkit') if m in sys.modules]\n"
        "assert not bad, bad\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr


def test_connect_takes_the_payload_held_in_the_gripper_and_the_torque_check_uses_it(omx, tmp_path):
    from robokin.errors import TorqueError

    assert robokin.TorqueError is TorqueError and "TorqueError" in robokin.__all__
    assert issubclass(robokin.TorqueError, robokin.RobokinError) and TorqueError.exit_code == 10
    for bad in (-1.0, float("nan"), 1e9, "0.3", True):
        with pytest.raises(robokin.InputError, match="a payload"):
            robokin.connect("sim", omx, state_dir=tmp_path, payload=bad)
    assert not list(tmp_path.iterdir())  # refused before the simulator opened
    with robokin.connect("sim", "omx", state_dir=tmp_path, payload=1.2) as heavy:
        assert heavy.robot.payload == 1.2 and heavy.backend.robot.payload == 1.2
        before = heavy.joints
        # 1.2 kg out flat: joint 2 needs about 3.7 N m, more than 80% of its servo's 4.1 N m
        with pytest.raises(robokin.TorqueError, match=r"^joint2 would need .* with 1\.2 kg at the tool") as e:
            heavy.move_joints([0, 0, 0, 0])
        assert e.value.payload == 1.2 and e.value.joint == "joint2" and e.value.needed > e.value.available
        np.testing.assert_allclose(heavy.joints, before)  # nothing moved
    with robokin.connect("sim", omx.with_payload(0.25), state_dir=tmp_path) as kept:
        assert kept.robot.payload == 0.25  # None keeps the robot's own
        kept.plan_to([0.2, 0.0, 0.1], DOWN)  # 250 g: a normal move plans
    with robokin.connect("sim", omx.with_payload(0.25), state_dir=tmp_path, payload=0) as empty:
        assert empty.robot.payload == 0.0
