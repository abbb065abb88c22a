"""Pictures of a move given as plain arrays: a GIF of the arm moving and joint plots against time.

Both take ``t (K,)`` in seconds and ``q (K, n)`` in radians (metres for prismatic joints), e.g. the
``t`` and ``q`` of a trajectory, so that they depend on nothing but numpy and matplotlib.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from robokin import extras, validate
from robokin.errors import InputError
from robokin.geometry import Array
from robokin.model import Robot
from robokin.scene import Scene
from robokin.viz.arm import PLANE_TITLES, PLANES, Arm2D, arm_size, bounds, fmt_q_deg, set_square_limits
from robokin.viz.bodies import Bodies, Extra, Outlines2D, draw_table_2d
from robokin.viz.figure import BAD_COLOR, TOOL_COLOR, new_figure, output_path, save

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

#: a GIF longer than this many frames is refused (lower ``fps`` or cut the move)
MAX_FRAMES = 1500
_LIMIT_SHADE = "#f6d5d5"


def _times_and_joints(robot: Robot, t: object, q: object, what: str = "q") -> tuple[Array, Array]:
    ta = validate.finite_array(t, "times t")
    if ta.ndim != 1 or ta.size < 2:
        raise InputError(f"times t must be a 1-D array of at least 2 values in seconds, got shape {ta.shape}")
    if not bool(np.all(np.diff(ta) > 0.0)):
        k = int(np.argmax(np.diff(ta) <= 0.0))
        raise InputError(f"times t must increase strictly, but t[{k + 1}] = {ta[k + 1]} follows t[{k}] = {ta[k]}")
    qa = np.asarray(validate.joint_values(q, robot.joint_names), dtype=float)
    if qa.shape != (ta.size, robot.dof):
        raise InputError(
            f"{what} must have one row of {robot.dof} joint values per time, shape ({ta.size}, {robot.dof}), "
            f"got shape {qa.shape}"
        )
    return ta, qa


def resample(t: Array, q: Array, fps: float) -> tuple[Array, Array]:
    """Frame times from ``t[0]`` to ``t[-1]`` at ``fps`` (the last frame exactly at ``t[-1]``) and
    the joint values there, linearly interpolated: ``(F,)``, ``(F, n)``."""
    duration = float(t[-1] - t[0])
    tf = t[0] + np.arange(math.floor(duration * fps + 1e-9) + 1) / fps
    if t[-1] - tf[-1] > 0.25 / fps:
        tf = np.append(tf, t[-1])
    else:
        tf[-1] = t[-1]
    qf = np.stack([np.interp(tf, t, q[:, j]) for j in range(q.shape[1])], axis=1)
    return tf, qf


def animate(
    robot: Robot,
    t: object,
    q: object,
    path: str | os.PathLike[str],
    fps: float = 20.0,
    *,
    dpi: float = 80.0,
    trace: bool = True,
    scene: Scene | None = None,
    opening: object | None = None,
    objects: Sequence[Extra] = (),
) -> Figure:
    """Write a GIF of ``robot`` following ``q(t)``: side and top views of its collision shapes (with
    the table and the obstacles) and its skeleton, the tool's path, the time.

    Parameters
    ----------
    robot : Robot
    t : (K,) array_like
        Strictly increasing times (s).
    q : (K, n) array_like
        Joint values at those times (rad, or m for prismatic joints); frames in between are
        interpolated linearly.
    path : str or PathLike
        The ``.gif`` to write.
    fps : float
        Frames per second of real time (1 to 60); the GIF plays in real time.
    dpi : float
        Pixels per inch; the figure is 9 x 4.6 inches (720 x 368 pixels at 80 dpi).
    trace : bool
        Draw the tool point's whole path, faintly.
    scene : Scene, optional
        The table and obstacles to draw (default ``robot.world``); carried ones ride on the tool.
    opening : float or (K,) array_like, optional
        The gripper's opening (m, between the fingers), fixed or at each time; None: fully open.
    objects : sequence of (Shape, (K, 4, 4) array_like)
        Extra objects with their frame in the world at each time ``T[k]`` (e.g. a cube a task
        moves), each drawn at ``T @ shape.pose`` (with the shape's default identity pose, ``T`` is
        where its centre is). Positions are interpolated between times, orientations not.

    Returns
    -------
    matplotlib.figure.Figure
        The figure as drawn in the last frame (panels labelled ``"side"`` and ``"top"``).
    """
    ta, qa = _times_and_joints(robot, t, q)
    f = validate.finite_scalar(fps, "fps")
    if not 1.0 <= f <= 60.0:
        raise InputError(f"fps must be between 1 and 60 frames per second, got {f}")
    out = output_path(path, (".gif",))
    tf, qf = resample(ta, qa, f)
    if tf.size > MAX_FRAMES:
        raise InputError(
            f"the move lasts {ta[-1] - ta[0]:.1f} s, {tf.size} frames at {f:g} fps, more than {MAX_FRAMES}: lower fps"
        )
    frames = robot.fk_frames(qf)  # (F, n + 2, 4, 4)
    size = arm_size(robot)
    triad = 0.11 * size
    extra = [(s, _resample_poses(ta, _object_poses(s, P, ta.size, k), tf)) for k, (s, P) in enumerate(objects)]
    bodies = Bodies(robot, scene, extra)
    poses = _body_poses(bodies, frames, _openings(opening, ta, tf))
    points = np.concatenate([frames[:, :, :3, 3].reshape(-1, 3), bodies.points(poses)])
    centre, half = bounds(points, 0.05 * size)
    fig = new_figure(9.0, 4.6, dpi)
    gs = fig.add_gridspec(1, 2, left=0.07, right=0.98, top=0.80, bottom=0.12, wspace=0.25)
    arms = []
    outlines = []
    for col, name in enumerate(("side", "top")):
        ax = fig.add_subplot(gs[0, col], label=name)
        set_square_limits(ax, centre, half, PLANES[name])
        ax.set_title(PLANE_TITLES[name], fontsize=9)
        h, v = PLANES[name]
        draw_table_2d(ax, bodies.scene, PLANES[name])
        if trace:
            tool = frames[:, -1, :3, 3]
            ax.plot(tool[:, h], tool[:, v], ":", color=TOOL_COLOR, lw=1.5, zorder=1.95)
        outlines.append(Outlines2D(ax, bodies, PLANES[name]))
        arms.append(Arm2D(ax, robot, PLANES[name], triad=triad, frames_shown=False, thin=True))
    head = fig.text(0.5, 0.93, "", ha="center", fontsize=11)
    sub = fig.text(0.5, 0.865, "", ha="center", fontsize=9)
    drawn = [o.outlines(poses) for o in outlines]  # every frame's outlines in one go
    moving = [head, sub, *(x for o in outlines for x in o.artists()), *(x for a in arms for x in a.artists())]
    for x in moving:
        x.set_animated(True)
    t0 = time.perf_counter()
    images = _blit_frames(
        fig,
        moving,
        tf.size,
        lambda k: _frame(arms, outlines, drawn, head, sub, robot, frames[k], poses[k], k, tf, qf),
    )
    _write_gif(images, out, f)
    for x in moving:
        x.set_animated(False)
    fig.canvas.draw()  # the figure as in the last frame, for whoever looks at it next
    fig.robokin_seconds = time.perf_counter() - t0  # type: ignore[attr-defined]
    fig.robokin_frames = int(tf.size)  # type: ignore[attr-defined]
    return fig


def _object_poses(shape: object, poses: object, count: int, k: int) -> Array:
    """An extra object's poses as ``(count, 4, 4)``, or InputError."""
    P = validate.finite_array(poses, f"the poses of extra object {k}")
    if P.shape != (count, 4, 4):
        raise InputError(f"extra object {k} needs one 4x4 pose per time, shape ({count}, 4, 4), got shape {P.shape}")
    return P


def _resample_poses(t: Array, P: Array, tf: Array) -> Array:
    """Poses ``(K, 4, 4)`` at times ``t`` taken to the frame times ``tf``: positions interpolated,
    each orientation that of the nearest earlier time."""
    out = P[np.clip(np.searchsorted(t, tf, side="right") - 1, 0, len(t) - 1)].copy()
    for i in range(3):
        out[:, i, 3] = np.interp(tf, t, P[:, i, 3])
    return out


def _openings(opening: object | None, t: Array, tf: Array) -> Array | float | None:
    """The gripper opening at each frame time (or one for all), or InputError."""
    if opening is None:
        return None
    w = validate.finite_array(opening, "the gripper opening")
    if w.ndim == 0:
        return float(w)
    if w.shape != t.shape:
        raise InputError(f"the gripper opening is one number or one per time, shape ({t.size},), got shape {w.shape}")
    out: Array = np.interp(tf, t, w)
    return out


def _body_poses(bodies: Bodies, frames: Array, opening: Array | float | None) -> Array:
    """Every body's pose ``(F, B, 4, 4)`` at each frame."""
    if opening is None or isinstance(opening, float):
        return bodies.poses(frames, opening)
    return np.stack([bodies.poses(frames[k], float(opening[k]), index=k) for k in range(len(frames))])


def _frame(
    arms: list[Arm2D],
    outlines: list[Outlines2D],
    drawn: list[list[Array]],
    head: Any,
    sub: Any,
    robot: Robot,
    frames: Array,
    poses: Array,
    k: int,
    tf: Array,
    qf: Array,
) -> None:
    t, q = tf[k] - tf[0], qf[k]
    for o, xy in zip(outlines, drawn, strict=True):
        o.update(poses, [x[k] for x in xy])
    for a in arms:
        a.update(frames)
    head.set_text(f"{robot.name}   t = {t:.2f} s")
    sub.set_text(f"q = {fmt_q_deg(robot, q)}")


def _blit_frames(fig: Figure, moving: list[Any], count: int, update: Any) -> list[Any]:
    """Draw the still parts once, then per frame only the moving artists over a copy of them: the
    axes, ticks and labels (most of the drawing time) are not redrawn for every frame."""
    Image = extras.require("PIL.Image", "writing a GIF", "viz")

    canvas: Any = fig.canvas
    canvas.draw()
    background = canvas.copy_from_bbox(fig.bbox)
    images = []
    for k in range(count):
        canvas.restore_region(background)
        update(k)
        for x in sorted(moving, key=lambda a: a.get_zorder()):  # stable: the list's order within a zorder
            fig.draw_artist(x)
        images.append(Image.fromarray(np.asarray(canvas.buffer_rgba())[..., :3].copy()))
    return images


def _write_gif(images: list[Any], path: Any, fps: float) -> None:
    """Frames as one looping GIF on a shared palette (taken from the first frame, which holds every
    colour the move uses), so that colours do not flicker between frames."""
    Image = extras.require("PIL.Image", "writing a GIF", "viz")

    palette = images[0].quantize(colors=128, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE)
    frames = [im.quantize(palette=palette, dither=Image.Dither.NONE) for im in images]
    try:
        frames[0].save(
            path, save_all=True, append_images=frames[1:], duration=round(1000.0 / fps), loop=0, optimize=False
        )
    except OSError as e:
        raise InputError(f"cannot write {str(path)!r}: {e.strerror or e}") from None


def _view_range(data: Array, limits: tuple[float, float]) -> tuple[float, float]:
    """y-range showing ``data`` and both limits, with a margin."""
    lo, hi = min(float(np.min(data)), limits[0]), max(float(np.max(data)), limits[1])
    pad = 0.08 * max(hi - lo, 1e-9)
    return lo - pad, hi + pad


def _limits(ax: Axes, limits: tuple[float, float], y: tuple[float, float], gid: str) -> None:
    """Dashed lines at the limits, the outside shaded."""
    lo, hi = limits
    ax.axhline(lo, color=BAD_COLOR, ls="--", lw=1.1, gid=f"{gid}:lower")
    ax.axhline(hi, color=BAD_COLOR, ls="--", lw=1.1, gid=f"{gid}:upper")
    ax.axhspan(y[0] - 1e9, lo, color=_LIMIT_SHADE, zorder=0, lw=0)
    ax.axhspan(hi, y[1] + 1e9, color=_LIMIT_SHADE, zorder=0, lw=0)
    ax.set_ylim(*y)


def plot_joints(
    robot: Robot,
    t: object,
    q: object,
    path: str | os.PathLike[str] | None = None,
    qd: object | None = None,
    *,
    degrees: bool = True,
    dpi: float = 100.0,
) -> Figure:
    """Each joint's value and velocity against time, with its position and velocity limits.

    Parameters
    ----------
    robot : Robot
    t : (K,) array_like
        Strictly increasing times (s).
    q : (K, n) array_like
        Joint values (rad, or m for prismatic joints).
    path : str or PathLike, optional
        Where to write the picture (.png, .svg, .pdf, ...); None only returns the figure.
    qd : (K, n) array_like, optional
        Joint velocities (rad/s or m/s); None differentiates ``q`` numerically.
    degrees : bool
        Show revolute joints in degrees (prismatic ones in millimetres); False shows rad and m.
    dpi : float
        Pixels per inch (11 inches wide, 1.9 inches per joint).

    Returns
    -------
    matplotlib.figure.Figure
        One row per joint, columns labelled ``"q:<joint>"`` and ``"qd:<joint>"``; limit lines have
        gids ``"limit:<joint>:lower"`` (and ``upper``, ``vlimit:...`` for velocities).
    """
    ta, qa = _times_and_joints(robot, t, q)
    if qd is None:
        qda = np.gradient(qa, ta, axis=0)
        vnote = "; from q by finite differences"
    else:
        _, qda = _times_and_joints(robot, ta, qd, "qd")
        vnote = ""
    if path is not None:
        output_path(path, (".png", ".svg", ".pdf", ".jpg", ".jpeg", ".webp"))
    n = robot.dof
    fig = new_figure(11.0, 1.9 * n + 1.3, dpi)
    gs = fig.add_gridspec(
        n,
        2,
        left=0.09,
        right=0.98,
        top=1.0 - 0.75 / (1.9 * n + 1.3),
        bottom=0.55 / (1.9 * n + 1.3),
        hspace=0.35,
        wspace=0.22,
    )
    rel = ta - ta[0]
    first: Any = None
    for i, j in enumerate(robot.chain.joints):
        revolute = j.kind == "revolute"
        k = (180.0 / math.pi if revolute else 1000.0) if degrees else 1.0
        unit = ("°" if revolute else " mm") if degrees else ("rad" if revolute else "m")
        ax = fig.add_subplot(gs[i, 0], label=f"q:{j.name}", sharex=first)
        first = first or ax
        ax.plot(rel, qa[:, i] * k, color="#1f77b4", lw=1.8, gid=f"q:{j.name}")
        y = _view_range(qa[:, i] * k, (j.lower * k, j.upper * k))
        _limits(ax, (j.lower * k, j.upper * k), y, f"limit:{j.name}")
        bad = (qa[:, i] < j.lower - 1e-9) | (qa[:, i] > j.upper + 1e-9)
        if bad.any():
            ax.plot(rel[bad], qa[bad, i] * k, ".", color=BAD_COLOR, ms=4)
        ax.set_ylabel(f"{j.name}\n({unit.strip()})", fontsize=9)
        vx = fig.add_subplot(gs[i, 1], label=f"qd:{j.name}", sharex=first)
        vel = qda[:, i] * k
        vx.plot(rel, vel, color="#9467bd", lw=1.8, gid=f"qd:{j.name}")
        vy = _view_range(vel, (-j.velocity * k, j.velocity * k))
        _limits(vx, (-j.velocity * k, j.velocity * k), vy, f"vlimit:{j.name}")
        fast = np.abs(qda[:, i]) > j.velocity + 1e-9
        if fast.any():
            vx.plot(rel[fast], vel[fast], ".", color=BAD_COLOR, ms=4)
        vx.set_ylabel(f"({unit.strip()}/s)", fontsize=9)
        for a in (ax, vx):
            a.grid(True, color="#e6e6e6", lw=0.7)
            a.tick_params(labelsize=8)
            if i < n - 1:
                a.tick_params(labelbottom=False)
        if i == 0:
            ax.set_title("joint values (dashed: position limits)", fontsize=10)
            vx.set_title("joint velocities (dashed: velocity limits" + vnote + ")", fontsize=10)
        if i == n - 1:
            ax.set_xlabel("time (s)")
            vx.set_xlabel("time (s)")
    fig.suptitle(f"{robot.name}: a {ta[-1] - ta[0]:.2f} s move", fontsize=12)
    fig.canvas.draw()
    if path is not None:
        save(fig, path)
    return fig
