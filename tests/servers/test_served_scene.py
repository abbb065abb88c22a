"""The served simulator in the pick-place scene, with MuJoCo's physics and no ROS: a SimArm closing
its gripper on the scene's cube stalls there, as a GripperCommand goal's watch
(:class:`robokin.servers.trajectory_goals.GripperWatch`, fed as the action servers feed it) sees
it, while the same close in the air reaches its goal; ``sim serve --scene`` and the server take a
scene by name and refuse an unknown one in one sentence, before anything is served.

(The same over ROS, through the actions: tests/ros/test_gripping_a_cube.py.)"""

from __future__ import annotations

import re
import time
from pathlib import Path

import numpy as np
import pytest

from robokin import InputError
from robokin.cli.main import main
from robokin.servers import simulator
from robokin.servers.simarm import GripperState, SimArm
from robokin.servers.simulator import RosServer
from robokin.servers.trajectory_goals import GRIPPER_GOAL_TOLERANCE, STALL_TIMEOUT, GripperWatch
from robokin.tasks.scene import CUBE, pick_place_mjcf
from tests.support.cube_grip import CUBE_HALF, CUBE_XY, MAX_EFFORT, ON_THE_CUBE, blade_face, grasp_points, plan_to

ERROR_LINE = re.compile(r"\Arobokin: error: [^\n]+\n\Z")
#: seconds (wall clock) a move or a gripper goal may take here, on a loaded 2-core machine
WITHIN = 20.0


def settle(arm: SimArm) -> None:
    """Wait until the arm's trajectory has ended and its joints have stopped (the servo model lags)."""
    deadline = time.monotonic() + WITHIN
    still_since = None
    while True:
        assert arm.wait_tick(1.0), "the arm stopped stepping"
        assert time.monotonic() < deadline, "the arm did not come to rest"
        if arm.desired().moving or float(np.max(np.abs(arm.state().qd))) > 2e-3:
            still_since = None
        elif still_since is None:
            still_since = time.monotonic()
        elif time.monotonic() - still_since > 0.2:
            return


def to_the_grasp(arm: SimArm) -> None:
    """Open the gripper and put the fingers around where the cube stands, as the pick-and-place task
    does: a joint move above it, a straight line down, each planned from where the servos hold the arm."""
    robot = arm.robot
    hover, grasp = grasp_points(robot)
    arm.gripper(robot.gripper.upper if robot.gripper is not None else 0.0)
    arm.run_from_held(lambda start: plan_to(robot, start, hover))
    settle(arm)
    arm.run_from_held(lambda start: plan_to(robot, start, grasp, line=True))
    settle(arm)


def close_as_an_action_does(arm: SimArm, max_effort: float) -> tuple[tuple[bool, bool], GripperState, float]:
    """Close the gripper, each finger pushing with at most ``max_effort`` N, and watch it end as the
    served GripperCommand does (:mod:`robokin.servers.action_jobs`: every tick, SimArm's gripper
    state into a GripperWatch): ``((reached_goal, stalled), the gripper then, seconds it took)``."""
    goal = arm.robot.gripper.lower if arm.robot.gripper is not None else 0.0
    t0 = time.monotonic()
    arm.gripper(goal, max_effort)
    watch = GripperWatch(goal, t0)
    while time.monotonic() - t0 < WITHIN:
        assert arm.wait_tick(1.0), "the arm stopped stepping"
        s = arm.gripper_state()
        ended = watch.update(time.monotonic(), s.position, s.velocity, s.moving)
        if ended is not None:
            return ended, s, time.monotonic() - t0
    raise AssertionError(f"the gripper goal did not end in {WITHIN} s")


def cube_at(arm: SimArm) -> np.ndarray:
    model, data = arm._sim.model, arm._sim.data
    adr = model.joint(CUBE).qposadr[0]
    with arm._lock:
        return np.array(data.qpos[adr : adr + 3])


@pytest.mark.slow
def test_a_gripper_closing_on_the_cube_stalls_on_its_faces(omx, tmp_path):
    with SimArm(omx, state_dir=tmp_path, scene=pick_place_mjcf) as arm:
        assert arm.mode == "servo"  # the served default: the arm sags and lags
        start = cube_at(arm)
        assert np.allclose(start, [*CUBE_XY, CUBE_HALF], atol=1e-3)
        to_the_grasp(arm)
        (reached, stalled), s, took = close_as_an_action_does(arm, MAX_EFFORT)
        cube = cube_at(arm)
    g = omx.gripper
    assert g is not None
    print(
        f"\nclosing on the cube: stalled after {took:.2f} s at {s.position * 1000:.2f} mm (closed: "
        f"{g.lower * 1000:.0f} mm), blades {blade_face(omx, s.position) * 1000:.2f} mm from the axis, "
        f"effort {s.effort:.3f} N"
    )
    assert (reached, stalled) == (False, True)
    # the fingers stopped on the cube's faces, far from closed, squeezing it with the capped force
    assert blade_face(omx, s.position) == pytest.approx(CUBE_HALF, abs=ON_THE_CUBE)
    assert s.position > g.lower + 0.005
    assert abs(s.effort) == pytest.approx(MAX_EFFORT, rel=0.05)
    # stalled once the fingers had stood still for the stall timeout: not before, not much later
    travel = (g.upper - s.position) / g.velocity
    assert travel + STALL_TIMEOUT < took < travel + STALL_TIMEOUT + 2.0
    # the cube is held where it stood, not pushed away
    assert np.linalg.norm(cube[:2] - start[:2]) < 0.005


@pytest.mark.slow
def test_the_same_close_without_the_cube_reaches_its_goal(omx, tmp_path):
    with SimArm(omx, state_dir=tmp_path) as arm:
        to_the_grasp(arm)
        (reached, stalled), s, took = close_as_an_action_does(arm, MAX_EFFORT)
    assert (reached, stalled) == (True, False)
    assert omx.gripper is not None
    assert s.position == pytest.approx(omx.gripper.lower, abs=GRIPPER_GOAL_TOLERANCE)
    assert took < 3.0


def test_the_server_runs_a_scene_by_name_and_says_so(omx, tmp_path):
    server = RosServer(omx, 2, state_dir=tmp_path, scene="pick-place")
    try:
        assert server.scene_name == "pick-place" and server.arm.scene is pick_place_mjcf
        assert server.describe().startswith(f"serving {omx.name} (servo model, pick-place scene) as a ROS 2 robot")
        assert server.arm._sim.model.joint(CUBE).qposadr.size == 1  # MuJoCo has the cube
    finally:
        server.close()
    plain = RosServer(omx, 2, state_dir=tmp_path, mode="ideal")
    try:
        assert plain.arm.scene is None and "scene" not in plain.describe()
        assert plain.describe().startswith(f"serving {omx.name} (ideal servos) as")
    finally:
        plain.close()


def test_an_unknown_scene_is_refused_before_anything_opens(omx, tmp_path):
    with pytest.raises(InputError, match=r"^unknown simulator scene 'cubes'; the scenes are pick-place$"):
        RosServer(omx, 2, state_dir=tmp_path, scene="cubes")
    assert not list(tmp_path.iterdir())  # no lock, no state
    with SimArm(omx, state_dir=tmp_path):  # the simulated arm is free
        pass


@pytest.mark.parametrize(
    ("scene", "words"),
    [
        ("cubes", "got 'cubes'"),
        ("Pick-Place", "got 'Pick-Place'"),
        ("", "got ''"),
        ("desk.toml", "a scene file of obstacles goes before the command: robokin --scene FILE sim serve"),
    ],
)
@pytest.mark.parametrize("ros", ["--ros1", "--ros2"])
def test_sim_serve_refuses_an_unknown_scene_in_one_sentence_and_serves_nothing(
    ros, scene, words, tmp_path, monkeypatch, capsys
):
    monkeypatch.setenv("ROBOKIN_STATE_DIR", str(tmp_path))
    served: list[object] = []
    monkeypatch.setattr(simulator, "serve_until_signal", lambda *a, **k: served.append(a) or 0)
    assert main(["sim", "serve", ros, "--scene", scene]) == 2
    out, err = capsys.readouterr()
    assert out == "" and ERROR_LINE.match(err), err
    assert "sim serve --scene takes the name of a simulator scene (pick-place)" in err and words in err
    assert served == [] and not list(tmp_path.iterdir())


def test_sim_serve_hands_the_scene_to_the_server(tmp_path, monkeypatch):
    monkeypatch.setenv("ROBOKIN_STATE_DIR", str(tmp_path))
    served: list[dict[str, object]] = []
    monkeypatch.setattr(simulator, "serve_until_signal", lambda robot, version, **k: served.append(k) or 0)
    assert main(["sim", "serve", "--ros2", "--scene", "pick-place"]) == 0
    assert main(["--scene", str(Path(__file__).parents[2] / "examples" / "desk.toml"), "sim", "serve", "--ros1"]) == 0
    assert [k["scene"] for k in served] == ["pick-place", None]


def test_the_servers_own_command_line_takes_a_scene_and_refuses_an_unknown_one(capsys, monkeypatch):
    served: list[dict[str, object]] = []
    monkeypatch.setattr(simulator, "serve_until_signal", lambda robot, version, **k: served.append(k) or 0)
    assert simulator.main(["--ros2", "--scene", "pick-place"]) == 0
    assert served[0]["scene"] is pick_place_mjcf
    assert simulator.main(["--ros1", "--scene", "cubes"]) == 2
    assert capsys.readouterr().err == "robokin: error: unknown simulator scene 'cubes'; the scenes are pick-place\n"
    assert len(served) == 1
