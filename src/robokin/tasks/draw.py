"""Drawing: a shape traced by the tool point, planned and validated whole before the first move.

A drawing is two moves: a joint-space *approach* to the shape's first point (the IK solution
within limits nearest the arm's joints) and the *stroke*, the dense Cartesian path of the shape
timed from the tool speed and the joints' limits (:mod:`robokin.tasks.path`). Both are planned
and validated before either runs.

>>> import robokin
>>> from robokin.tasks.draw import plan_drawing
>>> arm = robokin.load("omx")
>>> d = plan_drawing(arm, arm.pose("home"), "heart", (0.2, 0.0, 0.05), 0.06)
>>> d.stroke.trajectory.duration > 0
True
"""

from __future__ import annotations

import math
import os
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from robokin import validate
from robokin.errors import InputError
from robokin.geometry import Array
from robokin.model import Robot
from robokin.motion.plan import MotionPlan, plan_joints
from robokin.motion.trajectory import DEFAULT_RATE
from robokin.tasks import shapes
from robokin.tasks.path import DEFAULT_ACCELERATION, PathPlan, time_path

if TYPE_CHECKING:
    from matplotlib.figure import Figure

#: the tool's default drawing speed (m/s)
DEFAULT_SPEED = 0.05


class Drawing(NamedTuple):
    """A planned drawing.

    Attributes
    ----------
    shape : str
    approach : MotionPlan
        The joint move to the first point.
    stroke : PathPlan
        The timed path along the shape.
    """

    shape: str
    approach: MotionPlan
    stroke: PathPlan


def default_pitch(plane: str) -> float:
    """The tool pitch a drawing uses unless told: pointing down on a horizontal plane (+pi/2),
    forward on a vertical one (0)."""
    return math.pi / 2.0 if plane == "horizontal" else 0.0


def plan_drawing(
    robot: Robot,
    start: object,
    shape: str,
    centre: object,
    size: float,
    *,
    pitch: float | None = None,
    plane: str = "horizontal",
    speed: float = DEFAULT_SPEED,
    acceleration: float = DEFAULT_ACCELERATION,
    points: Array | None = None,
    rate: float = DEFAULT_RATE,
) -> Drawing:
    """Plan the approach and the stroke of ``shape`` drawn around ``centre``.

    Parameters
    ----------
    robot : Robot
        An arm with closed-form IK (the OMX family).
    start : (n,) array_like
        The arm's joints now (rad).
    shape : str
        One of :data:`robokin.tasks.shapes.SHAPES`.
    centre : (3,) array_like
        The shape's centre (m, world frame).
    size : float
        The shape's size (m): a line's length, a circle's diameter, a square's side, a rhombus's
        diagonals, a heart's width, a polyline's larger side.
    pitch : float, optional
        Tool pitch (rad); default :func:`default_pitch` of the plane.
    plane : "horizontal" or "vertical"
    speed : float
        The tool's speed along the shape (m/s).
    acceleration : float
        The tool's largest acceleration (m/s^2).
    points : (M, 2) array, optional
        A polyline's points (plane coordinates).
    rate : float
        Samples per second.

    Raises
    ------
    InputError, UnreachableError, JointLimitError
        With the place where the shape cannot be drawn; nothing has moved.
    """
    if shape not in shapes.SHAPES:
        raise InputError(f"unknown shape {shape!r}; use one of: {', '.join(shapes.SHAPES)}")
    if plane not in shapes.PLANES:
        raise InputError(f"unknown plane {plane!r}; use one of: {', '.join(shapes.PLANES)}")
    c = np.asarray(validate.position(centre), dtype=float)
    # a pitch of many turns is the same direction: reduced first, it keeps its precision
    w = default_pitch(plane) if pitch is None else validate.angle(pitch, "pitch")
    uv = shapes.shape_points(shape, size, points)
    axis = robot.chain.joints[0].origin[:3, 3] if robot.dof else None
    first = shapes.place(uv[:1], c, plane, axis)[0]
    goal = robot.ik(first, w, near=start).require()  # before the dense path: a far shape is refused at once
    P = shapes.resample(shapes.place(uv, c, plane, axis))
    W = np.full(len(P), w)
    approach = plan_joints(robot, start, goal, rate=rate)
    stroke = time_path(
        robot, P, W, approach.goal, speed=speed, acceleration=acceleration, rate=rate, what=f"the {shape}"
    )
    return Drawing(shape, approach, stroke)


#: instants of a stroke at which :func:`tracking` predicts the arm's sag
SAG_SAMPLES = 64


class Tracking(NamedTuple):
    """How closely the simulated tool followed a stroke (m).

    Attributes
    ----------
    path_rms, path_max : float
        Distance from the tool site to the nearest point of the planned path.
    time_rms, time_max : float
        Distance from the tool site to where the plan puts the tool at the same instant.
    samples : int
    sag_rms : float or None
        How far the servos' stiffness predicts the tool to hang off the plan under gravity
        (:func:`robokin.motion.torque.predicted_sag` along the stroke, RMS); None when the arm
        does not sag (ideal servos).
    beyond_sag_rms : float or None
        Distance from the tool site to where the plan puts the tool once sagged (RMS): what the
        static sag does not explain (the servos' lag, friction, the 100 Hz stream).
    """

    path_rms: float
    path_max: float
    time_rms: float
    time_max: float
    samples: int
    sag_rms: float | None = None
    beyond_sag_rms: float | None = None


def distance_to_polyline(X: Array, P: Array) -> Array:
    """``(M,)`` the distance of each point ``X`` ``(M, 3)`` to the polyline ``P`` ``(N, 3)``."""
    a, b = P[:-1], P[1:]
    ab = b - a
    L2 = np.maximum(np.sum(ab * ab, axis=1), 1e-30)
    out = np.empty(len(X))
    for i0 in range(0, len(X), 256):
        x = X[i0 : i0 + 256, None, :]
        f = np.clip(np.sum((x - a) * ab, axis=-1) / L2, 0.0, 1.0)
        d = np.linalg.norm(x - (a + f[..., None] * ab), axis=-1)
        out[i0 : i0 + 256] = d.min(axis=1)
    return out


def tracking(robot: Robot, stroke: PathPlan, times: Array, positions: Array, *, sags: bool = False) -> Tracking:
    """The tracking error of tool-site ``positions`` ``(M, 3)`` recorded at stroke ``times`` ``(M,)``;
    ``sags``: the arm's servos sag under gravity (the simulator's servo model, a real arm), and the
    error is also split into the predicted sag and the rest (at :data:`SAG_SAMPLES` instants)."""
    if len(times) == 0:
        return Tracking(0.0, 0.0, 0.0, 0.0, 0)
    to_path = distance_to_polyline(positions, stroke.points)
    q, _ = stroke.trajectory.interpolate(times)
    planned = robot.fk(q)[:, :3, 3]
    to_plan = np.linalg.norm(positions - planned, axis=1)

    def rms(e: Array) -> float:
        return float(np.sqrt(np.mean(e * e)))

    sag = beyond = None
    if sags:
        from robokin.motion.torque import predicted_sag

        k = np.unique(np.linspace(0, len(times) - 1, min(SAG_SAMPLES, len(times))).round().astype(int))
        sagged = robot.fk(np.array([q[i] + predicted_sag(robot, q[i]) for i in k]))[:, :3, 3]
        sag = rms(np.linalg.norm(sagged - planned[k], axis=1))
        beyond = rms(np.linalg.norm(positions[k] - sagged, axis=1))
    return Tracking(rms(to_path), float(to_path.max()), rms(to_plan), float(to_plan.max()), len(times), sag, beyond)


def preview(robot: Robot, drawing: Drawing, path: str | os.PathLike[str]) -> Figure:
    """Draw the planned stroke (and the approach's end) over the workspace at the drawing's pitch,
    and write the picture to ``path`` (.png, .svg, ...); nothing moves.

    The side view shows the path by its horizontal distance from joint 1's axis against z, the
    top view by x and y.
    """
    from robokin.viz import plot_workspace
    from robokin.viz.figure import output_path, save

    output_path(path, (".png", ".svg", ".pdf", ".jpg", ".jpeg", ".webp"))
    P = drawing.stroke.points
    fig = plot_workspace(robot, None, pitch=float(drawing.stroke.pitches[0]), samples=200_000)
    axis = robot.chain.joints[0].origin[:3, 3] if robot.dof else np.zeros(3)
    for ax in fig.axes:
        label = ax.get_label()
        if label == "side":
            h = np.hypot(P[:, 0] - axis[0], P[:, 1] - axis[1]) + axis[0]
            ax.plot(h, P[:, 2], "-", color="#d7191c", lw=1.8, zorder=6, label=f"{drawing.shape} path")
            ax.plot(h[:1], P[:1, 2], "o", color="#d7191c", ms=5, zorder=7)
        elif label == "top":
            ax.plot(P[:, 0], P[:, 1], "-", color="#d7191c", lw=1.8, zorder=6)
            ax.plot(P[:1, 0], P[:1, 1], "o", color="#d7191c", ms=5, zorder=7)
    T = drawing.stroke.trajectory.duration
    fig.text(
        0.62,
        0.03,
        f"{drawing.shape}: {drawing.stroke.length * 1000:.0f} mm of path in {T:.2f} s "
        f"(+ {drawing.approach.trajectory.duration:.2f} s approach)\nred: the planned tool path, o: its start",
        fontsize=9.5,
        family="monospace",
        va="bottom",
    )
    save(fig, path)
    return fig
