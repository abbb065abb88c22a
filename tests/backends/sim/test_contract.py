"""The backend contract, run on the MuJoCo simulator for the OMX (with its gripper) and the UR5e."""

from __future__ import annotations

import pytest

import robokin
from robokin.backends.sim import SimBackend
from tests.backends.contract import BackendContract
from tests.support.servo_rest import FRICTION_BAND as SERVO_BAND


class TestSimOMX(BackendContract):
    # the servo model (the default): P-only XM430s sag under the arm's weight, and rest within the
    # band their friction holds them in (0.1 N m over 18.9 N m/rad: 5 mrad) plus a pulse
    SAGS = True
    FRICTION_BAND = SERVO_BAND

    @pytest.fixture
    def robot(self):
        return robokin.load("omx")

    @pytest.fixture
    def make_backend(self, tmp_path):
        return lambda robot: SimBackend(robot, state_dir=tmp_path)


class TestSimUR5e(BackendContract):
    @pytest.fixture
    def robot(self):
        return robokin.load("ur5e")

    @pytest.fixture
    def make_backend(self, tmp_path):
        return lambda robot: SimBackend(robot, state_dir=tmp_path)
