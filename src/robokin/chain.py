"""A serial kinematic chain: a base pose, a list of 1-DOF joints and a fixed tool frame.

Every robot description robokin reads (its TOML robot files, URDF, a DH table) becomes one
:class:`Chain`. Joint ``i`` moves its child frame by ``T_parent_child = origin_i @ M_i(q_i)``, where
``M_i`` is a rotation about (revolute) or a translation along (prismatic) the unit ``axis_i``,
expressed in the joint frame, exactly as in URDF.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING, Literal

import numpy as np

from robokin.geometry import Array

if TYPE_CHECKING:
    from robokin.chain_codegen import CompiledChain

JointKind = Literal["revolute", "prismatic"]

#: joint values beyond a limit by less than this (rad or m) count as within it (rounding)
LIMIT_TOLERANCE = 1e-9

# The numbers a robot description may hold (``docs/robot-files.md``, "Valid ranges"): every real
# serial arm fits well inside them, and within them every computation robokin makes stays far
# from overflow and keeps its precision (a float near 100 m is exact to 1e-14 m).

#: the largest link offset (each coordinate of an origin, a tool, a base, a DH d or a), in m
MAX_LENGTH = 100.0
#: the largest travel of a prismatic joint (each limit), in m
MAX_TRAVEL = 100.0
#: the most whole turns a revolute joint's limits may reach either way
MAX_TURNS = 1000
#: the largest revolute joint limit (rad): MAX_TURNS turns
MAX_ANGLE = 2 * MAX_TURNS * math.pi  # the value of "2000*pi" in a robot file, to the last bit
#: the largest fixed angle of a frame (each rpy angle, a DH theta or alpha), in rad: two turns
MAX_FRAME_ANGLE = 4.0 * math.pi
#: the range of a velocity limit (rad/s or m/s)
VELOCITY_RANGE = (1e-6, 1e4)
#: the range of an acceleration limit (rad/s^2 or m/s^2)
ACCELERATION_RANGE = (1e-6, 1e6)


def range_problem(value: float, low: float, high: float, unit: str, what: str = "") -> str | None:
    """None when ``low <= value <= high``, else the end of a sentence: "must be within ..., got ..."."""
    if low <= value <= high:
        return None
    span = f"within ±{high:g} {unit}" if low == -high else f"from {low:g} to {high:g} {unit}"
    return f"must be {span}{f' ({what})' if what else ''}, got {value:.6g}"


@dataclass(frozen=True, eq=False)
class Joint:
    """One actuated joint.

    Attributes
    ----------
    name : str
    kind : "revolute" or "prismatic"
    origin : (4, 4) array
        Pose of the joint frame in its parent's frame at q = 0 (URDF ``<origin>``).
    axis : (3,) array
        Unit axis in the joint frame.
    lower, upper : float
        Position limits (rad or m).
    velocity : float
        Speed limit (rad/s or m/s).
    acceleration : float
        Acceleration limit used for planning (rad/s^2 or m/s^2).
    """

    name: str
    kind: JointKind
    origin: Array
    axis: Array
    lower: float
    upper: float
    velocity: float
    acceleration: float


@dataclass(frozen=True, eq=False)
class Chain:
    """A serial chain ``T_world_tool(q) = base @ prod_i(origin_i @ M_i(q_i)) @ tool``."""

    joints: tuple[Joint, ...]
    base: Array = field(default_factory=lambda: np.eye(4))
    tool: Array = field(default_factory=lambda: np.eye(4))
    tool_name: str = "tool"

    @property
    def dof(self) -> int:
        return len(self.joints)

    @cached_property
    def names(self) -> tuple[str, ...]:
        return tuple(j.name for j in self.joints)

    @cached_property
    def lower(self) -> Array:
        return np.array([j.lower for j in self.joints])

    @cached_property
    def upper(self) -> Array:
        return np.array([j.upper for j in self.joints])

    @cached_property
    def bounds(self) -> tuple[tuple[float, float], ...]:
        """Each joint's (lower, upper), widened by LIMIT_TOLERANCE: the range a value may take."""
        return tuple((j.lower - LIMIT_TOLERANCE, j.upper + LIMIT_TOLERANCE) for j in self.joints)

    @cached_property
    def wide_range(self) -> bool:
        """Whether a revolute joint's range passes +-pi, so that a wrapped angle may need a turn."""
        return any(
            j.kind == "revolute" and (j.lower < -math.pi - 1e-6 or j.upper > math.pi + 1e-6) for j in self.joints
        )

    @cached_property
    def centre(self) -> tuple[float, float, float]:
        """Where joint 1's frame is (world, m): the tool point stays within :attr:`reach` of it."""
        c = (self.base @ self.joints[0].origin)[:3, 3] if self.joints else self.base[:3, 3]
        return float(c[0]), float(c[1]), float(c[2])

    @cached_property
    def reach(self) -> float:
        """An upper bound of the tool point's distance from :attr:`centre` (m), whatever ``q``.

        ``p = c + R_1 M_1 (o_2 + R_2 M_2 (... + t))``: a revolute joint turns about an axis
        through its frame's origin and keeps distances from it, a prismatic one moves it by at
        most its largest limit, so ``|p - c|`` is at most the sum of the offsets after joint 1,
        the tool's and the prismatic travels.
        """
        r = sum(float(np.linalg.norm(j.origin[:3, 3])) for j in self.joints[1:])
        r += float(np.linalg.norm(self.tool[:3, 3]))
        r += sum(max(abs(j.lower), abs(j.upper)) for j in self.joints if j.kind == "prismatic")
        return r

    def distance_from_centre(self, point: Sequence[float]) -> float:
        """How far (m) ``point`` (world) is from :attr:`centre`."""
        cx, cy, cz = self.centre
        return math.hypot(float(point[0]) - cx, float(point[1]) - cy, float(point[2]) - cz)

    @cached_property
    def kernels(self) -> CompiledChain:
        """The chain's FK, frames and Jacobian as generated Python (:mod:`robokin.chain_codegen`),
        generated on first use: what ``robot.fk`` runs, and what the numeric solver measures with."""
        from robokin.chain_codegen import compile_chain

        return compile_chain(self)

    def with_base(self, base: Array) -> Chain:
        """The same chain on another base pose ``T_world_base``."""
        return Chain(self.joints, np.asarray(base, dtype=float), self.tool, self.tool_name)


def dh_transform(theta: float, d: float, a: float, alpha: float) -> Array:
    """Standard (distal) DH link transform ``Rz(theta) Tz(d) Tx(a) Rx(alpha)``."""
    ct, st, ca, sa = math.cos(theta), math.sin(theta), math.cos(alpha), math.sin(alpha)
    return np.array(
        [
            [ct, -st * ca, st * sa, a * ct],
            [st, ct * ca, -ct * sa, a * st],
            [0.0, sa, ca, d],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )


@dataclass(frozen=True)
class DHRow:
    """One row of a standard DH table: ``theta = q + theta_offset`` for a revolute joint."""

    joint: str
    theta_offset: float
    d: float
    a: float
    alpha: float


@dataclass(frozen=True, eq=False)
class DHTable:
    """A standard DH table, the pose of its frame 0 relative to the robot's base (``base``), and
    the tool pose in the last row's frame (``tool``)."""

    rows: tuple[DHRow, ...]
    base: Array = field(default_factory=lambda: np.eye(4))
    tool: Array = field(default_factory=lambda: np.eye(4))

    def to_chain(self, template: tuple[Joint, ...], robot_base: Array, tool_name: str = "tool") -> Chain:
        """The chain this table describes on ``robot_base`` (``T_world_base``), with joint limits
        taken from ``template`` (same joint order).

        ``Rz(off + q) Tz(d) Tx(a) Rx(alpha) = [Rz(off) Tz(d)] Rz(q) [Tx(a) Rx(alpha)]`` (Rz and Tz
        commute), so each row's constant tail becomes the origin of the next joint.
        """
        if len(template) != len(self.rows):
            raise ValueError("DH table and joint list differ in length")
        joints = []
        before = self.base  # then the previous row's Tx(a) Rx(alpha)
        for row, j in zip(self.rows, template, strict=True):
            head = dh_transform(row.theta_offset, row.d, 0.0, 0.0)
            joints.append(
                Joint(
                    j.name,
                    "revolute",
                    before @ head,
                    np.array([0.0, 0.0, 1.0]),
                    j.lower,
                    j.upper,
                    j.velocity,
                    j.acceleration,
                )
            )
            before = dh_transform(0.0, 0.0, row.a, row.alpha)
        return Chain(tuple(joints), np.asarray(robot_base, dtype=float), before @ self.tool, tool_name)
