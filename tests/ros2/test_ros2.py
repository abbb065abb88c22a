"""ROS 2: robokin move against the served simulator, the server's rate and refusals, name
mapping, and every way a connection can fail ending in one sentence within its timeout."""

from __future__ import annotations

import json
import threading
import time

import numpy as np
import pytest

import robokin
from robokin import BackendError
from robokin.backends.ros.messages import TrajectoryMsg, TrajectoryPoint
from robokin.backends.ros.ros2 import Ros2Backend
from robokin.backends.ros.transport import open_transport
from robokin.motion import plan_joint_move
from tests import _reliability
from tests.ros1.faults import not_one_sentence, not_one_sentence_error
from tests.ros1.served import FakeJointStates, Served, omx_with_ros_table, run_cli, run_python

OMX_NAMES = ("joint1", "joint2", "joint3", "joint4", "gripper_left_joint", "gripper_right_joint")
HOME_STATE = (0.0, -1.0, 1.0, 0.0, 0.0, 0.0)
#: slack (s) on a timeout for the error to be raised and reported: a loaded 2-core machine can pause
#: a process for over a second; still less than the default connect timeout (ROS 1: 5 s, ROS 2: 10 s)
#: minus the 1 s the tests give, so a timeout option that is ignored still fails them
SLACK = 3.0
#: how long a test lets DDS discover a peer of the same process
DISCOVERY = 5.0


@pytest.fixture
def omx():
    return robokin.load("omx")


@pytest.fixture
def transport(ros_env):
    t = open_transport(2, "robokin_test_peer", 5.0)
    yield t
    t.close()


def next_states(backend, count: int):
    """Wait for ``count`` more joint states (each wait bounded by the backend's state timeout)."""
    s = backend.states.wait_next(None)
    for _ in range(count):
        s = backend.states.wait_next(s)
    return s


# ---------------------------------------------------------------------- robokin move
def test_robokin_move_on_ros2_ends_within_2_mm_of_the_target(served, ros_env, omx):
    target = [0.2, -0.05, 0.1]
    done = run_cli(["move", *map(str, target), "1.3", "--backend", "ros2", "--json"], ros_env)
    assert done.returncode == 0, done.stderr
    report = json.loads(done.stdout)
    assert report["completed"] and report["backend"] == "ros2"
    assert np.linalg.norm(np.array(report["position"]) - target) < 2e-3
    with Ros2Backend(omx) as b:  # another client reads the arm there
        assert np.linalg.norm(omx.fk(b.read_joints())[:3, 3] - target) < 2e-3


# ---------------------------------------------------------------------- the served simulator
def test_the_served_simulator_publishes_joint_states_at_least_at_50_hz(served, omx):
    with Ros2Backend(omx) as b:
        first = b.states.wait_next(None)
        s = next_states(b, 100)
        rate = (s.number - first.number) / (s.time - first.time)
    assert rate >= 50.0, rate


def test_the_served_simulator_publishes_the_gripper_and_its_mimic_joint(served, transport):
    names: list[tuple[str, ...]] = []
    got = threading.Event()

    def note(m) -> None:
        names.append(m.names)
        got.set()

    transport.subscribe_joint_states("/joint_states", note)
    assert got.wait(10.0)
    assert names[-1] == OMX_NAMES


def test_the_served_simulator_refuses_a_trajectory_outside_the_limits_and_nothing_moves(served, transport, omx):
    with Ros2Backend(omx) as b:
        before = b.read_joints()
        pub = transport.trajectory_publisher("/arm_controller/joint_trajectory")
        deadline = time.monotonic() + DISCOVERY
        while pub.subscribers() == 0 and time.monotonic() < deadline:
            b.states.wait_next(None)
        bad = (*before[:1], 2.5, *before[2:])
        pub.publish(TrajectoryMsg(omx.joint_names, (TrajectoryPoint(tuple(bad), (), 2.0),)))
        pub.publish(TrajectoryMsg(("elbow",), (TrajectoryPoint((0.0,), (), 2.0),)))
        next_states(b, 30)
        np.testing.assert_allclose(b.read_joints(), before, atol=1e-6)
    log = served.stderr()
    assert "refused a command on /arm_controller/joint_trajectory: the trajectory breaks a joint limit" in log
    assert "it names the joints elbow, but this arm's are joint1, joint2, joint3, joint4" in log


def test_an_empty_trajectory_stops_the_served_arm_where_it_is(served, omx):
    with Ros2Backend(omx) as b:
        start = b.read_joints()
        goal = np.array([1.0, 0.3, -0.2, 0.5])
        stop = threading.Event()

        def watch(fraction: float) -> None:
            if fraction >= 0.4:
                stop.set()

        result = b.execute(plan_joint_move(omx, start, goal), progress=watch, cancel=stop)
        assert not result.completed
        held = b.read_joints()
        assert 0.1 < np.linalg.norm(held - start) < 0.9 * np.linalg.norm(goal - start)
        next_states(b, 30)
        np.testing.assert_allclose(b.read_joints(), held, atol=1e-4)


def test_joint_names_come_from_the_hardware_ros_table(ros_env, tmp_path):
    table = (
        "[hardware.ros]\n"
        'joints = { joint1 = "waist", joint2 = "shoulder", joint3 = "elbow", joint4 = "wrist", gripper = "hand" }\n'
        'joint_states = "/mapped/joint_states"\n'
        "[hardware.ros.ros2]\n"
        'trajectory_topic = "/mapped/arm"\n'
        'gripper_topic = "/mapped/gripper"\n'
        'gripper_mimic = ["hand_mirror"]\n'
    )
    robot_file = tmp_path / "mapped.toml"
    robot_file.write_text(omx_with_ros_table(table))
    server = Served(2, tmp_path / "mapped", robot=str(robot_file))
    try:
        robot = robokin.load(robot_file)
        with Ros2Backend(robot) as b:
            goal = np.array([0.3, -0.5, 0.6, 0.1])
            assert b.execute(plan_joint_move(robot, b.read_joints(), goal)).completed
            np.testing.assert_allclose(b.read_joints(), goal, atol=2e-3)
            assert b.gripper(0.01) == pytest.approx(0.01, abs=1e-3)
    finally:
        assert server.stop() == 0, server.stderr()


# ---------------------------------------------------------------------- failures: one sentence, in time
def test_no_joint_states_is_one_sentence_within_the_timeout(ros_env, omx):
    t0 = time.monotonic()
    with pytest.raises(BackendError, match=r"^no joint states on /nobody/joint_states; .*\(waited 1 s\)$") as e:
        Ros2Backend(omx, joint_states="/nobody/joint_states", timeout=1.0).connect()
    assert time.monotonic() - t0 < 1.0 + SLACK
    tracebacks = not_one_sentence_error(str(e.value))
    _reliability.fault("ros2", "no joint states (connect)", tracebacks=tracebacks)
    assert tracebacks == 0


def test_no_joint_states_from_the_command_line_is_one_line_and_exit_code_6(ros_env, tmp_path):
    robot_file = tmp_path / "nobody.toml"
    robot_file.write_text(omx_with_ros_table('[hardware.ros]\njoint_states = "/nobody/joint_states"\ntimeout = 1.0\n'))
    t0 = time.monotonic()
    done = run_cli(["--robot", str(robot_file), "state", "--backend", "ros2"], ros_env, timeout=60.0)
    tracebacks = not_one_sentence(done.stderr)
    _reliability.fault("ros2", "no joint states (robokin state)", tracebacks=tracebacks)
    assert tracebacks == 0
    assert done.returncode == 6
    assert done.stderr.startswith("robokin: error: no joint states on /nobody/joint_states; ")
    assert done.stderr.count("\n") == 1
    assert time.monotonic() - t0 < 1.0 + 15.0  # interpreter start and imports included


def test_joint_states_without_the_robots_joints_say_which_names_they_have(transport, omx):
    fake = FakeJointStates(transport, "/partial/joint_states", ("a", "b"), (0.0, 0.0))
    try:
        with pytest.raises(BackendError, match=r"name a, b but not every one of joint1, joint2, joint3, joint4") as e:
            Ros2Backend(omx, joint_states="/partial/joint_states", timeout=DISCOVERY).connect()
    finally:
        fake.stop()
    tracebacks = not_one_sentence_error(str(e.value))
    _reliability.fault("ros2", "joint states without the robot's joints", tracebacks=tracebacks)
    assert tracebacks == 0


def test_no_controller_is_one_sentence_within_the_timeout(transport, omx):
    fake = FakeJointStates(transport, "/lonely/joint_states", OMX_NAMES, HOME_STATE)
    try:
        t0 = time.monotonic()
        with pytest.raises(BackendError, match=r"^nothing subscribes to /lonely/arm after 5 s; ") as e:
            Ros2Backend(
                omx, joint_states="/lonely/joint_states", trajectory_topic="/lonely/arm", timeout=DISCOVERY
            ).connect()
        assert time.monotonic() - t0 < 2 * DISCOVERY + SLACK  # the joint states, then the controller
    finally:
        fake.stop()
    tracebacks = not_one_sentence_error(str(e.value))
    _reliability.fault("ros2", "no controller (connect)", tracebacks=tracebacks)
    assert tracebacks == 0


def test_a_controller_that_does_not_move_the_arm_ends_in_a_backend_error(transport, omx):
    fake = FakeJointStates(transport, "/stuck/joint_states", OMX_NAMES, HOME_STATE)
    received = threading.Event()
    transport.subscribe_trajectory("/stuck/arm", lambda m: received.set())
    try:
        with Ros2Backend(
            omx,
            joint_states="/stuck/joint_states",
            trajectory_topic="/stuck/arm",
            timeout=DISCOVERY,
            settle_timeout=0.5,
        ) as b:
            traj = plan_joint_move(omx, b.read_joints(), [0.1, -1.0, 1.0, 0.0])
            t0 = time.monotonic()
            with pytest.raises(
                BackendError, match=r"did not reach its goal within 0.5 s .*joint1 is 0.1000 from it"
            ) as e:
                b.execute(traj)
            assert time.monotonic() - t0 < traj.duration + 0.5 + SLACK
            assert received.is_set()
    finally:
        fake.stop()
    tracebacks = not_one_sentence_error(str(e.value))
    _reliability.fault("ros2", "a controller that does not move the arm", tracebacks=tracebacks)
    assert tracebacks == 0


def test_joint_states_that_stop_during_a_move_end_it_in_a_backend_error(transport, omx):
    fake = FakeJointStates(transport, "/dying/joint_states", OMX_NAMES, HOME_STATE)
    transport.subscribe_trajectory("/dying/arm", lambda m: fake.stop())  # the "driver" dies on the command
    try:
        with Ros2Backend(
            omx,
            joint_states="/dying/joint_states",
            trajectory_topic="/dying/arm",
            timeout=DISCOVERY,
            state_timeout=1.5,  # the fake's own joint states must not pause that long
        ) as b:
            traj = plan_joint_move(omx, b.read_joints(), [0.5, -1.0, 1.0, 0.0])
            t0 = time.monotonic()
            with pytest.raises(BackendError, match=r"joint states on /dying/joint_states stopped") as e:
                b.execute(traj)
            assert time.monotonic() - t0 < 1.5 + SLACK
            with pytest.raises(BackendError, match="stopped") as again:
                b.read_joints()
    finally:
        fake.stop()
    tracebacks = not_one_sentence_error(str(e.value)) + not_one_sentence_error(str(again.value))
    _reliability.fault("ros2", "joint states stopping mid-move", tracebacks=tracebacks)
    assert tracebacks == 0


def test_the_ros2_backend_refuses_ros1_only_options(omx):
    with pytest.raises(robokin.InputError, match="command must be one of topic for ROS 2"):
        Ros2Backend(omx, command="service")


def test_importing_robokin_and_its_ros_modules_does_not_import_rclpy(ros_env):
    code = (
        "import sys, robokin, robokin.backends.ros.ros1, robokin.backends.ros.ros2, robokin.servers.simulator\n"
        "print(sorted(m for m in ('rospy', 'rclpy', 'genpy') if m in sys.modules))\n"
    )
    done, _ = run_python(code, ros_env, timeout=60.0)
    assert done.stdout.strip() == "[]", done.stderr
