"""What the command-line tests share: ``run``, the ``robokin`` command in a fresh process."""

from __future__ import annotations

import os
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import pytest

#: the ``robokin`` command, from this interpreter
EXE = [sys.executable, "-m", "robokin"]


@pytest.fixture
def run(tmp_path: Path) -> Callable[..., subprocess.CompletedProcess[str]]:
    """``run(*args)``: ``robokin ARGS`` in ``tmp_path`` with its own simulator state there
    (``run.state_file``), wide output and no debug tracebacks. A test file may define its own."""
    env = dict(os.environ, COLUMNS="200", ROBOKIN_STATE_DIR=str(tmp_path))
    env.pop("ROBOKIN_DEBUG", None)

    def go(*args: str) -> subprocess.CompletedProcess[str]:
        return subprocess.run([*EXE, *args], capture_output=True, text=True, timeout=120, env=env, cwd=tmp_path)

    go.state_file = tmp_path / "sim-omx.json"  # type: ignore[attr-defined]
    return go
