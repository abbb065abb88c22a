"""Formatting for people (rich tables) and for programs (stable JSON)."""

from __future__ import annotations

import json
import math
import sys
from collections.abc import Sequence
from typing import Any

import numpy as np

#: whether this process has printed a JSON answer (a refusal then adds none of its own)
emitted = False


def emit_json(data: dict[str, Any]) -> None:
    global emitted
    emitted = True
    sys.stdout.write(json.dumps(data, indent=2) + "\n")


def console() -> Any:
    from rich.console import Console  # imported only when printing for people

    # a pipe or file gets a comfortable fixed width instead of rich's 80 columns
    width = None if sys.stdout.isatty() else 120
    return Console(highlight=False, soft_wrap=False, width=width)


def clean(x: float) -> float:
    """``x`` without negative zero (a matrix of -0.0 entries confuses readers)."""
    return x + 0.0


def fmt_angle(rad: float, degrees: bool) -> str:
    return f"{math.degrees(rad):8.3f}°" if degrees else f"{clean(rad):8.4f}"


def fmt_q(q: Sequence[float], degrees: bool) -> str:
    return "(" + ", ".join(fmt_angle(v, degrees).strip() for v in q) + ")" + ("" if degrees else " rad")


def fmt_xyz(xyz: Sequence[float] | np.ndarray, mm: bool) -> str:
    """A position (m) as "(x, y, z) m", or in millimetres with ``mm``; no "-0.0"."""
    if mm:
        return "(" + ", ".join(f"{round(float(v) * 1000.0, 2) + 0.0:.2f}" for v in xyz) + ") mm"
    return "(" + ", ".join(f"{round(float(v), 4) + 0.0:.4f}" for v in xyz) + ") m"


def matrix_table(T: np.ndarray, title: str) -> Any:
    from rich.table import Table

    table = Table(title=title, show_header=False, box=None, pad_edge=False)
    for _ in range(T.shape[1]):
        table.add_column(justify="right")
    for row in T:
        table.add_row(*(f"{clean(float(v)):.6f}" for v in row))
    return table
