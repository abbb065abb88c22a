"""Both ROS versions: the simulator served in the pick-place scene (``--scene pick-place``: a free
36 mm cube on the table, MuJoCo's contact physics), the arm driven to the cube through the served
FollowJointTrajectory action, and a real GripperCommand action client closing the gripper on it:
the goal ends stalled, short of its goal, the fingers on the cube's faces; the same close in the
air reaches its goal. robokin's backend closing on the cube reads the same stalled result.

The simulator is served with its servo model (the default of ``sim serve``), under names of its own
(:data:`CUBE_TABLE`: everything below ``/cube``), so that it and the suite's other served
simulators do not meet.
"""

from __future__ import annotations

import threading
import time

import pytest

import robokin
from robokin.motion import plan_joint_move
from tests.ros.served import Served, omx_with_ros_table, still
from tests.support.cube_grip import (
    CUBE_HALF,
    FROM_THE_READING,
    MAX_EFFORT,
    ON_THE_CUBE,
    blade_face,
    grasp_points,
    plan_to,
)

#: seconds any one answer may take on a loaded 2-core machine
ANSWER = 20.0
#: the backends' connect timeout here
CONNECT = 20.0
#: the served simulator's names: ROBOTIS's, below /cube
CUBE_TABLE = (
    "[hardware.ros]\n"
    'joint_states = "/cube/joint_states"\n'
    'trajectory_action = "/cube/arm_controller/follow_joint_trajectory"\n'
    'gripper_action = "/cube/gripper_controller/gripper_cmd"\n'
    "timeout = 20.0\n"
    "[hardware.ros.ros1]\n"
    'trajectory_topic = "/cube/arm_controller/command"\n'
    'gripper_topic = "/cube/gripper_controller/command"\n'
    'joint_path_service = "/cube/goal_joint_space_path"\n'
    'tool_control_service = "/cube/goal_tool_control"\n'
    "[hardware.ros.ros2]\n"
    'trajectory_topic = "/cube/arm_controller/joint_trajectory"\n'
    'gripper_topic = "/cube/gripper_controller/joint_trajectory"\n'
)
GRIPPER_ACTION = "/cube/gripper_controller/gripper_cmd"


@pytest.fixture(scope="module")
def cube_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("cube-robot") / "omx-cube.toml"
    path.write_text(omx_with_ros_table(CUBE_TABLE))
    return path


@pytest.fixture(scope="module")
def cube_served(ros, graph, cube_file, tmp_path_factory):
    """The simulator served in the pick-place scene, with its servo model, under /cube."""
    server = Served(ros.version, tmp_path_factory.mktemp("cube"), robot=str(cube_file), sim="servo", scene="pick-place")
    yield server
    assert server.stop() == 0, server.stderr()


@pytest.fixture(scope="module")
def omx(cube_file):
    return robokin.load(cube_file)


@pytest.fixture(scope="module")
def watch(ros, cube_served, omx):
    """The served arm's joint states (a read-only backend: no lock)."""
    with ros.backend(omx, read_only=True, timeout=CONNECT) as b:
        yield b


class Hand:
    """A real GripperCommand action client of :data:`GRIPPER_ACTION`: rclpy's ``ActionClient`` on
    ROS 2, actionlib's on ROS 1 (on the node this process's backends run)."""

    def __init__(self, version: int) -> None:
        self.version = version
        if version == 2:
            from control_msgs.action import GripperCommand
            from rclpy.action import ActionClient

            from robokin.servers.rclpy_node import RclpyNode

            self._node = RclpyNode("test_cube_gripper_client")
            self.action = GripperCommand
            self.client = ActionClient(self._node.node, GripperCommand, GRIPPER_ACTION)
            assert self.client.wait_for_server(timeout_sec=ANSWER), f"no action server at {GRIPPER_ACTION}"
        else:
            import actionlib
            import rospy

            from robokin.backends.ros import control_msgs1

            self.action = control_msgs1.gripper_command()
            self.client = actionlib.ActionClient(GRIPPER_ACTION, self.action.action)
            assert self.client.wait_for_server(rospy.Duration.from_sec(ANSWER)), f"no action server at {GRIPPER_ACTION}"

    def command(self, position: float, max_effort: float):
        """Send the goal and wait for its end: ``(succeeded, result, seconds from sending to the result)``."""
        t0 = time.monotonic()
        if self.version == 2:
            from action_msgs.msg import GoalStatus

            goal = self.action.Goal()
            goal.command.position, goal.command.max_effort = position, max_effort
            handle = _wait(self.client.send_goal_async(goal))
            assert handle.accepted
            done = _wait(handle.get_result_async())
            return done.status == GoalStatus.STATUS_SUCCEEDED, done.result, time.monotonic() - t0
        from actionlib import CommState
        from actionlib_msgs.msg import GoalStatus

        goal = self.action.goal()
        goal.command.position, goal.command.max_effort = position, max_effort
        handle = self.client.send_goal(goal)
        deadline = t0 + ANSWER
        while handle.get_comm_state() != CommState.DONE:
            assert time.monotonic() < deadline, "no result in time"
            time.sleep(0.01)  # actionlib's client has no event to wait on
        took = time.monotonic() - t0
        return handle.get_terminal_state() == GoalStatus.SUCCEEDED, handle.get_result(), took

    def close(self) -> None:
        if self.version == 2:
            self.client.destroy()
            self._node.close()


def _wait(future, timeout: float = ANSWER):
    done = threading.Event()
    future.add_done_callback(lambda _: done.set())
    assert done.wait(timeout), "no answer in time"
    return future.result()


@pytest.fixture(scope="module")
def hand(ros, watch):
    h = Hand(ros.version)  # kept for the module: rospy loses re-advertised topics
    yield h
    h.close()


def test_the_simulator_is_served_in_the_pick_place_scene(cube_served):
    assert cube_served.ready_line.startswith("serving omx (servo model, pick-place scene) as a ROS")
    assert GRIPPER_ACTION in cube_served.ready_line


def test_a_gripper_command_closing_on_the_cube_ends_stalled_on_its_faces(ros, omx, watch, hand):
    g = omx.gripper
    hover, grasp = grasp_points(omx, above=FROM_THE_READING)  # a ROS client plans from the joints it reads
    with ros.backend(omx, timeout=CONNECT, command="action") as b:
        assert b.via == "action"
        succeeded, result, _ = hand.command(g.upper, 0.0)  # open
        assert succeeded and result.reached_goal and not result.stalled
        assert b.execute(plan_to(omx, b.commanded_joints(), hover)).completed
        still(watch)
        # in the air (the fingertips well above the cube): the close reaches its goal
        succeeded, result, in_the_air = hand.command(g.lower, MAX_EFFORT)
        assert succeeded and result.reached_goal and not result.stalled
        assert result.position == pytest.approx(g.lower, abs=5e-4)
        assert hand.command(g.upper, 0.0)[1].reached_goal
        # down around the cube, and close on it: stalled on its faces, far from closed
        assert b.execute(plan_to(omx, b.commanded_joints(), grasp, line=True)).completed
        still(watch)
        succeeded, result, took = hand.command(g.lower, MAX_EFFORT)
        print(
            f"\nROS {ros.version} GripperCommand on the cube: stalled={result.stalled} "
            f"reached_goal={result.reached_goal} at {result.position * 1000:.2f} mm (blades "
            f"{blade_face(omx, result.position) * 1000:.2f} mm from the axis, the cube's half width "
            f"{CUBE_HALF * 1000:.0f} mm), effort {result.effort:.3f} N, result after {took:.2f} s "
            f"(in the air: reached after {in_the_air:.2f} s)"
        )
        assert succeeded and result.stalled and not result.reached_goal
        assert blade_face(omx, result.position) == pytest.approx(CUBE_HALF, abs=ON_THE_CUBE)
        assert result.position > g.lower + 0.005
        assert abs(result.effort) == pytest.approx(MAX_EFFORT, rel=0.05)
        assert took < in_the_air + 2.0
        # robokin's own backend, closing through the same action, reads the same stall
        b.gripper(g.lower)
        assert b.gripper_via == "action" and b.last_gripper is not None
        assert b.last_gripper.stalled and not b.last_gripper.reached_goal
        assert blade_face(omx, b.last_gripper.position) == pytest.approx(CUBE_HALF, abs=ON_THE_CUBE)
        # let go, and back home
        assert hand.command(g.upper, 0.0)[1].reached_goal
        assert b.execute(plan_to(omx, b.commanded_joints(), hover, line=True)).completed
        assert b.execute(plan_joint_move(omx, b.commanded_joints(), omx.pose("home"))).completed
