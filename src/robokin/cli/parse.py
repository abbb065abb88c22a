"""Turn command-line words into SI numbers. Degrees and millimetres exist only here."""

from __future__ import annotations

import argparse
import math
from collections.abc import Sequence

from robokin.errors import InputError
from robokin.loader import load
from robokin.model import Robot


def number(text: str, what: str) -> float:
    """One finite number from ``text``; InputError names ``what`` and the text otherwise."""
    try:
        x = float(text)
    except ValueError:
        raise InputError(f"{what} must be a number, got {text.strip()!r}") from None
    if not math.isfinite(x):
        raise InputError(f"{what} must be a finite number, got {text.strip()!r}")
    return x


def numbers(texts: Sequence[str], names: Sequence[str], unit: str) -> list[float]:
    """Exactly ``len(names)`` finite numbers, named in messages."""
    if len(texts) != len(names):
        raise InputError(f"expected {len(names)} values ({', '.join(names)}) in {unit}, got {len(texts)}")
    return [number(t, n) for t, n in zip(texts, names, strict=True)]


def angles(texts: Sequence[str], names: Sequence[str], degrees: bool) -> list[float]:
    """Joint values in radians (converted from degrees when ``degrees``)."""
    vals = numbers(texts, names, "degrees" if degrees else "radians")
    return [math.radians(v) for v in vals] if degrees else vals


def robot_from(args: argparse.Namespace) -> Robot:
    """The robot chosen by the global ``--robot``, ``--tool`` and ``--base`` options."""
    base = None
    if args.base is not None:
        base = numbers(args.base, ("base x", "base y", "base z"), "metres")
    return load(args.robot, tool=args.tool, base=base)
