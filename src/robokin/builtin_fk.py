"""The forward kinematics of the built-in robots as plain Python, for ``robokin fk`` without NumPy.

:mod:`robokin._robot_cache` holds, next to each built-in robot file as tomllib parses it, what its
forward kinematics needs: the joint names and kinds, the bounds of each joint (its limits widened
by the rounding tolerance, ``Chain.bounds``), the tool's name, ``T_world_tool`` written as a Python
function of the joint values (generated from :func:`robokin.chain_codegen.tool_frame`'s walk, the
one ``Robot.fk`` runs, so the same arithmetic on the same constants) and, for an arm with the
closed form, its tool pitch before wrapping. :func:`built_in` gives it while the robot file still
reads as the text the cache was made from, as :func:`robokin.robotfile.read_robot_file` does.

This module imports no NumPy; ``python -m robokin.robotfile`` writes the cache.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from typing import NamedTuple

from robokin.angles import wrap

#: the directory of the built-in robot files (the loader's and the robot-file reader's too)
ROBOTS_DIR = os.path.join(os.path.dirname(__file__), "robots")

#: what the cache holds per robot file: (joint names, revolute?, (low, high) bounds, tool name,
#: fk, raw pitch or None)
Entry = tuple[
    tuple[str, ...],
    tuple[bool, ...],
    tuple[tuple[float, float], ...],
    str,
    Callable[[Sequence[float]], tuple[float, ...]],
    Callable[[Sequence[float]], float] | None,
]


def fingerprint(text: str) -> tuple[int, int, int]:
    """Size, CRC-32 and Adler-32 of ``text`` in UTF-8: the cache's check that a file is unchanged."""
    import zlib

    raw = text.encode("utf-8")
    return len(raw), zlib.crc32(raw), zlib.adler32(raw)


class BuiltInKinematics(NamedTuple):
    """A built-in robot's forward kinematics, in radians (metres for a prismatic joint) and metres."""

    name: str
    joint_names: tuple[str, ...]
    revolute: tuple[bool, ...]
    #: each joint's (lower, upper) limit widened by the rounding tolerance (``Chain.bounds``)
    bounds: tuple[tuple[float, float], ...]
    tool_name: str
    #: ``T_world_tool`` of one configuration: its 16 entries, row-major
    fk: Callable[[Sequence[float]], tuple[float, ...]]
    #: the closed form's ``pitch0 + sum(sigma_k q_k)``, not yet wrapped; None: no closed form
    raw_pitch: Callable[[Sequence[float]], float] | None

    def within_limits(self, q: Sequence[float]) -> bool:
        """Whether ``q`` breaks no limit (what ``Robot.check_limits`` finds nothing in)."""
        return len(q) == len(self.bounds) and all(
            low <= v <= high for v, (low, high) in zip(q, self.bounds, strict=True)
        )

    def pitch(self, q: Sequence[float]) -> float | None:
        """The tool pitch (rad, in (-pi, pi], +pi/2 pointing down), as ``robot.planar.pitch``; None
        for an arm without the closed form."""
        return None if self.raw_pitch is None else wrap(self.raw_pitch(q))


def built_in(name: str) -> BuiltInKinematics | None:
    """The kinematics of the built-in robot ``name`` (``"omx"``), or None: not a built-in name, the
    file unreadable, or edited since the cache was made (then only parsing it says what it holds)."""
    from robokin._robot_cache import FILES, KINEMATICS

    file = name + ".toml"
    entry, data = KINEMATICS.get(file), FILES.get(file)
    if entry is None or data is None:
        return None
    try:
        with open(os.path.join(ROBOTS_DIR, file), encoding="utf-8") as f:
            text = f.read()
    except (OSError, UnicodeDecodeError):
        return None
    if fingerprint(text) != data[0]:
        return None
    return BuiltInKinematics(name, *entry)
