"""The viewer's 3D scene: rotations as viser wants them (quaternions), an arm drawn from
:meth:`Robot.fk_frames` (:class:`ArmDrawing`), and frame axes with their names.

Nothing here imports viser: the functions take the server's ``scene`` (``server.scene``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from robokin.geometry import Array
from robokin.model import Robot

ARM_LINK = (170, 178, 190)
ARM_JOINT = (40, 70, 140)
ARM_BASE = (60, 60, 60)
TOOL = (255, 127, 14)


def quaternion(R: Array) -> Array:
    """Unit quaternion ``(w, x, y, z)`` of a rotation matrix (3, 3), w >= 0."""
    m = np.asarray(R, dtype=float)
    t = m[0, 0] + m[1, 1] + m[2, 2]
    if t > 0.0:
        s = 2.0 * math.sqrt(t + 1.0)
        q = np.array([0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s])
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        q = np.array([(m[2, 1] - m[1, 2]) / s, 0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s])
    elif m[1, 1] > m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        q = np.array([(m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s])
    else:
        s = 2.0 * math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        q = np.array([(m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s])
    q /= np.linalg.norm(q)
    out: Array = -q if q[0] < 0.0 else q
    return out


def rotation(wxyz: Sequence[float] | Array) -> Array:
    """Rotation matrix of a quaternion ``(w, x, y, z)`` (normalised first)."""
    w, x, y, z = np.asarray(wxyz, dtype=float) / np.linalg.norm(np.asarray(wxyz, dtype=float))
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def _z_to(d: Array) -> Array:
    """A rotation taking +z onto the unit vector ``d`` (cylinders in viser lie along their z)."""
    z = np.array([0.0, 0.0, 1.0])
    c = float(np.clip(z @ d, -1.0, 1.0))
    axis = np.cross(z, d)
    s = float(np.linalg.norm(axis))
    if s < 1e-12:
        return np.eye(3) if c > 0 else np.diag([1.0, -1.0, -1.0])
    k = axis / s
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    out: Array = np.eye(3) + s * K + (1 - c) * (K @ K)
    return out


def node_pose(T: Array) -> dict[str, tuple[float, ...]]:
    """A scene node's ``position`` and ``wxyz`` for the pose ``T`` (4, 4)."""
    return {"position": tuple(float(v) for v in T[:3, 3]), "wxyz": tuple(float(v) for v in quaternion(T[:3, :3]))}


def move_nodes(nodes: Sequence[Any], frames: Array) -> None:
    """Put each scene node at its pose of ``frames`` (one (4, 4) pose per node)."""
    for node, T in zip(nodes, frames, strict=True):
        p = node_pose(T)
        node.position, node.wxyz = p["position"], p["wxyz"]


def add_axes(scene: Any, prefix: str, robot: Robot, q: Array, names: Sequence[str], size: float) -> list[Any]:
    """A hidden frame node with axes and a name label at each frame of ``robot.fk_frames(q)``."""
    frames = robot.fk_frames(q)
    out = []
    for k, T in enumerate(frames):
        node = scene.add_frame(
            f"{prefix}/f{k}",
            show_axes=True,
            axes_length=0.12 * size,
            axes_radius=0.006 * size,
            visible=False,
            **node_pose(T),
        )
        scene.add_label(f"{prefix}/f{k}/name", names[k], font_screen_scale=0.65)
        out.append(node)
    return out


class ArmDrawing:
    """One arm in the scene: a node per frame of :meth:`Robot.fk_frames` carrying link cylinders,
    joint cylinders (along each joint axis), a base box and a tool sphere. :meth:`update` only
    moves the frame nodes."""

    def __init__(
        self,
        scene: Any,
        prefix: str,
        robot: Robot,
        q: Array,
        *,
        size: float,
        link: tuple[int, int, int],
        joint: tuple[int, int, int],
        opacity: float | None = None,
        visible: bool = True,
        thickness: float = 1.0,
    ) -> None:
        """``thickness`` scales the links, joints and base (not the tool sphere): below 1, a
        skeleton inside the arm's drawn shapes."""
        self.robot, self.prefix = robot, prefix
        frames = robot.fk_frames(q)
        self.nodes = [
            scene.add_frame(f"{prefix}/f{k}", show_axes=False, visible=visible, **node_pose(frames[k]))
            for k in range(frames.shape[0])
        ]
        self.parts: list[Any] = []
        r = 0.035 * size * thickness
        kw: dict[str, Any] = {"opacity": opacity, "cast_shadow": False, "receive_shadow": False}
        for k in range(frames.shape[0] - 1):
            # the next frame's origin, seen from this frame: fixed for a revolute joint
            d = np.linalg.solve(frames[k], frames[k + 1])[:3, 3]
            length = float(np.linalg.norm(d))
            if length < 1e-6:
                continue
            self.parts.append(
                scene.add_cylinder(
                    f"{prefix}/f{k}/link",
                    radius=r,
                    height=length,
                    color=link,
                    position=tuple(d / 2.0),
                    wxyz=tuple(quaternion(_z_to(d / length))),
                    **kw,
                )
            )
        for k, j in enumerate(robot.chain.joints, start=1):
            self.parts.append(
                scene.add_cylinder(
                    f"{prefix}/f{k}/joint",
                    radius=1.45 * r,
                    height=3.2 * r,
                    color=joint,
                    wxyz=tuple(quaternion(_z_to(j.axis / np.linalg.norm(j.axis)))),
                    **kw,
                )
            )
        self.parts.append(scene.add_box(f"{prefix}/f0/base", color=ARM_BASE, dimensions=(6 * r, 6 * r, 2 * r), **kw))
        last = frames.shape[0] - 1
        self.parts.append(scene.add_icosphere(f"{prefix}/f{last}/tool", radius=0.042 * size, color=TOOL, **kw))

    def update(self, frames: Array) -> None:
        """Move the drawing to the frames ``(n + 2, 4, 4)`` of one configuration."""
        move_nodes(self.nodes, frames)

    def set_visible(self, visible: bool) -> None:
        for node in self.nodes:
            node.visible = visible

    def set_color(self, color: tuple[int, int, int]) -> None:
        for part in self.parts:
            part.color = color
