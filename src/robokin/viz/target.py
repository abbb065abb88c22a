"""The viewer's IK target: the gizmo's orientation and the pitch it shows, a translucent ghost of
every closed-form branch (green within the joint limits, red breaking one) and the table of
solutions.

Nothing here imports viser: :class:`Ghosts` takes the server's ``scene``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from robokin.geometry import Array
from robokin.ik.analytic import BRANCHES
from robokin.ik.result import IKResult
from robokin.model import Robot
from robokin.viz.scene import ArmDrawing, quaternion, rotation

GHOST_OK = (40, 200, 90)
GHOST_BAD = (230, 50, 50)
GHOST_OPACITY = 0.35


def azimuth(robot: Robot, p: Array, q: Array) -> float:
    """Direction from joint 1's axis to ``p`` (the arm's direction at ``q`` when ``p`` is on the axis)."""
    arm = robot.planar
    assert arm is not None
    dx, dy = float(p[0]) - arm.x1, float(p[1]) - arm.y1
    if math.hypot(dx, dy) < 1e-9:
        return arm.psi0 + arm.sigma[0] * float(q[0])
    return math.atan2(dy, dx)


def target_wxyz(robot: Robot, p: Array, pitch: float, q: Array) -> Array:
    """Gizmo orientation for a target: x along the tool (pitched down by ``pitch``), y the pitch axis."""
    az = azimuth(robot, p, q)
    c, s = math.cos(az), math.sin(az)
    Rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    cp, sp = math.cos(pitch), math.sin(pitch)
    Ry = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
    return quaternion(Rz @ Ry)


def pitch_of(robot: Robot, position: Array, wxyz: Sequence[float] | Array, q: Array) -> float:
    """The pitch a gizmo orientation shows at ``position``: its x axis tilted down from the
    horizontal direction away from joint 1's axis (+pi/2 = pointing down)."""
    d = rotation(wxyz)[:, 0]
    az = azimuth(robot, position, q)
    return math.atan2(-float(d[2]), float(d[0]) * math.cos(az) + float(d[1]) * math.sin(az))


class Ghosts:
    """A hidden translucent arm and a label per branch of :data:`~robokin.ik.analytic.BRANCHES`."""

    def __init__(self, scene: Any, robot: Robot, q: Array, size: float) -> None:
        self.robot = robot
        self.arms: list[ArmDrawing] = []
        self.labels: list[Any] = []
        for i, branch in enumerate(BRANCHES):
            g = ArmDrawing(
                scene,
                f"/ghost{i}",
                robot,
                q,
                size=size * 0.98,
                link=GHOST_OK,
                joint=GHOST_OK,
                opacity=GHOST_OPACITY,
                visible=False,
            )
            self.arms.append(g)
            self.labels.append(scene.add_label(f"/ghost{i}/f3/label", branch, font_screen_scale=0.7, visible=False))

    def draw(self, result: IKResult | None, show: bool) -> None:
        """Show each branch of ``result`` (when ``show``), coloured by its limits; hide the others."""
        sols = result.solutions if result is not None else ()
        by_branch = {s.branch: s for s in sols}
        for g, label, branch in zip(self.arms, self.labels, BRANCHES, strict=True):
            s = by_branch.get(branch)
            if s is None or not show:
                g.set_visible(False)
                label.visible = False
                continue
            g.update(self.robot.fk_frames(s.q))
            g.set_color(GHOST_OK if s.within_limits else GHOST_BAD)
            g.set_visible(True)
            label.visible = True
            label.text = branch + ("" if s.within_limits else " (breaks limits)")


def describe(result: IKResult, target: tuple[Array, float] | None, display: Callable[[Array], list[float]]) -> str:
    """The solutions table (markdown) of ``result`` for ``target`` (position, pitch); joints shown
    with ``display`` (degrees, mm)."""
    p, pitch = target or (np.zeros(3), 0.0)
    head = f"target ({p[0] * 1e3:.1f}, {p[1] * 1e3:.1f}, {p[2] * 1e3:.1f}) mm, pitch {math.degrees(pitch):.1f}°"
    if not result.solutions:
        return f"{head}\n\n**unreachable:** {result.reason}"
    rows = [head, "", "| branch | joints (°) | limits |", "| --- | --- | --- |"]
    for i, s in enumerate(result.solutions):
        mark = " **(best)**" if i == result.best_index else ""
        ok = "ok" if s.within_limits else "breaks " + ", ".join(v.joint for v in s.violations)
        rows.append(f"| {s.branch}{mark} | {', '.join(f'{v:.1f}' for v in display(s.q))} | {ok} |")
    if result.best is None:
        rows += ["", f"**no allowed solution:** {result.reason}"]
    return "\n".join(rows)
