"""Both ROS versions: robokin move against the served simulator, the server's rate and refusals,
name mapping, and every way a connection can fail ending in one sentence within its timeout.
(ROS 1's own: tests/ros/test_ros1_only.py; ROS 2's: tests/ros/test_ros2_only.py.)"""

from __future__ import annotations

import json
import threading
import time

import numpy as np
import pytest

import robokin
from robokin import BackendError
from robokin.backends.ros.messages import JointPathRequest, TrajectoryMsg, TrajectoryPoint
from robokin.backends.ros.transport import open_transport
from robokin.motion import plan_joint_move
from tests import _reliability
from tests.ros.faults import not_one_sentence, not_one_sentence_error
from tests.ros.served import FakeJointStates, Served, omx_with_ros_table, run_cli, run_python

#: slack (s) on a timeout for the error to be raised and reported: a loaded 2-core machine can pause
#: a process for over a second; still less than the default connect timeout (ROS 1: 5 s, ROS 2: 10 s)
#: minus the 1 s the tests give, so a timeout option that is ignored still fails them
SLACK = 3.0


@pytest.fixture
def omx():
    return robokin.load("omx")


@pytest.fixture
def transport(graph, ros):
    t = open_transport(ros.version, "robokin_test_peer", 5.0)
    yield t
    t.close()


def next_states(backend, count: int):
    """Wait for ``count`` more joint states (each wait bounded by the backend's state timeout)."""
    s = backend.states.wait_next(None)
    for _ in range(count):
        s = backend.states.wait_next(s)
    return s


def wait_for_subscriber(publisher, backend, timeout: float) -> None:
    deadline = time.monotonic() + timeout
    while publisher.subscribers() == 0 and time.monotonic() < deadline:
        backend.states.wait_next(None)


# ---------------------------------------------------------------------- robokin move
def test_robokin_move_ends_within_2_mm_of_the_target(served, graph, ros, command, tmp_path, omx):
    robot_file = tmp_path / f"omx-{ros.name}.toml"
    # a fresh process discovers the served simulator in 1 to 3 s, longer on a loaded machine
    robot_file.write_text(omx_with_ros_table(f'[hardware.ros.{ros.name}]\ncommand = "{command}"\ntimeout = 30.0\n'))
    target = [0.2, 0.05, 0.12]
    args = ["--robot", str(robot_file), "move", *map(str, target), "1.2", "--backend", ros.name, "--json"]
    done = run_cli(args, graph)
    assert done.returncode == 0, done.stderr
    report = json.loads(done.stdout)
    assert report["completed"] and report["backend"] == ros.name
    assert np.linalg.norm(np.array(report["position"]) - target) < 2e-3
    # and the arm really is there, as another client reads it
    with ros.backend(omx) as b:
        assert np.linalg.norm(omx.fk(b.read_joints())[:3, 3] - target) < 2e-3


# ---------------------------------------------------------------------- the served simulator
def test_the_served_simulator_publishes_joint_states_at_least_at_50_hz(served, ros, omx):
    with ros.backend(omx) as b:
        first = b.states.wait_next(None)
        s = next_states(b, 100)
        rate = (s.number - first.number) / (s.time - first.time)
    assert rate >= 50.0, rate


def test_the_served_simulator_publishes_the_gripper_and_its_mimic_joint(served, ros, transport):
    names: list[tuple[str, ...]] = []
    got = threading.Event()

    def note(m) -> None:
        names.append(m.names)
        got.set()

    transport.subscribe_joint_states("/joint_states", note)
    assert got.wait(10.0)
    assert names[-1] == ros.state_names


def test_the_served_simulator_refuses_a_command_outside_the_limits_and_nothing_moves(served, ros, transport, omx):
    topic = ros.backend(omx).config.trajectory_topic
    with ros.backend(omx) as b:
        before = b.read_joints()
        if ros.version == 1:  # ROBOTIS's services
            call = transport.joint_path_client("/goal_joint_space_path", 5.0)
            assert not call(JointPathRequest("arm", ("joint1", "joint2"), (0.0, 2.5), 1.0))
            assert not call(JointPathRequest("arm", ("elbow",), (0.0,), 1.0))
            tool = transport.joint_path_client("/goal_tool_control", 5.0)
            assert not tool(JointPathRequest("arm", ("gripper",), (0.5,), 1.0))
        # a trajectory beyond joint2's limit on the topic is refused, and one naming joints the arm has not
        pub = transport.trajectory_publisher(topic)
        wait_for_subscriber(pub, b, 5.0)
        bad = (*before[:1], 2.5, *before[2:])
        pub.publish(TrajectoryMsg(omx.joint_names, (TrajectoryPoint(tuple(bad), (), 2.0),)))
        pub.publish(TrajectoryMsg(("elbow",), (TrajectoryPoint((0.0,), (), 2.0),)))
        next_states(b, 30)  # 0.3 s of joint states
        np.testing.assert_allclose(b.read_joints(), before, atol=1e-6)
    log = served.stderr()
    if ros.version == 1:
        assert "refused a command on /goal_joint_space_path" in log
    assert f"refused a command on {topic}: the trajectory breaks a joint limit" in log
    assert "it names the joints elbow, but this arm's are joint1, joint2, joint3, joint4" in log


def test_an_empty_trajectory_stops_the_served_arm_where_it_is(served, ros, omx):
    with ros.backend(omx, command="topic") as b:
        start = b.read_joints()
        goal = np.array([1.0, 0.3, -0.2, 0.5])
        halfway = threading.Event()

        def watch(fraction: float) -> None:
            if fraction >= 0.4:
                halfway.set()

        result = b.execute(plan_joint_move(omx, start, goal), progress=watch, cancel=halfway)
        assert not result.completed
        held = b.read_joints()
        assert 0.1 < np.linalg.norm(held - start) < 0.9 * np.linalg.norm(goal - start)
        next_states(b, 30)
        np.testing.assert_allclose(b.read_joints(), held, atol=1e-4)


#: the mapped names of the hardware.ros tables below, per version
MAPPED = {
    1: (
        "[hardware.ros.ros1]\n"
        'joint_path_service = "/mapped/goal_joint_space_path"\n'
        'tool_control_service = "/mapped/goal_tool_control"\n'
        'trajectory_topic = "/mapped/command"\n'
        'gripper_topic = "/mapped/gripper"\n'
        'trajectory_action = "/mapped/follow"\n'
        'gripper_action = "/mapped/gripper_cmd"\n',
        ("waist", "shoulder", "elbow", "wrist", "hand"),
    ),
    2: (
        '[hardware.ros.ros2]\ntrajectory_topic = "/mapped/arm"\ngripper_topic = "/mapped/gripper"\n'
        'trajectory_action = "/mapped/follow"\ngripper_action = "/mapped/gripper_cmd"\n'
        'gripper_mimic = ["hand_mirror"]\n',
        ("waist", "shoulder", "elbow", "wrist", "hand", "hand_mirror"),
    ),
}


def test_joint_names_come_from_the_hardware_ros_table(graph, ros, tmp_path):
    table = (
        "[hardware.ros]\n"
        'joints = { joint1 = "waist", joint2 = "shoulder", joint3 = "elbow", joint4 = "wrist", gripper = "hand" }\n'
        'joint_states = "/mapped/joint_states"\n'
    ) + MAPPED[ros.version][0]
    robot_file = tmp_path / "mapped.toml"
    robot_file.write_text(omx_with_ros_table(table))
    server = Served(ros.version, tmp_path / "mapped", robot=str(robot_file))
    try:
        robot = robokin.load(robot_file)
        peer = open_transport(ros.version, "robokin_test_names", 5.0)
        names: list[tuple[str, ...]] = []
        got = threading.Event()

        def note(m) -> None:
            names.append(m.names)
            got.set()

        peer.subscribe_joint_states("/mapped/joint_states", note)
        try:
            for command in ros.commands:
                with ros.backend(robot, command=command) as b:
                    goal = np.array([0.3, -0.5, 0.6, 0.1]) if command == ros.commands[0] else robot.pose("home")
                    assert b.execute(plan_joint_move(robot, b.read_joints(), goal)).completed
                    np.testing.assert_allclose(b.read_joints(), goal, atol=2e-3)
                    assert b.gripper(0.01) == pytest.approx(0.01, abs=1e-3)
            assert got.wait(10.0)
            assert names[-1] == MAPPED[ros.version][1]
        finally:
            peer.close()
    finally:
        assert server.stop() == 0, server.stderr()


# ---------------------------------------------------------------------- failures: one sentence, in time
def test_no_joint_states_is_one_sentence_within_the_timeout(graph, ros, omx):
    t0 = time.monotonic()
    with pytest.raises(BackendError, match=r"^no joint states on /nobody/joint_states; .*\(waited 1 s\)$") as e:
        ros.backend(omx, joint_states="/nobody/joint_states", timeout=1.0).connect()
    assert time.monotonic() - t0 < 1.0 + SLACK
    tracebacks = not_one_sentence_error(str(e.value))
    _reliability.fault(ros.name, "no joint states (connect)", tracebacks=tracebacks)
    assert tracebacks == 0


def test_no_joint_states_from_the_command_line_is_one_line_and_exit_code_6(graph, ros, tmp_path):
    robot_file = tmp_path / "nobody.toml"
    robot_file.write_text(omx_with_ros_table('[hardware.ros]\njoint_states = "/nobody/joint_states"\ntimeout = 1.0\n'))
    t0 = time.monotonic()
    done = run_cli(["--robot", str(robot_file), "state", "--backend", ros.name], graph, timeout=60.0)
    tracebacks = not_one_sentence(done.stderr)
    _reliability.fault(ros.name, "no joint states (robokin state)", tracebacks=tracebacks)
    assert tracebacks == 0
    assert done.returncode == 6
    assert done.stderr.startswith("robokin: error: no joint states on /nobody/joint_states; ")
    assert done.stderr.count("\n") == 1
    assert time.monotonic() - t0 < 1.0 + 15.0  # interpreter start and imports included


def test_joint_states_without_the_robots_joints_say_which_names_they_have(transport, ros, omx):
    fake = FakeJointStates(transport, "/partial/joint_states", ("a", "b"), (0.0, 0.0))
    try:
        with pytest.raises(BackendError, match=r"name a, b but not every one of joint1, joint2, joint3, joint4") as e:
            ros.backend(omx, joint_states="/partial/joint_states", timeout=ros.discovery).connect()
    finally:
        fake.stop()
    tracebacks = not_one_sentence_error(str(e.value))
    _reliability.fault(ros.name, "joint states without the robot's joints", tracebacks=tracebacks)
    assert tracebacks == 0


def test_no_controller_is_one_sentence_within_the_timeout(transport, ros, omx, command):
    fake = FakeJointStates(transport, "/lonely/joint_states", ros.state_names, ros.home_state)
    t = ros.discovery
    options, message = {
        "service": ({"joint_path_service": "/lonely/goal"}, rf"^no /lonely/goal service within {t:g} s; "),
        "topic": ({"trajectory_topic": "/lonely/command"}, rf"^nothing subscribes to /lonely/command after {t:g} s; "),
        "auto": (
            {"trajectory_topic": "/lonely/command", "trajectory_action": "/lonely/follow"},
            rf"^neither an action server at /lonely/follow nor a subscriber of /lonely/command after {t:g} s; "
            if ros.version == 2
            else rf"^found neither the FollowJointTrajectory action /lonely/follow, nor ROBOTIS's service "
            rf"/lonely/goal, nor a subscriber of /lonely/command on the master within {t:g} s; ",
        ),
    }[command]
    if ros.version == 1 and command == "auto":
        options["joint_path_service"] = "/lonely/goal"
    try:
        t0 = time.monotonic()
        with pytest.raises(BackendError, match=message) as e:
            ros.backend(omx, joint_states="/lonely/joint_states", timeout=t, command=command, **options).connect()
        assert time.monotonic() - t0 < 2 * t + SLACK  # the joint states, then the controller
    finally:
        fake.stop()
    tracebacks = not_one_sentence_error(str(e.value))
    _reliability.fault(ros.name, f"no controller ({command} mode, connect)", tracebacks=tracebacks)
    assert tracebacks == 0


def test_a_controller_that_does_not_move_the_arm_ends_in_a_backend_error(transport, ros, omx):
    fake = FakeJointStates(transport, "/stuck/joint_states", ros.state_names, ros.home_state)
    received = threading.Event()
    transport.subscribe_trajectory("/stuck/command", lambda m: received.set())
    try:
        with ros.backend(
            omx,
            command="topic",
            joint_states="/stuck/joint_states",
            trajectory_topic="/stuck/command",
            timeout=ros.peer_timeout,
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
    _reliability.fault(ros.name, "a controller that does not move the arm", tracebacks=tracebacks)
    assert tracebacks == 0


def test_joint_states_that_stop_during_a_move_end_it_in_a_backend_error(transport, ros, omx):
    fake = FakeJointStates(transport, "/dying/joint_states", ros.state_names, ros.home_state)
    transport.subscribe_trajectory("/dying/command", lambda m: fake.stop())  # the "driver" dies on the command
    try:
        with ros.backend(
            omx,
            command="topic",
            joint_states="/dying/joint_states",
            trajectory_topic="/dying/command",
            timeout=ros.peer_timeout,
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
    _reliability.fault(ros.name, "joint states stopping mid-move", tracebacks=tracebacks)
    assert tracebacks == 0


def test_importing_robokin_and_its_ros_modules_imports_no_ros(ros_env):
    code = (
        "import sys, robokin, robokin.backends.ros.ros1, robokin.backends.ros.ros2, robokin.backends.ros.transport\n"
        "import robokin.servers.simulator, robokin.servers.kinematics, robokin.cli.main\n"
        "robokin.cli.main.build_parser()\n"
        "print(sorted(m for m in ('rospy', 'rclpy', 'genpy') if m in sys.modules))\n"
    )
    done, _ = run_python(code, ros_env, timeout=60.0)
    assert done.stdout.strip() == "[]", done.stderr
