"""Tasks command the gripper *joint* (m of finger travel, the robot file's ``[gripper]`` range), not
``Arm.gripper``'s width between the fingers: a teach file's gripper values replay as written, and
pick and place sees an empty grasp."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import robokin
from robokin.backends.sim import SimBackend
from robokin.tasks import pickplace

TAUGHT = """\
format: 1
robot: omx
joints: [joint1, joint2, joint3, joint4]
angle_unit: deg
length_unit: mm
waypoints:
  - q: [0, -60, 60, 0]
    gripper: 19
  - q: [30, -20, 40, 10]
    gripper: -5
  - q: [-30, -20, 40, 10]
"""


def test_a_replay_puts_the_gripper_joint_where_the_teach_file_says(omx, tmp_path: Path) -> None:
    path = tmp_path / "moves.yaml"
    path.write_text(TAUGHT)
    with robokin.connect("sim", omx, state_dir=tmp_path) as arm:
        seen = []
        real = arm.backend.gripper

        def gripper(position: float) -> float:
            seen.append(position)
            return real(position)

        arm.backend.gripper = gripper  # type: ignore[method-assign]
        arm.replay(path)
        # the servos hold the last waypoint; the arm rests sagged off it under its weight
        np.testing.assert_allclose(arm.commanded, np.radians([-30, -20, 40, 10]), rtol=0, atol=1e-9)
        np.testing.assert_allclose(arm.joints, np.radians([-30, -20, 40, 10]), atol=0.05)
        assert arm.gripper_position == pytest.approx(-0.005, abs=1e-3)
    assert seen == pytest.approx([0.019, -0.005])  # the joint values of the file, in metres


def test_pick_and_place_reports_fingers_that_closed_on_nothing(omx, tmp_path: Path, monkeypatch) -> None:
    real = pickplace.place_cube

    def elsewhere(backend: SimBackend, xy: object) -> np.ndarray:
        real(backend, (0.1, -0.2))  # the cube is not where the arm will grip
        return np.array([*np.asarray(xy, dtype=float), pickplace.CUBE_HALF])

    monkeypatch.setattr(pickplace, "place_cube", elsewhere)
    with (
        robokin.connect("sim", omx, scene="pick-place", state_dir=tmp_path) as arm,
        pytest.raises(robokin.RobokinError, match="the gripper closed on nothing"),
    ):
        arm.pick_and_place((0.2, 0.1), (0.15, -0.12))
