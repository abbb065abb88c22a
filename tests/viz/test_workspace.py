"""``robokin workspace`` with collisions: the cells within limits split into clear (3) and only in
collision (2), checked against the library's own collision check and IK, not against stored maps.

Every map here is small (a coarse grid) so that the file runs in a minute or two; the checks are
of properties that hold at any resolution.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys

import numpy as np
import pytest

import robokin
from robokin.collision.check import check_configuration, in_collision
from robokin.scene import Scene
from robokin.shapes import Shape
from robokin.viz.workspace import PITCH_STEPS, WorkspaceMap, workspace_map

pytestmark = pytest.mark.slow

EXE = [sys.executable, "-m", "robokin"]
SAMPLES = 40_000  # closed form: about 440 cells in the arm's plane x 90 pitches
#: the test obstacle's radius (m): larger than the open gripper's gap, which a smaller ball may sit in
BALL = 0.05
PITCHES = np.linspace(-math.pi, math.pi, PITCH_STEPS, endpoint=False)


def sphere(name: str, xyz: tuple[float, float, float], radius: float) -> Shape:
    T = np.eye(4)
    T[:3, 3] = xyz
    return Shape("sphere", np.array([radius, 0.0, 0.0]), T, "world", name, "a test obstacle")


@pytest.fixture(scope="module")
def maps(omx: robokin.Robot) -> dict[str, WorkspaceMap]:
    front = Scene().with_obstacles(sphere("ball", (0.2, 0.0, 0.1), BALL))
    left = Scene().with_obstacles(sphere("ball", (0.0, 0.2, 0.1), BALL))
    return {
        "table": workspace_map(omx, samples=SAMPLES),
        "no table": workspace_map(omx.with_scene(Scene().without_table()), samples=SAMPLES),
        "unchecked": workspace_map(omx, samples=SAMPLES, collisions=False),
        "ball in front": workspace_map(omx.with_scene(front), samples=SAMPLES),
        "ball to the left": workspace_map(omx.with_scene(left), samples=SAMPLES),
    }


def centres(ws: WorkspaceMap) -> tuple[np.ndarray, np.ndarray]:
    """The side view's cell centres: horizontal (world x for the OMX) and z, each (rows, cols)."""
    left, right, bottom, top = ws.side_extent
    rows, cols = ws.side.shape
    x = left + (np.arange(cols) + 0.5) * (right - left) / cols
    z = bottom + (np.arange(rows) + 0.5) * (top - bottom) / rows
    return np.meshgrid(x, z)


def test_the_codes_keep_their_order_and_the_unchecked_map_is_the_old_one(maps):
    ws, old = maps["table"], maps["unchecked"]
    assert set(np.unique(ws.side)) == {0, 1, 2, 3} and set(np.unique(old.side)) <= {0, 1, 2}
    assert ws.checked and not old.checked and math.isnan(old.volume_clear)
    # the collision check only splits the cells within limits
    np.testing.assert_array_equal(ws.side >= 2, old.side == 2)
    np.testing.assert_array_equal(ws.top >= 2, old.top == 2)
    np.testing.assert_array_equal(ws.side == 1, old.side == 1)
    assert ws.volume == old.volume and 0.0 < ws.volume_clear < ws.volume
    assert "clear of collisions" in ws.summary() and "collisions not checked" in old.summary()


def test_a_target_below_the_table_is_never_clear_with_the_table(maps):
    ws = maps["table"]
    _, z = centres(ws)
    assert np.any((z < 0.0) & (ws.side == 2))  # there are such cells within limits ...
    assert not np.any((z < 0.0) & (ws.side == 3))  # ... and none is clear
    # without the table, much of that region is clear
    assert np.any((z < 0.0) & (maps["no table"].side == 3))


def test_without_the_table_the_clear_set_only_grows(maps):
    on, off = maps["table"], maps["no table"]
    assert np.all(off.side[on.side == 3] == 3)
    assert np.all(off.top[on.top == 3] == 3)
    assert off.volume_clear > on.volume_clear
    assert off.volume == on.volume
    assert "no table" in off.collisions and "the table" in on.collisions


def test_clear_cells_carry_a_solution_that_reaches_them_within_limits_and_clear(omx, maps):
    """The configuration the map found for a clear cell: its tool point is the cell's centre, it is
    within every limit, and robokin's own check (check_configuration, in_collision) finds it clear."""
    rng = np.random.default_rng(7)
    for name in ("table", "ball in front"):
        ws = maps[name]
        robot = (
            omx if name == "table" else omx.with_scene(Scene().with_obstacles(sphere("ball", (0.2, 0.0, 0.1), BALL)))
        )
        x, z = centres(ws)
        rows, cols = np.nonzero(ws.side == 3)
        assert not np.isnan(ws.side_solutions[rows, cols]).any()
        assert np.isnan(ws.side_solutions[ws.side != 3]).all()
        pick = rng.choice(len(rows), size=min(25, len(rows)), replace=False)
        Q = ws.side_solutions[rows[pick], cols[pick]]
        np.testing.assert_allclose(
            robot.fk(Q)[:, :3, 3],
            np.stack([x[rows[pick], cols[pick]], np.zeros(len(pick)), z[rows[pick], cols[pick]]], axis=1),
            atol=1e-9,
        )
        for q in Q:
            assert not robot.check_limits(q)
            check_configuration(robot, q)  # raises if it collides
        assert not in_collision(robot, Q).any()


def test_cells_in_collision_have_every_solution_within_limits_in_collision(omx, maps):
    """Every IK solution within limits of the cell's centre, at each of the pitches the map tries,
    is in collision by robokin's in_collision (the check every move passes)."""
    ws = maps["table"]
    x, z = centres(ws)
    rows, cols = np.nonzero(ws.side == 2)
    rng = np.random.default_rng(3)
    pick = rng.choice(len(rows), size=min(12, len(rows)), replace=False)
    below = 0
    for i, j in zip(rows[pick], cols[pick], strict=True):
        target = np.tile([x[i, j], 0.0, z[i, j]], (len(PITCHES), 1))
        b = omx.ik_batch(target, PITCHES)
        Q = b.q[b.within_limits]
        assert len(Q) > 0, (x[i, j], z[i, j])
        assert in_collision(omx, Q).all(), (x[i, j], z[i, j])
        below += z[i, j] < 0.0
    # and the cells in collision above the table are not all of that kind either
    up = np.nonzero((ws.side == 2) & (z > 0.01))
    assert len(up[0]) > 0  # the arm folded into its own base


def test_an_obstacle_removes_the_cells_around_it_in_its_direction_only(omx, maps):
    base, front, left = maps["table"], maps["ball in front"], maps["ball to the left"]
    x, z = centres(base)
    near = np.hypot(x - 0.2, z - 0.1) < 0.03  # well inside the ball, in the side view's plane
    assert np.all(base.side[near] == 3)
    assert not np.any(front.side[near] == 3)
    # the obstacle only removes cells: what is clear with it is clear without it
    assert np.all(base.side[front.side == 3] == 3)
    assert front.volume_clear < base.volume_clear
    # the same ball a quarter turn away leaves the side view's plane as it was, not the volume
    np.testing.assert_array_equal(left.side, base.side)
    assert left.volume_clear < base.volume_clear
    assert left.volume_clear == pytest.approx(front.volume_clear, rel=0.05)
    assert "ball" in front.collisions and front.yaw_directions > 0


def test_the_clearance_margin_counts(omx):
    wide = workspace_map(omx.with_scene(Scene().with_margin(0.03)), samples=20_000)
    narrow = workspace_map(omx.with_scene(Scene().with_margin(0.0)), samples=20_000)
    assert np.all(narrow.side[wide.side == 3] == 3)
    assert wide.volume_clear < narrow.volume_clear
    assert "margin 30 mm" in wide.collisions


def test_the_fk_path_checks_collisions_too(ur5e):
    ws = workspace_map(ur5e, samples=20_000, seed=2)
    off = workspace_map(ur5e.with_scene(Scene().without_table()), samples=20_000, seed=2)
    assert ws.method.startswith("FK") and set(np.unique(ws.side)) <= {0, 1, 2, 3}
    assert np.any(ws.side == 3) and np.any(ws.side == 2)
    assert np.all(off.side[ws.side == 3] == 3)
    assert 0.0 < ws.volume_clear < off.volume_clear <= ws.volume + 1e-12
    rows, cols = np.nonzero(ws.side == 3)
    Q = ws.side_solutions[rows[:20], cols[:20]]
    assert not np.isnan(Q).any() and not in_collision(ur5e, Q).any()
    # the solution lands in its cell (the side view folds every direction onto r >= 0)
    p = ur5e.fk(Q)[:, :3, 3]
    b = ur5e.chain.base[:3, 3]
    r, z = np.hypot(p[:, 0] - b[0], p[:, 1] - b[1]), p[:, 2]
    left, right, bottom, top = ws.side_extent
    nrow, ncol = ws.side.shape
    np.testing.assert_array_equal(np.floor((r - left) / (right - left) * ncol).astype(int), cols[:20])
    np.testing.assert_array_equal(np.floor((z - bottom) / (top - bottom) * nrow).astype(int), rows[:20])
    # below the table every sample collides
    _, zc = centres(ws)
    assert not np.any((zc < -ws.cell) & (ws.side == 3))


def test_bad_input_is_one_sentence(omx):
    with pytest.raises(robokin.InputError, match="collisions must be True or False"):
        workspace_map(omx, samples=20_000, collisions="yes")  # type: ignore[arg-type]


def run(*args: str) -> subprocess.CompletedProcess[str]:
    env = dict(os.environ, COLUMNS="120")
    env.pop("ROBOKIN_DEBUG", None)
    return subprocess.run([*EXE, *args], capture_output=True, text=True, timeout=300, env=env)


@pytest.mark.parametrize(
    ("before", "words"),
    [
        ((), "collisions checked: the table (z = 0.0 mm), the arm itself; clearance margin 5 mm"),
        (("--no-table",), "collisions checked: no table, the arm itself"),
        (("--scene", "examples/desk.toml"), "2 obstacles mug, book"),
        (("--clearance", "12"), "clearance margin 12 mm"),
    ],
)
def test_cli_workspace_with_collisions(tmp_path, before, words):
    out = tmp_path / "x.png"
    r = run(*before, "workspace", "-o", str(out), "--samples", "20000")
    assert r.returncode == 0, r.stderr
    assert out.stat().st_size > 10_000
    assert words in r.stdout, r.stdout
    assert "clear of collisions" in r.stdout and "within limits but only in collision" in r.stdout
    assert f"wrote {out}" in r.stdout


def test_cli_workspace_without_the_collision_check_and_bad_input(tmp_path):
    r = run("workspace", "-o", str(tmp_path / "w.png"), "--samples", "20000", "--no-collisions")
    assert r.returncode == 0, r.stderr
    assert "collisions not checked" in r.stdout
    for args, code, words in (
        (("--clearance", "-3", "workspace", "-o", str(tmp_path / "w.png")), 2, "--clearance"),
        (("--clearance", "500", "workspace", "-o", str(tmp_path / "w.png")), 2, "--clearance"),
        (("--scene", str(tmp_path / "none.toml"), "workspace", "-o", str(tmp_path / "w.png")), 5, "none.toml"),
        (("workspace", "-o", str(tmp_path / "w.png"), "--samples", "10"), 2, "--samples"),
    ):
        r = run(*args)
        assert r.returncode == code, (args, r.stderr)
        assert r.stderr.count("\n") == 1 and words in r.stderr, r.stderr


def test_the_picture_shows_the_collision_colour_and_says_what_was_checked(omx, maps, tmp_path):
    from matplotlib.colors import to_rgb
    from PIL import Image

    from robokin.viz import plot_workspace
    from robokin.viz.workspace import COLLISION_COLOR

    path = tmp_path / "ws.png"
    fig = plot_workspace(omx, path, data=maps["table"])
    img = np.asarray(Image.open(path).convert("RGB")).astype(int)
    blocked = np.array(to_rgb(COLLISION_COLOR)) * 255
    assert np.mean(np.linalg.norm(img - blocked, axis=2) < 20) > 0.01
    text = " ".join(t.get_text() for t in fig.texts) + " ".join(
        t.get_text() for g in fig.legends for t in g.get_texts()
    )
    assert "every way there collides" in text and "collisions checked" in text


def test_a_grid_finer_than_the_collision_budget_takes_a_coarser_collision_layer(omx):
    from robokin.viz.workspace import COLLISION_CELLS

    ws = workspace_map(omx, pitch=math.pi / 2, samples=3 * COLLISION_CELLS)
    old = workspace_map(omx, pitch=math.pi / 2, samples=3 * COLLISION_CELLS, collisions=False)
    assert ws.collision_cell > 1.5 * ws.cell
    np.testing.assert_array_equal(ws.side >= 2, old.side == 2)
    _, z = centres(ws)
    assert np.any(ws.side == 3) and not np.any((z < 0.0) & (ws.side == 3))
    assert 0.0 < ws.volume_clear < ws.volume == old.volume
    assert "collision layer on a" in ws.summary()
    # the coarse layer's own map, at the fine map's clear cells, is clear there too
    coarse = workspace_map(omx, pitch=math.pi / 2, samples=COLLISION_CELLS)
    x, z = centres(ws)
    rows, cols = np.nonzero(ws.side == 3)
    ci = np.clip(
        np.floor(
            (z[rows, cols] - coarse.side_extent[2])
            / (coarse.side_extent[3] - coarse.side_extent[2])
            * coarse.side.shape[0]
        ).astype(int),
        0,
        coarse.side.shape[0] - 1,
    )
    cj = np.clip(
        np.floor(
            (x[rows, cols] - coarse.side_extent[0])
            / (coarse.side_extent[1] - coarse.side_extent[0])
            * coarse.side.shape[1]
        ).astype(int),
        0,
        coarse.side.shape[1] - 1,
    )
    assert np.all(coarse.side[ci, cj] == 3)
