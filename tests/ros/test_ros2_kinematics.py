"""ROS 2 only: ``robokin ros kinematics --ros2``, the original project's kinematics services
(``robot_kinematics/srv/Transform`` on ``/kinematics/inverse_transformation`` and
``/kinematics/forward_transformation``) answered by robokin's solvers in a child process, called by
a real rclpy client. A request that cannot be answered gets an empty output, and the same sentence
as on ROS 1 is logged on ``/rosout``."""

from __future__ import annotations

import signal
import threading
import time

import numpy as np
import pytest

import robokin
from robokin.servers.kinematics import FORWARD_SERVICE, INVERSE_SERVICE
from robokin.servers.rclpy_node import RclpyNode
from tests.ros.served import KinematicsNode


class Client:
    """A real rclpy client of both services, and what ``/rosout`` says."""

    def __init__(self) -> None:
        from rcl_interfaces.msg import Log
        from robot_kinematics.srv import Transform

        self.Transform = Transform
        self.node = RclpyNode("robokin_kinematics_test")
        self.logs: list[str] = []
        self.node.node.create_subscription(Log, "/rosout", lambda m: self.logs.append(m.msg), 100)
        names = (INVERSE_SERVICE, FORWARD_SERVICE)
        self.clients = {name: self.node.node.create_client(Transform, name) for name in names}
        for c in self.clients.values():
            assert c.wait_for_service(timeout_sec=15)

    def __call__(self, name: str, values) -> list[float]:
        done = threading.Event()
        future = self.clients[name].call_async(self.Transform.Request(input=[float(v) for v in values]))
        future.add_done_callback(lambda _: done.set())
        assert done.wait(10), f"{name} did not answer"
        return list(future.result().output)

    def logged(self, text: str, timeout: float = 5.0) -> str:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            found = [m for m in self.logs if text in m]
            if found:
                return found[-1]
            time.sleep(0.02)
        raise AssertionError(f"nothing logged on /rosout says {text!r}: {self.logs}")

    def close(self) -> None:
        self.node.close()


@pytest.fixture(scope="module")
def node(ros_env):
    n = KinematicsNode(2, ros_env)
    yield n
    code, err = n.stop()
    assert code == 0, err


@pytest.fixture(scope="module")
def client(node):
    c = Client()
    yield c
    c.close()


@pytest.fixture(scope="module")
def omx():
    return robokin.load("omx")


def test_the_node_says_what_it_serves(node):
    assert "on ROS 2 (robot_kinematics/srv/Transform)" in node.ready_line
    assert INVERSE_SERVICE in node.ready_line and FORWARD_SERVICE in node.ready_line


def test_inverse_of_forward_gives_the_joints_back(client, omx):
    rng = np.random.default_rng(8)
    for q in rng.uniform(omx.lower + 0.1, omx.upper - 0.1, size=(4, omx.dof)):
        T = omx.fk(q)
        target = [*T[:3, 3], float(omx.pitch(q))]
        np.testing.assert_allclose(client(INVERSE_SERVICE, [*target, *q]), q, atol=1e-7)
        np.testing.assert_allclose(client(INVERSE_SERVICE, target), omx.ik(target[:3], target[3]).require(), atol=1e-9)


def test_forward_matches_robot_fk(client, omx):
    for q in (omx.pose("home"), [0.3, -0.4, 0.5, 0.6]):
        out = client(FORWARD_SERVICE, q)
        np.testing.assert_allclose(out[:3], omx.fk(q)[:3, 3], atol=1e-12)
        assert out[3] == pytest.approx(float(omx.pitch(q)))


@pytest.mark.parametrize(
    ("name", "values", "expected"),
    [
        (INVERSE_SERVICE, [0.6, 0.0, 0.1, 0.0], "208.4 mm beyond reach at pitch 0.0 deg (0.0000 rad)"),
        (INVERSE_SERVICE, [0.0, 0.0, 0.2, 0.0], "break joint limits"),
        (INVERSE_SERVICE, [0.2, 0.0, 0.1, 0.0, 0.0], "or 8 with the 4 joint values to stay near, got 5"),
        (FORWARD_SERVICE, [0.0, float("inf"), 0.0, 0.0], "input value 2 (joint2) must be a finite number"),
    ],
)
def test_a_request_that_cannot_be_answered_gets_no_output_and_the_reason_on_rosout(client, name, values, expected):
    assert client(name, values) == []
    said = client.logged(expected)
    assert said.startswith(f"{name}: ") and "\n" not in said and "Traceback" not in said


def test_the_services_keep_answering_after_errors(client, omx):
    q = [0.1, -0.2, 0.3, 0.4]
    np.testing.assert_allclose(client(FORWARD_SERVICE, q)[:3], omx.fk(q)[:3, 3], atol=1e-12)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_the_node_exits_cleanly_on_a_signal(ros_env, sig):
    n = KinematicsNode(2, ros_env, "--inverse-service", "/other/inverse", "--forward-service", "/other/forward")
    assert "/other/inverse" in n.ready_line and "/other/forward" in n.ready_line
    code, err = n.stop(sig)
    assert code == 0 and "Traceback" not in err
