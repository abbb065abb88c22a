"""Pictures and a live viewer: pose and workspace plots, a GIF of a move, joint plots, a 3D web viewer.

Everything here needs the ``viz`` extra (``pip install "robokin[viz]"``: matplotlib and viser). The
modules import matplotlib and viser only inside the functions that draw, so ``import robokin.viz``
stays cheap and ``import robokin`` never touches either. Pictures are drawn on matplotlib's Agg
canvas (no display needed) and never change pyplot's global backend.

>>> import robokin, robokin.viz as viz
>>> arm = robokin.load("omx")
>>> fig = viz.plot_pose(arm, arm.pose("home"), "pose.png")          # doctest: +SKIP
>>> fig = viz.plot_workspace(arm, "ws.png", pitch=1.5708)            # doctest: +SKIP
"""

from __future__ import annotations

from robokin.viz.arm import plot_pose
from robokin.viz.moves import animate, plot_joints
from robokin.viz.viewer import Viewer, check_host, serve
from robokin.viz.workspace import WorkspaceMap, plot_workspace, workspace_map

__all__ = [
    "Viewer",
    "WorkspaceMap",
    "animate",
    "check_host",
    "plot_joints",
    "plot_pose",
    "plot_workspace",
    "serve",
    "workspace_map",
]
