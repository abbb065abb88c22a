"""MJCF (MuJoCo's model format) generated from a robot's chain, so any robot robokin loads can be
simulated. Plain text from NumPy: MuJoCo itself is not needed to write it.

The model mirrors the chain one to one: a fixed ``base`` body at ``T_world_base``; for joint ``i``
a body at ``origin_i`` in its parent with a hinge (revolute) or slide (prismatic) joint of the same
name, axis and range; a sphere at each joint (its servo) and a capsule along each link; the
``tool`` site at the chain's tool pose. Mass comes from the geoms (density :data:`DENSITY`).
Every joint has a position actuator ``<joint>/q`` and a velocity actuator ``<joint>/qd``
(together a PD controller that tracks position and velocity, with the gains given);
gravity is on and compensated through the actuators (``actuatorgravcomp``), as a servo's
integral term would. A robot with a gripper gets two fingers on slide joints ``finger_left`` and
``finger_right`` across the tool frame's y axis, each at the gripper value, with actuators
``finger_left/q`` and ``finger_right/q``. Contacts are off: the simulator checks motion, not
collisions.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Mapping

import numpy as np

from robokin.geometry import Array
from robokin.model import Gripper, Robot

#: link density (kg/m^3), about that of a plastic-and-servo arm
DENSITY = 1000.0
#: physics time step (s)
DEFAULT_TIMESTEP = 0.002
TOOL_SITE = "tool"
FINGERS = ("finger_left", "finger_right")


def quaternion(R: Array) -> Array:
    """``(4,)`` unit quaternion (w, x, y, z), MuJoCo's order, of a rotation matrix ``(3, 3)``."""
    m = np.asarray(R, dtype=float)
    tr = float(np.trace(m))
    if tr > 0.0:
        w = math.sqrt(1.0 + tr) * 2.0
        q = [0.25 * w, (m[2, 1] - m[1, 2]) / w, (m[0, 2] - m[2, 0]) / w, (m[1, 0] - m[0, 1]) / w]
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        w = math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2]) * 2.0
        q = [(m[2, 1] - m[1, 2]) / w, 0.25 * w, (m[0, 1] + m[1, 0]) / w, (m[0, 2] + m[2, 0]) / w]
    elif m[1, 1] > m[2, 2]:
        w = math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2]) * 2.0
        q = [(m[0, 2] - m[2, 0]) / w, (m[0, 1] + m[1, 0]) / w, 0.25 * w, (m[1, 2] + m[2, 1]) / w]
    else:
        w = math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1]) * 2.0
        q = [(m[1, 0] - m[0, 1]) / w, (m[0, 2] + m[2, 0]) / w, (m[1, 2] + m[2, 1]) / w, 0.25 * w]
    out = np.array(q)
    normalised: Array = out / np.linalg.norm(out)
    return normalised


def _num(values: object) -> str:
    return " ".join(repr(float(v)) for v in np.ravel(np.asarray(values, dtype=float)))


def _place(el: ET.Element, T: Array) -> None:
    el.set("pos", _num(T[:3, 3]))
    if not np.allclose(T[:3, :3], np.eye(3), atol=1e-15):
        el.set("quat", _num(quaternion(T[:3, :3])))


def link_radius(robot: Robot) -> float:
    """The capsule radius (m): 4% of the summed link lengths, within [6 mm, 50 mm]."""
    lengths = [float(np.linalg.norm(j.origin[:3, 3])) for j in robot.chain.joints[1:]]
    reach = sum(lengths) + float(np.linalg.norm(robot.chain.tool[:3, 3]))
    return min(max(0.04 * reach, 0.006), 0.05)


def _link(body: ET.Element, to: Array, r: float, color: str) -> None:
    """A sphere at the body's origin and a capsule from it to ``to`` (3,) in the body's frame."""
    ET.SubElement(body, "geom", type="sphere", size=_num([r * 1.2]), rgba="0.15 0.15 0.18 1")
    if float(np.linalg.norm(to)) > r * 0.5:
        ET.SubElement(body, "geom", type="capsule", fromto=_num([0.0, 0.0, 0.0, *to]), size=_num([r]), rgba=color)


def _fingers(parent: ET.Element, g: Gripper, tool: Array, r: float) -> None:
    """Two fingers on slide joints across the tool frame's y axis, at ``tool`` in ``parent``."""
    holder = ET.SubElement(parent, "body", name="gripper")
    _place(holder, tool)
    length, thick = 2.5 * r, 0.4 * r
    gap = thick / 2.0 - g.lower + 0.001  # at the closed limit the fingers are 2 mm apart
    for name, side in zip(FINGERS, (1.0, -1.0), strict=True):
        finger = ET.SubElement(holder, "body", name=name, gravcomp="1")
        ET.SubElement(
            finger,
            "joint",
            name=name,
            type="slide",
            axis=_num([0.0, side, 0.0]),
            range=_num([g.lower, g.upper]),
            actuatorgravcomp="true",
        )
        ET.SubElement(
            finger,
            "geom",
            type="box",
            pos=_num([-length / 2.0, side * gap, 0.0]),
            size=_num([length / 2.0, thick / 2.0, thick * 1.5]),
            rgba="0.8 0.8 0.85 1",
        )


def mjcf(
    robot: Robot, *, timestep: float = DEFAULT_TIMESTEP, gains: Mapping[str, tuple[float, float]] | None = None
) -> str:
    """The MJCF text of ``robot`` (see the module's description).

    ``gains`` maps a joint (or finger) name to its servo's ``(kp, kv)``; joints not in it get
    placeholders (``robokin.backends.sim.tuned_mjcf`` fills them from the model's inertia).
    """
    chain = robot.chain
    r = link_radius(robot)
    root = ET.Element("mujoco", model=robot.name)
    ET.SubElement(root, "compiler", angle="radian", autolimits="true")
    option = ET.SubElement(root, "option", timestep=repr(timestep), integrator="implicitfast", gravity="0 0 -9.81")
    ET.SubElement(option, "flag", contact="disable")
    ET.SubElement(root, "default").append(ET.Element("geom", density=repr(DENSITY)))
    world = ET.SubElement(root, "worldbody")
    ET.SubElement(world, "light", pos="0 0 3", dir="0 0 -1")
    ET.SubElement(world, "geom", name="floor", type="plane", size="2 2 0.01", rgba="0.9 0.9 0.9 1")
    body = ET.SubElement(world, "body", name="base")
    _place(body, chain.base)
    ET.SubElement(body, "geom", type="cylinder", size=_num([2.0 * r, r / 2.0]), rgba="0.3 0.3 0.35 1")
    first = chain.joints[0].origin[:3, 3] if chain.joints else chain.tool[:3, 3]
    if float(np.linalg.norm(first)) > r * 0.5:
        ET.SubElement(
            body, "geom", type="capsule", fromto=_num([0, 0, 0, *first]), size=_num([r]), rgba="0.3 0.3 0.35 1"
        )
    colors = ("0.95 0.55 0.1 1", "0.2 0.45 0.85 1")
    for i, joint in enumerate(chain.joints):
        body = ET.SubElement(body, "body", name=f"{joint.name}/link", gravcomp="1")
        _place(body, joint.origin)
        ET.SubElement(
            body,
            "joint",
            name=joint.name,
            type="hinge" if joint.kind == "revolute" else "slide",
            axis=_num(joint.axis),
            range=_num([joint.lower, joint.upper]),
            actuatorgravcomp="true",
        )
        nxt = chain.joints[i + 1].origin[:3, 3] if i + 1 < chain.dof else chain.tool[:3, 3]
        _link(body, nxt, r, colors[i % 2])
    site = ET.SubElement(body, "site", name=TOOL_SITE, size=_num([r / 2.0]), rgba="1 0.1 0.1 1")
    _place(site, chain.tool)
    if robot.gripper is not None:
        _fingers(body, robot.gripper, chain.tool, r)
    actuators = ET.SubElement(root, "actuator")
    gains = gains or {}
    for joint in chain.joints:
        kp, kv = gains.get(joint.name, (1.0, 1.0))
        ET.SubElement(actuators, "position", name=f"{joint.name}/q", joint=joint.name, kp=repr(kp))
        ET.SubElement(actuators, "velocity", name=f"{joint.name}/qd", joint=joint.name, kv=repr(kv))
    if robot.gripper is not None:
        for name in FINGERS:
            kp, kv = gains.get(name, (1.0, 0.1))
            ET.SubElement(actuators, "position", name=f"{name}/q", joint=name, kp=repr(kp), kv=repr(kv))
    ET.indent(root)
    return ET.tostring(root, encoding="unicode") + "\n"
