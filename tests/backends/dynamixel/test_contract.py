"""The backend contract on the DYNAMIXEL backend: the real ``dynamixel-sdk`` over a pseudo-terminal,
talking to the XM430 emulator in ``tests/support``."""

from __future__ import annotations

import pytest

import robokin
from robokin.backends.dynamixel import DynamixelBackend
from tests.backends.contract import BackendContract
from tests.support.dxl_emulator import DxlEmulator
from tests.support.dxl_testing import assert_every_goal_within_limits

#: a busy test machine can stall a reply past the SDK's 34 ms timeout now and then: retry more
RETRIES = 4


class TestDynamixelOMX(BackendContract):
    @pytest.fixture
    def robot(self):
        return robokin.load("omx")

    @pytest.fixture
    def emulator(self):
        with DxlEmulator() as emu:
            yield emu
            assert_every_goal_within_limits(emu)

    @pytest.fixture
    def make_backend(self, emulator):
        return lambda robot: DynamixelBackend(robot, port=emulator.port, retries=RETRIES)
