"""Every script in examples/ runs against the simulator, each in its own state directory."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"

EXPECTED = {
    "first_move.py": [
        "servos hold: [",
        "tool at: [0.19",
        "refused: target (0.6000, 0.0000, 0.1000) m is",
        "completed: True",
    ],
    "draw_heart.py": ["mm of path in", "tracking error ", "the servos' predicted sag "],
    "pick_and_place.py": ["success"],
    "teach_and_replay.py": ["taught 3 waypoints", "smooth", "joints at the end: [-0.524 -0.349  0.698  0.175]"],
}


def test_every_example_is_tested():
    assert sorted(p.name for p in EXAMPLES.glob("*.py")) == sorted(EXPECTED)


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_the_example_runs_on_the_simulator(name, tmp_path):
    env = dict(os.environ, ROBOKIN_STATE_DIR=str(tmp_path))
    r = subprocess.run(
        [sys.executable, str(EXAMPLES / name)], capture_output=True, text=True, timeout=60, env=env, cwd=tmp_path
    )
    assert r.returncode == 0, r.stderr
    for words in EXPECTED[name]:
        assert words in r.stdout, (words, r.stdout)


def test_the_heart_example_can_only_preview(tmp_path):
    env = dict(os.environ, ROBOKIN_STATE_DIR=str(tmp_path))
    r = subprocess.run(
        [sys.executable, str(EXAMPLES / "draw_heart.py"), "heart.png"],
        capture_output=True,
        text=True,
        timeout=60,
        env=env,
        cwd=tmp_path,
    )
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "heart.png").stat().st_size > 10_000
    assert not (tmp_path / "sim-omx.json").exists()
