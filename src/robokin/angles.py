"""One angle wrapped to (-pi, pi] in plain Python (no NumPy: ``robokin fk`` uses it before NumPy
is imported); :func:`robokin.geometry.wrap_angle` is the vectorised one."""

from __future__ import annotations

import math


def wrap(a: float) -> float:
    """``a`` in (-pi, pi]: a value inside is returned as it is; a remainder that rounds to -pi is pi."""
    if -math.pi < a <= math.pi:
        return a
    r = math.pi - (math.pi - a) % (2.0 * math.pi)
    return r if r > -math.pi else math.pi
