"""`robokin move --gif/--plot`: pictures of the planned move, written before anything moves."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

pytestmark = pytest.mark.slow


def robokin_cli(*args: str, state: Path) -> subprocess.CompletedProcess[str]:
    env = dict(os.environ, ROBOKIN_STATE_DIR=str(state))
    return subprocess.run(
        [sys.executable, "-m", "robokin", *args], capture_output=True, text=True, timeout=120, env=env
    )


def test_move_writes_an_animation_and_a_joint_plot_of_the_planned_move(tmp_path: Path) -> None:
    gif, png = tmp_path / "move.gif", tmp_path / "joints.png"
    r = robokin_cli("move", "0.2", "0", "0.1", "90", "--deg", "--gif", str(gif), "--plot", str(png), state=tmp_path)
    assert r.returncode == 0, r.stderr
    with Image.open(gif) as im:
        assert im.n_frames > 10  # one frame per 1/20 s of a ~1.2 s move
        assert im.size[0] > 200 and im.size[1] > 150
    with Image.open(png) as im:
        dark = int((np.asarray(im.convert("L")) < 200).sum())
        assert im.size[0] > 300 and dark > 1000  # lines were drawn


def test_a_bad_picture_path_is_refused_before_the_arm_moves(tmp_path: Path) -> None:
    assert robokin_cli("joints", "0.3", "-1", "1", "0", state=tmp_path).returncode == 0
    state = tmp_path / "sim-omx.json"
    before = state.read_bytes()
    r = robokin_cli("move", "0.2", "0", "0.1", "90", "--deg", "--gif", "/nonexistent/m.gif", state=tmp_path)
    assert r.returncode == 2 and "does not exist" in r.stderr and r.stderr.count("\n") == 1
    assert state.read_bytes() == before
