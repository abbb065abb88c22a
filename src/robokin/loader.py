"""Find a robot by built-in name or by path, and load it."""

from __future__ import annotations

import os
from functools import lru_cache
from pathlib import Path

from numpy.typing import ArrayLike

from robokin.errors import RobotFileError, UnknownRobotError
from robokin.model import Robot

ROBOTS_DIR = Path(__file__).parent / "robots"


def builtin_models() -> dict[str, Path]:
    """The robots robokin ships, by name."""
    return {p.stem: p for p in sorted(ROBOTS_DIR.glob("*.toml"))}


def _looks_like_path(name: str) -> bool:
    """Whether ``name`` is meant as a file: it has a robot file's suffix or a path separator."""
    return Path(name).suffix.lower() in (".toml", ".urdf", ".xml") or "/" in name or os.sep in name


@lru_cache(maxsize=32)
def _load_path(path: str, tool: str | None) -> Robot:
    if path.lower().endswith((".urdf", ".xml")):
        from robokin.urdf import load_urdf

        return load_urdf(path, tool)
    from robokin.robotfile import load_robot_file

    return load_robot_file(path)


def clear_cache() -> None:
    """Forget the robots loaded so far: the next :func:`load` of a path reads its file again (a file
    changed on disk, or a test that writes one file many times)."""
    _load_path.cache_clear()


def load(name: str | Path, *, tool: str | None = None, base: ArrayLike | None = None) -> Robot:
    """A robot by built-in name (``"omx"``, ``"ur5e"``) or by path to a robokin TOML file or a URDF.

    Parameters
    ----------
    name : str or Path
        A name from :func:`builtin_models` or a file path (``.toml``, ``.urdf``).
    tool : str, optional
        For a URDF, the link to use as the tool (default: the tree's only leaf link).
    base : (3,) or (4, 4) array, optional
        Replace the robot's base pose ``T_world_base`` (e.g. ``(0, 0, 0)`` for the OMX as in
        ROBOTIS's Jazzy description, which drops the default 0.017 m).
    """
    key = str(name)
    models = builtin_models()
    if key in models:
        path = str(models[key])
    elif Path(key).is_file():
        path = str(Path(key).resolve())
    elif _looks_like_path(key):
        what = "not a file" if Path(key).exists() else "no such file"
        raise RobotFileError(
            f"{what}: {key}; give the path of a .toml or .urdf robot file, or a built-in name ({', '.join(models)})"
        )
    else:
        raise UnknownRobotError(
            f"unknown robot {key!r}: give a built-in name ({', '.join(models)}) or the path of a .toml or .urdf file"
        )
    robot = _load_path(path, tool)
    return robot if base is None else robot.with_base(base)
