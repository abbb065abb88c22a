"""The pick-and-place scene: the arm's own model (:mod:`robokin.backends.mjcf`) on a table, with a
small cube to pick up.

Built from the arm's tuned MJCF text with contacts turned on for the fingers, the cube and the
table only (every other geom of the arm keeps ``contype = conaffinity = 0``): the fingers grip the
cube by friction, not by a weld. The table's top is the world's ``z = 0`` plane (where the OMX's
``link1`` frame is); the cube is a free body named :data:`CUBE`. The task hands it to the
simulator: ``SimBackend(robot, scene=pick_place_mjcf)``, or by name,
``robokin.connect("sim", scene="pick-place")`` (:data:`SCENES`, :func:`named_scene`).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from typing import TYPE_CHECKING

from robokin.errors import InputError
from robokin.model import Robot

if TYPE_CHECKING:
    from robokin.backends.sim import Scene

#: the cube's body and free joint
CUBE = "cube"
#: half the cube's side (m)
CUBE_HALF = 0.0125
#: the cube's mass (kg)
CUBE_MASS = 0.01
#: where the cube starts (x, y) unless moved (m)
CUBE_START = (0.2, 0.1)
#: sliding, torsional and rolling friction of the fingers and the cube
FRICTION = "1.5 0.02 0.0001"
#: the fingers' position servo gain (N/m): a firm grip of a closed-on cube
FINGER_KP = 300.0
#: the fingers' damping (N s/m)
FINGER_KV = 4.0


def _num(*values: float) -> str:
    return " ".join(repr(float(v)) for v in values)


def pick_place_mjcf(robot: Robot, xml: str, cube: tuple[float, float] = CUBE_START) -> str:
    """The scene's MJCF: ``xml`` (the arm, as :func:`robokin.backends.sim.tuned_mjcf` writes it)
    with contacts on, a table, and the cube at ``cube`` (x, y) facing joint 1's axis."""
    root = ET.fromstring(xml)  # noqa: S314 (robokin's own generated text, not untrusted input)
    option = root.find("option")
    if option is not None:
        for flag in option.findall("flag"):
            option.remove(flag)
        option.set("cone", "elliptic")
        option.set("impratio", "10")
    default = root.find("default")
    if default is not None:
        geom = default.find("geom")
        if geom is not None:
            geom.set("contype", "0")
            geom.set("conaffinity", "0")
    world = root.find("worldbody")
    assert world is not None
    for g in world.findall("geom"):
        if g.get("name") == "floor":
            g.set("pos", "0 0 -0.4")
    for body in root.iter("body"):
        if body.get("name", "").startswith("finger_"):
            for g in body.findall("geom"):
                g.set("contype", "1")
                g.set("conaffinity", "1")
                g.set("condim", "4")
                g.set("friction", FRICTION)
                g.set("solref", "0.004 1")
    table = ET.SubElement(world, "body", name="table")
    ET.SubElement(
        table,
        "geom",
        name="table",
        type="box",
        pos=_num(0.15, 0.0, -0.01),
        size=_num(0.3, 0.35, 0.01),
        rgba="0.72 0.6 0.45 1",
        contype="1",
        conaffinity="1",
        condim="3",
        friction="0.8 0.005 0.0001",
    )
    axis = robot.chain.joints[0].origin[:3, 3] if robot.dof else (0.0, 0.0, 0.0)
    yaw = math.atan2(cube[1] - float(axis[1]), cube[0] - float(axis[0]))
    body = ET.SubElement(
        world,
        "body",
        name=CUBE,
        pos=_num(cube[0], cube[1], CUBE_HALF),
        quat=_num(math.cos(yaw / 2), 0, 0, math.sin(yaw / 2)),
    )
    ET.SubElement(body, "freejoint", name=CUBE)
    ET.SubElement(
        body,
        "geom",
        name=CUBE,
        type="box",
        size=_num(CUBE_HALF, CUBE_HALF, CUBE_HALF),
        mass=repr(CUBE_MASS),
        rgba="0.85 0.15 0.15 1",
        contype="1",
        conaffinity="1",
        condim="4",
        friction=FRICTION,
    )
    actuators = root.find("actuator")
    if actuators is not None:
        for a in actuators.findall("position"):
            if a.get("name", "").startswith("finger_"):
                a.set("kp", repr(FINGER_KP))
                a.set("kv", repr(FINGER_KV))
    ET.indent(root)
    return ET.tostring(root, encoding="unicode") + "\n"


#: the simulator scenes robokin's tasks bring, by name (``robokin.connect("sim", scene=NAME)``)
SCENES: dict[str, Scene] = {"pick-place": pick_place_mjcf}


def named_scene(name: str) -> Scene:
    """The scene called ``name`` (:data:`SCENES`), or InputError naming the known ones."""
    try:
        return SCENES[name]
    except KeyError:
        raise InputError(f"unknown simulator scene {name!r}; known scenes: {', '.join(SCENES)}") from None
