"""Where the simulated arm is between two ``robokin`` commands: one small JSON file per robot.

The directory is ``$ROBOKIN_STATE_DIR`` when set, else ``$XDG_STATE_HOME/robokin``, else
``~/.local/state/robokin``. The file of robot ``omx`` is ``sim-omx.json``::

    {"format": 1, "robot": "omx", "joints": ["joint1", ...], "q": [...], "gripper": 0.0}

It is written atomically (a temporary file in the same directory, then ``os.replace``), so a
reader never sees half a file; when two commands run at once the last one to finish wins.
"""

from __future__ import annotations

import json
import os
import re
import tempfile
from pathlib import Path
from typing import NamedTuple

from robokin.errors import BackendError

FORMAT = 1


class SimState(NamedTuple):
    """The persisted state of one simulated robot (joint values in rad or m, gripper in m)."""

    robot: str
    joints: tuple[str, ...]
    q: tuple[float, ...]
    gripper: float | None


def state_dir() -> Path:
    """The directory robokin keeps the simulator's state in (not created here)."""
    env = os.environ.get("ROBOKIN_STATE_DIR")
    if env:
        return Path(env).expanduser()
    xdg = os.environ.get("XDG_STATE_HOME")
    base = Path(xdg).expanduser() if xdg else Path.home() / ".local" / "state"
    return base / "robokin"


def state_path(robot_name: str, directory: Path | None = None) -> Path:
    """The state file of ``robot_name`` (unsafe characters become ``_``)."""
    safe = re.sub(r"[^A-Za-z0-9_.-]", "_", robot_name) or "robot"
    return (directory if directory is not None else state_dir()) / f"sim-{safe}.json"


def load_state(path: Path) -> SimState | None:
    """The state in ``path``, or None when there is none yet; BackendError if it is unreadable."""
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        return None
    except OSError as e:
        raise BackendError(f"cannot read the simulator state {path}: {e.strerror}") from None
    try:
        data = json.loads(text)
        if data.get("format") != FORMAT:
            raise ValueError("unknown format")
        gripper = data.get("gripper")
        return SimState(
            str(data["robot"]),
            tuple(str(j) for j in data["joints"]),
            tuple(float(v) for v in data["q"]),
            None if gripper is None else float(gripper),
        )
    except (ValueError, KeyError, TypeError, AttributeError):
        raise BackendError(
            f"the simulator state {path} is not a robokin state file; run `robokin sim reset` to start over"
        ) from None


def save_state(path: Path, state: SimState) -> None:
    """Write ``state`` to ``path`` atomically, creating the directory if needed."""
    data = {
        "format": FORMAT,
        "robot": state.robot,
        "joints": list(state.joints),
        "q": list(state.q),
        "gripper": state.gripper,
    }
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=path.name + ".", suffix=".tmp", dir=path.parent)
        try:
            with os.fdopen(fd, "w", encoding="utf-8") as f:
                json.dump(data, f, indent=1)
                f.write("\n")
            os.replace(tmp, path)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
    except OSError as e:
        raise BackendError(f"cannot write the simulator state {path}: {e.strerror}") from None


def clear_state(path: Path) -> bool:
    """Delete ``path``; True when there was a state to delete."""
    try:
        path.unlink()
    except FileNotFoundError:
        return False
    except OSError as e:
        raise BackendError(f"cannot delete the simulator state {path}: {e.strerror}") from None
    return True
