"""Pictures (matplotlib, Agg): the content is checked in pixels, not only that a file appeared.

Where a test looks for the tool it maps fk's tool point through the returned figure's own axes
transforms to a pixel of the written file and checks that pixel has the tool marker's colour.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
import time

import numpy as np
import pytest
from matplotlib.colors import to_rgb
from PIL import Image

import robokin
from robokin.viz import animate, plot_joints, plot_pose, plot_workspace, workspace_map
from robokin.viz.figure import IGNORING_COLOR, TOOL_COLOR, WITHIN_COLOR

pytestmark = pytest.mark.slow

EXE = [sys.executable, "-m", "robokin"]
TOOL_RGB = np.array(to_rgb(TOOL_COLOR)) * 255


def rgb(path: os.PathLike[str] | str) -> np.ndarray:
    return np.asarray(Image.open(path).convert("RGB")).astype(int)


def pixel_of(fig, ax, x: float, y: float) -> tuple[int, int]:
    """Column and row, in the written file, of data point (x, y) of 2D axes ``ax``."""
    px, py = ax.transData.transform((x, y))
    height = fig.get_size_inches()[1] * fig.dpi
    return round(px), round(height - py)


def near_colour(img: np.ndarray, col: int, row: int, colour: np.ndarray, tol: float = 40.0, r: int = 1) -> bool:
    patch = img[row - r : row + r + 1, col - r : col + r + 1].reshape(-1, 3)
    return bool(np.any(np.linalg.norm(patch - colour, axis=1) < tol))


def non_background(img: np.ndarray) -> float:
    return float(np.mean(np.any(img < 245, axis=2)))


def axes_named(fig, name: str):
    return next(a for a in fig.axes if a.get_label() == name)


def test_import_robokin_and_fk_never_load_matplotlib_or_viser():
    code = (
        "import sys, robokin, robokin.cli.main as m; m.main(['fk', '0', '0', '0', '0', '--json']); "
        "import robokin.viz; "
        "print(sorted(k for k in ('matplotlib', 'viser', 'PIL', 'playwright') if k in sys.modules))"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip().splitlines()[-1] == "[]"


def test_pose_picture_draws_the_tool_where_fk_puts_it_in_every_view(omx, tmp_path):
    q = [0.6, -0.5, 0.7, 0.4]
    path = tmp_path / "pose.png"
    t0 = time.perf_counter()
    fig = plot_pose(omx, q, path)
    print(f"pose picture written in {time.perf_counter() - t0:.2f} s")
    img = rgb(path)
    assert img.shape == (620, 1200, 3)
    assert 0.05 < non_background(img) < 0.6
    tool = omx.fk(q)[:3, 3]
    for name, (h, v) in (("side", (0, 2)), ("top", (0, 1))):
        col, row = pixel_of(fig, axes_named(fig, name), tool[h], tool[v])
        assert near_colour(img, col, row, TOOL_RGB), (name, img[row, col])
    # the 3D view: project the tool point with the axes' own projection
    from mpl_toolkits.mplot3d import proj3d

    ax3 = axes_named(fig, "3d")
    x2, y2, _ = proj3d.proj_transform(*tool, ax3.get_proj())
    px, py = ax3.transData.transform((x2, y2))
    col, row = round(px), round(620 - py)
    assert near_colour(img, col, row, TOOL_RGB, r=2), img[row, col]
    # every frame is named: base, each joint, the tool
    texts = {t.get_text() for t in ax3.texts}
    assert {"0: base", "1: joint1", "4: joint4", "5: tool"} <= texts
    # frame axes in red, green and blue are drawn
    for c in ("#d62728", "#2ca02c", "#1f5fd6"):
        assert np.any(np.linalg.norm(img - np.array(to_rgb(c)) * 255, axis=2) < 30), c


def test_pose_picture_of_a_six_joint_arm(ur5e, tmp_path):
    q = [0.3, -1.2, 1.3, -0.5, 1.2, 0.0]
    fig = plot_pose(ur5e, q, tmp_path / "ur.png", dpi=80)
    img = rgb(tmp_path / "ur.png")
    assert img.shape == (496, 960, 3)
    tool = ur5e.fk(q)[:3, 3]
    col, row = pixel_of(fig, axes_named(fig, "side"), tool[0], tool[2])
    assert near_colour(img, col, row, TOOL_RGB)


def test_pictures_refuse_bad_input_in_one_sentence(omx, tmp_path):
    with pytest.raises(robokin.InputError, match="expected 4 joint values"):
        plot_pose(omx, [0, 0, 0])
    with pytest.raises(robokin.InputError, match="does not exist"):
        plot_pose(omx, [0, 0, 0, 0], tmp_path / "no" / "pose.png")
    with pytest.raises(robokin.InputError, match=r"must end in \.png"):
        plot_pose(omx, [0, 0, 0, 0], tmp_path / "pose.txt")
    with pytest.raises(robokin.InputError, match="at least 1000"):
        workspace_map(omx, samples=10)
    t = np.linspace(0, 1, 5)
    with pytest.raises(robokin.InputError, match="increase strictly"):
        animate(omx, t[::-1], np.zeros((5, 4)), tmp_path / "m.gif")
    with pytest.raises(robokin.InputError, match=r"shape \(5, 4\)"):
        plot_joints(omx, t, np.zeros((4, 4)))
    with pytest.raises(robokin.InputError, match=r"\.gif"):
        animate(omx, t, np.zeros((5, 4)), tmp_path / "m.png")


def test_workspace_at_a_pitch_matches_the_geometry_and_the_ik(omx, tmp_path):
    """Pointing down, the region ignoring limits is a spherical shell around joint 2's axis point
    shifted down by the last link: its volume is 4/3 pi (Ro^3 - Ri^3), Ro = L2 + L3, Ri = |L2 - L3|;
    and each cell agrees with robot.ik at the cell's centre."""
    arm = omx.planar
    ws = workspace_map(omx, pitch=math.pi / 2, samples=300_000, collisions=False)
    Ro, Ri = arm.L2 + arm.L3, abs(arm.L2 - arm.L3)
    assert ws.volume_ignoring == pytest.approx(4 / 3 * math.pi * (Ro**3 - Ri**3), rel=0.02)
    assert 0.0 < ws.volume < ws.volume_ignoring
    assert ws.max_reach_ignoring == pytest.approx(Ro, abs=2 * ws.cell)
    assert ws.max_reach <= ws.max_reach_ignoring + 1e-12
    assert ws.samples >= 300_000
    # cells against the IK at their centres (the side view is the x-z plane through joint 1's axis)
    rng = np.random.default_rng(1)
    left, right, bottom, top = ws.side_extent
    rows, cols = ws.side.shape
    agree = 0
    n = 400
    for _ in range(n):
        i, j = int(rng.integers(rows)), int(rng.integers(cols))
        x = left + (j + 0.5) * (right - left) / cols
        z = bottom + (i + 0.5) * (top - bottom) / rows
        r = omx.ik([x, 0.0, z], math.pi / 2)
        code = 2 if r.best is not None else (1 if r.solutions else 0)
        agree += code == ws.side[i, j]
    assert agree >= 0.97 * n  # only cells cut by a boundary may differ


def test_workspace_picture_shows_both_colours_and_the_numbers(omx, tmp_path):
    path = tmp_path / "ws.png"
    t0 = time.perf_counter()
    fig = plot_workspace(omx, path, samples=400_000)
    print(f"workspace picture (400k IK targets, every pitch) written in {time.perf_counter() - t0:.2f} s")
    ws = fig.robokin_workspace
    img = rgb(path)
    assert img.shape == (640, 1200, 3)
    within, ignoring = np.array(to_rgb(WITHIN_COLOR)) * 255, np.array(to_rgb(IGNORING_COLOR)) * 255
    assert np.mean(np.linalg.norm(img - within, axis=2) < 20) > 0.05
    assert np.mean(np.linalg.norm(img - ignoring, axis=2) < 20) > 0.002
    # a point the arm reaches within limits (its home tool point) is drawn in the "within" colour
    tool = omx.fk(omx.pose("home"))[:3, 3]
    ax = axes_named(fig, "top")
    col, row = pixel_of(fig, ax, tool[0] + 0.03, tool[1] + 0.03)
    assert near_colour(img, col, row, within, tol=20)
    # below the base, with the tool pointing anywhere, only limit-breaking solutions exist
    ax = axes_named(fig, "side")
    col, row = pixel_of(fig, ax, 0.012, -0.27)
    assert near_colour(img, col, row, ignoring, tol=20)
    text = " ".join(t.get_text() for t in fig.texts)
    assert "max reach" in text and "volume" in text and f"{ws.samples:,}" in text


def test_workspace_of_an_arm_without_closed_form_samples_fk(ur5e):
    ws = workspace_map(ur5e, samples=30_000, seed=3)
    assert ws.method.startswith("FK")
    reach = 0.425 + 0.3922 + 0.1333 + 0.0996  # a bound: the UR5e's horizontal link lengths
    assert 0.8 * reach < ws.max_reach < reach + 0.1
    assert ws.volume > 0.0 and set(np.unique(ws.side)) <= {0, 1, 2, 3}
    with pytest.raises(robokin.RobokinError, match="no closed-form IK"):
        workspace_map(ur5e, pitch=0.0)


def quintic(a, b, duration, rate):
    t = np.linspace(0.0, duration, int(duration * rate) + 1)
    s = t / duration
    s = 10 * s**3 - 15 * s**4 + 6 * s**5
    return t, a + (b - a) * s[:, None]


def test_animate_writes_a_gif_whose_frames_follow_the_move(omx, tmp_path):
    a, b = omx.pose("home"), np.array([1.2, 0.3, -0.4, 0.9])
    t, q = quintic(a, b, 1.5, 100)
    path = tmp_path / "move.gif"
    t0 = time.perf_counter()
    fig = animate(omx, t, q, path, fps=10)
    print(f"GIF ({fig.robokin_frames} frames) written in {time.perf_counter() - t0:.2f} s")
    assert fig.robokin_frames == 16
    assert path.stat().st_size < 1_000_000
    gif = Image.open(path)
    assert gif.n_frames == 16 and gif.size == (720, 368)
    assert gif.info["duration"] == 100 and gif.info.get("loop") == 0
    frames = []
    for k in (0, gif.n_frames - 1):
        gif.seek(k)
        frames.append(np.asarray(gif.convert("RGB")).astype(int))
    first, last = frames
    assert np.mean(np.any(first != last, axis=2)) > 0.002  # the arm moved
    for img, qq in ((first, a), (last, b)):
        tool = omx.fk(qq)[:3, 3]
        for name, (h, v) in (("side", (0, 2)), ("top", (0, 1))):
            col, row = pixel_of(fig, axes_named(fig, name), tool[h], tool[v])
            assert near_colour(img, col, row, TOOL_RGB, tol=45), (name, img[row, col])


def test_plot_joints_draws_each_joint_with_its_limits(omx, tmp_path):
    a, b = omx.pose("home"), np.array([1.2, 0.3, -0.4, 0.9])
    t, q = quintic(a, b, 2.0, 50)
    path = tmp_path / "joints.png"
    t0 = time.perf_counter()
    fig = plot_joints(omx, t, q, path)
    print(f"joint plot written in {time.perf_counter() - t0:.2f} s")
    img = rgb(path)
    assert img.shape == (round((1.9 * 4 + 1.3) * 100), 1100, 3)
    assert non_background(img) > 0.05
    for j in omx.chain.joints:
        ax = axes_named(fig, f"q:{j.name}")
        lines = {ln.get_gid(): ln for ln in ax.get_lines()}
        np.testing.assert_allclose(lines[f"limit:{j.name}:lower"].get_ydata(), math.degrees(j.lower))
        np.testing.assert_allclose(lines[f"limit:{j.name}:upper"].get_ydata(), math.degrees(j.upper))
        k = omx.joint_names.index(j.name)
        np.testing.assert_allclose(lines[f"q:{j.name}"].get_ydata(), np.degrees(q[:, k]))
        vx = axes_named(fig, f"qd:{j.name}")
        vlines = {ln.get_gid(): ln for ln in vx.get_lines()}
        np.testing.assert_allclose(vlines[f"vlimit:{j.name}:upper"].get_ydata(), math.degrees(j.velocity))
        # velocities by finite differences match the quintic's derivative (30 (b - a) s^2 (1 - s)^2 / T)
        s = t / 2.0
        exact = np.degrees((b[k] - a[k]) * 30 * s**2 * (1 - s) ** 2 / 2.0)
        np.testing.assert_allclose(vlines[f"qd:{j.name}"].get_ydata(), exact, atol=0.02 * max(np.abs(exact).max(), 1))
        # the curve is drawn where the data says: sample the middle of the move
        col, row = pixel_of(fig, ax, t[50] - t[0], math.degrees(q[50, k]))
        assert near_colour(img, col, row, np.array(to_rgb("#1f77b4")) * 255, tol=60, r=2)
    # qd given: plotted as given
    fig = plot_joints(omx, t, q, qd=np.ones_like(q), degrees=False)
    ln = next(x for x in axes_named(fig, "qd:joint2").get_lines() if x.get_gid() == "qd:joint2")
    np.testing.assert_allclose(ln.get_ydata(), 1.0)


def run(*args: str) -> subprocess.CompletedProcess[str]:
    env = dict(os.environ, COLUMNS="120")
    env.pop("ROBOKIN_DEBUG", None)
    return subprocess.run([*EXE, *args], capture_output=True, text=True, timeout=120, env=env)


def test_cli_plot_and_workspace_write_pictures_and_fail_in_one_line(tmp_path):
    r = run("plot", "0", "-60", "60", "0", "--deg", "-o", str(tmp_path / "p.png"))
    assert r.returncode == 0, r.stderr
    assert "wrote" in r.stdout and rgb(tmp_path / "p.png").shape == (620, 1200, 3)
    r = run("workspace", "-o", str(tmp_path / "w.png"), "--pitch", "90", "--deg", "--samples", "50000")
    assert r.returncode == 0, r.stderr
    assert "max reach" in r.stdout and "50," in r.stdout
    assert rgb(tmp_path / "w.png").shape == (640, 1200, 3)
    for args, code, words in (
        (("plot", "0", "0", "0", "-o", str(tmp_path / "x.png")), 2, "expected 4 values"),
        (("plot", "0", "0", "0", "0", "-o", str(tmp_path / "nope" / "x.png")), 2, "does not exist"),
        (("plot", "0", "0", "0", "0"), 2, "-o/--output"),
        (("workspace", "-o", str(tmp_path / "w.png"), "--samples", "1e9"), 2, "--samples"),
        (("--robot", "ur5e", "workspace", "-o", str(tmp_path / "w.png"), "--pitch", "0"), 8, "no closed-form IK"),
    ):
        r = run(*args)
        assert r.returncode == code, (args, r.stderr)
        assert r.stderr.count("\n") == 1 and words in r.stderr, r.stderr
