"""The backend contract on ROS 1, against the simulator served by ``python -m robokin.servers.simulator --ros1``,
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

    def prepare(self, backend):
        start_fresh(backend)  # one served arm for every test: put it back where a fresh one stands


class TestRos1ThroughRobotisServices(ServedContract):
    COMMAND = "service"


class TestRos1ThroughTrajectoryTopic(ServedContract):
    COMMAND = "topic"
