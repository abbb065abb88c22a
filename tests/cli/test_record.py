"""Issue 16 on the command line: ``--record FILE.gif|.mp4`` films the simulated run, ``--plot`` on the
simulator draws measured against planned joints with the torques; both are refused, before anything
moves, where they cannot be honoured."""

from __future__ import annotations

import os
import re
import subprocess
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from tests.cli.conftest import EXE

Run = Callable[..., subprocess.CompletedProcess[str]]
RECORDED = re.compile(r"^recorded (\d+) frames? to (\S+)$", re.M)


def _frames(out: str, name: str) -> int:
    m = RECORDED.search(out)
    assert m is not None, out
    assert m.group(2) == name
    return int(m.group(1))


def _gif_duration_ms(path: Path) -> int:
    from PIL import Image

    with Image.open(path) as im:
        total = 0
        for k in range(im.n_frames):
            im.seek(k)
            total += int(im.info["duration"])
        assert im.size == (640, 480)
    return total


def test_move_records_a_gif_of_the_run(run: Run, tmp_path: Path) -> None:
    r = run("move", "0.2", "0", "0.1", "90", "--deg", "--record", "m.gif")
    assert r.returncode == 0, r.stderr
    n = _frames(r.stdout, "m.gif")
    duration = float(re.search(r"joint move of ([\d.]+) s", r.stdout).group(1))  # type: ignore[union-attr]
    assert n >= duration * 30  # the move, then its settling, at 30 frames a second of simulated time
    assert _gif_duration_ms(tmp_path / "m.gif") == 10 * round(n * 100 / 30)
    assert r.stderr == ""


def test_joints_records_an_mp4_and_plots_measured_against_planned(run: Run, tmp_path: Path) -> None:
    import imageio.v2 as imageio

    r = run("joints", "30", "-20", "40", "10", "--deg", "--record", "j.mp4", "--plot", "j.png")
    assert r.returncode == 0, r.stderr
    n = _frames(r.stdout, "j.mp4")
    reader = imageio.get_reader(tmp_path / "j.mp4", format="FFMPEG")
    try:
        frames = [np.asarray(f) for f in reader]
    finally:
        reader.close()
    assert len(frames) == n and frames[0].shape == (480, 640, 3)
    assert np.mean(np.abs(frames[0].astype(int) - frames[-1].astype(int))) > 1.0  # the arm moved
    assert "measured against planned" in r.stdout
    assert (tmp_path / "j.png").stat().st_size > 20_000


def test_home_records_with_json_on_stderr(run: Run, tmp_path: Path) -> None:
    assert run("joints", "20", "-30", "30", "0", "--deg").returncode == 0
    r = run("home", "--json", "--record", "h.gif")
    assert r.returncode == 0, r.stderr
    assert r.stdout.lstrip().startswith("{")  # stdout stays JSON
    assert _frames(r.stderr, "h.gif") > 10 and (tmp_path / "h.gif").exists()


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (
            ["--record", "m.gif", "--backend", "dynamixel"],
            "--record renders the simulator's run; it needs --backend sim",
        ),
        (["--record", "m.avi"], "a recording is a .gif or an .mp4 file"),
        (["--record", "nowhere/m.gif"], "the folder 'nowhere' does not exist"),
    ],
)
def test_a_record_that_cannot_be_written_is_refused_before_anything_moves(
    run: Run, tmp_path: Path, args: list[str], message: str
) -> None:
    r = run("joints", "30", "-20", "40", "10", "--deg", *args)
    assert r.returncode == 2
    assert message in r.stderr and len(r.stderr.strip().splitlines()) == 1
    assert "Traceback" not in r.stderr
    assert not run.state_file.exists()  # type: ignore[attr-defined]  # nothing moved, nothing was saved
    assert not list(tmp_path.glob("*.gif")) and not list(tmp_path.glob("*.avi"))


def test_a_machine_that_cannot_render_says_what_to_install(tmp_path: Path) -> None:
    """MUJOCO_GL=glfw with no display: one sentence, the backend error's exit code, the arm still."""
    env = dict(os.environ, COLUMNS="200", ROBOKIN_STATE_DIR=str(tmp_path), MUJOCO_GL="glfw")
    for name in ("DISPLAY", "WAYLAND_DISPLAY", "ROBOKIN_DEBUG"):
        env.pop(name, None)
    r = subprocess.run(
        [*EXE, "joints", "30", "-20", "40", "10", "--deg", "--record", "m.gif"],
        capture_output=True,
        text=True,
        timeout=120,
        env=env,
        cwd=tmp_path,
    )
    assert r.returncode == 6, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "cannot render the simulator offscreen with MUJOCO_GL=glfw" in lines[0]
    assert "MUJOCO_GL=egl" in lines[0] and "libegl" in lines[0]
    assert "move of" not in r.stdout  # refused before the move started
    assert not (tmp_path / "m.gif").exists()


def test_preview_and_dry_run_have_no_run_to_record(run: Run, tmp_path: Path) -> None:
    r = run(
        "draw", "circle", "--center", "0.2", "0", "0.05", "--size", "0.04", "--preview", "c.png", "--record", "d.gif"
    )
    assert r.returncode == 2 and "--preview" in r.stderr and "--record" in r.stderr
    (tmp_path / "t.yaml").write_text("robot: omx\nwaypoints:\n  - q: [0, -1, 1, 0]\n")
    r = run("replay", "t.yaml", "--dry-run", "--record", "r.gif")
    assert r.returncode == 2 and "--dry-run" in r.stderr
    assert not list(tmp_path.glob("*.gif"))


def test_draw_records_the_approach_and_the_stroke(run: Run, tmp_path: Path) -> None:
    r = run("draw", "line", "--center", "0.2", "0", "0.05", "--size", "0.03", "--record", "d.gif")
    assert r.returncode == 0, r.stderr
    n = _frames(r.stdout, "d.gif")
    assert n > 30 and _gif_duration_ms(tmp_path / "d.gif") == 10 * round(n * 100 / 30)


@pytest.mark.slow
def test_pick_place_records_the_cube_being_carried(run: Run, tmp_path: Path) -> None:
    r = run("demo", "pick-place", "--from", "0.2", "0.05", "--to", "0.2", "-0.05", "--record", "p.mp4")
    assert r.returncode == 0, r.stderr
    assert _frames(r.stdout, "p.mp4") > 100 and (tmp_path / "p.mp4").stat().st_size > 10_000
