"""MJCF (MuJoCo's model format) generated from a robot's chain, its collision shapes and its world,
so any robot robokin loads can be simulated. Plain text from NumPy: MuJoCo itself is not needed to
write it.

The model mirrors the chain one to one: a fixed ``base`` body at ``T_world_base``; for joint ``i``
a body ``<joint>/link`` at ``origin_i`` in its parent with a hinge (revolute) or slide (prismatic)
joint of the same name, axis and range; the ``tool`` site at the chain's tool pose. A robot with a
gripper gets a ``gripper`` body at the tool pose holding two finger bodies ``finger_left`` and
``finger_right`` on slide joints of the same names, each at the gripper value. Their frames are
robokin's finger frames (:mod:`robokin.shapes`): at the gripper value ``g`` the left finger's body
is at ``+(g - lower)`` along the tool's y axis, the right one at ``-(g - lower)`` turned by
``Rx(pi)``, so that the opening between them is ``2 (g - lower)`` (:mod:`robokin.gripper`).

What is drawn and what collides are the robot's collision shapes (``robot.collision.shapes``: the
robot file's shapes, or stand-in capsules), each a geom named after its shape on the body of its
link (``tool`` shapes on the last link at the tool pose, finger shapes on the finger bodies), with
no mass.

The world is the robot's scene (``robot.world``): the table as a plane named :data:`TABLE` whose
top is ``z = table_z``, each fixed obstacle a static geom named after it, and each object the tool
carries a geom on the last link. Contacts are on between exactly the pairs robokin's own check
measures (``robot.collision.pairs(robot.world)``), each an explicit MuJoCo ``<pair>`` of the two
geoms (margin and gap 0; stiff, :data:`CONTACT_TIME`): every geom robokin writes has
``contype = 0``, so no other pair of them ever touches; adjacent links, the two fingers and the
pairs the robot file or the scene allow are simply not listed. Their ``conaffinity`` is
:data:`SCENE_BIT`, so an object a scene adds with ``contype = SCENE_BIT`` (the pick-and-place
cube) collides with all of them.

Mass does not come from the collision shapes. A link with mass properties in the robot file
(``robot.inertials``: ROBOTIS's for the OMX) gets them as its body's ``<inertial>``; any other
link, as before those existed, invisible non-colliding geoms (group :data:`MASS_GROUP`: a sphere at
each joint, a capsule along each link, a box for each finger) at density :data:`DENSITY`. A payload
(``robot.payload``, kg) is a point mass at the tool (body :data:`PAYLOAD_BODY`).

The joints are driven in one of two ways. With ``servos`` (the servo model: see
:mod:`robokin.backends.servo`) each joint has the servo's armature, Coulomb friction and damping,
gravity is not compensated, and one motor ``<joint>/duty`` whose force is
``stall_torque * duty - (stall_torque / no_load_speed) * speed`` (MuJoCo's affine bias: the
torque-speed line), the duty in [-1, 1] set by the servo's controller every physics step. Without
(ideal servos), every joint has a position actuator ``<joint>/q`` and a velocity actuator
``<joint>/qd`` (together a PD controller that tracks position and velocity, with the gains given),
and gravity is compensated through the actuators (``actuatorgravcomp``), as a servo's integral term
would. The fingers have position actuators ``finger_left/q`` and ``finger_right/q`` either way.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence

import numpy as np

from robokin.dynamics import combined
from robokin.errors import InputError
from robokin.geometry import Array
from robokin.model import Gripper, Inertial, Robot, Servo
from robokin.scene import TABLE as TABLE_NAME
from robokin.shapes import BASE, FINGER_LEFT, FINGER_RIGHT, TOOL, Shape

#: link density (kg/m^3), about that of a plastic-and-servo arm
DENSITY = 1000.0
#: physics time step (s)
DEFAULT_TIMESTEP = 0.002
TOOL_SITE = "tool"
FINGERS = (FINGER_LEFT, FINGER_RIGHT)
#: the table's geom
TABLE = TABLE_NAME
#: the body holding the fingers, at the tool pose
GRIPPER_BODY = "gripper"
#: the body of the payload (``robot.payload``), at the tool point
PAYLOAD_BODY = "payload"
#: the ``conaffinity`` bit of every geom robokin writes: objects a scene adds with this ``contype``
#: collide with the arm, the table and the obstacles
SCENE_BIT = 2
#: the contacts' time constant (s; at least two time steps): stiff, so that a servo pressing the
#: arm on the table sinks it by millimetres, not centimetres
CONTACT_TIME = 0.004
#: the contacts' impedance (MuJoCo's ``solimp``)
CONTACT_IMPEDANCE = "0.95 0.99 0.001"
#: the geom group of the invisible geoms that carry the mass (MuJoCo's viewer shows groups 0-2)
MASS_GROUP = 3

_ARM_COLORS = ("0.95 0.55 0.1 1", "0.2 0.45 0.85 1")
_BASE_COLOR = "0.3 0.3 0.35 1"
_FINGER_COLOR = "0.8 0.8 0.85 1"
_OBSTACLE_COLOR = "0.45 0.65 0.4 1"
_CARRIED_COLOR = "0.85 0.3 0.6 1"
_TABLE_COLOR = "0.72 0.6 0.45 1"
_MASS_COLOR = "0.5 0.5 0.5 0.3"
_RX_PI = np.diag([1.0, -1.0, -1.0, 1.0])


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


def _reach(robot: Robot) -> float:
    lengths = [float(np.linalg.norm(j.origin[:3, 3])) for j in robot.chain.joints[1:]]
    return sum(lengths) + float(np.linalg.norm(robot.chain.tool[:3, 3]))


def link_radius(robot: Robot) -> float:
    """The radius (m) of the mass-carrying capsules: 4% of the summed link lengths, within [6 mm, 50 mm]."""
    return min(max(0.04 * _reach(robot), 0.006), 0.05)


def body_name(link: str) -> str:
    """The MuJoCo body of a joint's link (``joint2`` -> ``joint2/link``)."""
    return f"{link}/link"


def _mass(body: ET.Element, **attrs: str) -> None:
    """A geom that carries mass only: not drawn (group :data:`MASS_GROUP`), never in contact."""
    ET.SubElement(
        body, "geom", {"group": str(MASS_GROUP), "contype": "0", "conaffinity": "0", "rgba": _MASS_COLOR, **attrs}
    )


def _link_mass(body: ET.Element, to: Array, r: float) -> None:
    """A sphere at the body's origin and a capsule from it to ``to`` (3,) in the body's frame."""
    _mass(body, type="sphere", size=_num([r * 1.2]))
    if float(np.linalg.norm(to)) > r * 0.5:
        _mass(body, type="capsule", fromto=_num([0.0, 0.0, 0.0, *to]), size=_num([r]))


def _inertial(body: ET.Element, parts: Sequence[Inertial]) -> None:
    mass, com, J = combined(
        [(p.mass, np.asarray(p.com, dtype=float), np.asarray(p.inertia, dtype=float)) for p in parts]
    )
    ET.SubElement(
        body,
        "inertial",
        pos=_num(com),
        mass=repr(mass),
        fullinertia=_num([J[0, 0], J[1, 1], J[2, 2], J[0, 1], J[0, 2], J[1, 2]]),
    )


#: the payload's radius (m) for its inertia: a small dense ball
PAYLOAD_RADIUS = 0.01


def _size(s: Shape) -> str:
    h = s.half
    if s.kind == "sphere":
        return _num([h[0]])
    if s.kind in ("capsule", "cylinder"):
        return _num([h[0], h[1]])
    return _num(h)


def shape_geom(parent: ET.Element, s: Shape, T: Array, rgba: str) -> ET.Element:
    """The geom of shape ``s`` at ``T`` (``T_body_shape``) in ``parent``: named after it, drawn,
    massless, in contact only through explicit pairs (see the module)."""
    g = ET.SubElement(
        parent,
        "geom",
        name=s.name,
        type=s.kind,
        size=_size(s),
        rgba=rgba,
        density="0",
        contype="0",
        conaffinity=str(SCENE_BIT),
    )
    _place(g, T)
    return g


def _fingers(parent: ET.Element, g: Gripper, tool: Array, r: float, comp: bool) -> dict[str, ET.Element]:
    """The gripper body at ``tool`` in ``parent`` and the two fingers on their slide joints
    (gravity compensated when ``comp``)."""
    holder = ET.SubElement(parent, "body", name=GRIPPER_BODY)
    _place(holder, tool)
    length, thick = 2.5 * r, 0.4 * r
    out: dict[str, ET.Element] = {}
    for name, frame in zip(FINGERS, (np.eye(4), _RX_PI), strict=True):
        T = frame.copy()
        T[1, 3] = -g.lower if name == FINGER_LEFT else g.lower  # at the value g: +-(g - lower)
        finger = ET.SubElement(holder, "body", {"name": name, **({"gravcomp": "1"} if comp else {})})
        _place(finger, T)
        attrs = {
            "name": name,
            "type": "slide",
            "axis": "0 1 0",  # away from the other finger (the right finger's frame is turned)
            "range": _num([g.lower, g.upper]),
        }
        if comp:
            attrs["actuatorgravcomp"] = "true"
        ET.SubElement(finger, "joint", attrs)
        # the mass of the fingers as before the collision shapes: 2 mm apart at the closed limit
        _mass(
            finger,
            type="box",
            pos=_num([-length / 2.0, thick / 2.0 + 0.001, 0.0]),
            size=_num([length / 2.0, thick / 2.0, thick * 1.5]),
        )
        out[name] = finger
    return out


def _check_names(robot: Robot, shapes: tuple[Shape, ...]) -> None:
    seen: set[str] = set()
    for s in shapes:
        if not s.name:
            raise InputError(f"{robot.name}: every collision shape needs a name for the simulator")
        if s.name in seen or s.name == TABLE:
            raise InputError(
                f"{robot.name}: the simulator names each geom after its shape, and {s.name!r} is taken twice "
                f"(the robot's shapes, the obstacles and {TABLE!r} need different names)"
            )
        seen.add(s.name)


def mjcf(
    robot: Robot,
    *,
    timestep: float = DEFAULT_TIMESTEP,
    gains: Mapping[str, tuple[float, float]] | None = None,
    servos: Sequence[Servo] | None = None,
) -> str:
    """The MJCF text of ``robot`` in its world ``robot.world`` (see the module's description).

    ``gains`` maps a joint (or finger) name to its ideal servo's ``(kp, kv)``; joints not in it
    get placeholders (``robokin.backends.sim.tuned_mjcf`` fills them from the model's inertia).
    ``servos`` (one per joint) gives the servo model instead (see the module): no gravity
    compensation, each joint's armature, friction and damping, and a ``<joint>/duty`` motor.
    """
    if servos is not None and len(servos) != robot.dof:
        raise ValueError(f"{robot.name} has {robot.dof} joints, and {len(servos)} servos were given")
    chain = robot.chain
    world_scene = robot.world
    shapes = robot.collision.shapes
    _check_names(robot, shapes + world_scene.obstacles)
    r = link_radius(robot)
    root = ET.Element("mujoco", model=robot.name)
    ET.SubElement(root, "compiler", angle="radian", autolimits="true")
    ET.SubElement(root, "option", timestep=repr(timestep), integrator="implicitfast", gravity="0 0 -9.81")
    ET.SubElement(root, "default").append(ET.Element("geom", density=repr(DENSITY)))
    world = ET.SubElement(root, "worldbody")
    ET.SubElement(world, "light", pos="0 0 3", dir="0 0 -1")
    if world_scene.table:
        half = max(1.0, 2.0 * _reach(robot))  # drawn this far around the base; collides everywhere
        ET.SubElement(
            world,
            "geom",
            name=TABLE,
            type="plane",
            pos=_num([chain.base[0, 3], chain.base[1, 3], world_scene.table_z]),
            size=_num([half, half, 0.01]),
            rgba=_TABLE_COLOR,
            contype="0",
            conaffinity=str(SCENE_BIT),
        )
    for s in world_scene.fixed:
        shape_geom(world, s, s.pose, _OBSTACLE_COLOR)
    body = ET.SubElement(world, "body", name="base")
    _place(body, chain.base)
    bodies: dict[str, ET.Element] = {BASE: body}
    inertials: dict[str, list[Inertial]] = {}
    for part in robot.inertials:
        inertials.setdefault(part.link, []).append(part)
    if BASE in inertials:
        _inertial(body, inertials[BASE])
    else:
        _mass(body, type="cylinder", size=_num([2.0 * r, r / 2.0]))
        first = chain.joints[0].origin[:3, 3] if chain.joints else chain.tool[:3, 3]
        if float(np.linalg.norm(first)) > r * 0.5:
            _mass(body, type="capsule", fromto=_num([0, 0, 0, *first]), size=_num([r]))
    comp = {} if servos is not None else {"gravcomp": "1"}
    for i, joint in enumerate(chain.joints):
        body = ET.SubElement(body, "body", {"name": body_name(joint.name), **comp})
        bodies[joint.name] = body
        _place(body, joint.origin)
        attrs = {
            "name": joint.name,
            "type": "hinge" if joint.kind == "revolute" else "slide",
            "axis": _num(joint.axis),
            "range": _num([joint.lower, joint.upper]),
        }
        if servos is None:
            attrs["actuatorgravcomp"] = "true"
        else:
            sv = servos[i]
            attrs.update(armature=repr(sv.armature), frictionloss=repr(sv.friction), damping=repr(sv.damping))
        ET.SubElement(body, "joint", attrs)
        if joint.name in inertials:
            _inertial(body, inertials[joint.name])
        else:
            nxt = chain.joints[i + 1].origin[:3, 3] if i + 1 < chain.dof else chain.tool[:3, 3]
            _link_mass(body, nxt, r)
    last = body
    if robot.payload > 0.0:  # held at the tool point
        load = ET.SubElement(last, "body", name=PAYLOAD_BODY)
        _place(load, chain.tool)
        inertia = 0.4 * robot.payload * PAYLOAD_RADIUS**2
        ET.SubElement(load, "inertial", pos="0 0 0", mass=repr(robot.payload), diaginertia=_num([inertia] * 3))
    site = ET.SubElement(last, "site", name=TOOL_SITE, size=_num([r / 2.0]), rgba="1 0.1 0.1 1")
    _place(site, chain.tool)
    fingers = _fingers(last, robot.gripper, chain.tool, r, servos is None) if robot.gripper is not None else {}
    index = {name: i for i, name in enumerate(robot.joint_names)}
    for s in shapes:
        if s.link in fingers:
            shape_geom(fingers[s.link], s, s.pose, _FINGER_COLOR)
        elif s.link in (TOOL, FINGER_LEFT, FINGER_RIGHT):  # fingers of a robot without a gripper: closed
            shape_geom(last, s, chain.tool @ (_RX_PI if s.link == FINGER_RIGHT else np.eye(4)) @ s.pose, _FINGER_COLOR)
        else:
            color = _BASE_COLOR if s.link == BASE else _ARM_COLORS[index[s.link] % 2]
            shape_geom(bodies[s.link], s, s.pose, color)
    for s in world_scene.carried:
        shape_geom(last, s, chain.tool @ s.pose, _CARRIED_COLOR)
    contact = ET.SubElement(root, "contact")
    stiff = {"solref": _num([max(CONTACT_TIME, 2.0 * timestep), 1.0]), "solimp": CONTACT_IMPEDANCE}
    for a, b in robot.collision.pairs(world_scene).names:
        ET.SubElement(contact, "pair", {"geom1": a, "geom2": b, "margin": "0", "gap": "0", **stiff})
    actuators = ET.SubElement(root, "actuator")
    gains = gains or {}
    for i, joint in enumerate(chain.joints):
        if servos is not None:  # the torque-speed line: stall_torque * duty - back_emf * speed
            sv = servos[i]
            ET.SubElement(
                actuators,
                "general",
                name=f"{joint.name}/duty",
                joint=joint.name,
                gainprm=repr(sv.stall_torque),
                biastype="affine",
                biasprm=_num([0.0, 0.0, -sv.back_emf]),
                ctrlrange="-1 1",
            )
            continue
        kp, kv = gains.get(joint.name, (1.0, 1.0))
        ET.SubElement(actuators, "position", name=f"{joint.name}/q", joint=joint.name, kp=repr(kp))
        ET.SubElement(actuators, "velocity", name=f"{joint.name}/qd", joint=joint.name, kv=repr(kv))
    if robot.gripper is not None:
        for name in FINGERS:
            kp, kv = gains.get(name, (1.0, 0.1))
            ET.SubElement(actuators, "position", name=f"{name}/q", joint=name, kp=repr(kp), kv=repr(kv))
    ET.indent(root)
    return ET.tostring(root, encoding="unicode") + "\n"
