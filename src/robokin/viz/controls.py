"""The viewer's joint controls: joint values as the sliders show them (degrees, or millimetres for
prismatic joints), a slider per joint within its limits, and the rounding between the two.

Nothing here imports viser: :func:`add_joint_sliders` takes the server's ``gui``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from robokin.geometry import Array
from robokin.model import Robot


def display(robot: Robot, q: Array) -> list[float]:
    """Joint values as the sliders show them: degrees, or millimetres for prismatic joints."""
    return [math.degrees(v) if j.kind == "revolute" else v * 1000.0 for j, v in zip(robot.chain.joints, q, strict=True)]


def from_display(robot: Robot, values: Sequence[float]) -> Array:
    """Joint values (rad, m) from the sliders' degrees and millimetres."""
    pairs = zip(robot.chain.joints, values, strict=True)
    return np.array([math.radians(v) if j.kind == "revolute" else v / 1000.0 for j, v in pairs])


def slider_value(slider: Any, x: float) -> float:
    """``x`` as a slider shows it: rounded to 1e-4 (degrees or mm), and then kept within the
    slider's range (rounding -85.94367° gives -85.9437°, beyond the limit)."""
    return float(min(max(round(float(x), 4), slider.min), slider.max))


def snap(slider: Any, x: float) -> float:
    """A slider's value within display rounding (1e-3) of an end of its range is that end, so a
    joint put at its limit by the slider is at the limit, not 1e-7 rad past it."""
    if slider.min - 1e-3 <= x < slider.min:
        return float(slider.min)
    if slider.max < x <= slider.max + 1e-3:
        return float(slider.max)
    return x


def add_joint_sliders(gui: Any, robot: Robot, q: Array, moved: Callable[[int, object], None]) -> list[Any]:
    """A slider per joint of ``robot``, from its lower to its upper limit, starting at ``q``; a
    move in the browser calls ``moved(index, value)``."""
    sliders: list[Any] = []
    for k, (j, v) in enumerate(zip(robot.chain.joints, display(robot, q), strict=True)):
        revolute = j.kind == "revolute"
        lo, hi = (math.degrees(j.lower), math.degrees(j.upper)) if revolute else (j.lower * 1e3, j.upper * 1e3)
        marks = ((lo, f"{lo:.1f}"), *(((0.0, "0"),) if lo < 0.0 < hi else ()), (hi, f"{hi:.1f}"))
        s = gui.add_slider(
            f"{j.name} ({'°' if revolute else 'mm'})",
            min=lo,
            max=hi,
            step=0.1,
            initial_value=min(max(v, lo), hi),
            marks=marks,
        )
        s.on_update(lambda e, k=k: moved(k, e.target.value))
        sliders.append(s)
    return sliders
