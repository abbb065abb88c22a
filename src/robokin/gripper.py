"""The gripper's opening: the one conversion between the gripper joint and the width between the fingers.

A robot file's ``[gripper]`` names one prismatic joint (the OMX's ``gripper_left_joint``) and its
range ``[lower, upper]`` (m). Each finger moves by the joint's value, the two in opposite
directions, and the fingers touch at ``lower``; so the opening between them is
``2 * (q - lower)``: 0 when closed, ``2 * (upper - lower)`` when open (58 mm for the OMX).

People ask for and read widths (``robokin gripper 30 --mm``, ``arm.gripper(0.03)``); backends,
teach files and ROS carry the joint value. Everything converts through here, from the robot's own
limits.
"""

from __future__ import annotations

from robokin import validate
from robokin.errors import InputError, UnsupportedError
from robokin.model import Gripper, Robot

#: how far (m) past an end of the range a width may be and still be taken as that end (rounding)
TOLERANCE = 1e-9


def of(robot: Robot) -> Gripper:
    """``robot``'s gripper, or UnsupportedError (exit code 8) saying it has none."""
    if robot.gripper is None:
        raise UnsupportedError(f"{robot.name} has no gripper in its robot file")
    return robot.gripper


def max_width(g: Gripper) -> float:
    """The opening (m) when fully open."""
    return 2.0 * (g.upper - g.lower)


def width(g: Gripper, joint: float) -> float:
    """The opening between the fingers (m) at the gripper joint value ``joint`` (m)."""
    return 2.0 * (joint - g.lower) + 0.0


def joint(g: Gripper, opening: float) -> float:
    """The gripper joint value (m) that opens the fingers ``opening`` (m) apart."""
    return g.lower + opening / 2.0


def in_range(g: Gripper, opening: float) -> bool:
    """Whether ``opening`` (m) is one the gripper can take (0 to :func:`max_width`)."""
    return -TOLERANCE <= opening <= max_width(g) + TOLERANCE


def target(robot: Robot, value: object) -> float:
    """The gripper joint value (m) for ``"open"``, ``"close"`` or an opening between the fingers (m).

    Raises
    ------
    UnsupportedError
        ``robot`` has no gripper.
    InputError
        ``value`` is another word, not a finite number, or an opening outside 0 to the widest
        (the message gives the valid range).
    """
    g = of(robot)
    if isinstance(value, str):
        word = value.strip().lower()
        if word == "open":
            return g.upper
        if word in ("close", "closed"):
            return g.lower
        raise InputError(f"the gripper takes 'open', 'close' or a width in metres, got {validate.shown(value)}")
    if isinstance(value, bool):
        raise InputError(f"the gripper takes 'open', 'close' or a width in metres, got {value!r}")
    w = validate.finite_scalar(value, "the gripper width")
    if not in_range(g, w):
        raise InputError(
            f"a gripper width of {w:.4g} m is outside its range: 0 (closed) to {max_width(g):.4g} m (open)"
        )
    return min(max(joint(g, w), g.lower), g.upper)


__all__ = ["TOLERANCE", "in_range", "joint", "max_width", "of", "target", "width"]
