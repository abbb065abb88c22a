"""``robokin move``, ``joints``, ``home``, ``state`` and ``gripper``: the commands that drive an arm.

Every command that moves the arm plans and validates the whole motion first; on any problem it
prints one line and exits non-zero without sending anything. Heavy modules (MuJoCo, rich,
matplotlib) are imported only by the commands that run them. The backend session and its options
are :mod:`robokin.cli.session`'s, what they print :mod:`robokin.cli.reports`'s; ``robokin sim`` is
:mod:`robokin.cli.sim`, ``robokin shell`` :mod:`robokin.cli.shell`.
"""

from __future__ import annotations

import argparse
import contextlib
import sys
from collections.abc import Iterator
from typing import TYPE_CHECKING, Any

from robokin.cli import output, parse, reports
from robokin.cli.session import EXIT_INTERRUPTED, Session, add_backend_options, interrupt_cancels, session_for
from robokin.errors import InputError, RobokinError, UnsupportedError

if TYPE_CHECKING:
    from robokin.model import Robot
    from robokin.motion.plan import MotionPlan

PITCH_HELP = "tool pitch: +90° (+pi/2) points the tool straight down, 0 forward, -90° up (pitch = q2 + q3 + q4)"


# ---------------------------------------------------------------------- registration
def _move_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--duration", metavar="S", help="seconds (default: the shortest within the joints' limits)")
    p.add_argument("--profile", default="quintic", choices=("quintic", "trapezoid"), help="velocity profile")
    p.add_argument("--json", action="store_true", help="print JSON (always metres and radians)")
    p.add_argument("--gif", metavar="FILE", help="also write an animation of the planned move (needs robokin[viz])")
    p.add_argument(
        "--plot",
        metavar="FILE",
        help="also write the joints against time: on the simulator measured against planned with the torques "
        "and the servos' limits (after the move); elsewhere the planned angles and velocities with their limits",
    )
    add_record_option(p)
    add_backend_options(p)


def add_record_option(p: argparse.ArgumentParser) -> None:
    """``--record FILE``: a film of the simulated run (MuJoCo's renderer), .gif or .mp4."""
    p.add_argument(
        "--record",
        metavar="FILE",
        help="sim: also film the simulated run with MuJoCo's renderer (the arm, the table, the scene), "
        "written after the run as FILE.gif or FILE.mp4 (needs robokin[viz])",
    )


def register(sub: Any) -> None:
    p = sub.add_parser("move", help="move the tool to X Y Z PITCH (joint-space, or a straight line with --line)")
    p.add_argument(
        "target",
        nargs="*",
        metavar="X Y Z PITCH",
        help="tool position (metres; mm with --mm) and " + PITCH_HELP + " (radians; degrees with --deg)",
    )
    p.add_argument("--mm", action="store_true", help="X Y Z are in millimetres")
    p.add_argument("--deg", action="store_true", help="PITCH is in degrees (and joints are shown in degrees)")
    p.add_argument("--line", action="store_true", help="move the tool along a straight line")
    _move_options(p)
    p.set_defaults(run=cmd_move, collect="target")

    p = sub.add_parser("joints", help="move to joint values Q...")
    p.add_argument("q", nargs="+", metavar="Q", help="joint values (radians, or degrees with --deg)")
    p.add_argument("--deg", action="store_true", help="joint values are in degrees")
    _move_options(p)
    p.set_defaults(run=cmd_joints)

    p = sub.add_parser("home", help="move to the robot's home pose (or another named pose)")
    p.add_argument(
        "pose",
        nargs="?",
        default="home",
        help="a pose from the robot file (default: home, for the OMX ROBOTIS's (0, -1, 1, 0) rad; the original "
        "project's home sent all zeros: `home zero`)",
    )
    p.add_argument("--deg", action="store_true", help="show joints in degrees")
    _move_options(p)
    p.set_defaults(run=cmd_home)

    p = sub.add_parser("state", help="where the arm is: joints, tool pose, gripper")
    p.add_argument("--deg", action="store_true", help="show joints in degrees")
    p.add_argument("--mm", action="store_true", help="show the tool position in millimetres")
    p.add_argument("--json", action="store_true", help="print JSON (always metres and radians)")
    add_backend_options(p)
    p.set_defaults(run=cmd_state)

    p = sub.add_parser("gripper", help="open or close the gripper, or open its fingers WIDTH apart")
    p.add_argument(
        "width",
        metavar="open|close|WIDTH",
        help="WIDTH: the opening between the fingers (m; mm with --mm), 0 = closed; for the OMX 0 to 58 mm "
        "(from the robot file's [gripper] range: opening = 2 x (joint value - lower))",
    )
    p.add_argument("--mm", action="store_true", help="WIDTH is in millimetres")
    p.add_argument("--json", action="store_true", help="print JSON (always metres)")
    add_backend_options(p)
    p.set_defaults(run=cmd_gripper)


# ---------------------------------------------------------------------- parsing
def _duration(args: argparse.Namespace) -> float | None:
    if args.duration is None:
        return None
    d = parse.number(args.duration, "--duration")
    if d <= 0.0:
        raise InputError(f"--duration must be a positive number of seconds, got {parse.shown(args.duration)}")
    return d


def _target(args: argparse.Namespace) -> tuple[list[float], float]:
    """X Y Z (m) and PITCH (rad): each word is checked to be a number before they are counted."""
    unit = "millimetres" if args.mm else "metres"
    parse.numbers(args.target, ("X", "Y", "Z", "PITCH"), f"{unit} and {'degrees' if args.deg else 'radians'}")
    xyz = parse.lengths(args.target[:3], ("X", "Y", "Z"), args.mm)
    return xyz, parse.angle(args.target[3], "PITCH", args.deg)


# ---------------------------------------------------------------------- commands
def cmd_move(args: argparse.Namespace) -> int:
    xyz, pitch = _target(args)
    duration = _duration(args)
    from robokin.motion.plan import plan_pose_move

    with session_for(args) as session:
        check_watch(session, args)  # before the backend opens
        robot = session.planning_robot()  # within the servos' own limits on the dynamixel backend
        q0 = session.backend().commanded_joints()
        opening = session.backend().gripper_opening()  # as the backend's own check will take it
        with parse.unit_hints(session.robot, xyz, args.mm), session.explained():
            try:
                plan = plan_pose_move(
                    robot, q0, xyz, pitch, line=args.line, duration=duration, profile=args.profile, opening=opening
                )
            except RobokinError as e:
                if session.robot.has_closed_form or not isinstance(e, UnsupportedError):
                    raise
                from robokin.cli.kinematics import no_closed_form

                raise no_closed_form(session.robot, e, "move") from None
        return run_plan(session, plan, args, target=(xyz, pitch))


def cmd_joints(args: argparse.Namespace) -> int:
    duration = _duration(args)
    from robokin.motion.limits import goal_configuration
    from robokin.motion.plan import plan_joints

    with session_for(args) as session:
        check_watch(session, args)  # before the backend opens
        q = parse.joint_values(args.q, session.robot, args.deg)
        goal_configuration(session.robot, q)  # the robot file's limits, before the backend opens
        robot = session.planning_robot()
        q0, opening = session.backend().commanded_joints(), session.backend().gripper_opening()
        with session.explained():
            plan = plan_joints(robot, q0, q, duration=duration, profile=args.profile, opening=opening)
        return run_plan(session, plan, args)


def cmd_home(args: argparse.Namespace) -> int:
    duration = _duration(args)
    from robokin.motion.limits import goal_configuration
    from robokin.motion.plan import plan_joints

    with session_for(args) as session:
        check_watch(session, args)  # before the backend opens
        goal = goal_configuration(session.robot, session.robot.pose(args.pose))
        robot = session.planning_robot()
        q0, opening = session.backend().commanded_joints(), session.backend().gripper_opening()
        with session.explained():
            plan = plan_joints(robot, q0, goal, duration=duration, profile=args.profile, opening=opening)
        return run_plan(session, plan, args)


def run_plan(
    session: Session,
    plan: MotionPlan,
    args: argparse.Namespace,
    target: tuple[list[float], float] | None = None,
) -> int:
    """Execute a validated plan with a progress bar (on a terminal) and print where the arm ended."""
    backend = session.backend()
    robot = session.robot
    deg = getattr(args, "deg", False)
    if session.verbose and not args.json:
        reports.show_plan(robot, plan, target, deg)
    traj = plan.trajectory
    measured = session.backend_name == "sim" and getattr(args, "plot", None) is not None
    if measured and traj.duration <= 0.0:
        raise InputError("the arm is already there: there is no move to draw for --plot")
    _write_pictures(robot, plan, args, planned_plot=not measured)  # before moving: a bad path is refused
    watch = Watch.for_args(session, args, configurations=traj.q, plan=(traj.t, traj.q))
    note = session.bound_note(traj)
    if note is not None:  # a servo's own limit, not the robot file's, sets this move's speed
        print(f"note: {note}", file=sys.stderr if args.json else sys.stdout, flush=True)
    with interrupt_cancels() as cancel:
        if not args.json:
            via = getattr(backend, "command_text", None)  # ROS: the action, the service or the topic
            through = f", {via()}" if callable(via) else ""
            print(
                f"{plan.kind} move of {traj.duration:.2f} s on {backend.name}{through} (Ctrl-C stops)"
                if traj.duration > 0
                else f"already there: no move on {backend.name}",
                flush=True,
            )
        with _progress_bar(traj.duration > 0 and not args.json) as progress, watch:
            result = backend.execute(traj, progress=progress, cancel=cancel)
    watch.write(robot, sys.stderr if args.json else sys.stdout)
    end = backend.tool_pose()
    sag = reports.predicted_sag(robot, plan.goal)  # at the goal, the servos' stiffness against gravity
    if args.json:
        output.emit_json(reports.move_json(robot, backend, plan, result, end, target, sag))
    else:
        reports.print_move(robot, backend, plan, result, end, deg, getattr(args, "mm", False), sag)
    return 0 if result.completed else EXIT_INTERRUPTED


def _write_pictures(robot: Robot, plan: MotionPlan, args: argparse.Namespace, *, planned_plot: bool = True) -> None:
    """``--gif`` and ``--plot``: pictures of the planned trajectory (what the backend will be sent);
    without ``planned_plot`` the plot is left to :class:`Watch` (measured against planned, after the run)."""
    gif, plot = getattr(args, "gif", None), getattr(args, "plot", None) if planned_plot else None
    if gif is None and plot is None:
        return
    from robokin import extras

    extras.require("matplotlib", "--gif and --plot", "viz")  # before robokin.viz: one message, exit code 7
    from robokin import viz

    traj = plan.trajectory
    if traj.duration <= 0.0:
        raise InputError("the arm is already there: there is no move to draw for --gif or --plot")
    note = sys.stderr if args.json else sys.stdout
    if gif is not None:
        viz.animate(robot, traj.t, traj.q, gif)
        print(f"wrote {gif} (the planned move)", file=note)
    if plot is not None:
        viz.plot_joints(robot, traj.t, traj.q, plot, qd=traj.qd)
        print(f"wrote {plot} (joint angles and velocities with their limits)", file=note)


def check_watch(session: Session, args: argparse.Namespace) -> None:
    """``--record`` (and ``--plot`` of a simulated run) checked before the backend opens: the
    simulator only, a .gif or .mp4 name in a folder that exists, the extras installed."""
    record = getattr(args, "record", None)
    if record is None:
        return
    if session.backend_name != "sim":
        raise InputError("--record renders the simulator's run; it needs --backend sim")
    from robokin.viz.record import check_output

    check_output(record)


class Watch:
    """What watches a simulated run for ``--record`` (a :class:`~robokin.viz.record.SimRecorder`)
    and ``--plot`` (a :class:`~robokin.viz.run_plot.RunSampler`), attached to the simulator while
    inside ``with``; :meth:`write` writes the film and the plot after the run. Empty (and free) on
    other backends or without the options."""

    def __init__(self) -> None:
        self.recorder: Any = None
        self.sampler: Any = None
        self.record: str | None = None
        self.plot: str | None = None
        self.plan: tuple[Any, Any] | None = None
        self.t0 = 0.0

    @classmethod
    def for_args(
        cls,
        session: Session,
        args: argparse.Namespace,
        *,
        configurations: Any = None,
        plan: tuple[Any, Any] | None = None,
    ) -> Watch:
        """The watch ``args`` ask for on ``session``'s backend (see :meth:`on`); empty on a
        backend other than the simulator, where ``--plot`` stays the planned one."""
        check_watch(session, args)
        record, plot = getattr(args, "record", None), getattr(args, "plot", None)
        if session.backend_name != "sim":
            return cls()
        return cls.on(session.backend(), record=record, plot=plot, configurations=configurations, plan=plan)

    @classmethod
    def on(
        cls,
        backend: Any,
        *,
        record: str | None = None,
        plot: str | None = None,
        configurations: Any = None,
        plan: tuple[Any, Any] | None = None,
    ) -> Watch:
        """A watch on the simulator ``backend``: a film to ``record``, a plot to ``plot`` of the run
        against ``plan`` = (t from the run's start, q) (no plot without a plan).
        ``configurations (K, n)`` frame the film (default the arm's whole reach). The first frame
        is rendered here: a machine that cannot render says so before anything moves."""
        from robokin import extras

        watch = cls()
        if plot is not None and plan is not None:
            extras.require("matplotlib", "--plot", "viz")
            from robokin.viz.figure import STILL_SUFFIXES, output_path
            from robokin.viz.run_plot import RunSampler

            output_path(plot, STILL_SUFFIXES)
            watch.plot, watch.plan, watch.sampler = plot, plan, RunSampler(backend)
        if record is not None:
            from robokin.viz.record import SimRecorder, camera_for, check_output

            check_output(record)
            camera = None
            if configurations is not None and len(configurations):
                step = max(1, len(configurations) // 50)
                camera = camera_for(backend.robot, configurations[::step])
            watch.record, watch.recorder = record, SimRecorder(backend, camera=camera)
            watch.recorder.render()
        return watch

    def __enter__(self) -> Watch:
        if self.sampler is not None:
            self.sampler.start()
            self.t0 = float(self.sampler.backend.data.time)
        if self.recorder is not None:
            self.recorder.start()
        return self

    def __exit__(self, *exc: object) -> None:
        for observer in (self.recorder, self.sampler):
            if observer is not None:
                observer.stop()

    def write(self, robot: Robot, out: Any) -> None:
        """Write the film and the plot (after the run), one line each on ``out``."""
        if self.recorder is not None and self.record is not None:
            try:
                n = self.recorder.save(self.record)
            finally:
                self.recorder.close()
            print(f"recorded {n} frame{'s' if n != 1 else ''} to {self.record}", file=out, flush=True)
        if self.sampler is not None and self.plot is not None and self.plan is not None:
            from robokin.viz.run_plot import plot_run

            t, q = self.plan
            run = self.sampler.samples()
            plot_run(robot, run, self.t0 + t, q, self.plot)
            print(
                f"wrote {self.plot} (measured against planned joints, the torques with the servos' limits; "
                f"{len(run.t)} samples)",
                file=out,
                flush=True,
            )


@contextlib.contextmanager
def _progress_bar(wanted: bool) -> Iterator[Any]:
    """A callback drawing a transient progress bar on a terminal's stderr, or None."""
    if not (wanted and sys.stderr.isatty()):
        yield None
        return
    from rich.progress import BarColumn, Progress, TaskProgressColumn, TextColumn

    with Progress(TextColumn("moving"), BarColumn(), TaskProgressColumn(), transient=True) as bar:
        task = bar.add_task("move", total=1.0)
        yield lambda fraction: bar.update(task, completed=fraction)


def cmd_state(args: argparse.Namespace) -> int:
    args.watch = True  # reading only: on ROS, no controller lock (see Session.watch)
    with session_for(args) as session:
        data = reports.state_dict(session)
    if args.json:
        output.emit_json(data)
    else:
        reports.print_state(data, args.deg, session.robot, args.mm)
    return 0


def gripper_target(robot: Robot, text: str, mm: bool) -> tuple[float, float]:
    """``(opening, joint value)`` in metres for ``open``, ``close`` or an opening between the
    fingers in m (mm with ``mm``); a width outside the range is refused with the range in that unit."""
    from robokin import gripper

    g = gripper.of(robot)
    word = text.strip().lower()
    if word in ("open", "close", "closed"):
        q = gripper.target(robot, word)
        return gripper.width(g, q), q
    unit = "mm" if mm else "m"
    try:
        x = parse.length(text, "WIDTH", mm)
    except InputError:
        raise InputError(
            f"the gripper takes open, close or a width in {unit} between the fingers, got {parse.shown(text)}"
        ) from None
    if not gripper.in_range(g, x):
        k = 1000.0 if mm else 1.0
        raise InputError(
            f"WIDTH {x * k:.4g} {unit} is outside the gripper's range: 0 (closed) to "
            f"{gripper.max_width(g) * k:.4g} {unit} (open), the opening between the fingers"
        )
    return x, gripper.target(robot, x)


def cmd_gripper(args: argparse.Namespace) -> int:
    from robokin import gripper

    with session_for(args) as session:
        width, q = gripper_target(session.robot, args.width, args.mm)
        backend = session.backend()
        reached = backend.gripper(q)
        outcome = getattr(backend, "last_gripper", None)  # a GripperCommand action's result (ROS 2)
    g = gripper.of(session.robot)
    opening = gripper.width(g, reached)
    stalled = bool(getattr(outcome, "stalled", False))
    if args.json:
        fields: dict[str, object] = {
            "robot": session.robot.name,
            "target_width": width,
            "width": opening,
            "target_joint": q,
            "gripper_joint": reached,
        }
        if outcome is not None:
            fields |= {"stalled": stalled, "reached_goal": bool(getattr(outcome, "reached_goal", False))}
        output.emit_json(fields)
    else:
        held = "; stalled (held by something between the fingers)" if stalled else ""
        print(f"gripper   {reports.gripper_text(session.robot, opening, reached)} (asked {width * 1000:.2f} mm){held}")
    return 0
