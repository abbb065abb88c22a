"""The scripting API: connect to an arm and tell it where to go.

>>> import robokin
>>> with robokin.connect("sim") as arm:                      # doctest: +SKIP
...     arm.move_to([0.2, 0.0, 0.1], pitch=1.5708)            # tool 200 mm ahead, 100 mm up, pointing down
...     arm.line_to([0.2, 0.05, 0.1], pitch=1.5708)           # a straight line of the tool
...     arm.gripper("close")
...     arm.home()
...     arm.joints, arm.tool_pose

Every move is planned and validated whole (joint limits, velocities, continuity) before anything
moves, with the same planners and the same one-sentence errors as the ``robokin`` command: a
:class:`~robokin.UnreachableError`, :class:`~robokin.JointLimitError` or
:class:`~robokin.InputError` leaves the arm where it was. SI units and radians throughout.

Nothing heavy is imported here: the backend's module (MuJoCo, serial ports, ROS) is imported by
:func:`connect`.
"""

from __future__ import annotations

import os
import threading
from pathlib import Path
from types import TracebackType
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from robokin import gripper as gripper_
from robokin import validate
from robokin.geometry import Array
from robokin.model import Robot
from robokin.scene import Scene, load_scene

if TYPE_CHECKING:
    from robokin.backends.base import Backend, Execution, Progress
    from robokin.motion.plan import MotionPlan
    from robokin.tasks.draw import Drawing, Tracking
    from robokin.tasks.pickplace import PickPlaceReport
    from robokin.tasks.replay import ReplayPlan


class MoveResult(NamedTuple):
    """What one move did.

    Attributes
    ----------
    plan : MotionPlan
        The validated plan that ran.
    execution : Execution
        The backend's report: measured joints, completed or not, times.
    tool_pose : (4, 4) array
        ``T_world_tool`` when it ended, from the backend (MuJoCo's site on the simulator).
    error : float
        Metres between the planned and the reported tool position at the end.
    """

    plan: MotionPlan
    execution: Execution
    tool_pose: Array
    error: float

    @property
    def completed(self) -> bool:
        return self.execution.completed


class DrawResult(NamedTuple):
    """A drawing that ran: its plan, the stroke's execution and how well the tool tracked it
    (tracking is measured on the simulator only; None elsewhere)."""

    drawing: Drawing
    approach: MoveResult
    stroke: Execution
    tracking: Tracking | None


class Arm:
    """A connected arm: a robot and the backend that drives it.

    Use :func:`connect` to make one. Closing it (or leaving its ``with`` block) disconnects the
    backend when the arm opened it.

    Parameters
    ----------
    robot : Robot
    backend : Backend
        Connected.
    owns_backend : bool
        Close the backend in :meth:`close`.
    """

    def __init__(self, robot: Robot, backend: Backend, *, owns_backend: bool = True) -> None:
        self.robot = robot
        self.backend = backend
        self._owns = owns_backend
        #: called with the fraction done (0..1) of each move, e.g. for a progress bar
        self.progress: Progress | None = None
        #: set it (from another thread, or a signal handler) to stop the present move
        self.cancel: threading.Event | None = None

    # ------------------------------------------------------------------ lifecycle
    def close(self) -> None:
        """Disconnect (when this arm opened the backend); the arm holds where it is."""
        if self._owns:
            self.backend.close()

    def __enter__(self) -> Arm:
        return self

    def __exit__(self, kind: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"<robokin.Arm {self.robot.name} on {self.backend.name}>"

    # ------------------------------------------------------------------ reading
    @property
    def joints(self) -> Array:
        """``(n,)`` the measured joints (rad or m)."""
        return self.backend.read_joints()

    @property
    def commanded(self) -> Array:
        """``(n,)`` the joints the arm holds: where its servos were last sent, where every plan
        starts (:meth:`robokin.backends.base.Backend.commanded_joints`; a servo holding the arm
        against gravity rests short of it by its sag)."""
        return self.backend.commanded_joints()

    @property
    def tool_pose(self) -> Array:
        """``(4, 4)`` ``T_world_tool`` now, from the backend (MuJoCo's tool site on the simulator)."""
        return self.backend.tool_pose()

    @property
    def position(self) -> Array:
        """``(3,)`` the tool point now (m)."""
        out: Array = self.tool_pose[:3, 3].copy()
        return out

    @property
    def gripper_width(self) -> float | None:
        """The measured opening between the fingers (m, 0 = closed), or None for a robot without a gripper."""
        q = self.backend.read_gripper()
        return None if q is None or self.robot.gripper is None else gripper_.width(self.robot.gripper, q)

    @property
    def gripper_position(self) -> float | None:
        """The measured gripper *joint* value (m: each finger's travel, as the robot file's
        ``[gripper]`` range and teach files give it), or None; :attr:`gripper_width` is the opening."""
        return self.backend.read_gripper()

    # ------------------------------------------------------------------ moving
    def run(self, plan: MotionPlan) -> MoveResult:
        """Execute a validated plan (it is validated again against the arm's joints first)."""
        result = self.backend.execute(plan.trajectory, progress=self.progress, cancel=self.cancel)
        end = self.backend.tool_pose()
        return MoveResult(plan, result, end, float(np.linalg.norm(end[:3, 3] - plan.target[:3, 3])))

    def plan_to(
        self, xyz: object, pitch: float, *, line: bool = False, duration: float | None = None, profile: str = "quintic"
    ) -> MotionPlan:
        """The validated plan of :meth:`move_to`, without moving."""
        from robokin.motion.plan import plan_pose_move

        opening = self.backend.gripper_opening()
        return plan_pose_move(
            self.robot, self.commanded, xyz, pitch, line=line, duration=duration, profile=profile, opening=opening
        )

    def move_to(
        self, xyz: object, pitch: float, *, line: bool = False, duration: float | None = None, profile: str = "quintic"
    ) -> MoveResult:
        """Put the tool point at ``xyz`` (m) with ``pitch`` (rad, +pi/2 = pointing down).

        A joint-space move to the IK solution within limits nearest the joints now, or with
        ``line=True`` a straight line of the tool. ``duration`` (s) defaults to the shortest within
        the joints' limits; ``profile`` is ``"quintic"`` or ``"trapezoid"``.
        """
        return self.run(self.plan_to(xyz, pitch, line=line, duration=duration, profile=profile))

    def line_to(
        self, xyz: object, pitch: float, *, duration: float | None = None, profile: str = "quintic"
    ) -> MoveResult:
        """The tool point on a straight line to ``xyz`` (m), its pitch turning evenly to ``pitch``."""
        return self.move_to(xyz, pitch, line=True, duration=duration, profile=profile)

    def move_joints(self, q: object, *, duration: float | None = None, profile: str = "quintic") -> MoveResult:
        """A straight joint-space move to ``q`` (rad or m, within the limits)."""
        from robokin.motion.plan import plan_joints

        opening = self.backend.gripper_opening()
        return self.run(plan_joints(self.robot, self.commanded, q, duration=duration, profile=profile, opening=opening))

    def home(self, pose: str = "home", *, duration: float | None = None, profile: str = "quintic") -> MoveResult:
        """A joint move to a named pose of the robot file (default ``home``)."""
        return self.move_joints(self.robot.pose(pose), duration=duration, profile=profile)

    def gripper(self, width: float | str) -> float:
        """Open the fingers ``width`` apart (m between them: 0 closed, 0.058 fully open on the OMX),
        or ``"open"`` / ``"close"``; returns the measured opening (m; wider than asked when the
        fingers hold something). A width outside 0 to the widest is an InputError giving the range.

        The conversion is :mod:`robokin.gripper`'s: opening = 2 x (joint value - the joint's lower
        limit). To command the joint value itself (teach files, ROS), use :meth:`gripper_joint`.
        """
        reached = self.backend.gripper(gripper_.target(self.robot, width))
        return gripper_.width(gripper_.of(self.robot), reached)

    def gripper_joint(self, value: float | str) -> float:
        """Move the gripper *joint* to ``value`` (m, within the robot file's ``[gripper]`` range), or
        ``"open"`` / ``"close"``; returns the measured joint value."""
        if isinstance(value, str):
            value = gripper_.target(self.robot, value)
        return self.backend.gripper(value)

    # ------------------------------------------------------------------ tasks
    def plan_drawing(self, shape: str, centre: object, size: float, **options: Any) -> Drawing:
        """The validated plan of :meth:`draw`, without moving."""
        from robokin.tasks.draw import plan_drawing

        validate.keywords(plan_drawing, options, "draw", given=("robot", "start", "shape", "centre", "size"))
        return plan_drawing(self.robot, self.commanded, shape, centre, size, **options)

    def draw(self, shape: str, centre: object, size: float, **options: Any) -> DrawResult:
        """Draw ``shape`` (``line``, ``circle``, ``square``, ``rhombus``, ``heart`` or ``polyline``
        with ``points=``) of ``size`` (m) around ``centre`` (m); options as for
        :func:`robokin.tasks.draw.plan_drawing` (``pitch``, ``plane``, ``speed``, ...).

        Approach and stroke are both planned and validated before the first moves. On the
        simulator the tool site is recorded during the stroke and the tracking error returned.
        """
        drawing = self.plan_drawing(shape, centre, size, **options)
        return self.run_drawing(drawing)

    def run_drawing(self, drawing: Drawing) -> DrawResult:
        """Execute a planned drawing (see :meth:`draw`)."""
        from robokin.tasks.draw import tracking

        approach = self.run(drawing.approach)
        if not approach.completed:
            return DrawResult(drawing, approach, approach.execution, None)
        times: list[float] = []
        positions: list[Array] = []
        records = hasattr(self.backend, "recorder")
        before = getattr(self.backend, "recorder", None)
        if records:

            def record(t: float, p: Array) -> None:
                times.append(t)
                positions.append(p)

            self.backend.recorder = record  # type: ignore[attr-defined]
        try:
            stroke = self.backend.execute(drawing.stroke.trajectory, progress=self.progress, cancel=self.cancel)
        finally:
            if records:
                self.backend.recorder = before  # type: ignore[attr-defined]
        track = None
        if records:
            track = tracking(
                self.robot, drawing.stroke, np.array(times), np.array(positions).reshape(-1, 3), sags=self.backend.sags
            )
        return DrawResult(drawing, approach, stroke, track)

    def plan_replay(self, path: str | os.PathLike[str], **options: Any) -> ReplayPlan:
        """The validated plan of :meth:`replay`, without moving."""
        from robokin.tasks.replay import plan_replay
        from robokin.tasks.teachfile import read_teach_file

        validate.keywords(plan_replay, options, "replay", given=("robot", "start", "taught"))
        return plan_replay(self.robot, self.commanded, read_teach_file(path, self.robot), **options)

    def replay(self, path: str | os.PathLike[str], **options: Any) -> list[MoveResult]:
        """Move through the waypoints of a teach file (docs/teach-files.md): a smooth motion
        within the joints' limits, the gripper moved where the file changes it. The whole file
        is read and every move planned before the first runs."""
        return self.run_replay(self.plan_replay(path, **options))

    def run_replay(self, plan: ReplayPlan) -> list[MoveResult]:
        """Execute a planned replay (see :meth:`replay`); stops early when a move does not complete."""
        from robokin.tasks.replay import run_replay

        return run_replay(plan, self.run, self.gripper_joint)

    def pick_and_place(self, source: object, target: object, *, home: bool = True) -> PickPlaceReport:
        """Pick the cube up at ``source`` and place it at ``target`` (x, y on the table, m), then go
        home; the arm must be the simulator in the pick-place scene (``connect("sim",
        scene="pick-place")``). See :func:`robokin.tasks.pickplace.pick_and_place`."""
        from robokin.tasks.pickplace import pick_and_place

        return pick_and_place(self.backend, source, target, home=home, progress=self.progress, cancel=self.cancel)


def connect(
    backend: str = "sim",
    robot: Robot | str = "omx",
    *,
    tool: str | None = None,
    base: ArrayLike | None = None,
    payload: float | None = None,
    **options: Any,
) -> Arm:
    """Connect to an arm.

    Parameters
    ----------
    backend : str
        A name from :data:`robokin.backends.REGISTRY` (``"sim"``, the MuJoCo simulator, by default).
    robot : Robot or str
        A robot, or a built-in name or robot file for :func:`robokin.load`.
    tool, base
        For :func:`robokin.load` when ``robot`` is a name.
    payload : float, optional
        The mass (kg) held in the gripper, carried at the tool point (:meth:`Robot.with_payload`:
        0 to :data:`robokin.model.MAX_PAYLOAD`, else an :class:`~robokin.InputError` before the
        backend opens). Every move is planned and torque-checked with it (a
        :class:`~robokin.TorqueError` when a servo cannot carry it) and the simulator carries it as a
        point mass at the tool. None (the default) keeps ``robot``'s own payload (0 for a name).
    **options
        Given to the backend's constructor (e.g. ``port=`` for servos, ``realtime=True`` or
        ``state_dir=`` for the simulator). ``scene`` is the world motions are checked against and
        the simulator shows: a :class:`robokin.Scene` (the table, obstacles, the clearance margin)
        or a scene file (``.toml``, ``docs/scenes.md``); by name (``"pick-place"``) it is the
        task's scene of that name (:data:`robokin.tasks.scene.SCENES`).

    Returns
    -------
    Arm
        Connected; use it in a ``with`` block, or call :meth:`Arm.close`.
    """
    from robokin.backends import open_backend
    from robokin.loader import load

    arm = robot if isinstance(robot, Robot) else load(robot, tool=tool, base=base)
    if payload is not None:
        arm = arm.with_payload(payload)
    scene = options.get("scene")
    if isinstance(scene, Scene):
        arm = arm.with_scene(options.pop("scene"))
    elif isinstance(scene, Path) or (isinstance(scene, str) and scene.endswith(".toml")):
        arm = arm.with_scene(load_scene(options.pop("scene")))
    elif isinstance(scene, str):
        from robokin.tasks.scene import named_scene

        options["scene"] = named_scene(scene)
    opened = open_backend(backend, arm, **options)
    return Arm(opened.robot, opened)  # the backend's robot: on servos, within their own limits


__all__ = ["Arm", "DrawResult", "MoveResult", "connect"]
