"""A live 3D viewer in the browser (viser): joint sliders, a target gizmo running the closed-form IK.

:class:`Viewer` serves a page (on 127.0.0.1 unless told otherwise) that draws the arm from
:meth:`Robot.fk_frames` as cylinders and boxes, with

* a slider per joint, within its limits (degrees; millimetres for prismatic joints),
* for closed-form arms, a draggable target gizmo: its position and its pitch (turn it about its
  green axis, or use the pitch slider) run :meth:`Robot.ik` on every move and **every branch** is
  drawn as a translucent ghost, green when within the joint limits and red when it breaks one;
  the drawn arm follows the chosen solution (nearest the current joints, or a named branch),
* the frames of :meth:`Robot.fk_frames` and of the DH table on request (checkboxes),
* a "send" button passing the shown joint values to a callback: by default it only moves the drawn
  arm; :func:`backend_sender` plugs in a robokin backend.

Everything drawn is reachable through the server's API (``viewer.server``, ``viewer.sliders``,
``viewer.gizmo``...), which is how the tests drive it.
"""

from __future__ import annotations

import ipaddress
import math
import threading
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from robokin import extras, validate
from robokin.errors import BackendError, InputError, RobokinError
from robokin.geometry import Array
from robokin.ik.analytic import BRANCHES
from robokin.ik.result import IKResult
from robokin.model import Robot

#: receives the joint values (rad, m) the user chose to send; returns the arm's joints afterwards
#: (measured, drawn by the viewer) or None
SendFn = Callable[[Array], "Array | None"]

ARM_LINK = (170, 178, 190)
ARM_JOINT = (40, 70, 140)
ARM_BASE = (60, 60, 60)
TOOL = (255, 127, 14)
GHOST_OK = (40, 200, 90)
GHOST_BAD = (230, 50, 50)
GHOST_OPACITY = 0.35
NEAREST = "nearest allowed"


def is_loopback(host: str) -> bool:
    """``host`` only accepts connections from this machine (``localhost``, 127.0.0.0/8, ``::1``)."""
    if host.strip().lower() == "localhost":
        return True
    try:
        return ipaddress.ip_address(host.strip().strip("[]")).is_loopback
    except ValueError:
        return False


def check_host(host: str, allow_remote: bool = False) -> str:
    """``host`` if it is loopback, or if ``allow_remote``; InputError otherwise.

    The viewer has no login: anyone who can reach the port can move the arm (and, with a backend,
    the robot), so serving beyond this machine must be asked for explicitly.
    """
    if not isinstance(host, str) or not host.strip():
        raise InputError(f"a host is an address such as 127.0.0.1, got {host!r}")
    if not is_loopback(host) and not allow_remote:
        raise InputError(
            f"refusing to serve on {host!r}, which other machines may reach, because the viewer has no login; "
            "use the default 127.0.0.1, or add --allow-remote (allow_remote=True) if you mean it"
        )
    return host.strip()


def quaternion(R: Array) -> Array:
    """Unit quaternion ``(w, x, y, z)`` of a rotation matrix (3, 3), w >= 0."""
    m = np.asarray(R, dtype=float)
    t = m[0, 0] + m[1, 1] + m[2, 2]
    if t > 0.0:
        s = 2.0 * math.sqrt(t + 1.0)
        q = np.array([0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s])
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        q = np.array([(m[2, 1] - m[1, 2]) / s, 0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s])
    elif m[1, 1] > m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        q = np.array([(m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s])
    else:
        s = 2.0 * math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        q = np.array([(m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s])
    q /= np.linalg.norm(q)
    out: Array = -q if q[0] < 0.0 else q
    return out


def rotation(wxyz: Sequence[float] | Array) -> Array:
    """Rotation matrix of a quaternion ``(w, x, y, z)`` (normalised first)."""
    w, x, y, z = np.asarray(wxyz, dtype=float) / np.linalg.norm(np.asarray(wxyz, dtype=float))
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def _z_to(d: Array) -> Array:
    """A rotation taking +z onto the unit vector ``d`` (cylinders in viser lie along their z)."""
    z = np.array([0.0, 0.0, 1.0])
    c = float(np.clip(z @ d, -1.0, 1.0))
    axis = np.cross(z, d)
    s = float(np.linalg.norm(axis))
    if s < 1e-12:
        return np.eye(3) if c > 0 else np.diag([1.0, -1.0, -1.0])
    k = axis / s
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    out: Array = np.eye(3) + s * K + (1 - c) * (K @ K)
    return out


def _display(robot: Robot, q: Array) -> list[float]:
    """Joint values as the sliders show them: degrees, or millimetres for prismatic joints."""
    return [math.degrees(v) if j.kind == "revolute" else v * 1000.0 for j, v in zip(robot.chain.joints, q, strict=True)]


def _from_display(robot: Robot, values: Sequence[float]) -> Array:
    pairs = zip(robot.chain.joints, values, strict=True)
    return np.array([math.radians(v) if j.kind == "revolute" else v / 1000.0 for j, v in pairs])


def _slider_value(slider: Any, x: float) -> float:
    """``x`` as a slider shows it: rounded to 1e-4 (degrees or mm), and then kept within the
    slider's range (rounding -85.94367° gives -85.9437°, beyond the limit)."""
    return float(min(max(round(float(x), 4), slider.min), slider.max))


def _snap(slider: Any, x: float) -> float:
    """A slider's value within display rounding (1e-3) of an end of its range is that end, so a
    joint put at its limit by the slider is at the limit, not 1e-7 rad past it."""
    if slider.min - 1e-3 <= x < slider.min:
        return float(slider.min)
    if slider.max < x <= slider.max + 1e-3:
        return float(slider.max)
    return x


class ArmDrawing:
    """One arm in the scene: a node per frame of :meth:`Robot.fk_frames` carrying link cylinders,
    joint cylinders (along each joint axis), a base box and a tool sphere. :meth:`update` only
    moves the frame nodes."""

    def __init__(
        self,
        scene: Any,
        prefix: str,
        robot: Robot,
        q: Array,
        *,
        size: float,
        link: tuple[int, int, int],
        joint: tuple[int, int, int],
        opacity: float | None = None,
        visible: bool = True,
    ) -> None:
        self.robot, self.prefix = robot, prefix
        frames = robot.fk_frames(q)
        self.nodes = [
            scene.add_frame(f"{prefix}/f{k}", show_axes=False, visible=visible, **self._pose(frames[k]))
            for k in range(frames.shape[0])
        ]
        self.parts: list[Any] = []
        r = 0.035 * size
        kw: dict[str, Any] = {"opacity": opacity, "cast_shadow": False, "receive_shadow": False}
        for k in range(frames.shape[0] - 1):
            # the next frame's origin, seen from this frame: fixed for a revolute joint
            d = np.linalg.solve(frames[k], frames[k + 1])[:3, 3]
            length = float(np.linalg.norm(d))
            if length < 1e-6:
                continue
            self.parts.append(
                scene.add_cylinder(
                    f"{prefix}/f{k}/link",
                    radius=r,
                    height=length,
                    color=link,
                    position=tuple(d / 2.0),
                    wxyz=tuple(quaternion(_z_to(d / length))),
                    **kw,
                )
            )
        for k, j in enumerate(robot.chain.joints, start=1):
            self.parts.append(
                scene.add_cylinder(
                    f"{prefix}/f{k}/joint",
                    radius=1.45 * r,
                    height=3.2 * r,
                    color=joint,
                    wxyz=tuple(quaternion(_z_to(j.axis / np.linalg.norm(j.axis)))),
                    **kw,
                )
            )
        self.parts.append(scene.add_box(f"{prefix}/f0/base", color=ARM_BASE, dimensions=(6 * r, 6 * r, 2 * r), **kw))
        last = frames.shape[0] - 1
        self.parts.append(scene.add_icosphere(f"{prefix}/f{last}/tool", radius=1.2 * r, color=TOOL, **kw))

    @staticmethod
    def _pose(T: Array) -> dict[str, tuple[float, ...]]:
        return {"position": tuple(float(v) for v in T[:3, 3]), "wxyz": tuple(float(v) for v in quaternion(T[:3, :3]))}

    def update(self, frames: Array) -> None:
        """Move the drawing to the frames ``(n + 2, 4, 4)`` of one configuration."""
        for node, T in zip(self.nodes, frames, strict=True):
            p = self._pose(T)
            node.position = p["position"]
            node.wxyz = p["wxyz"]

    def set_visible(self, visible: bool) -> None:
        for node in self.nodes:
            node.visible = visible

    def set_color(self, color: tuple[int, int, int]) -> None:
        for part in self.parts:
            part.color = color


class BackendLink:
    """The viewer's "send" action for a robokin backend: a joint move from the arm's measured joints
    to the chosen ones (:func:`robokin.motion.plan_joint_move`), executed, then the joints read back.

    ``"none"`` has no arm behind it: sending only moves the drawn arm. Other names are opened with
    ``open_backend(name, robot, **options)`` from ``robokin.backends``.
    """

    def __init__(self, name: str, robot: Robot, **options: Any) -> None:
        self.name, self.robot = name, robot
        self.backend: Any = None
        if name == "none":
            return
        import importlib

        try:
            module = importlib.import_module("robokin.backends")
            opener = getattr(module, "open_backend", None)
            if opener is None:
                opener = importlib.import_module("robokin.backends.base").open_backend
        except ImportError:
            raise BackendError(
                f"the {name!r} backend is not available: this robokin has no robokin.backends; use --backend none"
            ) from None
        self.backend = opener(name, robot, **options)

    def joints(self) -> Array | None:
        """The arm's measured joints, or None without a backend."""
        return None if self.backend is None else np.asarray(self.backend.read_joints(), dtype=float)

    def send(self, q: Array) -> Array | None:
        """Move the arm to ``q`` and return where it ended (None without a backend)."""
        if self.backend is None:
            return None
        from robokin.motion import plan_joint_move

        start = self.backend.read_joints()
        self.backend.execute(plan_joint_move(self.robot, start, q))
        return self.joints()

    def close(self) -> None:
        if self.backend is not None:
            self.backend.close()


class Viewer:
    """The arm in a browser, served by viser on ``host:port`` (port 0 picks a free one).

    Parameters
    ----------
    robot : Robot
    host : str
        Loopback only (``127.0.0.1``, ``localhost``, ``::1``) unless ``allow_remote``.
    port : int
        TCP port; 0 lets the system choose (read :attr:`port`).
    allow_remote : bool
        Allow a ``host`` other machines can reach (the viewer has no login).
    send : callable, optional
        Called with the joint values (rad) when the user presses "send"; default: nothing beyond
        moving the drawn arm.
    backend_name : str
        Shown on the send button.
    q : (n,) array_like, optional
        Starting joint values (default: the ``home`` pose, or zeros).
    """

    def __init__(
        self,
        robot: Robot,
        *,
        host: str = "127.0.0.1",
        port: int = 8080,
        allow_remote: bool = False,
        send: SendFn | None = None,
        backend_name: str = "none",
        q: object | None = None,
    ) -> None:
        host = check_host(host, allow_remote)
        if isinstance(port, bool) or not isinstance(port, int) or not 0 <= port <= 65535:
            raise InputError(f"a port is a whole number from 0 to 65535, got {port!r}")
        viser = extras.require("viser", "the viewer", "viz")
        self.robot = robot
        q0 = robot.poses.get("home", np.zeros(robot.dof)) if q is None else q
        self.q = np.asarray(validate.joint_values(q0, robot.joint_names), dtype=float).reshape(robot.dof)
        self._send: SendFn = send or (lambda q: None)
        self._lock = threading.RLock()
        self._quiet = False
        self.result: IKResult | None = None
        self.target: tuple[Array, float] | None = None
        self.updates = 0
        self.last_update_seconds = 0.0
        P = robot.fk_frames(np.zeros(robot.dof))[:, :3, 3]
        self.size = max(float(np.sum(np.linalg.norm(np.diff(P, axis=0), axis=1))), 1e-3)

        self.server: Any = viser.ViserServer(host=host, port=port, verbose=False)
        self.host, self.port = host, int(self.server.get_port())
        scene, gui = self.server.scene, self.server.gui
        self._setup_camera()
        scene.add_grid(
            "/ground",
            width=3 * self.size,
            height=3 * self.size,
            cell_size=0.05 if self.size < 2 else 0.25,
            section_size=0.25 if self.size < 2 else 1.0,
            position=(0.0, 0.0, float(robot.chain.base[2, 3]) - 1e-4),
        )
        self.arm = ArmDrawing(scene, "/arm", robot, self.q, size=self.size, link=ARM_LINK, joint=ARM_JOINT)
        self.ghosts: list[ArmDrawing] = []
        self._ghost_labels: list[Any] = []
        if robot.has_closed_form:
            for i, branch in enumerate(BRANCHES):
                g = ArmDrawing(
                    scene,
                    f"/ghost{i}",
                    robot,
                    self.q,
                    size=self.size * 0.98,
                    link=GHOST_OK,
                    joint=GHOST_OK,
                    opacity=GHOST_OPACITY,
                    visible=False,
                )
                self.ghosts.append(g)
                self._ghost_labels.append(
                    scene.add_label(f"/ghost{i}/f3/label", branch, font_screen_scale=0.7, visible=False)
                )
        self._frame_axes = self._add_axes(scene, "/frames", robot, self.q, ("base", *robot.joint_names, "tool"))
        self.dh_robot = None if robot.dh is None else Robot(f"{robot.name} (DH)", robot.dh_chain())
        self._dh_axes: list[Any] = []
        if self.dh_robot is not None:
            names = tuple(f"DH {k}" for k in range(robot.dof + 1)) + ("DH tool",)
            self._dh_axes = self._add_axes(scene, "/dh", self.dh_robot, self.q, names)

        gui.add_markdown(
            f"**{robot.name}**: {robot.description or 'a serial arm'}. "
            + (
                "Drag the gizmo to set a target (turn it about its green axis for the pitch); "
                "every IK branch is drawn, green within limits, red breaking one."
                if robot.has_closed_form
                else "Move the sliders (this arm has no closed-form IK for the gizmo)."
            )
        )
        with gui.add_folder("Joints"):
            self.sliders: list[Any] = []
            for j, v in zip(robot.chain.joints, _display(robot, self.q), strict=True):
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
                s.on_update(self._on_slider)
                self.sliders.append(s)
            self.readout = gui.add_markdown("")
        self.gizmo: Any = None
        if robot.has_closed_form:
            with gui.add_folder("Target (closed-form IK)"):
                self.pitch_slider: Any = gui.add_slider("pitch (°)", min=-180.0, max=180.0, step=0.5, initial_value=0.0)
                self.pitch_slider.on_update(self._on_pitch)
                self.follow = gui.add_checkbox("arm follows the target", initial_value=True)
                self.choice = gui.add_dropdown("solution", (NEAREST, *BRANCHES), initial_value=NEAREST)
                self.choice.on_update(lambda _: self._solve())
                self.show_ghosts = gui.add_checkbox("show every branch", initial_value=True)
                self.show_ghosts.on_update(lambda _: self._draw_ghosts())
                self.solutions = gui.add_markdown("")
            T = robot.fk(self.q)
            pitch = float(robot.pitch(self.q))
            self.gizmo = scene.add_transform_controls(
                "/target",
                scale=0.45 * self.size,
                position=tuple(T[:3, 3]),
                wxyz=tuple(self._target_wxyz(T[:3, 3], pitch)),
                disable_sliders=True,
            )
            self.gizmo.on_update(self._on_gizmo)
            self._last_wxyz = np.array(self.gizmo.wxyz, dtype=float)
            self._quietly(lambda: setattr(self.pitch_slider, "value", round(math.degrees(pitch), 6)))
        with gui.add_folder("Frames"):
            self.show_frames = gui.add_checkbox("joint frames (fk_frames)", initial_value=False)
            self.show_frames.on_update(lambda e: self._toggle(self._frame_axes, bool(e.target.value)))
            self.show_dh = gui.add_checkbox(
                "DH frames" if self.dh_robot is not None else "DH frames (no DH table)",
                initial_value=False,
                disabled=self.dh_robot is None,
            )
            self.show_dh.on_update(lambda e: self._toggle(self._dh_axes, bool(e.target.value)))
        with gui.add_folder("Send"):
            self.send_button = gui.add_button(f"send to backend: {backend_name}")
            self.send_button.on_click(lambda _: self.send())
            self.status = gui.add_markdown(f"backend: {backend_name}")
        self._redraw_arm()
        if robot.has_closed_form:
            self._solve()

    # ------------------------------------------------------------------ building
    def _setup_camera(self) -> None:
        """Look at the arm from the front left, with the arm left of centre (the GUI panel is on the right)."""
        home = self.robot.fk_frames(self.q)[:, :3, 3]
        centre = home.mean(axis=0)
        back = self.size * np.array([0.75, -1.25, 0.62])
        right = np.cross(-back, np.array([0.0, 0.0, 1.0]))
        shift = 0.3 * self.size * right / np.linalg.norm(right)
        cam = self.server.initial_camera
        cam.up = (0.0, 0.0, 1.0)
        cam.look_at = tuple(float(v) for v in centre + shift)
        cam.position = tuple(float(v) for v in centre + shift + back)

    def _add_axes(self, scene: Any, prefix: str, robot: Robot, q: Array, names: Sequence[str]) -> list[Any]:
        frames = robot.fk_frames(q)
        out = []
        for k, T in enumerate(frames):
            node = scene.add_frame(
                f"{prefix}/f{k}",
                show_axes=True,
                axes_length=0.12 * self.size,
                axes_radius=0.006 * self.size,
                visible=False,
                **ArmDrawing._pose(T),
            )
            scene.add_label(f"{prefix}/f{k}/name", names[k], font_screen_scale=0.65)
            out.append(node)
        return out

    def _target_wxyz(self, p: Array, pitch: float) -> Array:
        """Gizmo orientation for a target: x along the tool (pitched down by ``pitch``), y the pitch axis."""
        az = self._azimuth(p)
        c, s = math.cos(az), math.sin(az)
        Rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        cp, sp = math.cos(pitch), math.sin(pitch)
        Ry = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
        return quaternion(Rz @ Ry)

    def _azimuth(self, p: Array) -> float:
        """Direction from joint 1's axis to ``p`` (the arm's current direction when ``p`` is on the axis)."""
        arm = self.robot.planar
        assert arm is not None
        dx, dy = float(p[0]) - arm.x1, float(p[1]) - arm.y1
        if math.hypot(dx, dy) < 1e-9:
            return arm.psi0 + arm.sigma[0] * float(self.q[0])
        return math.atan2(dy, dx)

    def pitch_of(self, position: Array, wxyz: Sequence[float] | Array) -> float:
        """The pitch a gizmo orientation shows at ``position``: its x axis tilted down from the
        horizontal direction away from joint 1's axis (+pi/2 = pointing down)."""
        d = rotation(wxyz)[:, 0]
        az = self._azimuth(position)
        return math.atan2(-float(d[2]), float(d[0]) * math.cos(az) + float(d[1]) * math.sin(az))

    # ------------------------------------------------------------------ callbacks
    def _quietly(self, fn: Callable[[], object]) -> None:
        """Set GUI values without their callbacks acting on them (viser calls them on assignment)."""
        with self._lock:
            was, self._quiet = self._quiet, True
            try:
                fn()
            finally:
                self._quiet = was

    def _refused(self, e: RobokinError) -> None:
        """A value from the browser that cannot be used: say so, and put the controls back where
        the viewer's state is (nothing else changes)."""
        with self._lock:
            shown = _display(self.robot, self.q)

            def restore() -> None:
                for s, x in zip(self.sliders, shown, strict=True):
                    s.value = _slider_value(s, x)
                if self.gizmo is not None and self.target is not None:
                    self.gizmo.position = tuple(float(v) for v in self.target[0])
                    self.pitch_slider.value = round(math.degrees(self.target[1]), 6)
                    self._square_gizmo()

            self._quietly(restore)
        self.status.content = f"**ignored:** {e}"

    def _on_slider(self, _: Any) -> None:
        if self._quiet:
            return
        try:
            with self._lock:
                values = [_snap(s, validate.finite_scalar(s.value, s.label)) for s in self.sliders]
                self.q = _from_display(self.robot, values)
                self._redraw_arm()
        except RobokinError as e:
            self._refused(e)

    def _on_pitch(self, _: Any) -> None:
        if self._quiet or self.gizmo is None:
            return
        try:
            pitch = math.radians(validate.finite_scalar(self.pitch_slider.value, "pitch"))
            p = self.target[0] if self.target is not None else np.array(self.gizmo.position, dtype=float)
            self.set_target(p, pitch)
        except RobokinError as e:
            self._refused(e)

    def _on_gizmo(self, event: Any) -> None:
        """A drag in the browser: a turn changes the pitch, a move keeps it; at the end of the drag
        the gizmo is squared up again (x along the tool, y the pitch axis)."""
        g = event.target
        try:
            p = np.array(validate.position(g.position), dtype=float)
            wxyz = np.array([validate.finite_scalar(v, "the gizmo's orientation") for v in g.wxyz], dtype=float)
            if wxyz.shape != (4,) or not 1e-6 < math.hypot(*wxyz) < 1e6:
                raise InputError(f"the gizmo's orientation is not a rotation quaternion (w, x, y, z): {tuple(g.wxyz)}")
        except (RobokinError, TypeError, ValueError) as e:
            self._refused(e if isinstance(e, RobokinError) else InputError(f"the gizmo sent {e}"))
            return
        with self._lock:
            turned = not np.allclose(wxyz, self._last_wxyz, atol=1e-6)
            self._last_wxyz = wxyz
            pitch = self.pitch_of(p, wxyz) if turned or self.target is None else self.target[1]
            self.target = (p, pitch)
            self._quietly(lambda: setattr(self.pitch_slider, "value", round(math.degrees(pitch), 6)))
            self._solve()
            if getattr(event, "phase", "update") == "end":
                self._square_gizmo()

    def _square_gizmo(self) -> None:
        if self.target is None:
            return
        wxyz = self._target_wxyz(*self.target)
        self.gizmo.wxyz = tuple(wxyz)
        self._last_wxyz = np.array(self.gizmo.wxyz, dtype=float)

    def _toggle(self, nodes: list[Any], on: bool) -> None:
        for n in nodes:
            n.visible = on
        self._redraw_arm()

    # ------------------------------------------------------------------ actions
    def set_joints(self, q: object) -> None:
        """Draw the arm at ``q`` (rad/m) and move the sliders there."""
        v = np.asarray(validate.joint_values(q, self.robot.joint_names), dtype=float)
        if v.shape != (self.robot.dof,):
            raise InputError(f"expected one configuration of {self.robot.dof} joint values, got shape {v.shape}")
        with self._lock:
            self.q = v
            shown = _display(self.robot, v)

            def move() -> None:
                for s, x in zip(self.sliders, shown, strict=True):
                    s.value = _slider_value(s, x)

            self._quietly(move)
            self._redraw_arm()

    def set_target(self, position: object, pitch: float | None = None) -> IKResult:
        """Put the gizmo at ``position`` (m) with ``pitch`` (rad; default: keep it) and solve, as a
        drag in the browser does; returns the IK result."""
        if self.gizmo is None:
            raise RobokinError(f"{self.robot.name} has no closed-form IK, so the viewer has no target gizmo")
        p = np.array(validate.position(position))
        w = (self.target[1] if self.target else 0.0) if pitch is None else validate.finite_scalar(pitch, "pitch")
        with self._lock:
            self.target = (p, w)
            self.gizmo.position = tuple(float(v) for v in p)
            self._square_gizmo()
            self._quietly(lambda: setattr(self.pitch_slider, "value", round(math.degrees(w), 6)))
            self._solve()
            assert self.result is not None
            return self.result

    def chosen(self) -> Array | None:
        """The solution the GUI selects (nearest allowed, or the named branch when allowed)."""
        r = self.result
        if r is None:
            return None
        if self.choice.value == NEAREST:
            return r.best
        for s in r.solutions:
            if s.branch == self.choice.value and s.within_limits:
                return s.q
        return None

    def send(self) -> None:
        """Move the drawn arm to the chosen solution (or keep it) and pass the joints to the send callback."""
        q = self.chosen() if self.gizmo is not None else None
        if q is not None:
            self.set_joints(q)
        self.status.content = "sending..."
        from robokin.motion.validate import SNAP

        # joints shown from a measured arm can rest a hair past a limit (servo tracking): those
        # are sent as the limit, as a move starting there would be; anything further is refused
        lo, hi = self.robot.lower, self.robot.upper
        goal = self.q.copy()
        hair = ((goal < lo) & (goal >= lo - SNAP)) | ((goal > hi) & (goal <= hi + SNAP))
        goal = np.where(hair, np.clip(goal, lo, hi), goal)
        try:
            measured = self._send(goal)
        except RobokinError as e:
            self.status.content = f"**send failed:** {e}"
            return
        if measured is not None:
            self.set_joints(measured)
        self.status.content = "sent q = (" + ", ".join(f"{v:.1f}" for v in _display(self.robot, self.q)) + ")"

    # ------------------------------------------------------------------ drawing
    def _solve(self) -> None:
        if self.gizmo is None:
            return
        t0 = time.perf_counter()
        with self._lock:
            if self.target is None:
                p = np.array(self.gizmo.position, dtype=float)
                self.target = (p, math.radians(float(self.pitch_slider.value)))
            p, pitch = self.target
            self.result = self.robot.ik(p, pitch, near=self.q)
            self._draw_ghosts()
            self._describe()
            q = self.chosen()
            if q is not None and self.follow.value:
                self.set_joints(q)
            self.updates += 1
        self.last_update_seconds = time.perf_counter() - t0

    def _draw_ghosts(self) -> None:
        r = self.result
        sols = r.solutions if r is not None else ()
        show = bool(self.show_ghosts.value)
        by_branch = {s.branch: s for s in sols}
        for g, label, branch in zip(self.ghosts, self._ghost_labels, BRANCHES, strict=True):
            s = by_branch.get(branch)
            if s is None or not show:
                g.set_visible(False)
                label.visible = False
                continue
            g.update(self.robot.fk_frames(s.q))
            g.set_color(GHOST_OK if s.within_limits else GHOST_BAD)
            g.set_visible(True)
            label.visible = True
            label.text = branch + ("" if s.within_limits else " (breaks limits)")

    def _describe(self) -> None:
        r = self.result
        if r is None:
            return
        p, pitch = self.target or (np.zeros(3), 0.0)
        head = f"target ({p[0] * 1e3:.1f}, {p[1] * 1e3:.1f}, {p[2] * 1e3:.1f}) mm, pitch {math.degrees(pitch):.1f}°"
        if not r.solutions:
            self.solutions.content = f"{head}\n\n**unreachable:** {r.reason}"
            return
        rows = [head, "", "| branch | joints (°) | limits |", "| --- | --- | --- |"]
        for i, s in enumerate(r.solutions):
            mark = " **(best)**" if i == r.best_index else ""
            ok = "ok" if s.within_limits else "breaks " + ", ".join(v.joint for v in s.violations)
            rows.append(f"| {s.branch}{mark} | {', '.join(f'{v:.1f}' for v in _display(self.robot, s.q))} | {ok} |")
        if r.best is None:
            rows += ["", f"**no allowed solution:** {r.reason}"]
        self.solutions.content = "\n".join(rows)

    def _redraw_arm(self) -> None:
        frames = self.robot.fk_frames(self.q)
        self.arm.update(frames)
        if self.show_frames.value:
            for node, T in zip(self._frame_axes, frames, strict=True):
                pose = ArmDrawing._pose(T)
                node.position, node.wxyz = pose["position"], pose["wxyz"]
        if self.dh_robot is not None and self.show_dh.value:
            for node, T in zip(self._dh_axes, self.dh_robot.fk_frames(self.q), strict=True):
                pose = ArmDrawing._pose(T)
                node.position, node.wxyz = pose["position"], pose["wxyz"]
        T = frames[-1]
        text = f"tool ({T[0, 3] * 1e3:.1f}, {T[1, 3] * 1e3:.1f}, {T[2, 3] * 1e3:.1f}) mm"
        if self.robot.has_closed_form:
            text += f", pitch {math.degrees(float(self.robot.pitch(self.q))):.1f}°"
        broken = self.robot.check_limits(self.q)
        if broken:
            text += "  \n**breaks:** " + "; ".join(v.describe() for v in broken)
        self.readout.content = text

    # ------------------------------------------------------------------ life
    @property
    def url(self) -> str:
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"http://{host}:{self.port}"

    def stop(self) -> None:
        """Stop serving."""
        self.server.stop()


def serve(
    robot: Robot,
    *,
    host: str = "127.0.0.1",
    port: int = 8080,
    allow_remote: bool = False,
    backend: str = "none",
    announce: Callable[[str], None] = print,
) -> None:
    """Serve :class:`Viewer` for ``robot`` until interrupted (Ctrl-C), then stop it and the backend.

    With a backend, the viewer starts from the arm's measured joints and "send" moves the arm.
    """
    host = check_host(host, allow_remote)
    link = BackendLink(backend, robot)
    try:
        viewer = Viewer(
            robot,
            host=host,
            port=port,
            allow_remote=allow_remote,
            send=link.send,
            backend_name=backend,
            q=link.joints(),
        )
        try:
            announce(f"robokin view: {robot.name} at {viewer.url} (port {viewer.port}); Ctrl-C stops")
            while True:
                time.sleep(0.5)
        finally:
            viewer.stop()
    finally:
        link.close()
