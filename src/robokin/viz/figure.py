"""Shared plumbing for the pictures: headless figures, checked output paths and the colours."""

from __future__ import annotations

import os
import time
from pathlib import Path
from typing import TYPE_CHECKING

from robokin import extras
from robokin.errors import InputError

if TYPE_CHECKING:
    from matplotlib.figure import Figure

#: frame axes: x red, y green, z blue (the usual RGB = xyz)
AXIS_COLORS = ("#d62728", "#2ca02c", "#1f5fd6")
LINK_COLOR = "#3c3c3c"
JOINT_FACE = "#ffffff"
#: the tool point's marker; tests look for this colour where fk puts the tool
TOOL_COLOR = "#ff7f0e"
#: workspace: reachable within every joint limit / reachable only when limits are ignored
WITHIN_COLOR = "#2b83ba"
IGNORING_COLOR = "#fdae61"
BAD_COLOR = "#d7191c"

#: formats matplotlib's Agg canvas writes for still pictures
STILL_SUFFIXES = (".png", ".svg", ".pdf", ".jpg", ".jpeg", ".webp")


def require_matplotlib(what: str = "drawing a picture") -> None:
    """Raise :class:`~robokin.errors.MissingExtraError` (exit code 7, the ``viz`` extra's hint) when
    matplotlib is not installed. Every picture calls this before it imports anything of matplotlib."""
    extras.require("matplotlib", what, "viz")


def new_figure(width: float, height: float, dpi: float = 100.0) -> Figure:
    """A figure on its own Agg canvas: no display, and pyplot's global backend is left alone."""
    require_matplotlib()
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), dpi=dpi)
    FigureCanvasAgg(fig)
    return fig


def output_path(path: str | os.PathLike[str], suffixes: tuple[str, ...]) -> Path:
    """``path`` as a Path after checking it can be written as one of ``suffixes`` (e.g. ``.png``)."""
    if not isinstance(path, str | os.PathLike):
        raise InputError(f"an output path must be a file name, got {path!r}")
    p = Path(path)
    if p.suffix.lower() not in suffixes:
        raise InputError(
            f"cannot write {str(p)!r}: the file name must end in {', '.join(suffixes)} (the format is taken from it)"
        )
    parent = p.parent if str(p.parent) else Path(".")
    if not parent.is_dir():
        raise InputError(f"cannot write {str(p)!r}: the folder {str(parent)!r} does not exist")
    if p.is_dir():
        raise InputError(f"cannot write {str(p)!r}: it is a folder")
    if not os.access(parent, os.W_OK) or (p.exists() and not os.access(p, os.W_OK)):
        raise InputError(f"cannot write {str(p)!r}: permission denied")
    return p


def save(fig: Figure, path: str | os.PathLike[str]) -> float:
    """Write ``fig`` to ``path`` at the figure's own dpi (so pixels match its transforms); return seconds."""
    p = output_path(path, STILL_SUFFIXES)
    t0 = time.perf_counter()
    try:
        fig.savefig(p, dpi=fig.dpi)
    except OSError as e:
        raise InputError(f"cannot write {str(p)!r}: {e.strerror or e}") from None
    return time.perf_counter() - t0
