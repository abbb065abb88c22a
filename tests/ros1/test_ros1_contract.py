"""The backend contract on ROS 1, against the simulator served by ``python -m robokin.ros.serve --ros1``,
through ROBOTIS's services (``command="service"``) and through JointTrajectory messages (``"topic"``)."""

from __future__ import annotations

import pytest

import robokin
from robokin.backends.ros.ros1 import Ros1Backend
from tests.backends.contract import BackendContract
from tests.ros1.served import start_fresh


class ServedContract(BackendContract):
    COMMAND = "service"

    @pytest.fixture
    def robot(self):
        return robokin.load("omx")

    @pytest.fixture
    def make_backend(self, served):
        return lambda robot: Ros1Backend(robot, command=self.COMMAND)

    @pytest.fixture
    def backend(self, robot, make_backend):
        b = make_backend(robot)
        b.connect()
        try:
            start_fresh(b)
        except BaseException:
            b.close()  # and its lock: the next test's backend may connect
            raise
        yield b
        b.close()


class TestRos1ThroughRobotisServices(ServedContract):
    COMMAND = "service"


class TestRos1ThroughTrajectoryTopic(ServedContract):
    COMMAND = "topic"
