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

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from robokin import validate
from robokin.errors import InputError
from robokin.geometry import Array
from robokin.tasks._files import file_name, read_text_file, text_lines

#: the shapes :func:`shape_points` knows (``polyline`` reads its points from a file)
SHAPES = ("line", "circle", "square", "rhombus", "heart", "polyline")
#: the planes a shape can be drawn on
PLANES = ("horizontal", "vertical")
#: the largest distance (m) between neighbouring points of a dense path
STEP = 1e-3
#: points of the fine polygon that stands for a smooth curve (circle, heart) before resampling
CURVE_POINTS = 720
#: the most points a dense path may have (:data:`STEP` apart: 200 m of path)
MAX_POINTS = 200_000
#: the largest polyline file read (bytes)
MAX_FILE_BYTES = 4_000_000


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
        big = float(np.max(np.abs(p)))
        if big > 0.0:
            p = p / big  # within [-1, 1]: the extent below neither overflows nor underflows
        lo, hi = p.min(axis=0), p.max(axis=0)
        extent = float(np.max(hi - lo))
        if not extent > 0.0:
            raise InputError("the polyline's points are all the same point; it needs at least two different ones")
        with np.errstate(all="ignore"):
            scaled: Array = (p - (lo + hi) / 2.0) * (s / extent)
        if not np.all(np.isfinite(scaled)):
            raise InputError(
                "the polyline's points are too close together to be scaled to the size "
                f"{size!r}; give points that differ by more than rounding"
            )
        return scaled
    raise InputError(f"unknown shape {shape!r}; use one of: {', '.join(SHAPES)}")


def read_polyline(path: str | Path) -> Array:
    """``(M, 2)`` points from a text file of ``u v`` lines (``#`` starts a comment; blank lines
    are skipped); InputError naming the line that is wrong."""
    p, text = read_text_file(path, "polyline file", MAX_FILE_BYTES)
    name = file_name(p)
    rows: list[list[float]] = []
    for number, line in enumerate(text_lines(text), start=1):
        words = line.split("#", 1)[0].replace(",", " ").split()
        if not words:
            continue
        try:
            values = [validate.text_number(w, "u v") for w in words]
        except InputError:
            raise InputError(f"{name} line {number}: expected two numbers 'u v', got {line.strip()!r}") from None
        if len(values) != 2 or not all(math.isfinite(v) for v in values):
            raise InputError(f"{name} line {number}: expected two finite numbers 'u v', got {line.strip()!r}")
        rows.append(values)
    if len(rows) < 2:
        raise InputError(f"{name} holds {len(rows)} point(s); a polyline needs at least 2 lines of 'u v'")
    return np.array(rows)


def plane_axes(centre: Array, plane: str, axis: Array | None = None) -> tuple[Array, Array]:
    """The world directions ``(u, v)`` (unit, (3,) each) of a drawing plane through ``centre``.

    ``axis`` is a point on joint 1's axis (default the world origin); the shape faces away from it.
    """
    if plane not in PLANES:
        raise InputError(f"unknown plane {plane!r}; use one of: {', '.join(PLANES)}")
    a = np.zeros(3) if axis is None else np.asarray(axis, dtype=float)
    dx, dy = float(centre[0]) - float(a[0]), float(centre[1]) - float(a[1])
    n = math.hypot(dx, dy)  # no overflow for huge coordinates
    radial = np.array([1.0, 0.0, 0.0]) if not 1e-9 <= n < math.inf else np.array([dx / n, dy / n, 0.0])
    right = np.array([radial[1], -radial[0], 0.0])  # radial turned by -90° about z
    if plane == "horizontal":
        return right, radial
    return right, np.array([0.0, 0.0, 1.0])


def place(uv: Array, centre: object, plane: str, axis: Array | None = None) -> Array:
    """``(M, 3)`` world points of plane coordinates ``uv`` ``(M, 2)`` around ``centre`` (m)."""
    c = np.asarray(validate.position(centre), dtype=float)
    u, v = plane_axes(c, plane, axis)
    with np.errstate(all="ignore"):
        out: Array = c + uv[:, :1] * u + uv[:, 1:2] * v
    if not np.all(np.isfinite(out)):
        raise InputError("the shape does not fit in floating point: its centre or size is far too large")
    return out


def resample(points: Array, step: float = STEP, max_points: int = MAX_POINTS) -> Array:
    """``(N, d)`` the polyline ``points`` ``(M, d)`` with every segment split evenly into pieces
    at most ``step`` long; corners are kept and repeated points dropped. InputError when that
    would be more than ``max_points`` points."""
    with np.errstate(all="ignore"):
        seg = np.linalg.norm(np.diff(points, axis=0), axis=1)
        if not np.all(np.isfinite(seg)):
            raise InputError("the path does not fit in floating point: the shape is far too large")
        p = points[np.concatenate([[True], seg > 1e-12])]
        seg = np.linalg.norm(np.diff(p, axis=0), axis=1)
        if len(p) < 2:
            raise InputError(
                "the path has no length: all its points are within 1e-12 m of each other; make the shape larger"
            )
        pieces_per_segment = np.maximum(1, np.ceil(seg / step - 1e-9))
        total = float(np.sum(pieces_per_segment)) + 1.0
        length = float(np.sum(seg))
    if not total <= max_points:
        raise InputError(
            f"the path is {length:.6g} m long, {total:.6g} points {step * 1000:g} mm apart; a path has at "
            f"most {max_points} points: make the shape smaller or give fewer points"
        )
    pieces = [p[:1]]
    for a, b, k in zip(p[:-1], p[1:], pieces_per_segment.astype(int).tolist(), strict=True):
        f = np.arange(1, k + 1)[:, None] / k
        pieces.append(a + f * (b - a))
    return np.vstack(pieces)


def path_length(points: Array) -> float:
    """Metres along the polyline ``points`` ``(N, d)``."""
    return float(np.sum(np.linalg.norm(np.diff(points, axis=0), axis=1)))
