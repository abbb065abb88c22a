"""ROS 2 only: the interface packages ``robokin ros build-interfaces`` built into this venv
(scripts/test-ros.sh runs it before the suite): up to date, loadable by rclpy, with upstream's type
hashes, and working on the wire: an action goal with feedback and a result, a refused goal, a cancel
(against a FollowJointTrajectory server of this test), the hash seen by the graph.

Where the expected hashes come from:

- control_msgs 6.8.0's own files (ros-controls/control_msgs, comments and all), hashed by these
  wheels' rosidl (``rosidl_adapter`` + ``rosidl_generator_type_description``): equal, type by
  type, to what robokin's comment-free field lists give;
- a colcon build of upstream control_msgs of the same ROS 2 generation found in a public workspace
  (generated ``follow_joint_trajectory__description.c`` and ``gripper_command__description.c``):
  the same hashes for GripperCommand, FollowJointTrajectory's Goal and Result and the messages;
  its FollowJointTrajectory and Feedback differ only because that release predates the feedback's
  ``index`` fields (6.3.0), and hashing 6.2.0's files here gives exactly its hashes.
"""

from __future__ import annotations

import json
import sys
import threading
import time
from pathlib import Path

import pytest

from robokin.servers import ros2_interfaces
from robokin.servers.rclpy_node import RclpyNode

#: RIHS01 hashes of control_msgs' types (the package's name left off)
UPSTREAM = {
    "action/FollowJointTrajectory": "ff29901b2693f5deb847e96084a1c2cdb26e70b7c847be21859b70a55fb29cf0",
    "action/FollowJointTrajectory_Goal": "8a9060704b269608f5a340934cc26e66869dd14bdac29e2e7fd9ec8b9882d205",
    "action/FollowJointTrajectory_Result": "8002e99ed2c14c6faa522f2a93c26d744c5982f254f9e98ff9c6f19789bdb220",
    "action/FollowJointTrajectory_Feedback": "0bb018d181bdc6384dd75365480967bd1d6eaee4ef3dd597c64cd0b8bdc10867",
    "action/FollowJointTrajectory_FeedbackMessage": "95618cc73912d99b9acaa17d2da5e832cb0bfdeede7534fa8ec600feca2a6c4b",
    "action/GripperCommand": "e17c0e644eccf14bea84a0a93e0977182872c2eb7873ca6694900059b46dbc84",
    "action/GripperCommand_Goal": "607d9f41eb241e1922e90f02125e87ae6bfb78f7f64a71dc92630263d01f8b6d",
    "msg/GripperCommand": "57eb8f326c9889ca8bb34ead82cc94cc09bf6bc5c3b6c09546dca3a00b589890",
    "msg/JointTolerance": "c254f9cece0f3b733017b6990fd46d1326e25242d6b8844398c97d9a88e7d648",
    "msg/JointComponentTolerance": "739ea7566931944d33830fa10f1bf5e7a7fbdc3172bce7a7eaac642bd6e3ffa4",
}


def installed_hashes() -> dict[str, str]:
    out = {}
    for pkg in ("control_msgs", "robot_kinematics"):
        for path in (Path(sys.prefix) / "share" / pkg).glob("*/*.json"):
            for entry in json.loads(path.read_text())["type_hashes"]:
                out[entry["type_name"]] = entry["hash_string"]
    return out


def test_the_interfaces_are_built_and_up_to_date():
    assert ros2_interfaces.up_to_date()
    t0 = time.monotonic()
    report = ros2_interfaces.build()
    assert not report.built and "up to date" in report.describe()
    assert time.monotonic() - t0 < 10


@pytest.mark.parametrize("name", sorted(UPSTREAM))
def test_the_type_hashes_are_upstreams(name):
    assert installed_hashes()[f"control_msgs/{name}"] == f"RIHS01_{UPSTREAM[name]}"


def test_the_types_load_with_upstreams_fields_and_constants():
    from control_msgs.action import FollowJointTrajectory, GripperCommand
    from control_msgs.msg import JointTolerance
    from robot_kinematics.srv import Transform

    goal = FollowJointTrajectory.Goal()
    assert list(goal.get_fields_and_field_types()) == [
        "trajectory",
        "multi_dof_trajectory",
        "path_tolerance",
        "component_path_tolerance",
        "goal_tolerance",
        "component_goal_tolerance",
        "goal_time_tolerance",
    ]
    r = FollowJointTrajectory.Result
    assert (r.SUCCESSFUL, r.INVALID_GOAL, r.INVALID_JOINTS, r.OLD_HEADER_TIMESTAMP) == (0, -1, -2, -3)
    assert (r.PATH_TOLERANCE_VIOLATED, r.GOAL_TOLERANCE_VIOLATED) == (-4, -5)
    assert "index" in FollowJointTrajectory.Feedback.get_fields_and_field_types()
    assert GripperCommand.Goal().command.get_fields_and_field_types() == {"position": "double", "max_effort": "double"}
    assert JointTolerance(name="joint1", position=0.1).position == 0.1
    assert Transform.Request.get_fields_and_field_types() == {"input": "sequence<double>"}
    assert Transform.Response.get_fields_and_field_types() == {"output": "sequence<double>"}


# ---------------------------------------------------------------------- on the wire
ACTION = "/test_interfaces/follow_joint_trajectory"


class TinyTrajectoryServer:
    """A FollowJointTrajectory server of this test: accepts goals naming joint1 only, sends one
    feedback per point (0.1 s apart) and succeeds, or ends canceled when asked to."""

    def __init__(self) -> None:
        from control_msgs.action import FollowJointTrajectory
        from rclpy.action import ActionServer, CancelResponse, GoalResponse

        self.type = FollowJointTrajectory
        self.node = RclpyNode("test_trajectory_server")
        self._goal, self._cancel = GoalResponse, CancelResponse
        self.server = ActionServer(
            self.node.node,
            FollowJointTrajectory,
            ACTION,
            self.execute,
            goal_callback=self.on_goal,
            cancel_callback=lambda handle: CancelResponse.ACCEPT,
        )

    def on_goal(self, goal):
        return self._goal.ACCEPT if list(goal.trajectory.joint_names) == ["joint1"] else self._goal.REJECT

    def execute(self, handle):
        result = self.type.Result()
        for i, point in enumerate(handle.request.trajectory.points):
            if handle.is_cancel_requested:
                handle.canceled()
                result.error_string = "canceled"
                return result
            feedback = self.type.Feedback(joint_names=["joint1"], index=i)
            feedback.desired.positions = list(point.positions)
            handle.publish_feedback(feedback)
            time.sleep(0.1)
        handle.succeed()
        result.error_code = self.type.Result.SUCCESSFUL
        return result

    def close(self) -> None:
        self.server.destroy()
        self.node.close()


@pytest.fixture(scope="module")
def action_pair():
    from control_msgs.action import FollowJointTrajectory
    from rclpy.action import ActionClient

    server = TinyTrajectoryServer()
    client_node = RclpyNode("test_trajectory_client")
    client = ActionClient(client_node.node, FollowJointTrajectory, ACTION)
    assert client.wait_for_server(timeout_sec=15)
    yield FollowJointTrajectory, client, client_node
    client.destroy()
    client_node.close()
    server.close()


def wait(future, timeout: float = 15.0):
    done = threading.Event()
    future.add_done_callback(lambda _: done.set())
    assert done.wait(timeout), "no answer in time"
    return future.result()


def goal_of(action, joints, n_points):
    from builtin_interfaces.msg import Duration
    from trajectory_msgs.msg import JointTrajectoryPoint

    goal = action.Goal()
    goal.trajectory.joint_names = joints
    goal.trajectory.points = [
        JointTrajectoryPoint(positions=[0.1 * (i + 1)] * len(joints), time_from_start=Duration(sec=i + 1))
        for i in range(n_points)
    ]
    return goal


def test_an_action_goal_gets_feedback_and_a_result(action_pair):
    action, client, _ = action_pair
    feedback = []
    handle = wait(client.send_goal_async(goal_of(action, ["joint1"], 3), feedback_callback=feedback.append))
    assert handle.accepted
    result = wait(handle.get_result_async())
    assert result.result.error_code == action.Result.SUCCESSFUL
    assert [f.feedback.index for f in feedback] == [0, 1, 2]
    assert [tuple(f.feedback.desired.positions) for f in feedback] == [(0.1,), (0.2,), (pytest.approx(0.3),)]


def test_a_refused_goal_is_not_accepted(action_pair):
    action, client, _ = action_pair
    handle = wait(client.send_goal_async(goal_of(action, ["joint9"], 1)))
    assert not handle.accepted


def test_a_goal_can_be_canceled(action_pair):
    from action_msgs.msg import GoalStatus

    action, client, _ = action_pair
    handle = wait(client.send_goal_async(goal_of(action, ["joint1"], 50)))
    assert handle.accepted
    time.sleep(0.3)
    cancel = wait(handle.cancel_goal_async())
    assert len(cancel.goals_canceling) == 1
    result = wait(handle.get_result_async())
    assert result.status == GoalStatus.STATUS_CANCELED and result.result.error_string == "canceled"


def test_the_graph_sees_upstreams_hash_on_the_feedback_topic(action_pair):
    _, _, client_node = action_pair
    node = client_node.node
    deadline = time.monotonic() + 10
    infos = []
    while not infos and time.monotonic() < deadline:
        infos = node.get_publishers_info_by_topic(f"{ACTION}/_action/feedback")
        time.sleep(0.05)
    assert infos, "the action server's feedback publisher was not discovered"
    assert infos[0].topic_type == "control_msgs/action/FollowJointTrajectory_FeedbackMessage"
    expected = f"RIHS01_{UPSTREAM['action/FollowJointTrajectory_FeedbackMessage']}"
    assert str(infos[0].topic_type_hash) == expected
