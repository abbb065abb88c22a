"""ROS 1: robokin move against the served simulator, ROBOTIS's service definition, the server's
rate and refusals, name mapping, and every way a connection can fail ending in one sentence
within its timeout."""

from __future__ import annotations

import json
import threading
import time

import numpy as np
import pytest

import robokin
from robokin import BackendError
from robokin.backends.ros.messages import JointPathRequest, TrajectoryMsg, TrajectoryPoint
from robokin.backends.ros.open_manipulator import SET_JOINT_POSITION_MD5, set_joint_position
from robokin.backends.ros.ros1 import Ros1Backend
from robokin.backends.ros.rospy_io import check_master
from robokin.backends.ros.transport import open_transport
from robokin.motion import plan_joint_move
from tests import _reliability
from tests.ros1.conftest import free_port
from tests.ros1.faults import not_one_sentence_error
from tests.ros1.served import FakeJointStates, Served, omx_with_ros_table, run_cli, run_python

OMX_NAMES = ("joint1", "joint2", "joint3", "joint4", "gripper")
#: slack (s) on a timeout for the error to be raised and reported: a loaded 2-core machine can pause
#: a process for over a second; still less than the default connect timeout (ROS 1: 5 s, ROS 2: 10 s)
#: minus the 1 s the tests give, so a timeout option that is ignored still fails them
SLACK = 3.0


@pytest.fixture
def omx():
    return robokin.load("omx")


@pytest.fixture
def transport(master):
    t = open_transport(1, "robokin_test_peer", 5.0)
    yield t
    t.close()


# ---------------------------------------------------------------------- robokin move
@pytest.mark.parametrize("command", ["service", "topic"])
def test_robokin_move_on_ros1_ends_within_2_mm_of_the_target(served, ros_env, command, tmp_path, omx):
    robot_file = tmp_path / "omx-ros1.toml"
    robot_file.write_text(omx_with_ros_table(f'[hardware.ros.ros1]\ncommand = "{command}"\n'))
    target = [0.2, 0.05, 0.12]
    args = ["--robot", str(robot_file), "move", *map(str, target), "1.2", "--backend", "ros1", "--json"]
    done = run_cli(args, ros_env)
    assert done.returncode == 0, done.stderr
    report = json.loads(done.stdout)
    assert report["completed"] and report["backend"] == "ros1"
    assert np.linalg.norm(np.array(report["position"]) - target) < 2e-3
    # and the arm really is there, as another client reads it
    with Ros1Backend(omx) as b:
        assert np.linalg.norm(omx.fk(b.read_joints())[:3, 3] - target) < 2e-3


# ---------------------------------------------------------------------- ROBOTIS's definitions
def test_the_built_set_joint_position_service_has_robotis_md5_sum():
    cls = set_joint_position()
    assert cls._type == "open_manipulator_msgs/SetJointPosition"
    assert cls._md5sum == SET_JOINT_POSITION_MD5
    req = cls._request_class(planning_group="arm", path_time=1.5)
    req.joint_position.joint_name = ["joint1"]
    assert req._md5sum == "ab867938df63c0b7946cf0ff4eeddfcc"
    assert cls._response_class(is_planned=True).is_planned


# ---------------------------------------------------------------------- the served simulator
def test_the_served_simulator_publishes_joint_states_at_least_at_50_hz(served, omx):
    with Ros1Backend(omx) as b:
        first = b.states.wait_next(None)
        s = first
        for _ in range(100):
            s = b.states.wait_next(s)
        rate = (s.number - first.number) / (s.time - first.time)
    assert rate >= 50.0, rate


def test_the_served_simulator_refuses_a_goal_outside_the_limits_and_nothing_moves(served, transport, omx):
    with Ros1Backend(omx) as b:
        before = b.read_joints()
        call = transport.joint_path_client("/goal_joint_space_path", 5.0)
        assert not call(JointPathRequest("arm", ("joint1", "joint2"), (0.0, 2.5), 1.0))
        assert not call(JointPathRequest("arm", ("elbow",), (0.0,), 1.0))
        tool = transport.joint_path_client("/goal_tool_control", 5.0)
        assert not tool(JointPathRequest("arm", ("gripper",), (0.5,), 1.0))
        # a trajectory beyond joint2's limit on the topic is refused too
        pub = transport.trajectory_publisher("/arm_controller/command")
        deadline = time.monotonic() + 5.0
        while pub.subscribers() == 0 and time.monotonic() < deadline:
            b.states.wait_next(None)
        bad = (*before[:1], 2.5, *before[2:])
        pub.publish(TrajectoryMsg(omx.joint_names, (TrajectoryPoint(tuple(bad), (), 2.0),)))
        s = b.states.wait_next(None)
        for _ in range(30):  # 0.3 s of joint states
            s = b.states.wait_next(s)
        np.testing.assert_allclose(b.read_joints(), before, atol=1e-6)
    assert "refused a command on /goal_joint_space_path" in served.stderr()
    assert "refused a command on /arm_controller/command" in served.stderr()


def test_an_empty_trajectory_stops_the_served_arm_where_it_is(served, omx):
    with Ros1Backend(omx, command="topic") as b:
        start = b.read_joints()
        goal = np.array([1.0, 0.3, -0.2, 0.5])
        traj = plan_joint_move(omx, start, goal)
        halfway = threading.Event()

        def watch(fraction: float) -> None:
            if fraction >= 0.4:
                halfway.set()

        result = b.execute(traj, progress=watch, cancel=halfway)
        assert not result.completed
        held = b.read_joints()
        assert 0.1 < np.linalg.norm(held - start) < 0.9 * np.linalg.norm(goal - start)
        s = b.states.wait_next(None)
        for _ in range(30):
            s = b.states.wait_next(s)
        np.testing.assert_allclose(b.read_joints(), held, atol=1e-4)


def test_joint_names_come_from_the_hardware_ros_table(master, ros_env, tmp_path):
    table = (
        "[hardware.ros]\n"
        'joints = { joint1 = "waist", joint2 = "shoulder", joint3 = "elbow", joint4 = "wrist", gripper = "hand" }\n'
        'joint_states = "/mapped/joint_states"\n'
        "[hardware.ros.ros1]\n"
        'joint_path_service = "/mapped/goal_joint_space_path"\n'
        'tool_control_service = "/mapped/goal_tool_control"\n'
        'trajectory_topic = "/mapped/command"\n'
        'gripper_topic = "/mapped/gripper"\n'
    )
    robot_file = tmp_path / "mapped.toml"
    robot_file.write_text(omx_with_ros_table(table))
    server = Served(1, tmp_path / "mapped", robot=str(robot_file))
    try:
        robot = robokin.load(robot_file)
        peer = open_transport(1, "robokin_test_names", 5.0)
        names: list[tuple[str, ...]] = []
        got = threading.Event()

        def note(m) -> None:
            names.append(m.names)
            got.set()

        peer.subscribe_joint_states("/mapped/joint_states", note)
        try:
            for command in ("service", "topic"):
                with Ros1Backend(robot, command=command) as b:
                    goal = np.array([0.3, -0.5, 0.6, 0.1]) if command == "service" else robot.pose("home")
                    assert b.execute(plan_joint_move(robot, b.read_joints(), goal)).completed
                    np.testing.assert_allclose(b.read_joints(), goal, atol=2e-3)
                    assert b.gripper(0.01) == pytest.approx(0.01, abs=1e-3)
            assert got.wait(5.0)
            assert names[-1] == ("waist", "shoulder", "elbow", "wrist", "hand")
        finally:
            peer.close()
    finally:
        assert server.stop() == 0, server.stderr()


# ---------------------------------------------------------------------- failures: one sentence, in time
def test_a_missing_master_is_one_sentence_within_the_timeout(ros_env):
    env = dict(ros_env, ROS_MASTER_URI=f"http://127.0.0.1:{free_port()}")
    code = (
        "import robokin\n"
        "from robokin.backends.ros.ros1 import Ros1Backend\n"
        "from robokin import BackendError\n"
        "try:\n"
        "    Ros1Backend(robokin.load('omx'), timeout=1.0).connect()\n"
        "except BackendError as e:\n"
        "    print(e)\n"
    )
    done, took = run_python(code, env, timeout=30.0)
    tracebacks = int(done.returncode != 0 or done.stderr != "") + not_one_sentence_error(done.stdout)
    _reliability.fault("ros1", "no master (connect)", tracebacks=tracebacks)
    assert tracebacks == 0
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip().startswith(f"no ROS master answers at {env['ROS_MASTER_URI']} within 1 s")
    assert "roscore" in done.stdout
    assert done.stdout.strip().count("\n") == 0
    assert took < 1.0 + 10.0  # interpreter start and imports included


def test_check_master_gives_up_within_its_timeout_on_a_silent_port():
    with socket_listening() as port:  # accepts connections, never answers
        t0 = time.monotonic()
        with pytest.raises(BackendError, match="no ROS master answers") as e:
            check_master(f"http://127.0.0.1:{port}", 0.5)
        assert time.monotonic() - t0 < 0.5 + SLACK
    tracebacks = not_one_sentence_error(str(e.value))
    _reliability.fault("ros1", "a master port that never answers", tracebacks=tracebacks)
    assert tracebacks == 0


class socket_listening:
    def __enter__(self) -> int:
        import socket

        self.s = socket.socket()
        self.s.bind(("127.0.0.1", 0))
        self.s.listen(1)
        return int(self.s.getsockname()[1])

    def __exit__(self, *exc: object) -> None:
        self.s.close()


def test_no_joint_states_is_one_sentence_within_the_timeout(master, omx):
    t0 = time.monotonic()
    with pytest.raises(BackendError, match=r"^no joint states on /nobody/joint_states; .*\(waited 1 s\)$") as e:
        Ros1Backend(omx, joint_states="/nobody/joint_states", timeout=1.0).connect()
    assert time.monotonic() - t0 < 1.0 + SLACK
    tracebacks = not_one_sentence_error(str(e.value))
    _reliability.fault("ros1", "no joint states (connect)", tracebacks=tracebacks)
    assert tracebacks == 0


def test_joint_states_without_the_robots_joints_say_which_names_they_have(transport, omx):
    fake = FakeJointStates(transport, "/partial/joint_states", ("a", "b"), (0.0, 0.0))
    try:
        with pytest.raises(BackendError, match=r"name a, b but not every one of joint1, joint2, joint3, joint4") as e:
            Ros1Backend(omx, joint_states="/partial/joint_states", timeout=1.0).connect()
    finally:
        fake.stop()
    tracebacks = not_one_sentence_error(str(e.value))
    _reliability.fault("ros1", "joint states without the robot's joints", tracebacks=tracebacks)
    assert tracebacks == 0


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"command": "service", "joint_path_service": "/lonely/goal"}, r"^no /lonely/goal service within 1 s; "),
        ({"command": "topic", "trajectory_topic": "/lonely/command"}, r"^nothing subscribes to /lonely/command "),
    ],
)
def test_no_controller_is_one_sentence_within_the_timeout(transport, omx, options, message):
    fake = FakeJointStates(transport, "/lonely/joint_states", OMX_NAMES, (0.0, -1.0, 1.0, 0.0, 0.0))
    try:
        t0 = time.monotonic()
        with pytest.raises(BackendError, match=message) as e:
            Ros1Backend(omx, joint_states="/lonely/joint_states", timeout=1.0, **options).connect()
        assert time.monotonic() - t0 < 1.0 + 1.0 + SLACK  # the joint states, then the controller
    finally:
        fake.stop()
    tracebacks = not_one_sentence_error(str(e.value))
    _reliability.fault("ros1", f"no controller ({options['command']} mode, connect)", tracebacks=tracebacks)
    assert tracebacks == 0


def test_a_controller_that_does_not_move_the_arm_ends_in_a_backend_error(transport, omx):
    fake = FakeJointStates(transport, "/stuck/joint_states", OMX_NAMES, (0.0, -1.0, 1.0, 0.0, 0.0))
    received = threading.Event()
    transport.subscribe_trajectory("/stuck/command", lambda m: received.set())
    try:
        with Ros1Backend(
            omx,
            command="topic",
            joint_states="/stuck/joint_states",
            trajectory_topic="/stuck/command",
            timeout=2.0,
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
    _reliability.fault("ros1", "a controller that does not move the arm", tracebacks=tracebacks)
    assert tracebacks == 0


def test_joint_states_that_stop_during_a_move_end_it_in_a_backend_error(transport, omx):
    fake = FakeJointStates(transport, "/dying/joint_states", OMX_NAMES, (0.0, -1.0, 1.0, 0.0, 0.0))
    transport.subscribe_trajectory("/dying/command", lambda m: fake.stop())  # the "driver" dies on the command
    try:
        with Ros1Backend(
            omx,
            command="topic",
            joint_states="/dying/joint_states",
            trajectory_topic="/dying/command",
            timeout=2.0,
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
    _reliability.fault("ros1", "joint states stopping mid-move", tracebacks=tracebacks)
    assert tracebacks == 0


def test_importing_robokin_and_its_ros_modules_does_not_import_rospy(ros_env):
    code = (
        "import sys, robokin, robokin.backends.ros.ros1, robokin.backends.ros.ros2, robokin.servers.simulator\n"
        "print(sorted(m for m in ('rospy', 'rclpy', 'genpy') if m in sys.modules))\n"
    )
    done, _ = run_python(code, ros_env, timeout=60.0)
    assert done.stdout.strip() == "[]", done.stderr
