"""Where the simulated arm is between two ``robokin`` commands: one small JSON file per robot.

The file of robot ``omx`` is ``sim-omx.json`` in robokin's state directory
(:func:`robokin.paths.state_path`)::

    {"format": 1, "robot": "omx", "joints": ["joint1", ...], "q": [...], "goal": [...], "gripper": 0.0}

``q`` is where the joints are, ``goal`` where their servos were last sent (with the servo model
the arm rests sagged short of it; the next command holds the same goal, so the arm does not sink
a little further at every command). ``goal`` may be missing (files from before it): then it is ``q``.

It is written atomically (a temporary file in the same directory, flushed to disk, then
``os.replace``), so a reader never sees half a file, even when the writer is killed mid-write; a
corrupt file is reported with how to start over. Only one process drives a simulated arm at a time
(:func:`robokin.locking.sim_lock`, taken by the simulator backend when it connects).
"""

from __future__ import annotations

import json
import math
import os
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
    goal: tuple[float, ...] | None = None


def load_state(path: Path) -> SimState | None:
    """The state in ``path``, or None when there is none yet; BackendError if it is unreadable
    or corrupt (not JSON, not this format, joint values that are not finite numbers, one per joint)."""
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        return None
    except OSError as e:
        raise BackendError(f"cannot read the simulator state {path}: {e.strerror}") from None
    try:
        data = json.loads(raw.decode("utf-8"))
        if data.get("format") != FORMAT:
            raise ValueError("unknown format")
        gripper, goal = data.get("gripper"), data.get("goal")
        state = SimState(
            str(data["robot"]),
            tuple(str(j) for j in data["joints"]),
            tuple(float(v) for v in data["q"]),
            None if gripper is None else float(gripper),
            None if goal is None else tuple(float(v) for v in goal),
        )
        for values in (state.q, state.goal):
            if values is not None and (len(values) != len(state.joints) or not all(map(math.isfinite, values))):
                raise ValueError("not one finite value per joint")
        if state.gripper is not None and not math.isfinite(state.gripper):
            raise ValueError("gripper not finite")
        return state
    except (ValueError, KeyError, TypeError, AttributeError, RecursionError):
        raise BackendError(
            f"the simulator state {path} is not a robokin state file (corrupt); run `robokin sim reset` to start over"
        ) from None


def save_state(path: Path, state: SimState) -> None:
    """Write ``state`` to ``path`` atomically, creating the directory if needed."""
    data: dict[str, object] = {
        "format": FORMAT,
        "robot": state.robot,
        "joints": list(state.joints),
        "q": list(state.q),
        "gripper": state.gripper,
    }
    if state.goal is not None:
        data["goal"] = list(state.goal)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=path.name + ".", suffix=".tmp", dir=path.parent)
        try:
            with os.fdopen(fd, "w", encoding="utf-8") as f:
                json.dump(data, f, indent=1, allow_nan=False)
                f.write("\n")
                f.flush()
                os.fsync(f.fileno())  # the data is on disk before the name points at it
            os.replace(tmp, path)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
    except OSError as e:
        raise BackendError(f"cannot write the simulator state {path}: {e.strerror}") from None
    except ValueError:  # allow_nan=False: never persist a state the next load would refuse
        raise BackendError(f"not saving the simulator state {path}: its joint values are not finite") from None


def remove_orphans(path: Path) -> int:
    """Delete the temporary files that writers of ``path`` killed mid-write left behind (call it
    holding the simulator's lock, so that no writer is running); returns how many."""
    count = 0
    for tmp in path.parent.glob(path.name + ".*.tmp"):
        try:
            tmp.unlink()
            count += 1
        except OSError:
            pass
    return count


def clear_state(path: Path) -> bool:
    """Delete ``path``; True when there was a state to delete."""
    try:
        path.unlink()
    except FileNotFoundError:
        return False
    except OSError as e:
        raise BackendError(f"cannot delete the simulator state {path}: {e.strerror}") from None
    return True
