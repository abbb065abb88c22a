"""Shapes to draw: plane curves turned into dense Cartesian paths of the tool point.

A shape is first a polyline in its own plane, in plane coordinates ``(u, v)`` (metres, centred
on the origin; ``u`` to the right and ``v`` up as seen from behind the arm). :func:`place` puts it
in the world:

* ``"horizontal"``: on the plane ``z = centre z``; ``v`` points away from joint 1's axis (the
  shape's top is the far side) and ``u`` to the right of that direction.
* ``"vertical"``: on the vertical plane through the centre that faces the arm; ``v`` is world
  ``+z`` and ``u`` points to the right.

:func:`resample` then spaces the points evenly along the path, at most :data:`STEP` apart, keeping
every corner of the polyline.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from robokin import validate
from robokin.errors import InputError
from robokin.geometry import Array

#: the shapes :func:`shape_points` knows (``polyline`` reads its points from a file)
SHAPES = ("line", "circle", "square", "rhombus", "heart", "polyline")
#: the planes a shape can be drawn on
PLANES = ("horizontal", "vertical")
#: the largest distance (m) between neighbouring points of a dense path
STEP = 1e-3
#: points of the fine polygon that stands for a smooth curve (circle, heart) before resampling
CURVE_POINTS = 720


def _closed(points: Array) -> Array:
    return np.vstack([points, points[:1]])


def shape_points(shape: str, size: float, points: Sequence[Sequence[float]] | Array | None = None) -> Array:
    """``(M, 2)`` the polyline of ``shape`` in plane coordinates (m), centred on the origin.

    Parameters
    ----------
    shape : str
        One of :data:`SHAPES`. ``line``: a horizontal segment of length ``size``. ``circle``: of
        diameter ``size``. ``square``: of side ``size``. ``rhombus``: with both diagonals
        ``size`` (the square turned by 45°). ``heart``: ``size`` wide. ``polyline``: ``points``,
        scaled so that the larger side of their bounding box is ``size`` and centred on the
        origin.
    size : float
        Metres, positive.
    points : sequence of (u, v), optional
        The polyline's points (any unit: only their shape counts); only for ``polyline``.

    Returns
    -------
    (M, 2) array
        A closed shape ends where it starts; the drawing starts at the first point.
    """
    s = validate.finite_scalar(size, "the shape's size")
    if s <= 0.0:
        raise InputError(f"the shape's size must be a positive number of metres, got {size}")
    h = s / 2.0
    if shape == "line":
        return np.array([[-h, 0.0], [h, 0.0]])
    if shape == "circle":
        a = np.linspace(0.0, 2.0 * math.pi, CURVE_POINTS + 1)
        return np.stack([h * np.cos(a), h * np.sin(a)], axis=-1)
    if shape == "square":
        return _closed(np.array([[-h, -h], [h, -h], [h, h], [-h, h]]))
    if shape == "rhombus":
        return _closed(np.array([[0.0, -h], [h, 0.0], [0.0, h], [-h, 0.0]]))
    if shape == "heart":
        t = np.linspace(0.0, 2.0 * math.pi, CURVE_POINTS + 1)
        u = 16.0 * np.sin(t) ** 3
        v = 13.0 * np.cos(t) - 5.0 * np.cos(2 * t) - 2.0 * np.cos(3 * t) - np.cos(4 * t)
        v = v - (v.max() + v.min()) / 2.0
        out: Array = np.stack([u, v], axis=-1) * (s / 32.0)
        return out
    if shape == "polyline":
        if points is None:
            raise InputError("a polyline needs its points: give a file of 'u v' lines")
        p = validate.finite_array(points, "the polyline's points")
        if p.ndim != 2 or p.shape[1] != 2 or len(p) < 2:
            raise InputError(f"a polyline is at least 2 points of (u, v), got an array of shape {p.shape}")
        lo, hi = p.min(axis=0), p.max(axis=0)
        extent = float(np.max(hi - lo))
        if extent <= 0.0:
            raise InputError("the polyline's points are all the same point; it needs at least two different ones")
        scaled: Array = (p - (lo + hi) / 2.0) * (s / extent)
        return scaled
    raise InputError(f"unknown shape {shape!r}; use one of: {', '.join(SHAPES)}")


def read_polyline(path: str | Path) -> Array:
    """``(M, 2)`` points from a text file of ``u v`` lines (``#`` starts a comment; blank lines
    are skipped); InputError naming the line that is wrong."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as e:
        raise InputError(f"cannot read the polyline file {str(p)!r}: {e.strerror or e}") from None
    rows: list[list[float]] = []
    for number, line in enumerate(text.splitlines(), start=1):
        words = line.split("#", 1)[0].replace(",", " ").split()
        if not words:
            continue
        try:
            values = [float(w) for w in words]
        except ValueError:
            raise InputError(f"{p} line {number}: expected two numbers 'u v', got {line.strip()!r}") from None
        if len(values) != 2 or not all(math.isfinite(v) for v in values):
            raise InputError(f"{p} line {number}: expected two finite numbers 'u v', got {line.strip()!r}")
        rows.append(values)
    if len(rows) < 2:
        raise InputError(f"{p} holds {len(rows)} point(s); a polyline needs at least 2 lines of 'u v'")
    return np.array(rows)


def plane_axes(centre: Array, plane: str, axis: Array | None = None) -> tuple[Array, Array]:
    """The world directions ``(u, v)`` (unit, (3,) each) of a drawing plane through ``centre``.

    ``axis`` is a point on joint 1's axis (default the world origin); the shape faces away from it.
    """
    if plane not in PLANES:
        raise InputError(f"unknown plane {plane!r}; use one of: {', '.join(PLANES)}")
    a = np.zeros(3) if axis is None else np.asarray(axis, dtype=float)
    radial = np.array([centre[0] - a[0], centre[1] - a[1], 0.0])
    n = float(np.linalg.norm(radial))
    radial = np.array([1.0, 0.0, 0.0]) if n < 1e-9 else radial / n
    right = np.array([radial[1], -radial[0], 0.0])  # radial turned by -90° about z
    if plane == "horizontal":
        return right, radial
    return right, np.array([0.0, 0.0, 1.0])


def place(uv: Array, centre: object, plane: str, axis: Array | None = None) -> Array:
    """``(M, 3)`` world points of plane coordinates ``uv`` ``(M, 2)`` around ``centre`` (m)."""
    c = np.asarray(validate.position(centre), dtype=float)
    u, v = plane_axes(c, plane, axis)
    out: Array = c + uv[:, :1] * u + uv[:, 1:2] * v
    return out


def resample(points: Array, step: float = STEP) -> Array:
    """``(N, d)`` the polyline ``points`` ``(M, d)`` with every segment split evenly into pieces
    at most ``step`` long; corners are kept and repeated points dropped."""
    keep = np.concatenate([[True], np.linalg.norm(np.diff(points, axis=0), axis=1) > 1e-12])
    p = points[keep]
    if len(p) < 2:
        raise InputError("the path has no length: all its points are the same point")
    pieces = [p[:1]]
    for a, b in itertools.pairwise(p):
        k = max(1, math.ceil(float(np.linalg.norm(b - a)) / step - 1e-9))
        f = np.arange(1, k + 1)[:, None] / k
        pieces.append(a + f * (b - a))
    return np.vstack(pieces)


def path_length(points: Array) -> float:
    """Metres along the polyline ``points`` ``(N, d)``."""
    return float(np.sum(np.linalg.norm(np.diff(points, axis=0), axis=1)))
