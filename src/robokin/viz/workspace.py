"""Where the tool can go: a side view and a top view of the reachable region, with and without limits.

Two ways to map it:

* **closed-form arms** (a yaw joint + three parallel pitch joints, :attr:`Robot.planar`): the arm's
  plane is covered by a grid of targets and :meth:`Robot.ik_batch` solves all of them at once, at one
  pitch or at many pitches (a cell counts when some pitch works). The yaw joint's own limit is applied
  per direction afterwards, so the top view and the volume are exact up to the grid.
* **any other arm**: forward kinematics of random configurations (uniform within the limits, and
  uniform over a full turn for "ignoring limits"), binned into cells.

Cells are coded 0 = unreachable, 1 = reachable only when the joint limits are ignored, 2 = reachable
within every limit.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from robokin import validate
from robokin.chain import LIMIT_TOLERANCE
from robokin.errors import InputError
from robokin.geometry import Array, wrap_angle
from robokin.model import Robot
from robokin.viz.figure import IGNORING_COLOR, LINK_COLOR, WITHIN_COLOR, new_figure, require_matplotlib, save

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

Mask = NDArray[np.bool_]

DEFAULT_SAMPLES = 1_000_000
#: pitches tried per cell when no pitch is given (closed form): every 4°
PITCH_STEPS = 90
_CHUNK = 200_000
#: bins per full turn when the yaw joint's limit is integrated into the volume
_AZIMUTH_BINS = 720


@dataclass(frozen=True)
class WorkspaceMap:
    """A mapped workspace; the images are coded 0 unreachable, 1 only ignoring limits, 2 within limits.

    Attributes
    ----------
    side, top : (rows, cols) int8 arrays
        Side view (horizontal ``side_label``, vertical world z) and top view (world x, y); row 0 is
        the bottom (``imshow(origin="lower")``).
    side_extent, top_extent : (left, right, bottom, top) in metres
    side_label : str
        What the side view's horizontal axis is.
    method : str
        ``"closed-form IK on a grid"`` or ``"FK of random configurations"``.
    pitch : float or None
        The pitch (rad) mapped, or None for every pitch.
    samples : int
        IK targets or FK configurations evaluated.
    cell : float
        Cell size (m) of the side view.
    max_reach, max_reach_ignoring : float
        Largest horizontal distance (m) of the tool from joint 1's axis (closed form) or from the
        base's z axis, within limits / ignoring them.
    z_range : (float, float)
        Lowest and highest tool height (m) within limits (NaN when nothing is reachable).
    volume, volume_ignoring : float
        Reachable volume estimates (m^3).
    """

    side: NDArray[np.int8]
    top: NDArray[np.int8]
    side_extent: tuple[float, float, float, float]
    top_extent: tuple[float, float, float, float]
    side_label: str
    method: str
    pitch: float | None
    samples: int
    cell: float
    max_reach: float
    max_reach_ignoring: float
    z_range: tuple[float, float]
    volume: float
    volume_ignoring: float

    def summary(self) -> str:
        """The numbers in a few lines, for a terminal or a caption."""
        z0, z1 = self.z_range
        how = (
            f"{self.samples:,} closed-form IK targets ({self.cell * 1000:.1f} mm grid"
            + ("" if self.pitch is not None else f" x {PITCH_STEPS} pitches")
            + ")"
            if self.method.startswith("closed")
            else f"{self.samples:,} random configurations (FK), {self.cell * 1000:.1f} mm cells"
        )
        return "\n".join(
            [
                f"max reach {self.max_reach:.3f} m within limits, {self.max_reach_ignoring:.3f} m ignoring limits"
                " (horizontal distance of the tool point)",
                f"height within limits from z = {z0:.3f} to {z1:.3f} m",
                f"reachable volume ≈ {self.volume:.4f} m³ ({self.volume * 1e3:.1f} L) within limits, "
                f"{self.volume_ignoring:.4f} m³ ignoring limits",
                f"from {how}",
            ]
        )


def _code(within: Mask, ignoring: Mask) -> NDArray[np.int8]:
    return np.where(within, 2, np.where(ignoring | within, 1, 0)).astype(np.int8)


def _yaw_ok(robot: Robot, q1: Array) -> Mask:
    """Joint 1 can take the value ``q1`` (or the same angle a whole turn away)."""
    lo, hi = robot.lower[0] - LIMIT_TOLERANCE, robot.upper[0] + LIMIT_TOLERANCE
    q = wrap_angle(q1)
    tau = 2.0 * math.pi
    out: Mask = ((q >= lo) & (q <= hi)) | ((q + tau >= lo) & (q + tau <= hi)) | ((q - tau >= lo) & (q - tau <= hi))
    return out


def _closed_form(robot: Robot, pitch: float | None, samples: int) -> WorkspaceMap:
    arm = robot.planar
    assert arm is not None
    L = arm.L2 + arm.L3 + arm.L4
    R = (abs(arm.r2) + L) * 1.04
    z_lo, z_hi = arm.z2 - L * 1.04, arm.z2 + L * 1.04
    pitches = np.array([pitch]) if pitch is not None else np.linspace(-math.pi, math.pi, PITCH_STEPS, endpoint=False)
    cells = max(samples // len(pitches), 64)
    h = math.sqrt(R * (z_hi - z_lo) / cells)
    ns, nz = max(math.ceil(R / h), 4), max(math.ceil((z_hi - z_lo) / h), 4)
    ds, dz = R / ns, (z_hi - z_lo) / nz
    s = (np.arange(ns) + 0.5) * ds
    z = z_lo + (np.arange(nz) + 0.5) * dz
    S, Z = np.meshgrid(s, z)  # (nz, ns)
    fwd = np.array([math.cos(arm.psi0), math.sin(arm.psi0)])
    P = np.stack([arm.x1 + S.ravel() * fwd[0], arm.y1 + S.ravel() * fwd[1], Z.ravel()], axis=1)
    lo = robot.lower[1:] - LIMIT_TOLERANCE
    hi = robot.upper[1:] + LIMIT_TOLERANCE
    front = np.zeros(P.shape[0], dtype=bool)  # the arm faces the cell: plane coordinate +s
    back = np.zeros(P.shape[0], dtype=bool)  # the arm reaches back over its base: plane coordinate -s
    reach = np.zeros(P.shape[0], dtype=bool)
    for w in pitches:
        for a in range(0, P.shape[0], _CHUNK):
            b = robot.ik_batch(P[a : a + _CHUNK], w)
            ok = b.reachable & np.all((b.q[..., 1:] >= lo) & (b.q[..., 1:] <= hi), axis=-1)
            front[a : a + _CHUNK] |= ok[:, 0] | ok[:, 1]
            back[a : a + _CHUNK] |= ok[:, 2] | ok[:, 3]
            reach[a : a + _CHUNK] |= np.any(b.reachable, axis=1)
    Pf, Pb, Re = front.reshape(nz, ns), back.reshape(nz, ns), reach.reshape(nz, ns)
    s1 = arm.sigma[0]

    def yaw(phi: Array) -> tuple[Mask, Mask]:
        """Joint 1 allows facing azimuth ``phi`` (front) / turning its back to it (back)."""
        return _yaw_ok(robot, s1 * (phi - arm.psi0)), _yaw_ok(robot, s1 * (phi + math.pi - arm.psi0))

    # side view: the vertical plane through joint 1's axis along the arm's q = 0 direction
    f_here, b_here = yaw(np.array([arm.psi0]))
    f_behind, b_behind = yaw(np.array([arm.psi0 + math.pi]))
    right = (Pf & f_here[0]) | (Pb & b_here[0])
    left = (Pf & f_behind[0]) | (Pb & b_behind[0])
    side = np.concatenate([_code(left, Re)[:, ::-1], _code(right, Re)], axis=1)
    off = arm.x1 * fwd[0] + arm.y1 * fwd[1]
    side_extent = (off - R, off + R, z_lo, z_hi)
    along_x = abs(fwd[0] - 1.0) < 1e-9
    side_label = "x (m)" if along_x else "horizontal (m), along the arm's q = 0 direction"

    # top view: a cell at (rho, phi) needs the plane column at rho and joint 1 facing (or backing) phi
    Fz: Mask = np.any(Pf, axis=0)
    Bz: Mask = np.any(Pb, axis=0)
    Rz: Mask = np.any(Re, axis=0)
    nt = min(2 * ns, 500)
    g = np.linspace(-R, R, nt + 1)
    g = (g[:-1] + g[1:]) / 2.0
    X, Y = np.meshgrid(arm.x1 + g, arm.y1 + g)
    rho = np.hypot(X - arm.x1, Y - arm.y1)
    phi = np.arctan2(Y - arm.y1, X - arm.x1)
    idx = np.minimum((rho / ds).astype(int), ns - 1)
    inside = rho < R
    fy, by = yaw(phi)
    top = _code(inside & ((Fz[idx] & fy) | (Bz[idx] & by)), inside & Rz[idx])
    top_extent = (arm.x1 - R, arm.x1 + R, arm.y1 - R, arm.y1 + R)

    # volume: integrate the plane over the azimuths joint 1 allows, front and back separately
    wgt = S * ds * dz
    Vf, Vb, Vfb = float(np.sum(wgt * Pf)), float(np.sum(wgt * Pb)), float(np.sum(wgt * (Pf | Pb)))
    az = np.linspace(0.0, 2.0 * math.pi, _AZIMUTH_BINS, endpoint=False) + math.pi / _AZIMUTH_BINS
    A, B = yaw(az)
    per = np.where(A & B, Vfb, np.where(A, Vf, np.where(B, Vb, 0.0)))
    volume = float(np.sum(per)) * 2.0 * math.pi / _AZIMUTH_BINS
    volume_ignoring = float(np.sum(wgt * Re)) * 2.0 * math.pi
    reach_any = (Pf & bool(A.any())) | (Pb & bool(B.any()))
    return WorkspaceMap(
        side=side,
        top=top,
        side_extent=side_extent,
        top_extent=top_extent,
        side_label=side_label,
        method="closed-form IK on a grid",
        pitch=pitch,
        samples=int(P.shape[0] * len(pitches)),
        cell=ds,
        max_reach=float(S[reach_any].max()) if reach_any.any() else 0.0,
        max_reach_ignoring=float(S[Re].max()) if Re.any() else 0.0,
        z_range=(float(Z[reach_any].min()), float(Z[reach_any].max())) if reach_any.any() else (math.nan,) * 2,
        volume=volume,
        volume_ignoring=volume_ignoring,
    )


def _positions(robot: Robot, q: Array) -> Array:
    return np.concatenate([robot.fk(q[a : a + _CHUNK])[:, :3, 3] for a in range(0, len(q), _CHUNK)])


def _sampled(robot: Robot, samples: int, seed: int) -> WorkspaceMap:
    rng = np.random.default_rng(seed)
    within = _positions(robot, robot.random_configurations(samples, rng))
    revolute = np.array([j.kind == "revolute" for j in robot.chain.joints])
    free = np.where(revolute[None, :], rng.uniform(-math.pi, math.pi, (samples, robot.dof)), 0.0)
    free = np.where(revolute[None, :], free, robot.random_configurations(samples, rng))
    ignoring = _positions(robot, free)
    base = robot.chain.base[:3, 3]
    both = np.concatenate([within, ignoring])
    r_w = np.hypot(within[:, 0] - base[0], within[:, 1] - base[1])
    r_i = np.hypot(ignoring[:, 0] - base[0], ignoring[:, 1] - base[1])
    R = float(max(r_w.max(), r_i.max())) * 1.05 + 1e-6
    z_lo, z_hi = float(both[:, 2].min()), float(both[:, 2].max())
    pad = 0.03 * (z_hi - z_lo) + 1e-6
    z_lo, z_hi = z_lo - pad, z_hi + pad
    # about 8 samples per side-view cell on average keeps the region solid
    h = max(math.sqrt(R * (z_hi - z_lo) / max(samples / 8.0, 1.0)), max(R, z_hi - z_lo) / 400.0)
    nr, nz = max(int(R / h), 4), max(int((z_hi - z_lo) / h), 4)

    def hist(a: Array, b: Array, ea: tuple[float, float], eb: tuple[float, float], na: int, nb: int) -> Mask:
        counts, _, _ = np.histogram2d(b, a, bins=(nb, na), range=(eb, ea))
        out: Mask = counts > 0
        return out

    side = _code(
        hist(r_w, within[:, 2], (0, R), (z_lo, z_hi), nr, nz), hist(r_i, ignoring[:, 2], (0, R), (z_lo, z_hi), nr, nz)
    )
    # the top view spreads the samples over a disc: cells sized for about 8 samples each as well
    nt = int(min(max(2.0 * R / math.sqrt(math.pi * R * R / max(samples / 8.0, 1.0)), 8.0), 500.0))
    ex, ey = (base[0] - R, base[0] + R), (base[1] - R, base[1] + R)
    top = _code(hist(within[:, 0], within[:, 1], ex, ey, nt, nt), hist(ignoring[:, 0], ignoring[:, 1], ex, ey, nt, nt))
    # volume: cubic voxels hit at least once (an underestimate where samples are sparse)
    lo, hi = both.min(axis=0), both.max(axis=0)
    v = float(np.max(hi - lo)) / 60.0 + 1e-9

    def voxels(p: Array) -> float:
        k = np.floor((p - lo) / v).astype(np.int64)
        keys = (k[:, 0] * 100_003 + k[:, 1]) * 100_003 + k[:, 2]
        return float(np.unique(keys).size) * v**3

    return WorkspaceMap(
        side=side,
        top=top,
        side_extent=(0.0, R, z_lo, z_hi),
        top_extent=(ex[0], ex[1], ey[0], ey[1]),
        side_label="horizontal distance from the base's z axis (m)",
        method="FK of random configurations",
        pitch=None,
        samples=samples,
        cell=h,
        max_reach=float(r_w.max()),
        max_reach_ignoring=float(max(r_i.max(), r_w.max())),
        z_range=(float(within[:, 2].min()), float(within[:, 2].max())),
        volume=voxels(within),
        volume_ignoring=voxels(np.concatenate([within, ignoring])),
    )


def workspace_map(
    robot: Robot, *, pitch: float | None = None, samples: int = DEFAULT_SAMPLES, seed: int = 0
) -> WorkspaceMap:
    """Map where ``robot``'s tool point can go, within its joint limits and ignoring them.

    Parameters
    ----------
    robot : Robot
    pitch : float, optional
        Tool pitch (rad, +pi/2 = pointing down) to map; None maps every pitch (the union over
        ``PITCH_STEPS`` pitches). Only for closed-form arms.
    samples : int
        How many IK targets (closed form: grid cells x pitches) or random configurations (other arms)
        to evaluate; the grid and cell size follow from it.
    seed : int
        Random seed of the sampled method (the grid method is deterministic).

    Returns
    -------
    WorkspaceMap
    """
    if isinstance(samples, bool) or not isinstance(samples, int | np.integer) or samples < 1000:
        raise InputError(f"samples must be a whole number of at least 1000, got {samples!r}")
    if samples > 50_000_000:
        raise InputError(f"samples must be at most 50,000,000 (memory and time), got {samples:,}")
    if robot.has_closed_form:
        w = None if pitch is None else validate.finite_scalar(pitch, "pitch")
        return _closed_form(robot, w, int(samples))
    if pitch is not None:
        robot.ik([0.0, 0.0, 0.0], 0.0)  # raises the one-sentence "no closed-form IK" error
    return _sampled(robot, int(samples), seed)


def _draw_arm_side(ax: Axes, robot: Robot, q: Array, closed_form: bool) -> None:
    P = robot.fk_frames(q)[:, :3, 3]
    if closed_form and robot.planar is not None:
        arm = robot.planar
        h = P[:, 0] * math.cos(arm.psi0) + P[:, 1] * math.sin(arm.psi0)
    else:
        b = robot.chain.base[:3, 3]
        h = np.hypot(P[:, 0] - b[0], P[:, 1] - b[1])
    ax.plot(h, P[:, 2], "-o", color=LINK_COLOR, lw=2.5, ms=4, mfc="white", zorder=5, label="arm at home")


def plot_workspace(
    robot: Robot,
    path: str | os.PathLike[str] | None = None,
    *,
    pitch: float | None = None,
    samples: int = DEFAULT_SAMPLES,
    seed: int = 0,
    dpi: float = 100.0,
    data: WorkspaceMap | None = None,
) -> Figure:
    """Picture of the workspace: side and top views in two colours, and the numbers.

    Parameters
    ----------
    robot : Robot
    path : str or PathLike, optional
        Where to write the picture (.png, .svg, .pdf, ...); None only returns the figure.
    pitch, samples, seed
        As for :func:`workspace_map` (ignored when ``data`` is given).
    dpi : float
        Pixels per inch (the figure is 12 x 6.4 inches).
    data : WorkspaceMap, optional
        A map computed before, to draw without computing again.

    Returns
    -------
    matplotlib.figure.Figure
        Panels labelled ``"side"`` and ``"top"``; the map is attached as ``fig.robokin_workspace``.
    """
    require_matplotlib()  # before the imports below: one message and exit code 7 without matplotlib
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Patch

    ws = data if data is not None else workspace_map(robot, pitch=pitch, samples=samples, seed=seed)
    cmap = ListedColormap(["#ffffff", IGNORING_COLOR, WITHIN_COLOR])
    fig = new_figure(12.0, 6.4, dpi)
    gs = fig.add_gridspec(1, 2, width_ratios=(1.0, 1.0), left=0.06, right=0.98, top=0.83, bottom=0.25, wspace=0.18)
    closed = ws.method.startswith("closed")
    home = robot.poses.get("home", np.zeros(robot.dof))
    views = (
        ("side", ws.side, ws.side_extent, ws.side_label, "z (m)"),
        ("top", ws.top, ws.top_extent, "x (m)", "y (m)"),
    )
    for col, (name, img, ext, xl, yl) in enumerate(views):
        ax: Any = fig.add_subplot(gs[0, col], label=name)
        ax.imshow(img, origin="lower", extent=ext, cmap=cmap, vmin=0, vmax=2, interpolation="nearest", aspect="equal")
        ax.set_xlabel(xl)
        ax.set_ylabel(yl)
        ax.grid(True, color="#d0d0d0", lw=0.6, alpha=0.7)
        if name == "side":
            _draw_arm_side(ax, robot, np.asarray(home, dtype=float), closed)
            what = "arm's plane (through joint 1's axis)" if closed else "all directions folded onto r ≥ 0"
            ax.set_title(f"side view: {what}", fontsize=10)
        else:
            ax.plot([robot.chain.base[0, 3]], [robot.chain.base[1, 3]], "s", color="black", ms=6)
            ax.set_title("top view: the tool point at some height", fontsize=10)
    where = "every pitch" if ws.pitch is None else f"pitch {math.degrees(ws.pitch):.1f}° (+90° = pointing down)"
    fig.suptitle(f"{robot.name} workspace of the tool point, {where if closed else 'any orientation'}", fontsize=13)
    fig.legend(
        handles=[
            Patch(color=WITHIN_COLOR, label="reachable within the joint limits"),
            Patch(color=IGNORING_COLOR, label="reachable only if the joint limits are ignored"),
        ],
        loc="upper center",
        bbox_to_anchor=(0.5, 0.935),
        ncol=2,
        frameon=False,
        fontsize=10,
    )
    fig.text(0.06, 0.03, ws.summary(), fontsize=9.5, family="monospace", va="bottom")
    fig.robokin_workspace = ws  # type: ignore[attr-defined]
    fig.canvas.draw()
    if path is not None:
        save(fig, path)
    return fig
