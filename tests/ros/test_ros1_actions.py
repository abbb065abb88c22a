"""ROS 1 only: control_msgs' FollowJointTrajectory and GripperCommand actions built at run time (their
MD5 sums against upstream's), the served simulator's action servers driven by real actionlib clients,
robokin's ROS 1 backend through them, and ``command="auto"`` choosing among the action, ROBOTIS's
service and the topic.

The action tests serve a second simulator, with its servo model (the P-only servos sag and lag, as
the real ones do), under names of its own (:data:`SERVO_TABLE`: everything below ``/servo``) on the
suite's master, so that it and the suite's served simulator (ideal servos, ROBOTIS's names) do not meet.
"""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

import robokin
from robokin import BackendError
from robokin.backends.ros.messages import JointPathRequest
from robokin.backends.ros.ros1 import Ros1Backend
from robokin.backends.ros.transport import open_transport
from robokin.motion import plan_joint_move
from robokin.motion.torque import predicted_sag
from tests.ros.faults import not_one_sentence, not_one_sentence_error
from tests.ros.served import (
    BAD_GOALS,
    FakeJointStates,
    Served,
    move_through_the_actions,
    omx_with_ros_table,
    run_cli,
    still,
)

#: seconds any one answer may take on a loaded 2-core machine
ANSWER = 20.0
#: the backends' connect timeout here
CONNECT = 20.0
JOINTS = ["joint1", "joint2", "joint3", "joint4"]
HOME = [0.0, -1.0, 1.0, 0.0]
STATE_NAMES = (*JOINTS, "gripper")
#: the servo model's names: ROBOTIS's, below /servo
SERVO_TABLE = (
    "[hardware.ros.ros1]\n"
    'joint_states = "/servo/joint_states"\n'
    'trajectory_topic = "/servo/arm_controller/command"\n'
    'gripper_topic = "/servo/gripper_controller/command"\n'
    'trajectory_action = "/servo/arm_controller/follow_joint_trajectory"\n'
    'gripper_action = "/servo/gripper_controller/gripper_cmd"\n'
    'joint_path_service = "/servo/goal_joint_space_path"\n'
    'tool_control_service = "/servo/goal_tool_control"\n'
    "timeout = 20.0\n"
)
ARM_ACTION = "/servo/arm_controller/follow_joint_trajectory"
GRIPPER_ACTION = "/servo/gripper_controller/gripper_cmd"

#: control_msgs' MD5 sums as upstream's generated code states them (control_msgs 1.5, Noetic: e.g.
#: rosserial's ros_lib headers of it, control_msgs/FollowJointTrajectoryAction.h ... GripperCommandResult.h)
PUBLISHED_MD5 = {
    "control_msgs/FollowJointTrajectoryAction": "bc4f9b743838566551c0390c65f1a248",
    "control_msgs/FollowJointTrajectoryActionGoal": "cff5c1d533bf2f82dd0138d57f4304bb",
    "control_msgs/FollowJointTrajectoryActionResult": "c4fb3b000dc9da4fd99699380efcc5d9",
    "control_msgs/FollowJointTrajectoryActionFeedback": "d8920dc4eae9fc107e00999cce4be641",
    "control_msgs/FollowJointTrajectoryGoal": "69636787b6ecbde4d61d711979bc7ecb",
    "control_msgs/FollowJointTrajectoryResult": "493383b18409bfb604b4e26c676401d2",
    "control_msgs/FollowJointTrajectoryFeedback": "10817c60c2486ef6b33e97dcd87f4474",
    "control_msgs/JointTolerance": "f544fe9c16cf04547e135dd6063ff5be",
    "control_msgs/GripperCommand": "680acaff79486f017132a7f198d40f08",
    "control_msgs/GripperCommandAction": "950b2a6ebe831f5d4f4ceaba3d8be01e",
    "control_msgs/GripperCommandActionGoal": "aa581f648a35ed681db2ec0bf7a82bea",
    "control_msgs/GripperCommandActionResult": "143702cb2df0f163c5283cedc5efc6b6",
    "control_msgs/GripperCommandActionFeedback": "653dff30c045f5e6ff3feb3409f4558d",
    "control_msgs/GripperCommandGoal": "86fd82f4ddc48a4cb6856cfa69217e43",
    "control_msgs/GripperCommandResult": "e4cbff56d3562bcf113da5a5adeef91f",
    "control_msgs/GripperCommandFeedback": "e4cbff56d3562bcf113da5a5adeef91f",
}


# ---------------------------------------------------------------------- the definitions
def test_the_built_messages_have_upstreams_md5_sums():
    from robokin.backends.ros import control_msgs1

    classes = control_msgs1.classes()
    assert {t: classes[t]._md5sum for t in PUBLISHED_MD5} == PUBLISHED_MD5
    for t in PUBLISHED_MD5:
        assert classes[t]._type == t


def test_the_messages_they_use_are_debians_own():
    import actionlib_msgs.msg
    import std_msgs.msg
    import trajectory_msgs.msg

    from robokin.backends.ros import control_msgs1

    classes = control_msgs1.classes()
    debian = {
        "std_msgs/Header": std_msgs.msg.Header,
        "actionlib_msgs/GoalID": actionlib_msgs.msg.GoalID,
        "actionlib_msgs/GoalStatus": actionlib_msgs.msg.GoalStatus,
        "trajectory_msgs/JointTrajectory": trajectory_msgs.msg.JointTrajectory,
        "trajectory_msgs/JointTrajectoryPoint": trajectory_msgs.msg.JointTrajectoryPoint,
    }
    assert set(debian) == set(control_msgs1.DEPENDENCIES)
    for t, cls in debian.items():
        assert classes[t]._md5sum == cls._md5sum, t


def test_a_built_goal_round_trips_through_its_wire_format():
    from io import BytesIO

    import rospy

    from robokin.backends.ros import control_msgs1

    fjt = control_msgs1.follow_joint_trajectory()
    goal = fjt.goal()
    goal.trajectory.joint_names = JOINTS
    goal.trajectory.points = [fjt.point(positions=HOME, time_from_start=rospy.Duration.from_sec(1.25))]
    goal.goal_tolerance = [fjt.tolerance(name="joint2", position=0.05)]
    goal.goal_time_tolerance = rospy.Duration.from_sec(0.5)
    buffer = BytesIO()
    goal.serialize(buffer)
    back = fjt.goal().deserialize(buffer.getvalue())
    assert list(back.trajectory.joint_names) == JOINTS
    assert list(back.trajectory.points[0].positions) == HOME
    assert back.trajectory.points[0].time_from_start.to_sec() == 1.25
    assert (back.goal_tolerance[0].name, back.goal_tolerance[0].position) == ("joint2", 0.05)
    assert back.goal_time_tolerance.to_sec() == 0.5
    result = fjt.result()
    assert (result.SUCCESSFUL, result.INVALID_GOAL, result.INVALID_JOINTS) == (0, -1, -2)
    assert (result.OLD_HEADER_TIMESTAMP, result.PATH_TOLERANCE_VIOLATED, result.GOAL_TOLERANCE_VIOLATED) == (-3, -4, -5)


# ---------------------------------------------------------------------- the served servo model
@pytest.fixture(scope="module")
def servo_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("servo-robot") / "omx-servo.toml"
    path.write_text(omx_with_ros_table(SERVO_TABLE))
    return path


@pytest.fixture(scope="module")
def servo(graph, servo_file, tmp_path_factory):
    """The simulator served with its servo model under /servo."""
    server = Served(1, tmp_path_factory.mktemp("servo"), robot=str(servo_file), sim="servo")
    yield server
    assert server.stop() == 0, server.stderr()


@pytest.fixture(scope="module")
def omx(servo_file):
    return robokin.load(servo_file)


@pytest.fixture(scope="module")
def watch(servo, omx):
    """The served arm's joint states (a read-only backend: no lock)."""
    with Ros1Backend(omx, read_only=True, timeout=CONNECT) as b:
        yield b


@pytest.fixture(scope="module")
def fjt():
    from robokin.backends.ros import control_msgs1

    return control_msgs1.follow_joint_trajectory()


def _client(watch, name, spec):
    """A real actionlib.ActionClient of ``name``, once it has found the server."""
    import actionlib
    import rospy

    client = actionlib.ActionClient(name, spec)
    assert client.wait_for_server(rospy.Duration.from_sec(ANSWER)), f"no action server at {name}"
    return client


@pytest.fixture(scope="module")
def arm(watch, fjt):
    return _client(watch, ARM_ACTION, fjt.action)  # kept for the process: rospy loses re-advertised topics


@pytest.fixture(scope="module")
def hand(watch):
    from robokin.backends.ros import control_msgs1

    gripper = control_msgs1.gripper_command()
    return gripper, _client(watch, GRIPPER_ACTION, gripper.action)


def goal_of(fjt, points, joints=JOINTS, goal_time: float = 0.0):
    """A FollowJointTrajectory goal through ``points``: (seconds, positions) pairs."""
    import rospy

    goal = fjt.goal()
    goal.trajectory.joint_names = list(joints)
    goal.trajectory.points = [
        fjt.point(positions=[float(x) for x in q], time_from_start=rospy.Duration.from_sec(t)) for t, q in points
    ]
    goal.goal_time_tolerance = rospy.Duration.from_sec(goal_time)
    return goal


def finish(handle, timeout: float = ANSWER):
    """``(terminal status, result)`` of a goal once it has ended."""
    from actionlib import CommState

    deadline = time.monotonic() + timeout
    while handle.get_comm_state() != CommState.DONE:
        assert time.monotonic() < deadline, "no result in time"
        time.sleep(0.02)  # actionlib's client has no event to wait on
    return handle.get_terminal_state(), handle.get_result()


def back_home(arm, fjt, watch):
    _, result = finish(arm.send_goal(goal_of(fjt, [(1.5, HOME)])))
    assert result.error_code == 0, result.error_string
    still(watch)


def test_an_action_goal_drives_the_served_arm_to_its_goal_with_feedback(arm, fjt, watch, omx):
    from actionlib_msgs.msg import GoalStatus

    goal = np.array([0.4, -0.3, 0.5, 0.4])
    feedback = []
    t0 = time.monotonic()
    handle = arm.send_goal(
        goal_of(fjt, [(1.0, [0.2, -0.6, 0.8, 0.2]), (2.0, goal)]), feedback_cb=lambda _, f: feedback.append(f)
    )
    status, result = finish(handle)
    took = time.monotonic() - t0
    assert status == GoalStatus.SUCCEEDED and result.error_code == result.SUCCESSFUL, result.error_string
    assert result.error_string.startswith("goal reached")
    final = still(watch)
    error = goal - final
    # the servo model's P-only servos rest short of the goal by their sag, within the default tolerance
    assert np.max(np.abs(error)) < 0.06, error
    np.testing.assert_allclose(final - goal, predicted_sag(omx, goal), atol=0.012)
    # feedback: desired - actual = error, its time advancing to the trajectory's end
    assert len(feedback) >= 10
    f = feedback[len(feedback) // 2]
    assert list(f.joint_names) == JOINTS
    np.testing.assert_allclose(np.array(f.desired.positions) - f.actual.positions, f.error.positions, atol=1e-12)
    times = [x.desired.time_from_start.to_sec() for x in feedback]
    assert times == sorted(times) and times[-1] == pytest.approx(2.0, abs=0.05)
    assert 2.0 < took < 2.0 + 10.0
    print(f"\nROS 1 action goal: {took:.2f} s for 2 s of trajectory; final error {np.round(error, 4)} rad")
    back_home(arm, fjt, watch)


def test_a_canceled_goal_stops_the_arm_where_it_is(arm, fjt, watch):
    from actionlib_msgs.msg import GoalStatus

    start = still(watch)
    goal = np.array([1.2, -0.2, 0.3, 0.8])
    handle = arm.send_goal(goal_of(fjt, [(5.0, goal)]))
    time.sleep(1.5)
    handle.cancel()
    status, result = finish(handle)
    assert status == GoalStatus.PREEMPTED
    assert "the arm holds where it is" in result.error_string
    held = still(watch)
    time.sleep(1.0)
    assert np.max(np.abs(watch.read_joints() - held)) < 2e-3  # it holds
    assert np.max(np.abs(held - start)) > 0.1  # it had moved ...
    assert np.max(np.abs(held - goal)) > 0.2  # ... and stopped part of the way
    back_home(arm, fjt, watch)


def bad_goals(fjt):
    result = fjt.result()
    with_tolerance = goal_of(fjt, [(1.0, HOME)])
    with_tolerance.goal_tolerance = [fjt.tolerance(name="joint2", position=-2.0)]
    return {
        "an unknown joint": (
            goal_of(fjt, [(1.0, [*HOME, 0.0])], [*JOINTS, "joint9"]),
            result.INVALID_JOINTS,
            "unknown joints joint9",
        ),
        "a missing joint": (goal_of(fjt, [(1.0, HOME[:3])], JOINTS[:3]), result.INVALID_JOINTS, "no joint4"),
        "a point outside the limits": (
            goal_of(fjt, [(2.0, [0.0, -1.0, 1.0, 3.0])]),
            result.INVALID_GOAL,
            "joint4 = 3.0000 rad",
        ),
        "non-increasing times": (
            goal_of(fjt, [(1.0, [0.1, -1.0, 1.0, 0.0]), (1.0, [0.2, -1.0, 1.0, 0.0])]),
            result.INVALID_GOAL,
            "does not come after the one before",
        ),
        "an illegal tolerance": (with_tolerance, result.INVALID_GOAL, "a tolerance is positive, 0 (the default)"),
    }


@pytest.mark.parametrize("case", BAD_GOALS)
def test_a_bad_goal_is_aborted_with_its_error_code_and_nothing_moves(arm, fjt, watch, servo, case):
    from actionlib_msgs.msg import GoalStatus

    goal, code, text = bad_goals(fjt)[case]
    before = still(watch)
    status, result = finish(arm.send_goal(goal))
    assert status == GoalStatus.ABORTED
    assert result.error_code == code, result.error_string
    assert text in result.error_string
    assert not_one_sentence_error(result.error_string) == 0
    time.sleep(0.5)
    assert np.max(np.abs(watch.read_joints() - before)) < 2e-3
    assert f"refused a goal on {ARM_ACTION}: {result.error_string}" in servo.stderr()


def test_a_bad_goal_does_not_disturb_the_running_one_and_a_new_goal_preempts_it(arm, fjt, watch):
    from actionlib import CommState
    from actionlib_msgs.msg import GoalStatus

    first = arm.send_goal(goal_of(fjt, [(3.0, [0.6, -0.6, 0.6, 0.3])]))
    time.sleep(0.5)
    status, result = finish(arm.send_goal(goal_of(fjt, [(1.0, [0.0, -1.0, 1.0, 9.0])])))
    assert (status, result.error_code) == (GoalStatus.ABORTED, result.INVALID_GOAL)
    assert first.get_comm_state() != CommState.DONE  # still running
    time.sleep(0.3)
    second = arm.send_goal(goal_of(fjt, [(2.0, HOME)]))
    status, result = finish(first)
    assert status == GoalStatus.PREEMPTED and "preempted by a new goal" in result.error_string
    status, result = finish(second)
    assert (status, result.error_code) == (GoalStatus.SUCCEEDED, result.SUCCESSFUL)
    still(watch)


def test_the_goals_tolerances_fail_it_with_their_codes_and_the_arm_holds(arm, fjt, watch):
    target = np.array([0.6, -0.6, 0.6, 0.3])
    # the servos lag behind any motion by far more than 1 mrad
    goal = goal_of(fjt, [(2.0, target)])
    goal.path_tolerance = [fjt.tolerance(name=n, position=1e-3) for n in JOINTS]
    _, result = finish(arm.send_goal(goal))
    assert result.error_code == result.PATH_TOLERANCE_VIOLATED, result.error_string
    assert "off the trajectory" in result.error_string
    held = still(watch)
    assert np.max(np.abs(held - target)) > 0.2  # it stopped early
    # ... and they sag by more than 1 mrad at the goal: after goal_time_tolerance, it has failed
    goal = goal_of(fjt, [(1.0, HOME)], goal_time=0.3)
    goal.goal_tolerance = [fjt.tolerance(name=n, position=1e-3) for n in JOINTS]
    _, result = finish(arm.send_goal(goal))
    assert result.error_code == result.GOAL_TOLERANCE_VIOLATED, result.error_string
    assert "beyond the goal time tolerance 0.3 s" in result.error_string
    back_home(arm, fjt, watch)


def test_the_gripper_action_reaches_its_goal_with_its_effort_capped(hand):
    from actionlib_msgs.msg import GoalStatus

    gripper, client = hand
    goal = gripper.goal()
    goal.command.position, goal.command.max_effort = 0.015, 0.0
    status, result = finish(client.send_goal(goal))
    assert status == GoalStatus.SUCCEEDED and result.reached_goal and not result.stalled
    assert result.position == pytest.approx(0.015, abs=5e-4)
    # max_effort caps each finger's force: 10 uN moves the (frictionless) fingers, slowly
    goal.command.position, goal.command.max_effort = 0.0, 1e-5
    status, result = finish(client.send_goal(goal))
    assert status == GoalStatus.SUCCEEDED
    assert abs(result.effort) == pytest.approx(1e-5, rel=1e-3)
    # out of its range: aborted, and nothing moves
    goal.command.position, goal.command.max_effort = 0.5, 0.0
    status, result = finish(client.send_goal(goal))
    assert status == GoalStatus.ABORTED and not result.reached_goal
    goal.command.position = 0.0
    assert finish(client.send_goal(goal))[1].reached_goal


# ---------------------------------------------------------------------- robokin's backend
def test_the_backend_moves_through_the_action_with_progress_and_the_gripper_action(servo, watch, omx):
    with Ros1Backend(omx, timeout=CONNECT) as b:
        assert b.via == "action"
        assert b.command_text() == f"the arm through the FollowJointTrajectory action {ARM_ACTION}"
        goal, done, took, q = move_through_the_actions(b, watch)
    print(
        f"\nROS 1 backend through the action: {took:.2f} s for {done.motion_time:.2f} s; error {np.round(goal - q, 4)}"
    )


def test_cancelling_the_backends_move_cancels_the_goal_and_the_arm_holds(servo, watch, omx):
    cancel = threading.Event()
    with Ros1Backend(omx, timeout=CONNECT, command="action") as b:
        assert b.via == "action"
        start = b.read_joints()
        goal = np.array([-1.0, -0.3, 0.4, 0.6])
        threading.Timer(1.5, cancel.set).start()
        done = b.execute(plan_joint_move(omx, start, goal, duration=5.0), cancel=cancel)
        assert not done.completed and 1.0 < done.motion_time < 3.5
        held = still(watch)
        time.sleep(0.8)
        assert np.max(np.abs(watch.read_joints() - held)) < 2e-3
        assert np.max(np.abs(held - goal)) > 0.2
        b.execute(plan_joint_move(omx, b.read_joints(), omx.pose("home")))


# ---------------------------------------------------------------------- command="auto"
@pytest.fixture
def peer(graph):
    t = open_transport(1, "robokin_test_stand_in", 5.0)
    yield t
    t.close()


def test_auto_uses_robotis_service_where_that_is_all_there_is(peer):
    omx = robokin.load("omx")
    fake = FakeJointStates(peer, "/service_only/joint_states", STATE_NAMES, (*HOME, 0.0))
    requests: list[JointPathRequest] = []
    peer.serve_joint_path("/service_only/goal", lambda r: requests.append(r) or True)
    try:
        options = {
            "joint_states": "/service_only/joint_states",
            "joint_path_service": "/service_only/goal",
            "trajectory_topic": "/service_only/command",
            "trajectory_action": "/service_only/follow",
        }
        with Ros1Backend(omx, timeout=CONNECT, **options) as b:
            assert b.via == "service"
            assert b.command_text() == (
                "the arm through ROBOTIS's service /service_only/goal (no action server at /service_only/follow)"
            )
            b.stop()  # service mode holds by sending the present position
        assert requests and requests[-1].positions == pytest.approx(HOME, abs=1e-9)
        t0 = time.monotonic()
        with pytest.raises(BackendError, match=r"^no action server at /service_only/follow after 2 s; ") as e:
            Ros1Backend(omx, timeout=2.0, command="action", **options).connect()
        assert time.monotonic() - t0 < 2 * 2.0 + 3.0
        assert not_one_sentence_error(str(e.value)) == 0
    finally:
        fake.stop()


def test_auto_uses_the_topic_where_only_a_trajectory_controller_listens(peer):
    omx = robokin.load("omx")
    fake = FakeJointStates(peer, "/topic_only/joint_states", STATE_NAMES, (*HOME, 0.0))
    received = threading.Event()
    peer.subscribe_trajectory("/topic_only/command", lambda m: received.set())
    try:
        with Ros1Backend(
            omx,
            joint_states="/topic_only/joint_states",
            joint_path_service="/topic_only/goal",
            trajectory_topic="/topic_only/command",
            trajectory_action="/topic_only/follow",
            timeout=CONNECT,
        ) as b:
            assert b.via == "topic"
            assert b.command_text() == (
                "the arm through JointTrajectory messages on /topic_only/command "
                "(no action server at /topic_only/follow; no service /topic_only/goal)"
            )
            b.stop()  # topic mode holds by sending an empty trajectory
            assert received.wait(ANSWER)
    finally:
        fake.stop()


def test_auto_prefers_the_action_over_the_service_and_the_topic_of_the_served_simulator(served):
    omx = robokin.load("omx")
    t0 = time.monotonic()
    with Ros1Backend(omx, timeout=CONNECT) as b:
        took = time.monotonic() - t0
        assert b.config.command == "auto" and b.via == "action"
    # the served simulator offers its action before its topics and services: no grace period is waited
    print(f"\nROS 1 auto-detection of the served simulator's action: {took:.2f} s")


def test_nothing_to_command_is_one_sentence_naming_what_was_looked_for(peer):
    omx = robokin.load("omx")
    fake = FakeJointStates(peer, "/nothing/joint_states", STATE_NAMES, (*HOME, 0.0))
    try:
        t0 = time.monotonic()
        with pytest.raises(BackendError) as e:
            Ros1Backend(
                omx,
                joint_states="/nothing/joint_states",
                joint_path_service="/nothing/goal",
                trajectory_topic="/nothing/command",
                trajectory_action="/nothing/follow",
                timeout=2.0,
            ).connect()
        assert time.monotonic() - t0 < 2 * 2.0 + 3.0
    finally:
        fake.stop()
    text = str(e.value)
    assert text.startswith(
        "found neither the FollowJointTrajectory action /nothing/follow, nor ROBOTIS's service /nothing/goal, "
        "nor a subscriber of /nothing/command on the master within 2 s; "
    )
    assert not_one_sentence_error(text) == 0


# ---------------------------------------------------------------------- the command line
@pytest.mark.parametrize(
    ("flag", "through"),
    [
        ([], "the arm through the FollowJointTrajectory action /arm_controller/follow_joint_trajectory"),
        (["--ros-command", "service"], "the arm through ROBOTIS's service /goal_joint_space_path"),
        (["--ros-command", "topic"], "the arm through JointTrajectory messages on /arm_controller/command"),
    ],
)
def test_ros_command_chooses_how_robokin_move_commands_the_arm(served, graph, flag, through):
    done = run_cli(["move", "0.2", "0.05", "0.12", "1.2", "--backend", "ros1", *flag], graph)
    assert done.returncode == 0, done.stderr
    assert f"on ros1, {through} (Ctrl-C stops)" in done.stdout
    home = run_cli(["home", "--backend", "ros1", *flag], graph)
    assert home.returncode == 0, home.stderr


@pytest.mark.parametrize(
    ("backend", "value", "message"),
    [
        (
            "ros1",
            "actions",
            "--ros-command must be one of auto, action, service, topic for the ros1 backend, got 'actions'",
        ),
        ("ros2", "service", "--ros-command must be one of auto, action, topic for the ros2 backend, got 'service'"),
        ("sim", "topic", "--ros-command does not apply to the sim backend"),
    ],
)
def test_a_bad_ros_command_is_one_sentence_and_exit_code_2(graph, backend, value, message):
    done = run_cli(["state", "--backend", backend, "--ros-command", value], graph)
    assert done.returncode == 2
    assert done.stderr == f"robokin: error: {message}\n"
    assert not_one_sentence(done.stderr) == 0
