"""Collision shapes: the convex primitives robokin checks motion against.

A :class:`Shape` is a sphere, capsule, cylinder or box with a fixed pose in the frame it moves with
(its ``link``): the robot's base, the link a joint moves, the tool, a gripper finger, or the world
for an obstacle. Capsules and cylinders lie along their own z axis, centred on their origin, as in
URDF and MuJoCo. Sizes follow URDF: a box gives its full edge lengths, a capsule and a cylinder a
radius and the length of their straight part.

Internally every shape is described by ``half``, three numbers in metres:

=========  ===========================================
kind       ``half``
=========  ===========================================
sphere     (radius, 0, 0)
capsule    (radius, half length of the segment, 0)
cylinder   (radius, half length, 0)
box        (half x, half y, half z)
=========  ===========================================

The table is not a shape here: it is a half space (:class:`robokin.scene.Scene`).

Finger frames: a robot with a gripper has two more frames, on its tool frame's y axis. With the
gripper's opening ``w`` (:mod:`robokin.gripper`: the width between the fingers),
``T_tool_finger_left = Trans(0, +w/2, 0)`` and ``T_tool_finger_right = Trans(0, -w/2, 0) @ Rx(pi)``:
each finger frame sits on that finger's inner face with its +y pointing away from the other finger,
so one description of a finger (a box from y = 0 outwards) serves both.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from robokin.geometry import Array

ShapeKind = Literal["sphere", "capsule", "cylinder", "box"]
KINDS: tuple[ShapeKind, ...] = ("sphere", "capsule", "cylinder", "box")

#: the largest size (m) of a shape: each radius, length or box edge
MAX_SIZE = 100.0
#: the smallest (m): a shape thinner than a hair is a typing mistake
MIN_SIZE = 1e-4

#: the frame of an obstacle that stands in the world (not on the robot)
WORLD = "world"
#: the robot's base frame
BASE = "base"
#: the tool frame
TOOL = "tool"
#: the gripper's fingers, each moved by the gripper value along its parent frame's y axis
FINGER_LEFT = "finger_left"
FINGER_RIGHT = "finger_right"


@dataclass(frozen=True, eq=False)
class Shape:
    """One convex primitive.

    Attributes
    ----------
    kind : "sphere", "capsule", "cylinder" or "box"
    half : (3,) array
        Its size in half measures (see the module docstring), m.
    pose : (4, 4) array
        ``T_link_shape``: where the shape's centre is in its link's frame.
    link : str
        What it moves with: :data:`WORLD`, :data:`BASE`, a joint's name (the link that joint
        moves), :data:`TOOL`, :data:`FINGER_LEFT` or :data:`FINGER_RIGHT`.
    name : str
        Unique on its robot or in its scene; what refusals print ("servo2", "finger_left").
    source : str
        Where its numbers come from (a datasheet, a drawing, an estimate), for the docs.
    """

    kind: ShapeKind
    half: Array
    pose: Array = field(default_factory=lambda: np.eye(4))
    link: str = WORLD
    name: str = ""
    source: str = ""

    @property
    def radius(self) -> float:
        """The largest distance (m) of a point of the shape from its centre."""
        h = self.half
        if self.kind == "sphere":
            return float(h[0])
        if self.kind == "capsule":
            return float(h[0] + h[1])
        if self.kind == "cylinder":
            return float(math.hypot(h[0], h[1]))
        return float(np.linalg.norm(h))

    def size_text(self) -> str:
        """Its size the way a robot or scene file writes it, in mm."""
        h = self.half * 1000.0
        if self.kind == "sphere":
            return f"sphere r {h[0]:.1f} mm"
        if self.kind in ("capsule", "cylinder"):
            return f"{self.kind} r {h[0]:.1f} x {2 * h[1]:.1f} mm"
        return f"box {2 * h[0]:.1f} x {2 * h[1]:.1f} x {2 * h[2]:.1f} mm"

    def moved(self, T: Array, link: str | None = None) -> Shape:
        """The same shape at ``T @ pose``, optionally on another link."""
        return Shape(
            self.kind, self.half, np.asarray(T, dtype=float) @ self.pose, link or self.link, self.name, self.source
        )


def sphere(radius: float, pose: Array | None = None, *, link: str = WORLD, name: str = "", source: str = "") -> Shape:
    return Shape("sphere", np.array([radius, 0.0, 0.0]), _pose(pose), link, name, source)


def capsule(
    radius: float, length: float, pose: Array | None = None, *, link: str = WORLD, name: str = "", source: str = ""
) -> Shape:
    """A capsule along its z axis: a segment of ``length`` swept by a ball of ``radius``."""
    return Shape("capsule", np.array([radius, length / 2.0, 0.0]), _pose(pose), link, name, source)


def cylinder(
    radius: float, length: float, pose: Array | None = None, *, link: str = WORLD, name: str = "", source: str = ""
) -> Shape:
    """A solid cylinder along its z axis, ``length`` long."""
    return Shape("cylinder", np.array([radius, length / 2.0, 0.0]), _pose(pose), link, name, source)


def box(
    size: tuple[float, float, float] | Array,
    pose: Array | None = None,
    *,
    link: str = WORLD,
    name: str = "",
    source: str = "",
) -> Shape:
    """A box of full edge lengths ``size`` (x, y, z), centred on its pose."""
    s = np.asarray(size, dtype=float)
    return Shape("box", s / 2.0, _pose(pose), link, name, source)


def _pose(pose: Array | None) -> Array:
    return np.eye(4) if pose is None else np.asarray(pose, dtype=float)
