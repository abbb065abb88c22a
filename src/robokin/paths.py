"""Where robokin keeps what outlives one command: the simulator's state files and the lock files.

The state directory is ``$ROBOKIN_STATE_DIR`` when set, else ``$XDG_STATE_HOME/robokin``, else
``~/.local/state/robokin``. In it:

- ``sim-ROBOT.json``: where the simulated arm of robot ``ROBOT`` rests (:func:`state_path`; the
  format is :mod:`robokin.backends.state`'s), and ``sim-ROBOT.lock`` next to it
  (:func:`robokin.locking.sim_lock`);
- ``locks/``: the locks of serial ports and ROS controllers (:func:`lock_dir`).

A bottom-level module: the locks (core) and the simulator (a backend) both find their files here.
Nothing is created here; the writers create the directories they need.
"""

from __future__ import annotations

import os
import re
from pathlib import Path


def state_dir() -> Path:
    """The directory robokin keeps its state in (not created here)."""
    env = os.environ.get("ROBOKIN_STATE_DIR")
    if env:
        return Path(env).expanduser()
    xdg = os.environ.get("XDG_STATE_HOME")
    base = Path(xdg).expanduser() if xdg else Path.home() / ".local" / "state"
    return base / "robokin"


def state_path(robot_name: str, directory: Path | None = None) -> Path:
    """The simulator's state file of ``robot_name`` in ``directory`` (default :func:`state_dir`);
    unsafe characters of the name become ``_``."""
    safe = re.sub(r"[^A-Za-z0-9_.-]", "_", robot_name) or "robot"
    return (directory if directory is not None else state_dir()) / f"sim-{safe}.json"


def lock_dir() -> Path:
    """The directory of the locks of serial ports and ROS controllers (not created here)."""
    return state_dir() / "locks"


__all__ = ["lock_dir", "state_dir", "state_path"]
