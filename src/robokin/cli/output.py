"""Formatting for people (rich tables) and for programs (stable JSON).

rich is imported only when it draws something: a :class:`Page` that goes to a pipe or a file and
that rich would write as plain text is written without it (``robokin fk`` starts faster by the
time rich takes to import).
"""

from __future__ import annotations

import math
import os
import re
import sys
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    import numpy as np

#: whether this process has printed a JSON answer (a refusal then adds none of its own)
emitted = False

#: the width of the console when stdout is not a terminal (see :func:`console`)
PIPE_WIDTH = 120


def emit_json(data: dict[str, Any]) -> None:
    import json

    global emitted
    emitted = True
    sys.stdout.write(json.dumps(data, indent=2) + "\n")


def console() -> Any:
    from rich.console import Console  # imported only when printing for people

    # a pipe or file gets a comfortable fixed width instead of rich's 80 columns
    width = None if sys.stdout.isatty() else PIPE_WIDTH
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


def matrix_cells(T: np.ndarray | Sequence[Sequence[float]]) -> list[list[str]]:
    """The entries of a matrix (an ndarray or rows of numbers) as :func:`matrix_table` writes them
    (6 decimals, no "-0.000000")."""
    return [[f"{clean(float(v)):.6f}" for v in row] for row in T]


def matrix_table(T: np.ndarray | Sequence[Sequence[float]], title: str) -> Any:
    from rich.table import Table

    cells = matrix_cells(T)
    table = Table(title=title, show_header=False, box=None, pad_edge=False)
    for _ in range(len(cells[0]) if cells else 0):
        table.add_column(justify="right")
    for row in cells:
        table.add_row(*row)
    return table


# ---------------------------------------------------------------------------------- pages
#: the markup of :class:`Page` lines that plain text drops (rich draws them as styles)
_STYLE_TAGS = ("[bold]", "[/bold]", "[yellow]", "[/yellow]")
#: what rich would read as an emoji code (``:smile:``) in a line
_EMOJI_CODE = r":\S*?:"
#: characters beyond printable ASCII that rich writes as they are, one cell wide each
_ONE_CELL = frozenset("°π")


def _plain_line(text: str) -> str | None:
    """``text`` as rich would write it on a pipe without wrapping it, or None where rich could write
    something else (other markup, an emoji code, a character of another width, a line it wraps)."""
    plain = text
    for tag in _STYLE_TAGS:
        plain = plain.replace(tag, "")
    if "\\" in text or "[" in plain or "]" in plain or len(plain) >= PIPE_WIDTH:
        return None
    if ":" in plain and re.search(_EMOJI_CODE, plain):
        return None
    if plain != plain.rstrip():
        return None
    if not all(" " <= c <= "~" or c in _ONE_CELL for c in plain):
        return None
    return plain


def _plain_matrix(T: np.ndarray | Sequence[Sequence[float]], title: str) -> list[str] | None:
    """The lines of :func:`matrix_table` as rich writes them on a pipe: the title centred over the
    columns (right-aligned, two spaces apart), or None where rich would lay it out otherwise."""
    rows = matrix_cells(T)
    widths = [max(len(c) for c in col) for col in zip(*rows, strict=True)] if rows and rows[0] else []
    width = sum(widths) + 2 * (len(widths) - 1)
    name = _plain_line(title)
    if not widths or not name or name != name.lstrip() or len(name) > width:
        return None
    if width >= PIPE_WIDTH or any(_plain_line(c) != c for r in rows for c in r):
        return None
    left = (width - len(name)) // 2
    head = " " * left + name + " " * (width - len(name) - left)
    return [head] + ["  ".join(c.rjust(w) for c, w in zip(r, widths, strict=True)) for r in rows]


def _rich_writes_plain_text() -> bool:
    """Whether rich would write this process's stdout as plain text: not a terminal, no colour
    asked for by the environment (TTY_COMPATIBLE, FORCE_COLOR), UTF-8 or a StringIO (rich's own
    hint on an encoding error then needs no repeating)."""
    out = sys.stdout
    try:
        tty = out.isatty()
    except (AttributeError, ValueError):
        return False
    env = os.environ
    if tty or env.get("TTY_COMPATIBLE", "") == "1" or env.get("FORCE_COLOR") is not None:
        return False
    encoding = getattr(out, "encoding", None)  # None: a StringIO, which takes any character
    return encoding is None or encoding.lower().replace("-", "") == "utf8"


class Page:
    """What a command prints for people, written at once by :meth:`show`: rich markup lines
    (``[bold]``, ``[yellow]``) and matrices. On a terminal, or wherever rich would write anything
    but the plain text, rich writes them (as :func:`console` and :func:`matrix_table` do); else
    they are written as that plain text, the same characters, without importing rich."""

    def __init__(self) -> None:
        self._items: list[str | tuple[np.ndarray | Sequence[Sequence[float]], str]] = []

    def print(self, markup: str) -> None:
        self._items.append(markup)

    def matrix(self, T: np.ndarray | Sequence[Sequence[float]], title: str) -> None:
        self._items.append((T, title))

    def plain(self) -> str | None:
        """The page as plain text, or None when only rich can write it as it would."""
        lines: list[str] = []
        for item in self._items:
            got = [_plain_line(item)] if isinstance(item, str) else _plain_matrix(*item)
            if got is None or None in got:
                return None
            lines.extend(line for line in got if line is not None)
        return "".join(line + "\n" for line in lines)

    def show(self) -> None:
        text = self.plain() if _rich_writes_plain_text() else None
        if text is None:
            self.show_with_rich()
        else:
            sys.stdout.write(text)
            sys.stdout.flush()

    def show_with_rich(self) -> None:
        """Write the page through rich, whatever stdout is."""
        con = console()
        for item in self._items:
            con.print(item if isinstance(item, str) else matrix_table(*item))
