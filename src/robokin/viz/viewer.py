"""A live 3D viewer in the browser (viser): joint sliders, a target gizmo running the closed-form IK.

:class:`Viewer` serves a page (on 127.0.0.1 unless told otherwise) that draws the arm's collision
shapes as solids (:mod:`robokin.viz.bodies`; the table and the obstacles of ``robot.world`` too)
over a thin skeleton from :meth:`Robot.fk_frames`, with

* a slider per joint, within its limits (degrees; millimetres for prismatic joints),
* for closed-form arms, a draggable target gizmo: its position and its pitch (turn it about its
  green axis, or use the pitch slider) run :meth:`Robot.ik` on every move and **every branch** is
  drawn as a translucent ghost, green when within the joint limits and red when it breaks one;
  the drawn arm follows the chosen solution (nearest the current joints, or a named branch),
* the frames of :meth:`Robot.fk_frames` and of the DH table on request (checkboxes),
* a "send" button passing the shown joint values to a callback: by default it only moves the drawn
  arm; :func:`backend_sender` makes one from an open robokin backend (``robokin view --backend``
  opens it in :mod:`robokin.cli.viz`).

Everything drawn is reachable through the server's API (``viewer.server``, ``viewer.sliders``,
``viewer.gizmo``...). What the browser sends goes through one public method per control
(:meth:`Viewer.move_slider`, :meth:`~Viewer.move_pitch`, :meth:`~Viewer.move_gizmo`,
:meth:`~Viewer.choose`), which is also how the tests play the browser.

The scene (:mod:`robokin.viz.scene`), the solids (:mod:`robokin.viz.bodies`), the joint sliders
(:mod:`robokin.viz.controls`) and the IK target with its ghosts (:mod:`robokin.viz.target`) have
modules of their own. This one is about 500 lines because what is left is one class,
:class:`Viewer`, wiring them together: splitting it further would split that class.
"""

from __future__ import annotations

import ipaddress
import math
import threading
import time
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from robokin import extras, validate
from robokin.errors import InputError, RobokinError, UnsupportedError
from robokin.geometry import Array
from robokin.ik.analytic import BRANCHES
from robokin.ik.result import IKResult
from robokin.model import Robot
from robokin.viz import target as ik_target
from robokin.viz.bodies import Bodies, SolidDrawing
from robokin.viz.controls import add_joint_sliders, display, from_display, slider_value, snap
from robokin.viz.scene import ARM_JOINT, ARM_LINK, ArmDrawing, add_axes, move_nodes
from robokin.viz.target import Ghosts

if TYPE_CHECKING:
    from robokin.backends.base import Backend

#: receives the joint values (rad, m) the user chose to send; returns the arm's joints afterwards
#: (measured, drawn by the viewer) or None
SendFn = Callable[[Array], "Array | None"]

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


def backend_sender(robot: Robot, backend: Backend) -> SendFn:
    """The viewer's "send" action for an open robokin backend: a joint move from the arm's measured
    joints to the chosen ones (:func:`robokin.motion.plan_joint_move`), executed, then the joints
    read back (what the viewer draws). The caller opens the backend and closes it."""
    from robokin.motion import plan_joint_move

    def send(q: Array) -> Array | None:
        start = backend.commanded_joints()
        backend.execute(plan_joint_move(robot, start, q))
        return np.asarray(backend.read_joints(), dtype=float)

    return send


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
        moving the drawn arm. :func:`backend_sender` makes one for a backend.
    backend_name : str
        Shown on the send button.
    q : (n,) array_like, optional
        Starting joint values (default: the ``home`` pose, or zeros).

    Attributes
    ----------
    arm : ArmDrawing
        The drawn arm's skeleton (frame nodes, thin links, the tool sphere).
    solids : SolidDrawing
        Its collision shapes, the table and the obstacles (``solids.nodes``, ``solids.table``).
    ghosts : Ghosts or None
        The IK branches' ghosts (``ghosts.arms``, ``ghosts.labels``); None without a closed form.
    frame_axes, dh_axes : list
        The scene nodes of the ``fk_frames`` axes and of the DH frames (empty without a DH table).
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
        self.solids = SolidDrawing(scene, "/solids", Bodies(robot), robot.fk_frames(self.q), size=self.size)
        self.arm = ArmDrawing(
            scene, "/arm", robot, self.q, size=self.size, link=ARM_LINK, joint=ARM_JOINT, thickness=0.3
        )
        self.ghosts = Ghosts(scene, robot, self.q, self.size) if robot.has_closed_form else None
        names = ("base", *robot.joint_names, "tool")
        self.frame_axes = add_axes(scene, "/frames", robot, self.q, names, self.size)
        self.dh_robot = None if robot.dh is None else Robot(f"{robot.name} (DH)", robot.dh_chain())
        self.dh_axes: list[Any] = []
        if self.dh_robot is not None:
            names = tuple(f"DH {k}" for k in range(robot.dof + 1)) + ("DH tool",)
            self.dh_axes = add_axes(scene, "/dh", self.dh_robot, self.q, names, self.size)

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
            self.sliders: list[Any] = add_joint_sliders(gui, robot, self.q, self.move_slider)
            self.readout = gui.add_markdown("")
        self.gizmo: Any = None
        if robot.has_closed_form:
            with gui.add_folder("Target (closed-form IK)"):
                self.pitch_slider: Any = gui.add_slider("pitch (°)", min=-180.0, max=180.0, step=0.5, initial_value=0.0)
                self.pitch_slider.on_update(lambda e: self.move_pitch(e.target.value))
                self.follow = gui.add_checkbox("arm follows the target", initial_value=True)
                self.choice = gui.add_dropdown("solution", (NEAREST, *BRANCHES), initial_value=NEAREST)
                self.choice.on_update(lambda e: self.choose(e.target.value))
                self.show_ghosts = gui.add_checkbox("show every branch", initial_value=True)
                self.show_ghosts.on_update(lambda _: self._draw_ghosts())
                self.solutions = gui.add_markdown("")
            T = robot.fk(self.q)
            pitch = float(robot.pitch(self.q))
            self.gizmo = scene.add_transform_controls(
                "/target",
                scale=0.45 * self.size,
                position=tuple(T[:3, 3]),
                wxyz=tuple(self.target_wxyz(T[:3, 3], pitch)),
                disable_sliders=True,
            )
            self.gizmo.on_update(
                lambda e: self.move_gizmo(e.target.position, e.target.wxyz, getattr(e, "phase", "update"))
            )
            self._last_wxyz = np.array(self.gizmo.wxyz, dtype=float)
            self._quietly(lambda: setattr(self.pitch_slider, "value", round(math.degrees(pitch), 6)))
        with gui.add_folder("Frames"):
            self.show_frames = gui.add_checkbox("joint frames (fk_frames)", initial_value=False)
            self.show_frames.on_update(lambda e: self._toggle(self.frame_axes, bool(e.target.value)))
            self.show_dh = gui.add_checkbox(
                "DH frames" if self.dh_robot is not None else "DH frames (no DH table)",
                initial_value=False,
                disabled=self.dh_robot is None,
            )
            self.show_dh.on_update(lambda e: self._toggle(self.dh_axes, bool(e.target.value)))
        with gui.add_folder("Shapes"):
            self.show_solids = gui.add_checkbox("collision shapes", initial_value=True)
            self.show_solids.on_update(lambda e: self.solids.set_visible(bool(e.target.value)))
            self.solid_opacity = gui.add_slider("opacity", min=0.1, max=1.0, step=0.05, initial_value=1.0)
            self.solid_opacity.on_update(lambda e: self.solids.set_opacity(float(e.target.value)))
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

    def target_wxyz(self, p: Array, pitch: float) -> Array:
        """Gizmo orientation for a target: x along the tool (pitched down by ``pitch``), y the pitch axis."""
        return ik_target.target_wxyz(self.robot, p, pitch, self.q)

    def pitch_of(self, position: Array, wxyz: Sequence[float] | Array) -> float:
        """The pitch a gizmo orientation shows at ``position``: its x axis tilted down from the
        horizontal direction away from joint 1's axis (+pi/2 = pointing down)."""
        return ik_target.pitch_of(self.robot, position, wxyz, self.q)

    # ------------------------------------------------------------------ what the browser sends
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
            shown = display(self.robot, self.q)

            def restore() -> None:
                for s, x in zip(self.sliders, shown, strict=True):
                    s.value = slider_value(s, x)
                if self.gizmo is not None and self.target is not None:
                    self.gizmo.position = tuple(float(v) for v in self.target[0])
                    self.pitch_slider.value = round(math.degrees(self.target[1]), 6)
                    self._square_gizmo()

            self._quietly(restore)
        self.status.content = f"**ignored:** {e}"

    def move_slider(self, index: int, value: object) -> None:
        """What moving joint slider ``index`` to ``value`` (degrees, or mm) in the browser does: the
        arm is drawn at the sliders' values; a value that cannot be used (not finite) is refused,
        the status says why and the controls go back. Does nothing while the viewer sets its own
        controls."""
        if self._quiet:
            return
        self._quietly(lambda: setattr(self.sliders[index], "value", value))
        try:
            with self._lock:
                values = [snap(s, validate.finite_scalar(s.value, s.label)) for s in self.sliders]
                self.q = from_display(self.robot, values)
                self._redraw_arm()
        except RobokinError as e:
            self._refused(e)

    def move_pitch(self, value: object) -> None:
        """What moving the pitch slider to ``value`` (degrees) in the browser does: the target keeps
        its position, takes that pitch and is solved; an unusable value is refused as by
        :meth:`move_slider`."""
        if self._quiet or self.gizmo is None:
            return
        self._quietly(lambda: setattr(self.pitch_slider, "value", value))
        try:
            pitch = math.radians(validate.finite_scalar(self.pitch_slider.value, "pitch"))
            p = self.target[0] if self.target is not None else np.array(self.gizmo.position, dtype=float)
            self.set_target(p, pitch)
        except RobokinError as e:
            self._refused(e)

    def move_gizmo(self, position: object, wxyz: Sequence[object], phase: str = "update") -> None:
        """What a drag of the target gizmo in the browser sends: its ``position`` (m), its orientation
        ``wxyz`` and the drag's ``phase``. A turn changes the pitch, a move keeps it; at the end of
        the drag (``phase="end"``) the gizmo is squared up again (x along the tool, y the pitch
        axis). An unusable position or orientation is refused as by :meth:`move_slider`."""
        try:
            p = np.array(validate.position(position), dtype=float)
            w = np.array([validate.finite_scalar(v, "the gizmo's orientation") for v in wxyz], dtype=float)
            if w.shape != (4,) or not 1e-6 < math.hypot(*w) < 1e6:
                raise InputError(f"the gizmo's orientation is not a rotation quaternion (w, x, y, z): {tuple(wxyz)}")
        except (RobokinError, TypeError, ValueError) as e:
            self._refused(e if isinstance(e, RobokinError) else InputError(f"the gizmo sent {e}"))
            return
        with self._lock:
            turned = not np.allclose(w, self._last_wxyz, atol=1e-6)
            self._last_wxyz = w
            pitch = self.pitch_of(p, w) if turned or self.target is None else self.target[1]
            self.target = (p, pitch)
            self._quietly(lambda: setattr(self.pitch_slider, "value", round(math.degrees(pitch), 6)))
            self._solve()
            if phase == "end":
                self._square_gizmo()

    def choose(self, branch: str) -> None:
        """What picking ``branch`` in the solution list does (a name of
        :data:`~robokin.ik.analytic.BRANCHES`, or "nearest allowed"): the target is solved again and
        the arm follows that solution when it is allowed."""
        if self.gizmo is None:
            raise UnsupportedError(f"{self.robot.name} has no closed-form IK, so the viewer has no solution list")
        if branch not in self.choice.options:
            raise InputError(f"a solution is one of {', '.join(self.choice.options)}, got {branch!r}")
        self._quietly(lambda: setattr(self.choice, "value", branch))
        self._solve()

    def _square_gizmo(self) -> None:
        if self.target is None:
            return
        wxyz = self.target_wxyz(*self.target)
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
            shown = display(self.robot, v)

            def move() -> None:
                for s, x in zip(self.sliders, shown, strict=True):
                    s.value = slider_value(s, x)

            self._quietly(move)
            self._redraw_arm()

    def set_target(self, position: object, pitch: float | None = None) -> IKResult:
        """Put the gizmo at ``position`` (m) with ``pitch`` (rad; default: keep it) and solve, as a
        drag in the browser does; returns the IK result."""
        if self.gizmo is None:
            raise UnsupportedError(f"{self.robot.name} has no closed-form IK, so the viewer has no target gizmo")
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
        from robokin.motion.limits import SNAP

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
        self.status.content = "sent q = (" + ", ".join(f"{v:.1f}" for v in display(self.robot, self.q)) + ")"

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
        if self.ghosts is not None:
            self.ghosts.draw(self.result, bool(self.show_ghosts.value))

    def _describe(self) -> None:
        if self.result is not None:
            self.solutions.content = ik_target.describe(self.result, self.target, lambda q: display(self.robot, q))

    def _redraw_arm(self) -> None:
        frames = self.robot.fk_frames(self.q)
        self.arm.update(frames)
        self.solids.update(frames)
        if self.show_frames.value:
            move_nodes(self.frame_axes, frames)
        if self.dh_robot is not None and self.show_dh.value:
            move_nodes(self.dh_axes, self.dh_robot.fk_frames(self.q))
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
    send: SendFn | None = None,
    backend_name: str = "none",
    q: object | None = None,
    announce: Callable[[str], None] = print,
) -> None:
    """Serve :class:`Viewer` for ``robot`` until interrupted (Ctrl-C), then stop it.

    ``send``, ``backend_name`` and ``q`` go to the viewer: with a backend behind "send"
    (:func:`backend_sender`), start from the arm's measured joints. The caller closes the backend.
    """
    viewer = Viewer(robot, host=host, port=port, allow_remote=allow_remote, send=send, backend_name=backend_name, q=q)
    try:
        announce(f"robokin view: {robot.name} at {viewer.url} (port {viewer.port}); Ctrl-C stops")
        while True:
            time.sleep(0.5)
    finally:
        viewer.stop()
