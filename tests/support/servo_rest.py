"""Where the simulator's default servo model leaves the arm after a move: sagged off the goal its
servos hold by what their stiffness predicts under gravity (robokin's Newton-Euler,
:func:`robokin.motion.torque.predicted_sag`, not MuJoCo), within the band their friction holds them in."""

from __future__ import annotations

import numpy as np

from robokin.model import Robot
from robokin.motion.torque import predicted_sag

#: rad: the XM430s' Coulomb friction (0.1 N m) over their stiffness (18.9 N m/rad) is 5 mrad; plus a pulse
FRICTION_BAND = 8e-3
#: m: the tool's share of that band, the OMX's arm at its longest (about 0.3 m)
TOOL_BAND = 1.5e-3


def rest(robot: Robot, goal: object) -> np.ndarray:
    """``(n,)`` where the servo model rests holding ``goal``: sagged, but no further than the joint
    ranges the simulated joints stop at (a goal on a limit sags onto it)."""
    q = np.asarray(goal, dtype=float)
    out: np.ndarray = np.clip(q + predicted_sag(robot, q), robot.lower, robot.upper)
    return out


def tool_at_rest(robot: Robot, goal: object) -> np.ndarray:
    """``(3,)`` the tool point (m) at :func:`rest`."""
    out: np.ndarray = robot.fk(rest(robot, goal))[:3, 3]
    return out
