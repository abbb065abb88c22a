"""ROS 2 only: the served simulator's FollowJointTrajectory and GripperCommand actions, with real
rclpy action clients, and robokin's ROS 2 backend driving them.

These tests serve the simulator with its servo model (the P-only servos sag and lag, as the real
ones do) on a ROS domain of their own (:data:`DOMAIN`), so that the suite's other served
simulator (ideal servos, domain 0) and its names do not meet this one.
"""

from __future__ import annotations

import json
import os
import threading
import time

import numpy as np
import pytest

import robokin
from robokin import BackendError
from robokin.backends.ros.base import result_text
from robokin.backends.ros.messages import RESULT_CODES, ActionResult
from robokin.backends.ros.ros2 import Ros2Backend
from robokin.motion import plan_joint_move
from robokin.motion.torque import predicted_sag, predicted_tool_drop
from tests.ros.faults import not_one_sentence_error
from tests.ros.served import BAD_GOALS, FakeJointStates, Served, move_through_the_actions, run_cli, still

#: this module's ROS domain
DOMAIN = "23"
#: seconds any one answer may take on a loaded 2-core machine
ANSWER = 20.0
#: the connect timeout of the backends here, the product's default: with robokin's participants
#: announcing every 0.5 s (rclpy_io.ANNOUNCE_PERIOD), a new one had the served simulator's first joint
#: states within 0.3 to 1.5 s on a loaded 2-core machine (Fast DDS's default 3 s period: up to 3.2 s)
DISCOVERY = 10.0
JOINTS = ["joint1", "joint2", "joint3", "joint4"]


@pytest.fixture(scope="module")
def domain(graph):
    """This module's ROS domain, for this process (and the served simulator's environment)."""
    mp = pytest.MonkeyPatch()
    mp.setenv("ROS_DOMAIN_ID", DOMAIN)
    yield dict(os.environ)
    mp.undo()


@pytest.fixture(scope="module")
def servo(domain, tmp_path_factory):
    """The simulator served with its servo model on :data:`DOMAIN`."""
    server = Served(2, tmp_path_factory.mktemp("servo"), env=domain, sim="servo")
    yield server
    assert server.stop() == 0, server.stderr()


@pytest.fixture(scope="module")
def omx():
    return robokin.load("omx")


@pytest.fixture(scope="module")
def node(servo):
    from robokin.servers.rclpy_node import RclpyNode

    n = RclpyNode("test_action_clients")
    yield n.node
    n.close()


@pytest.fixture(scope="module")
def arm(node):
    from control_msgs.action import FollowJointTrajectory
    from rclpy.action import ActionClient

    client = ActionClient(node, FollowJointTrajectory, "/arm_controller/follow_joint_trajectory")
    assert client.wait_for_server(timeout_sec=ANSWER)
    yield FollowJointTrajectory, client
    client.destroy()


@pytest.fixture(scope="module")
def hand(node):
    from control_msgs.action import GripperCommand
    from rclpy.action import ActionClient

    client = ActionClient(node, GripperCommand, "/gripper_controller/gripper_cmd")
    assert client.wait_for_server(timeout_sec=ANSWER)
    yield GripperCommand, client
    client.destroy()


@pytest.fixture(scope="module")
def watch(servo, omx):
    """The served arm's joint states (a read-only backend: no lock)."""
    with Ros2Backend(omx, read_only=True, timeout=DISCOVERY) as b:
        yield b


def wait(future, timeout: float = ANSWER):
    done = threading.Event()
    future.add_done_callback(lambda _: done.set())
    assert done.wait(timeout), "no answer in time"
    return future.result()


def goal_of(action, points, joints=JOINTS, **extra):
    """A FollowJointTrajectory goal through ``points``: (seconds, positions) pairs."""
    from builtin_interfaces.msg import Duration
    from trajectory_msgs.msg import JointTrajectoryPoint

    goal = action.Goal(**extra)
    goal.trajectory.joint_names = list(joints)
    goal.trajectory.points = [
        JointTrajectoryPoint(
            positions=[float(x) for x in q], time_from_start=Duration(sec=int(t), nanosec=round(t % 1 * 1e9))
        )
        for t, q in points
    ]
    return goal


def send(arm, goal, feedback=None):
    _, client = arm
    t0 = time.monotonic()
    handle = wait(client.send_goal_async(goal, feedback_callback=feedback))
    return handle, time.monotonic() - t0


def back_home(arm, watch):
    action, _ = arm
    handle, _ = send(arm, goal_of(action, [(1.5, [0.0, -1.0, 1.0, 0.0])]))
    assert handle.accepted
    assert wait(handle.get_result_async()).result.error_code == 0


# ---------------------------------------------------------------------- the arm's action
def test_an_action_goal_drives_the_served_arm_to_its_goal_with_feedback(arm, watch, omx):
    from action_msgs.msg import GoalStatus

    action, _ = arm
    goal = np.array([0.4, -0.3, 0.5, 0.4])
    feedback = []
    handle, answered = send(arm, goal_of(action, [(1.0, [0.2, -0.6, 0.8, 0.2]), (2.0, goal)]), feedback.append)
    assert handle.accepted
    result = wait(handle.get_result_async())
    assert result.status == GoalStatus.STATUS_SUCCEEDED and result.result.error_code == action.Result.SUCCESSFUL
    final = still(watch)
    error = goal - final
    # the servo model's P-only servos rest short of the goal by their sag, within the default tolerance
    sag = predicted_sag(omx, goal)
    assert np.max(np.abs(error)) < 0.06, error
    np.testing.assert_allclose(final - goal, sag, atol=0.012)
    assert result.result.error_string.startswith("goal reached")
    assert answered < 5.0
    # feedback: desired - actual = error, its time advancing, its index through the points
    assert len(feedback) >= 10
    f = feedback[len(feedback) // 2].feedback
    assert list(f.joint_names) == JOINTS
    np.testing.assert_allclose(np.array(f.desired.positions) - f.actual.positions, f.error.positions, atol=1e-12)
    stamps = [x.feedback.desired.time_from_start for x in feedback]
    times = [d.sec + d.nanosec * 1e-9 for d in stamps]
    assert times == sorted(times) and times[-1] == pytest.approx(2.0, abs=0.05)
    assert {x.feedback.index for x in feedback} == {0, 1}
    print(f"\naction round trip (goal accepted) {answered * 1e3:.1f} ms; final error {np.round(error, 4)} rad")
    back_home(arm, watch)


def test_a_canceled_goal_stops_the_arm_where_it_is(arm, watch):
    from action_msgs.msg import GoalStatus

    action, _ = arm
    start = still(watch)
    goal = [1.2, -0.2, 0.3, 0.8]
    handle, _ = send(arm, goal_of(action, [(5.0, goal)]))
    assert handle.accepted
    time.sleep(1.5)
    cancel = wait(handle.cancel_goal_async())
    assert len(cancel.goals_canceling) == 1
    result = wait(handle.get_result_async())
    assert result.status == GoalStatus.STATUS_CANCELED
    held = still(watch)
    time.sleep(1.0)
    later = watch.read_joints()
    assert np.max(np.abs(later - held)) < 2e-3  # it holds
    assert np.max(np.abs(held - start)) > 0.1  # it had moved ...
    assert np.max(np.abs(held - np.array(goal))) > 0.2  # ... and stopped part of the way
    back_home(arm, watch)


def bad_goals(action):
    home = [0.0, -1.0, 1.0, 0.0]
    return {
        "an unknown joint": (
            goal_of(action, [(1.0, home + [0.0])], JOINTS + ["joint9"]),
            action.Result.INVALID_JOINTS,
            "unknown joints joint9",
        ),
        "a missing joint": (goal_of(action, [(1.0, home[:3])], JOINTS[:3]), action.Result.INVALID_JOINTS, "no joint4"),
        "a point outside the limits": (
            goal_of(action, [(2.0, [0.0, -1.0, 1.0, 3.0])]),
            action.Result.INVALID_GOAL,
            "joint4 = 3.0000 rad",
        ),
        "non-increasing times": (
            goal_of(action, [(1.0, [0.1, -1.0, 1.0, 0.0]), (1.0, [0.2, -1.0, 1.0, 0.0])]),
            action.Result.INVALID_GOAL,
            "does not come after the one before",
        ),
        "an illegal tolerance": (
            _with_tolerance(action, goal_of(action, [(1.0, home)]), -2.0),
            action.Result.INVALID_GOAL,
            "a tolerance is positive, 0 (the default) or -1 (none)",
        ),
    }


def _with_tolerance(action, goal, value):
    from control_msgs.msg import JointTolerance

    goal.goal_tolerance = [JointTolerance(name="joint2", position=value)]
    return goal


@pytest.mark.parametrize("case", BAD_GOALS)
def test_a_bad_goal_is_aborted_with_its_error_code_and_nothing_moves(arm, watch, servo, case):
    from action_msgs.msg import GoalStatus

    action, _ = arm
    goal, code, text = bad_goals(action)[case]
    before = still(watch)
    handle, _ = send(arm, goal)
    result = wait(handle.get_result_async())
    assert result.status == GoalStatus.STATUS_ABORTED
    assert result.result.error_code == code, result.result.error_string
    assert text in result.result.error_string
    assert not_one_sentence_error(result.result.error_string) == 0
    time.sleep(0.5)
    assert np.max(np.abs(watch.read_joints() - before)) < 2e-3
    assert f"refused a goal on /arm_controller/follow_joint_trajectory: {result.result.error_string}" in servo.stderr()


def test_a_bad_goal_does_not_disturb_the_running_one_and_a_new_goal_preempts_it(arm, watch):
    from action_msgs.msg import GoalStatus

    action, _ = arm
    first, _ = send(arm, goal_of(action, [(3.0, [0.6, -0.6, 0.6, 0.3])]))
    time.sleep(0.5)
    bad, _ = send(arm, goal_of(action, [(1.0, [0.0, -1.0, 1.0, 9.0])]))
    assert wait(bad.get_result_async()).result.error_code == action.Result.INVALID_GOAL
    time.sleep(0.3)
    second, _ = send(arm, goal_of(action, [(2.0, [0.0, -1.0, 1.0, 0.0])]))
    preempted = wait(first.get_result_async())
    assert preempted.status == GoalStatus.STATUS_ABORTED
    assert preempted.result.error_code == action.Result.INVALID_GOAL
    assert "preempted" in preempted.result.error_string
    assert wait(second.get_result_async()).result.error_code == action.Result.SUCCESSFUL


def test_the_goals_tolerances_fail_it_with_their_codes_and_the_arm_holds(arm, watch):
    from builtin_interfaces.msg import Duration
    from control_msgs.msg import JointTolerance

    action, _ = arm
    # the servos lag behind any motion by far more than 1 mrad
    goal = goal_of(action, [(2.0, [0.6, -0.6, 0.6, 0.3])])
    goal.path_tolerance = [JointTolerance(name=n, position=1e-3) for n in JOINTS]
    handle, _ = send(arm, goal)
    result = wait(handle.get_result_async())
    assert result.result.error_code == action.Result.PATH_TOLERANCE_VIOLATED, result.result.error_string
    assert "off the trajectory" in result.result.error_string
    held = still(watch)
    assert np.max(np.abs(held - np.array([0.6, -0.6, 0.6, 0.3]))) > 0.2  # it stopped early
    # ... and they sag by more than 1 mrad at the goal: after goal_time_tolerance, it has failed
    goal = goal_of(action, [(1.0, [0.0, -1.0, 1.0, 0.0])], goal_time_tolerance=Duration(nanosec=300_000_000))
    goal.goal_tolerance = [JointTolerance(name=n, position=1e-3) for n in JOINTS]
    handle, _ = send(arm, goal)
    result = wait(handle.get_result_async())
    assert result.result.error_code == action.Result.GOAL_TOLERANCE_VIOLATED, result.result.error_string
    assert "beyond the goal time tolerance 0.3 s" in result.result.error_string
    back_home(arm, watch)


# ---------------------------------------------------------------------- the gripper's action
def test_the_gripper_action_reaches_its_goal_with_its_effort_capped(hand, watch):
    from action_msgs.msg import GoalStatus

    action, client = hand
    goal = action.Goal()
    goal.command.position, goal.command.max_effort = 0.015, 0.0
    handle = wait(client.send_goal_async(goal))
    result = wait(handle.get_result_async())
    assert result.status == GoalStatus.STATUS_SUCCEEDED
    assert result.result.reached_goal and not result.result.stalled
    assert result.result.position == pytest.approx(0.015, abs=5e-4)
    # max_effort caps each finger's force: 10 uN moves the (frictionless) fingers, slowly
    goal.command.position, goal.command.max_effort = 0.0, 1e-5
    result = wait(wait(client.send_goal_async(goal)).get_result_async())
    assert result.status == GoalStatus.STATUS_SUCCEEDED
    assert abs(result.result.effort) == pytest.approx(1e-5, rel=1e-3)
    # out of its range: aborted, and nothing moves
    goal.command.position, goal.command.max_effort = 0.5, 0.0
    result = wait(wait(client.send_goal_async(goal)).get_result_async())
    assert result.status == GoalStatus.STATUS_ABORTED and not result.result.reached_goal
    goal.command.position = 0.0
    assert wait(wait(client.send_goal_async(goal)).get_result_async()).result.reached_goal


def test_a_gripper_held_by_an_object_ends_stalled_after_the_stall_timeout():
    from robokin.servers.trajectory_goals import STALL_TIMEOUT, GripperWatch

    # closing on a cube: the fingers stop at 12 mm while the command still ramps towards 0
    w = GripperWatch(0.0, now=0.0)
    assert w.update(0.1, 0.014, -0.05, True) is None  # moving
    assert w.update(0.2, 0.012, 0.0, True) is None  # stopped on the cube
    assert w.update(0.2 + STALL_TIMEOUT + 0.01, 0.012, 0.0, False) == (False, True)
    # an open gripper reaching its goal
    w = GripperWatch(0.015, now=0.0)
    assert w.update(0.1, 0.0149, 0.01, True) is None  # there, but still commanded
    assert w.update(0.2, 0.01499, 0.0, False) == (True, False)


# ---------------------------------------------------------------------- robokin's backend
def test_the_backend_moves_through_the_action_with_progress_and_the_gripper_action(servo, arm, watch, omx):
    with Ros2Backend(omx, timeout=DISCOVERY) as b:
        assert b.via == "action"
        assert b.command_text() == (
            "the arm through the FollowJointTrajectory action /arm_controller/follow_joint_trajectory"
        )
        goal, done, took, q = move_through_the_actions(b, watch)
    error = np.round(goal - q, 4)
    print(f"\nbackend move through the action: {took:.2f} s for {done.motion_time:.2f} s of motion; error {error}")


def test_robokin_move_drives_the_servo_model_through_the_action_to_its_predicted_sag(servo, domain, watch, omx):
    done = run_cli(["move", "0.2", "0.05", "0.12", "1.2", "--backend", "ros2", "--json"], domain)
    assert done.returncode == 0 and done.stderr == "", done.stderr
    report = json.loads(done.stdout)
    assert report["completed"]
    # the tool rests below the target by the sag the servos' stiffness predicts, to a few mm
    drop = predicted_tool_drop(omx, report["goal"])
    assert report["error"]["position"] == pytest.approx(drop, abs=4e-3)
    print(f"\nrobokin move on the servo model: {report['error']['position'] * 1e3:.1f} mm off, sag {drop * 1e3:.1f} mm")


def test_cancelling_the_backends_move_cancels_the_goal_and_the_arm_holds(servo, watch, omx):
    cancel = threading.Event()
    with Ros2Backend(omx, timeout=DISCOVERY) as b:
        assert b.via == "action"
        start = b.read_joints()
        goal = np.array([-1.0, -0.3, 0.4, 0.6])
        traj = plan_joint_move(omx, start, goal, duration=5.0)
        threading.Timer(1.5, cancel.set).start()
        done = b.execute(traj, cancel=cancel)
        assert not done.completed and 1.0 < done.motion_time < 3.0
        held = still(watch)
        time.sleep(0.8)
        assert np.max(np.abs(watch.read_joints() - held)) < 2e-3
        assert np.max(np.abs(held - goal)) > 0.2
        b.execute(plan_joint_move(omx, b.read_joints(), omx.pose("home")))


def test_auto_falls_back_to_the_topic_and_says_so(domain, omx):
    from robokin.backends.ros.transport import open_transport

    peer = open_transport(2, "robokin_test_topic_only", 5.0)
    fake = FakeJointStates(
        peer,
        "/topic_only/joint_states",
        JOINTS + ["gripper_left_joint", "gripper_right_joint"],
        (0.0, -1.0, 1.0, 0.0, 0.0, 0.0),
    )
    peer.subscribe_trajectory("/topic_only/command", lambda m: None)
    try:
        with Ros2Backend(
            omx,
            joint_states="/topic_only/joint_states",
            trajectory_topic="/topic_only/command",
            trajectory_action="/topic_only/follow",
            timeout=DISCOVERY,
        ) as b:
            assert b.via == "topic"
            assert b.command_text() == (
                "the arm through JointTrajectory messages on /topic_only/command "
                "(no action server at /topic_only/follow)"
            )
        t0 = time.monotonic()
        with pytest.raises(BackendError, match=r"^no action server at /topic_only/follow after 2 s; ") as e:
            Ros2Backend(
                omx,
                command="action",
                joint_states="/topic_only/joint_states",
                trajectory_topic="/topic_only/command",
                trajectory_action="/topic_only/follow",
                timeout=2.0,
            ).connect()
        assert time.monotonic() - t0 < 2 * 2.0 + 3.0
        assert not_one_sentence_error(str(e.value)) == 0
    finally:
        fake.stop()
        peer.close()


@pytest.mark.parametrize("code", sorted(RESULT_CODES))
def test_every_result_code_is_one_sentence(code):
    text = result_text("/arm", ActionResult("aborted", code, "joint2 was 0.1 off the trajectory."))
    assert not_one_sentence_error(text) == 0 and text.count(". ") == 0 and not text.endswith(".")
    assert RESULT_CODES[code] in text and "joint2 was 0.1 off the trajectory)" in text
    for status in ("rejected", "canceled"):
        assert not_one_sentence_error(result_text("/arm", ActionResult(status))) == 0
