"""Find a robot by built-in name or by path, and load it."""

from __future__ import annotations

import os
from functools import lru_cache
from typing import TYPE_CHECKING, Any

from robokin import builtin_fk
from robokin.errors import RobotFileError, UnknownRobotError
from robokin.model import Robot

if TYPE_CHECKING:
    from pathlib import Path

    from numpy.typing import ArrayLike

#: the directory of the built-in robot files (``str(ROBOTS_DIR)``; see :data:`ROBOTS_DIR`)
_ROBOTS_DIR = builtin_fk.ROBOTS_DIR


def __getattr__(name: str) -> Any:
    """``ROBOTS_DIR``, the directory of the built-in robot files as a Path (pathlib is imported only
    when a Path is asked for: loading a built-in robot by name needs none)."""
    if name == "ROBOTS_DIR":
        from pathlib import Path

        return Path(_ROBOTS_DIR)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def _builtin_files() -> dict[str, str]:
    """:func:`builtin_models` as path strings, by name, in the same order."""
    names = sorted(f for f in os.listdir(_ROBOTS_DIR) if f.endswith(".toml") and len(f) > len(".toml"))
    return {f[: -len(".toml")]: os.path.join(_ROBOTS_DIR, f) for f in names}


def builtin_models() -> dict[str, Path]:
    """The robots robokin ships, by name."""
    from pathlib import Path

    return {name: Path(path) for name, path in _builtin_files().items()}


def _looks_like_path(name: str) -> bool:
    """Whether ``name`` is meant as a file: it has a robot file's suffix or a path separator."""
    from pathlib import Path

    return Path(name).suffix.lower() in (".toml", ".urdf", ".xml") or "/" in name or os.sep in name


@lru_cache(maxsize=32)
def _load_path(path: str, tool: str | None) -> Robot:
    if path.lower().endswith((".urdf", ".xml")):
        from robokin.urdf import load_urdf

        return load_urdf(path, tool)
    from robokin.robotfile import read_robot_file

    return read_robot_file(path)  # `path` is a built-in file or a resolved Path, as str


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
    models = _builtin_files()
    robot = _load_path(models[key] if key in models else _file(key, models), tool)
    return robot if base is None else robot.with_base(base)


def _file(key: str, models: dict[str, str]) -> str:
    """The resolved path of the robot file ``key`` names, or the error saying it names none."""
    from pathlib import Path

    if Path(key).is_file():
        return str(Path(key).resolve())
    if _looks_like_path(key):
        what = "not a file" if Path(key).exists() else "no such file"
        raise RobotFileError(
            f"{what}: {key}; give the path of a .toml or .urdf robot file, or a built-in name ({', '.join(models)})"
        )
    raise UnknownRobotError(
        f"unknown robot {key!r}: give a built-in name ({', '.join(models)}) or the path of a .toml or .urdf file"
    )
