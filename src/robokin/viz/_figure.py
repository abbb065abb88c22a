"""The old name of :mod:`robokin.viz.figure`, while tests/test_viz_pictures.py still imports it."""

from robokin.viz.figure import IGNORING_COLOR, TOOL_COLOR, WITHIN_COLOR

__all__ = ["IGNORING_COLOR", "TOOL_COLOR", "WITHIN_COLOR"]
