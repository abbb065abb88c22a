"""Draw an arm: its collision shapes as solids (:mod:`robokin.viz.bodies`), the table and the
obstacles, and over them the kinematic skeleton from :meth:`Robot.fk_frames` (links, joints, every
frame's axes and the tool).

The picture of :func:`plot_pose` has three panels: a 3D view with each frame's axes (x red, y green,
z blue) and its name, a side view (world x–z, seen from -y) and a top view (world x–y). The panels
are labelled ``"3d"``, ``"side"`` and ``"top"`` (``Axes.get_label()``), the tool marker has gid
``"tool"``, each solid the gid ``"<role>:<name>"`` (role robot, obstacle, carried or object) and the
table ``"table"``, so a program (or a test) can find where each was drawn.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from robokin import validate
from robokin.errors import InputError
from robokin.geometry import Array
from robokin.model import Robot
from robokin.scene import Scene
from robokin.viz.bodies import Bodies, Extra, Outlines2D, draw_bodies_3d, draw_table_2d, draw_table_3d, eye_direction
from robokin.viz.figure import AXIS_COLORS, BAD_COLOR, JOINT_FACE, LINK_COLOR, TOOL_COLOR, new_figure, save

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

#: (horizontal, vertical) world axes of the 2D views
PLANES = {"side": (0, 2), "top": (0, 1)}
PLANE_TITLES = {"side": "side view (x–z, seen from −y)", "top": "top view (x–y, seen from above)"}


def one_configuration(robot: Robot, q: object) -> Array:
    """``q`` as one ``(n,)`` configuration of ``robot``, or InputError."""
    v = np.asarray(validate.joint_values(q, robot.joint_names), dtype=float)
    if v.ndim != 1:
        raise InputError(f"expected one configuration of {robot.dof} joint values, got shape {v.shape}")
    return v


def frame_labels(robot: Robot) -> list[str]:
    """Names of the frames of :meth:`Robot.fk_frames`: the base, each joint's child frame, the tool."""
    return ["base", *robot.joint_names, robot.chain.tool_name]


def arm_size(robot: Robot) -> float:
    """The length of the chain (m): the sum of the distances between consecutive frame origins at q = 0."""
    P = robot.fk_frames(np.zeros(robot.dof))[:, :3, 3]
    return max(float(np.sum(np.linalg.norm(np.diff(P, axis=0), axis=1))), 1e-3)


def joint_axes(robot: Robot, frames: Array) -> Array:
    """World direction ``(n, 3)`` of each joint's axis in the frames ``(n + 2, 4, 4)``."""
    return np.array([frames[k + 1, :3, :3] @ j.axis for k, j in enumerate(robot.chain.joints)])


def fmt_q_deg(robot: Robot, q: Array) -> str:
    """Joint values for a caption: degrees for revolute joints, millimetres for prismatic ones."""
    parts = []
    for j, v in zip(robot.chain.joints, q, strict=True):
        parts.append(f"{math.degrees(v):.1f}°" if j.kind == "revolute" else f"{v * 1000:.1f} mm")
    return "(" + ", ".join(parts) + ")"


class Arm2D:
    """An arm drawn on 2D axes as the projection onto two world axes; :meth:`update` moves it."""

    def __init__(
        self,
        ax: Axes,
        robot: Robot,
        plane: tuple[int, int],
        *,
        triad: float,
        frames_shown: bool = True,
        thin: bool = False,
    ):
        """``thin``: a skeleton over the drawn solids (thinner links, smaller joints)."""
        self.ax, self.robot, self.plane, self.triad = ax, robot, plane, triad
        lw, ms = (1.6, 4.5) if thin else (4.0, 7.0)
        (self.links,) = ax.plot([], [], "-", color=LINK_COLOR, lw=lw, solid_capstyle="round", zorder=2)
        (self.joints,) = ax.plot([], [], "o", ms=ms, mfc=JOINT_FACE, mec="black", mew=1.0, zorder=4)
        (self.base,) = ax.plot([], [], "s", ms=9, color="black", zorder=3)
        self.axes_lines = [
            [ax.plot([], [], "-", color=c, lw=1.4, zorder=3)[0] for c in AXIS_COLORS]
            for _ in range(robot.dof + 2 if frames_shown else 0)
        ]
        (self.tool,) = ax.plot([], [], "*", ms=14, color=TOOL_COLOR, mec="black", mew=0.6, zorder=6, gid="tool")

    def artists(self) -> list[Any]:
        """Every artist this arm owns (to animate them)."""
        return [self.links, self.joints, self.base, *(x for lines in self.axes_lines for x in lines), self.tool]

    def update(self, frames: Array) -> None:
        """Redraw for the frames ``(n + 2, 4, 4)`` of one configuration."""
        h, v = self.plane
        P = frames[:, :3, 3]
        self.links.set_data(P[:, h], P[:, v])
        self.joints.set_data(P[1:-1, h], P[1:-1, v])
        self.base.set_data([P[0, h]], [P[0, v]])
        self.tool.set_data([P[-1, h]], [P[-1, v]])
        for k, lines in enumerate(self.axes_lines):
            for i, line in enumerate(lines):
                end = P[k] + self.triad * frames[k, :3, i]
                line.set_data([P[k, h], end[h]], [P[k, v], end[v]])


def bounds(points: Array, margin: float) -> tuple[Array, float]:
    """Centre and half-width of a cube holding ``points (N, 3)`` plus ``margin``."""
    lo, hi = points.min(axis=0), points.max(axis=0)
    return (lo + hi) / 2.0, float(np.max(hi - lo)) / 2.0 + margin


def set_square_limits(ax: Axes, centre: Array, half: float, plane: tuple[int, int]) -> None:
    """Equal scales on both axes around ``centre`` (fixed limits, so a projected point stays put)."""
    h, v = plane
    ax.set_xlim(centre[h] - half, centre[h] + half)
    ax.set_ylim(centre[v] - half, centre[v] + half)
    ax.set_aspect("equal", adjustable="box")
    ax.grid(True, color="#e6e6e6", lw=0.8)
    ax.set_xlabel("xyz"[h] + " (m)")
    ax.set_ylabel("xyz"[v] + " (m)")


def draw_arm_3d(ax: Any, robot: Robot, frames: Array, *, triad: float, labels: bool = True, thin: bool = False) -> None:
    """The arm on 3D axes: links, joints, dashed joint axes, each frame's axes and its name, the
    tool (``thin``: a skeleton over the drawn solids)."""
    ax.computed_zorder = False  # keep the tool marker on top, where a reader (and a test) looks for it
    P = frames[:, :3, 3]
    lw, s = (1.8, 22) if thin else (5.0, 55)
    ax.plot(P[:, 0], P[:, 1], P[:, 2], "-", color=LINK_COLOR, lw=lw, solid_capstyle="round", zorder=2)
    ax.scatter(*P[1:-1].T, s=s, c=JOINT_FACE, edgecolors="black", linewidths=1.0, depthshade=False, zorder=4)
    ax.scatter(*P[:1].T, s=70, c="black", marker="s", depthshade=False, zorder=3)
    for d, p in zip(joint_axes(robot, frames), P[1:-1], strict=True):
        a, b = p - 0.6 * triad * d, p + 0.6 * triad * d
        ax.plot([a[0], b[0]], [a[1], b[1]], [a[2], b[2]], "--", color="#7f7f7f", lw=1.0, zorder=3)
    names = frame_labels(robot)
    for k in range(len(P)):
        for i, c in enumerate(AXIS_COLORS):
            e = P[k] + triad * frames[k, :3, i]
            ax.plot([P[k, 0], e[0]], [P[k, 1], e[1]], [P[k, 2], e[2]], "-", color=c, lw=1.8, zorder=5)
        if labels:
            # alternate the labels above and below, so that close frames stay readable
            dz = (0.35 if k % 2 == 0 else -0.55) * triad
            name = "tool" if k == len(P) - 1 else names[k]
            ax.text(P[k, 0], P[k, 1], P[k, 2] + dz, f"{k}: {name}", fontsize=8, zorder=7)
    ax.scatter(*P[-1:].T, s=190, c=TOOL_COLOR, marker="*", edgecolors="black", linewidths=0.6, zorder=9, gid="tool")
    ax.scatter(*P[-1:].T, s=0.0, depthshade=False)  # keeps the autoscale honest for the star


def plot_pose(
    robot: Robot,
    q: object,
    path: str | os.PathLike[str] | None = None,
    *,
    dpi: float = 100.0,
    title: str | None = None,
    elev: float = 22.0,
    azim: float = -58.0,
    scene: Scene | None = None,
    opening: float | None = None,
    objects: Sequence[Extra] = (),
) -> Figure:
    """Picture of ``robot`` at ``q`` (rad/m): a labelled 3D view and side and top views, the arm's
    collision shapes drawn as solids with the table and the obstacles.

    Parameters
    ----------
    robot : Robot
    q : (n,) array_like
        One configuration, radians (metres for prismatic joints).
    path : str or PathLike, optional
        Where to write the picture (format from the suffix: .png, .svg, .pdf, ...). None: only return it.
    dpi : float
        Pixels per inch of the figure and of the written file (12 x 6.2 inches).
    title : str, optional
        Replaces the default title (robot name and joint values).
    elev, azim : float
        The 3D view's camera (degrees).
    scene : Scene, optional
        The table and obstacles to draw (default ``robot.world``); carried ones ride on the tool.
    opening : float, optional
        The gripper's opening (m, between the fingers) the finger shapes are drawn at; None: fully open.
    objects : sequence of (Shape, (4, 4) array)
        Extra objects, each drawn at ``T @ shape.pose`` (``T``: its frame in the world; with the
        shape's default identity pose, where its centre is), e.g. a cube the task moves.

    Returns
    -------
    matplotlib.figure.Figure
        Drawn, with panels labelled ``"3d"``, ``"side"`` and ``"top"``.
    """
    qv = one_configuration(robot, q)
    frames = robot.fk_frames(qv)
    size = arm_size(robot)
    triad = 0.11 * size
    bodies = Bodies(robot, scene, objects)
    poses = bodies.poses(frames, opening)
    fig = new_figure(12.0, 6.2, dpi)
    gs = fig.add_gridspec(
        2, 2, width_ratios=(1.25, 1.0), left=0.0, right=0.99, top=0.88, bottom=0.07, hspace=0.3, wspace=0.02
    )
    ax3: Any = fig.add_subplot(gs[:, 0], projection="3d", label="3d")
    draw_arm_3d(ax3, robot, frames, triad=triad, thin=True)
    ends = np.concatenate(
        [
            frames[:, :3, 3],
            (frames[:, :3, 3, None] + triad * frames[:, :3, :3]).transpose(0, 2, 1).reshape(-1, 3),
            bodies.points(poses),
        ]
    )
    centre, half = bounds(ends, 0.05 * size)
    draw_table_3d(ax3, bodies.scene, centre, half)
    draw_bodies_3d(ax3, bodies, poses, eye=eye_direction(elev, azim))
    ax3.set_xlim(centre[0] - half, centre[0] + half)
    ax3.set_ylim(centre[1] - half, centre[1] + half)
    ax3.set_zlim(centre[2] - half, centre[2] + half)
    ax3.set_box_aspect((1.0, 1.0, 1.0))
    ax3.set_xlabel("x (m)")
    ax3.set_ylabel("y (m)")
    ax3.set_zlabel("z (m)")
    ax3.view_init(elev=elev, azim=azim)
    ax3.set_title("frames: x red, y green, z blue; dashed: joint axes", fontsize=9)
    for row, name in enumerate(("side", "top")):
        ax = fig.add_subplot(gs[row, 1], label=name)
        draw_table_2d(ax, bodies.scene, PLANES[name])
        Outlines2D(ax, bodies, PLANES[name]).update(poses)
        arm = Arm2D(ax, robot, PLANES[name], triad=triad, thin=True)
        arm.update(frames)
        set_square_limits(ax, centre, half, PLANES[name])
        ax.set_title(PLANE_TITLES[name], fontsize=9)
    tool = frames[-1, :3, 3]
    caption = f"tool at ({tool[0]:.4f}, {tool[1]:.4f}, {tool[2]:.4f}) m"
    if robot.has_closed_form:
        caption += f", pitch {math.degrees(float(robot.pitch(qv))):.1f}° (+90° = pointing down)"
    fig.suptitle(title or f"{robot.name} at q = {fmt_q_deg(robot, qv)}", fontsize=13, y=0.975)
    fig.text(0.5, 0.915, caption, ha="center", fontsize=10)
    broken = robot.check_limits(qv)
    if broken:
        fig.text(0.5, 0.02, "breaks: " + "; ".join(v.describe() for v in broken), ha="center", color=BAD_COLOR)
    fig.canvas.draw()
    if path is not None:
        save(fig, path)
    return fig
