"""The pick-and-place scene: the arm's own model (:mod:`robokin.backends.mjcf`) in its world, with
a small cube to pick up.

Built from the arm's tuned MJCF text, which already has the table (a plane at the world's
``z = table_z``; the OMX's ``link1`` frame stands on ``z = 0``) and contacts on between the pairs
robokin checks. The scene adds the cube, a free body named :data:`CUBE` whose geom has
``contype`` :data:`~robokin.backends.mjcf.SCENE_BIT`, so that it collides with the table, the
fingers and every other shape of the arm (and stays visible, between the fingers, not inside a
link). The fingers grip it by friction, not by a weld: their geoms are the robot's finger shapes,
given the cube's friction. The task hands the scene to the simulator:
``SimBackend(robot, scene=pick_place_mjcf)``, or by name,
``robokin.connect("sim", scene="pick-place")`` (:data:`SCENES`, :func:`named_scene`).

A robot without finger shapes (the stand-in capsules of a robot file without shapes) grips with
the boxes that carry its fingers' mass, drawn and made to collide with the cube here.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from typing import TYPE_CHECKING

from robokin.backends.mjcf import FINGERS, MASS_GROUP, SCENE_BIT, TABLE
from robokin.errors import InputError
from robokin.model import Robot

if TYPE_CHECKING:
    from robokin.backends.sim import Scene

#: the cube's body and free joint
CUBE = "cube"
#: half the cube's side (m): a 36 mm cube, within the OMX gripper's stroke (its finger blades are 22 mm
#: apart when closed, 80 mm when open), held with the fingers 14 mm past closed
CUBE_HALF = 0.018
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
_CUBE_COLOR = "0.85 0.15 0.15 1"
_FINGER_COLOR = "0.8 0.8 0.85 1"


def _num(*values: float) -> str:
    return " ".join(repr(float(v)) for v in values)


def _grip(geom: ET.Element) -> None:
    geom.set("condim", "4")
    geom.set("friction", FRICTION)
    geom.set("solref", "0.004 1")


def pick_place_mjcf(robot: Robot, xml: str, cube: tuple[float, float] = CUBE_START) -> str:
    """The scene's MJCF: ``xml`` (the arm in its world, as :func:`robokin.backends.sim.tuned_mjcf`
    writes it) with the cube at ``cube`` (x, y) on the table, facing joint 1's axis."""
    root = ET.fromstring(xml)  # noqa: S314 (robokin's own generated text, not untrusted input)
    option = root.find("option")
    if option is not None:
        option.set("cone", "elliptic")
        option.set("impratio", "10")
    world = root.find("worldbody")
    assert world is not None
    table_z = 0.0
    table = next((g for g in world.findall("geom") if g.get("name") == TABLE), None)
    if table is None:  # a world without a table: the cube still needs one to stand on
        table = ET.SubElement(
            world, "geom", name=TABLE, type="plane", size="1 1 0.01", rgba="0.72 0.6 0.45 1", contype="0"
        )
        table.set("conaffinity", str(SCENE_BIT))
    else:
        table_z = float(table.get("pos", "0 0 0").split()[2])
    table.set("friction", "0.8 0.005 0.0001")
    for body in root.iter("body"):
        if body.get("name") in FINGERS:
            shapes = [g for g in body.findall("geom") if g.get("group") != str(MASS_GROUP)]
            if not shapes:  # no finger shapes: grip with the mass boxes, drawn and touching the cube
                shapes = body.findall("geom")
                for g in shapes:
                    g.attrib.pop("group", None)
                    g.set("rgba", _FINGER_COLOR)
                    g.set("conaffinity", str(SCENE_BIT))
            for g in shapes:
                _grip(g)
    axis = robot.chain.joints[0].origin[:3, 3] if robot.dof else (0.0, 0.0, 0.0)
    yaw = math.atan2(cube[1] - float(axis[1]), cube[0] - float(axis[0]))
    body = ET.SubElement(
        world,
        "body",
        name=CUBE,
        pos=_num(cube[0], cube[1], table_z + CUBE_HALF),
        quat=_num(math.cos(yaw / 2), 0, 0, math.sin(yaw / 2)),
    )
    ET.SubElement(body, "freejoint", name=CUBE)
    geom = ET.SubElement(
        body,
        "geom",
        name=CUBE,
        type="box",
        size=_num(CUBE_HALF, CUBE_HALF, CUBE_HALF),
        mass=repr(CUBE_MASS),
        rgba=_CUBE_COLOR,
        contype=str(SCENE_BIT),
        conaffinity=str(SCENE_BIT),
    )
    _grip(geom)
    geom.attrib.pop("solref")
    actuators = root.find("actuator")
    if actuators is not None:
        for a in actuators.findall("position"):
            if a.get("name", "").removesuffix("/q") in FINGERS:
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
