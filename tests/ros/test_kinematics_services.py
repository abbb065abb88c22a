"""ROS 1: ``robokin ros kinematics --ros1``, the original project's kinematics services
(``robot_kinematics/Transform`` on ``/kinematics/inverse_transformation`` and
``/kinematics/forward_transformation``) answered by robokin's solvers, in a child process."""

from __future__ import annotations

import signal
import subprocess
import sys
import time
import xmlrpc.client

import numpy as np
import pytest

import robokin
from robokin.servers.kinematics import FORWARD_SERVICE, INVERSE_SERVICE, SERVICE_TYPE, transform_service
from tests.ros.served import CLI, KinematicsNode


@pytest.fixture(scope="module")
def node(master, ros_env):
    n = KinematicsNode(1, ros_env)
    yield n
    code, err = n.stop()
    assert code == 0, err


@pytest.fixture(scope="module")
def client(node):
    import rospy

    from robokin.backends.ros.rospy_io import open_transport

    transport = open_transport("robokin_kinematics_test", 5.0)  # this process's node
    cls = transform_service()
    proxies = {}
    for name in (INVERSE_SERVICE, FORWARD_SERVICE):
        rospy.wait_for_service(name, timeout=10)
        proxies[name] = rospy.ServiceProxy(name, cls, persistent=True)

    def call(name: str, values) -> list[float]:
        return list(proxies[name](list(values)).output)

    yield call
    for p in proxies.values():
        p.close()
    transport.close()


@pytest.fixture(scope="module")
def omx():
    return robokin.load("omx")


def test_the_transform_service_has_the_original_fields():
    cls = transform_service()
    assert cls._type == SERVICE_TYPE == "robot_kinematics/Transform"
    assert cls._request_class.__slots__ == ["input"] and cls._request_class._slot_types == ["float64[]"]
    assert cls._response_class.__slots__ == ["output"] and cls._response_class._slot_types == ["float64[]"]
    assert len(cls._md5sum) == 32


def test_the_node_says_what_it_serves(node):
    assert INVERSE_SERVICE in node.ready_line and FORWARD_SERVICE in node.ready_line


def test_inverse_of_forward_gives_the_joints_back(client, omx):
    rng = np.random.default_rng(8)
    margin = 0.1
    for q in rng.uniform(omx.lower + margin, omx.upper - margin, size=(6, omx.dof)):
        T = omx.fk(q)
        target = [*T[:3, 3], float(omx.pitch(q))]
        # near q itself picks q's branch; the answer reaches the same target either way
        np.testing.assert_allclose(client(INVERSE_SERVICE, [*target, *q]), q, atol=1e-7)
        q_default = client(INVERSE_SERVICE, target)
        np.testing.assert_allclose(omx.fk(q_default)[:3, 3], T[:3, 3], atol=1e-7)
        assert omx.within_limits(q_default)


def test_inverse_without_near_is_the_solution_nearest_home(client, omx):
    target = [0.2, 0.05, 0.12, 1.2]
    expected = omx.ik(target[:3], target[3]).require()
    np.testing.assert_allclose(client(INVERSE_SERVICE, target), expected, atol=1e-9)


def test_forward_matches_robot_fk(client, omx):
    for q in (omx.pose("home"), [0.3, -0.4, 0.5, 0.6], [-1.0, 0.2, -0.3, 1.1]):
        out = client(FORWARD_SERVICE, q)
        np.testing.assert_allclose(out[:3], omx.fk(q)[:3, 3], atol=1e-12)
        assert out[3] == pytest.approx(float(omx.pitch(q)))


def _failure(client, name: str, values) -> str:
    import rospy

    with pytest.raises(rospy.ServiceException) as e:
        client(name, values)
    return str(e.value)


def test_an_unreachable_target_fails_saying_why(client):
    message = _failure(client, INVERSE_SERVICE, [0.6, 0.0, 0.1, 0.0])
    assert "beyond reach" in message and "208.4 mm" in message
    assert "at pitch 0.0 deg (0.0000 rad)" in message  # ASCII: rospy's client escapes the rest


def test_a_target_outside_the_joint_limits_fails_saying_which(client):
    message = _failure(client, INVERSE_SERVICE, [0.0, 0.0, 0.2, 0.0])  # above the base, tool level
    assert "break joint limits" in message and "joint2" in message and "\\x" not in message


@pytest.mark.parametrize(
    ("name", "values", "expected"),
    [
        (INVERSE_SERVICE, [0.2, 0.0, 0.1], "takes 4 input values"),
        (INVERSE_SERVICE, [0.2, 0.0, 0.1, 0.0, 0.0], "or 8 with the 4 joint values to stay near, got 5"),
        (INVERSE_SERVICE, [], "got 0"),
        (INVERSE_SERVICE, [0.2, float("nan"), 0.1, 0.0], "input value 2 (y) must be a finite number, got nan"),
        (FORWARD_SERVICE, [0.0, 0.0, 0.0], "takes 4 input values (the joints joint1, joint2, joint3, joint4"),
        (FORWARD_SERVICE, [0.0, float("inf"), 0.0, 0.0], "input value 2 (joint2) must be a finite number"),
    ],
)
def test_bad_input_fails_with_one_sentence(client, name, values, expected):
    message = _failure(client, name, values)
    assert expected in message
    assert "\n" not in message and "Traceback" not in message and "\\x" not in message


def test_the_services_keep_answering_after_errors(client, omx):
    q = [0.1, -0.2, 0.3, 0.4]
    np.testing.assert_allclose(client(FORWARD_SERVICE, q)[:3], omx.fk(q)[:3, 3], atol=1e-12)


def _offered(master: str) -> set[str]:
    code, _, state = xmlrpc.client.ServerProxy(master).getSystemState("/robokin_kinematics_test")
    assert code == 1
    return {name for name, _ in state[2]}


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_the_node_exits_cleanly_on_a_signal_and_withdraws_its_services(master, ros_env, sig):
    node = KinematicsNode(1, ros_env, "--inverse-service", "/other/inverse", "--forward-service", "/other/forward")
    assert "/other/inverse" in node.ready_line
    assert "/other/inverse" in _offered(master)
    code, err = node.stop(sig)
    assert code == 0 and err == ""
    deadline = time.monotonic() + 5
    while "/other/inverse" in _offered(master) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert "/other/inverse" not in _offered(master)


def test_no_master_fails_in_one_line_with_exit_6(ros_env):
    from tests.ros.conftest import free_port

    env = dict(ros_env, ROS_MASTER_URI=f"http://127.0.0.1:{free_port()}")
    done = subprocess.run(
        [sys.executable, "-c", CLI, "ros", "kinematics", "--ros1", "--timeout", "0.5"],
        env=env,
        capture_output=True,
        text=True,
        timeout=30,
        check=False,
    )
    assert done.returncode == 6
    assert done.stderr.count("\n") == 1 and "no ROS master answers" in done.stderr
