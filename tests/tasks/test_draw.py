"""Drawing: shapes, dense paths with branch continuity, timing within the joints' limits, the
whole path validated before a move, MuJoCo's tool site tracking the path, and ``robokin draw``."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest

import robokin
from robokin.backends.sim import SimBackend
from robokin.tasks import shapes
from robokin.tasks.draw import distance_to_polyline, plan_drawing
from robokin.tasks.path import follow

pytestmark = pytest.mark.slow

EXE = [sys.executable, "-m", "robokin"]
CENTRE = (0.2, 0.0, 0.05)


@pytest.mark.parametrize("shape", ["line", "circle", "square", "rhombus", "heart"])
def test_each_shape_has_its_size_and_closed_shapes_end_where_they_start(shape):
    uv = shapes.shape_points(shape, 0.08)
    width = float(np.ptp(uv[:, 0]))
    assert width == pytest.approx(0.08, rel=1e-3)
    if shape != "line":
        np.testing.assert_allclose(uv[0], uv[-1], atol=1e-12)
    dense = shapes.resample(shapes.place(uv, CENTRE, "horizontal"))
    steps = np.linalg.norm(np.diff(dense, axis=0), axis=1)
    assert steps.max() <= shapes.STEP + 1e-12 and steps.min() > 0
    np.testing.assert_allclose(dense[:, 2], CENTRE[2])


def test_a_vertical_shape_faces_the_arm_and_a_horizontal_one_lies_flat():
    u, v = shapes.plane_axes(np.array([0.0, 0.2, 0.1]), "vertical")
    np.testing.assert_allclose(v, [0, 0, 1])
    np.testing.assert_allclose(u, [1, 0, 0], atol=1e-12)  # right of the direction (0, 1) the arm faces
    u, v = shapes.plane_axes(np.array([0.2, 0.0, 0.1]), "horizontal")
    np.testing.assert_allclose(v, [1, 0, 0])
    np.testing.assert_allclose(u, [0, -1, 0], atol=1e-12)


@pytest.mark.parametrize(
    ("shape", "plane"), [("heart", "horizontal"), ("square", "vertical"), ("circle", "horizontal")]
)
def test_every_sample_of_a_planned_stroke_puts_the_tool_on_the_shape_within_the_limits(omx, shape, plane):
    centre = CENTRE if plane == "horizontal" else (0.2, 0.0, 0.15)
    d = plan_drawing(omx, omx.pose("home"), shape, centre, 0.06, plane=plane, speed=0.05)
    traj = d.stroke.trajectory
    tool = omx.fk(traj.q)[:, :3, 3]
    assert distance_to_polyline(tool, d.stroke.points).max() < 1e-6
    pitch = math.pi / 2 if plane == "horizontal" else 0.0
    np.testing.assert_allclose(omx.pitch(traj.q), pitch, atol=1e-9)
    assert np.all(np.abs(traj.qd) <= omx.velocity_limits * (1 + 1e-9))
    qdd = np.gradient(traj.qd, traj.t, axis=0)
    assert np.all(np.abs(qdd) <= omx.acceleration_limits * 1.001)
    speed = np.linalg.norm(np.gradient(tool, traj.t, axis=0), axis=1)
    assert speed.max() <= 0.05 * 1.02
    np.testing.assert_allclose(d.approach.goal, traj.q[0], atol=1e-12)


def test_the_ik_keeps_one_branch_along_the_path(omx):
    P = shapes.resample(shapes.place(shapes.shape_points("circle", 0.08), CENTRE, "horizontal"))
    q = follow(omx, P, np.full(len(P), math.pi / 2), omx.pose("home"))
    assert np.max(np.abs(np.diff(q, axis=0))) < 0.05


def test_a_shape_that_leaves_the_workspace_is_refused_with_the_place(omx):
    with pytest.raises(robokin.UnreachableError, match=r"the circle leaves the workspace at point \d+ of \d+"):
        plan_drawing(omx, omx.pose("home"), "circle", (0.2, 0.0, 0.05), 0.2)


def test_with_ideal_servos_mujocos_tool_site_tracks_a_heart_at_5_cm_per_second_within_a_millimetre(omx, tmp_path):
    with robokin.connect("sim", omx, state_dir=tmp_path, mode="ideal") as arm:
        result = arm.draw("heart", CENTRE, 0.08, speed=0.05)
    t = result.tracking
    assert result.stroke.completed and t is not None
    assert t.samples > 2000
    assert t.path_rms < 1e-3 and t.time_rms < 1e-3
    assert t.path_max < 1e-3
    assert t.sag_rms is None and t.beyond_sag_rms is None  # ideal servos do not sag


def test_on_the_servo_model_a_hearts_tracking_error_is_mostly_the_predicted_sag(omx, tmp_path):
    """The default simulator: the tool hangs off the plan by what the servos' stiffness predicts
    under gravity (robokin's Newton-Euler), plus what their lag and friction add."""
    with robokin.connect("sim", omx, state_dir=tmp_path) as arm:
        result = arm.draw("heart", CENTRE, 0.08, speed=0.05)
    t = result.tracking
    assert result.stroke.completed and t is not None and t.sag_rms is not None and t.beyond_sag_rms is not None
    assert 3e-3 < t.time_rms < 15e-3  # millimetres: what a real OMX on P-only servos shows
    assert t.sag_rms > 0.7 * t.time_rms  # the sag explains most of it ...
    assert t.beyond_sag_rms < 0.5 * t.time_rms  # ... and the rest is smaller


def test_the_recorder_samples_mujocos_site_at_every_physics_step(omx, tmp_path):
    seen: list[tuple[float, np.ndarray]] = []
    with SimBackend(omx, state_dir=tmp_path, recorder=lambda t, p: seen.append((t, p)), mode="ideal") as sim:
        plan = robokin.motion.plan_joints(omx, sim.read_joints(), [0.3, -0.5, 0.5, 0.2])
        sim.execute(plan.trajectory)
    times = np.array([t for t, _ in seen])
    np.testing.assert_allclose(np.diff(times), sim.timestep)
    q, _ = plan.trajectory.interpolate(times)
    err = np.linalg.norm(np.array([p for _, p in seen]) - omx.fk(q)[:, :3, 3], axis=1)
    assert err.max() < 2e-3


@pytest.fixture
def run(tmp_path):
    env = dict(os.environ, COLUMNS="120", ROBOKIN_STATE_DIR=str(tmp_path))
    env.pop("ROBOKIN_DEBUG", None)

    def go(*args: str) -> subprocess.CompletedProcess[str]:
        return subprocess.run([*EXE, *args], capture_output=True, text=True, timeout=60, env=env, cwd=tmp_path)

    return go


def test_draw_runs_a_heart_and_reports_the_tracking_error(run):
    r = run("draw", "heart", "--center", "200", "0", "50", "--size", "80", "--mm", "--json")
    assert r.returncode == 0, r.stderr
    data = json.loads(r.stdout)
    assert data["completed"] and data["shape"] == "heart"
    tracking = data["tracking"]
    assert tracking["path_rms"] < 15e-3 and tracking["sag_rms"] > 0.7 * tracking["time_rms"]
    r = run("draw", "heart", "--center", "200", "0", "50", "--size", "80", "--mm")
    assert r.returncode == 0, r.stderr
    assert "mm RMS from the path" in r.stdout and "the servos' sag under gravity predicts" in r.stdout


def test_draw_preview_writes_a_picture_and_does_not_move(run, tmp_path):
    r = run("draw", "polyline", "pts.txt", "--center", "0.2", "0", "0.05", "--size", "0.05", "--preview", "p.png")
    assert r.returncode == 2 and "cannot read the polyline file 'pts.txt'" in r.stderr
    (tmp_path / "pts.txt").write_text("# a zigzag\n0 0\n1 1\n2 0\n3 1\n")
    r = run("draw", "polyline", "pts.txt", "--center", "0.2", "0", "0.05", "--size", "0.05", "--preview", "p.png")
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "p.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not (tmp_path / "sim-omx.json").exists()  # nothing moved, nothing saved


@pytest.mark.parametrize(
    ("args", "code", "words"),
    [
        (("heart", "--center", "0.5", "0", "0.05", "--size", "0.08"), 3, "beyond reach"),
        (("circle", "--center", "0.2", "0", "0.05", "--size", "0.2"), 3, "the circle leaves the workspace at point"),
        (("square", "--center", "0.2", "0", "0.05", "--size", "-1"), 2, "size must be a positive number"),
        (
            ("line", "--center", "0.2", "0", "0.05", "--size", "0.05", "--speed", "0"),
            2,
            "tool speed must be a positive number",
        ),
        (("polyline", "--center", "0.2", "0", "0.05", "--size", "0.05"), 2, "a polyline needs its FILE"),
    ],
)
def test_a_drawing_that_cannot_be_done_is_one_line_and_nothing_moves(run, tmp_path, args, code, words):
    r = run("draw", *args)
    assert r.returncode == code, (r.returncode, r.stderr)
    assert words in r.stderr and r.stderr.count("\n") == 1
    assert not (tmp_path / "sim-omx.json").exists()
