"""``robokin draw``, ``demo pick-place``, ``teach`` and ``replay``: tasks built on the scripting API
(:mod:`robokin.api`). Each plans and validates everything before the first move; on a problem it
prints one line and exits non-zero with the arm where it was."""

from __future__ import annotations

import argparse
import contextlib
import os
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

from robokin.cli import output, parse
from robokin.cli.motion import add_record_option
from robokin.cli.session import EXIT_INTERRUPTED, add_backend_options, interrupt_cancels, session_for
from robokin.errors import BackendError, InputError

if TYPE_CHECKING:
    from robokin.api import Arm

SHAPE_NAMES = ("line", "circle", "square", "rhombus", "heart", "polyline")


def register(sub: Any) -> None:
    p = sub.add_parser(
        "draw",
        help="draw a shape with the tool: line, circle, square, rhombus, heart, or a polyline file",
        description="Trace a shape with the tool point: a dense Cartesian path, IK with branch continuity, timed "
        "from the tool speed and the joints' limits, validated whole before the first move.",
    )
    p.add_argument("shape", choices=SHAPE_NAMES, help="what to draw")
    p.add_argument(
        "file", nargs="?", default=None, help="polyline only: a text file of 'u v' lines (plane coordinates)"
    )
    p.add_argument(
        "--center", nargs=3, metavar=("X", "Y", "Z"), required=True, help="the shape's centre (m; mm with --mm)"
    )
    p.add_argument(
        "--size",
        required=True,
        metavar="S",
        help="line length, circle diameter, square side, rhombus diagonal, heart width, polyline's larger side (m)",
    )
    p.add_argument("--pitch", default=None, help="tool pitch (rad; deg with --deg); default 90° horizontal, 0 vertical")
    p.add_argument("--plane", default="horizontal", choices=("horizontal", "vertical"), help="the drawing plane")
    p.add_argument("--speed", default=None, help="tool speed along the shape (m/s; mm/s with --mm; default 0.05 m/s)")
    p.add_argument("--mm", action="store_true", help="--center, --size and --speed are in millimetres")
    p.add_argument("--deg", action="store_true", help="--pitch is in degrees")
    p.add_argument(
        "--preview", metavar="OUT.png", default=None, help="draw the planned path over the workspace; no move"
    )
    p.add_argument("--json", action="store_true", help="print JSON (metres, radians, seconds)")
    add_record_option(p)
    add_backend_options(p)
    p.set_defaults(run=cmd_draw)

    p = sub.add_parser("demo", help="demonstrations in the simulator: pick-place")
    demos = p.add_subparsers(dest="demo", metavar="pick-place", parser_class=type(p))
    demos.required = True
    d = demos.add_parser(
        "pick-place",
        help="pick a cube up from the table and place it elsewhere (MuJoCo contact physics)",
        description="In a MuJoCo scene with a table and a 25 mm cube: approach from above, grip with the "
        "simulated fingers, lift, carry, place and release. Success: the cube ends within 1 cm of --to.",
    )
    d.add_argument("--from", dest="source", nargs=2, metavar=("X", "Y"), required=True, help="where the cube starts")
    d.add_argument("--to", dest="target", nargs=2, metavar=("X", "Y"), required=True, help="where to put it")
    d.add_argument("--mm", action="store_true", help="X Y are in millimetres")
    d.add_argument("--json", action="store_true", help="print JSON (metres)")
    add_record_option(d)
    d.set_defaults(run=cmd_pick_place)

    p = sub.add_parser(
        "teach",
        help="record waypoints while the arm is moved by hand (torque off); q saves",
        description="Teach mode: the joints' torque goes off and each Enter records a waypoint (or --rate records "
        "continuously); on the simulator, a typed line of joint values moves the arm there and records it "
        "(one waypoint). q saves the file "
        "(docs/teach-files.md).",
    )
    p.add_argument("-o", "--output", required=True, metavar="FILE.yaml", help="the teach file to write")
    p.add_argument("--rate", default=None, metavar="HZ", help="record continuously this many times a second")
    p.add_argument("--keep-gripper", action="store_true", help="keep the gripper's torque on (drive it with 'gripper')")
    p.add_argument("--deg", action="store_true", help="typed joints are degrees, and the file is written in degrees")
    add_backend_options(p)
    p.set_defaults(run=cmd_teach)

    p = sub.add_parser(
        "replay",
        help="move smoothly through the waypoints of a teach file",
        description="Read and check the whole teach file, plan a smooth motion within the joints' limits through "
        "its waypoints (the gripper moved where the file changes it), then run it.",
    )
    p.add_argument("file", metavar="FILE.yaml", help="a teach file (docs/teach-files.md)")
    p.add_argument("--stop", action="store_true", help="stop at every waypoint instead of one smooth motion")
    p.add_argument("--dry-run", action="store_true", help="check and plan only; do not move")
    p.add_argument("--json", action="store_true", help="print JSON")
    add_record_option(p)
    add_backend_options(p)
    p.set_defaults(run=cmd_replay)


# ---------------------------------------------------------------------- draw
def _arm_for(session: Any) -> Arm:
    """An Arm on the session's backend that plans with the backend's robot (on the dynamixel
    backend: within the servos' own limits)."""
    from robokin.api import Arm

    return Arm(session.planning_robot(), session.backend(), owns_backend=False)


def cmd_draw(args: argparse.Namespace) -> int:
    import numpy as np

    from robokin.cli.motion import Watch, check_watch
    from robokin.tasks.draw import DEFAULT_SPEED, plan_drawing, preview
    from robokin.tasks.shapes import read_polyline

    centre = parse.lengths(args.center, ("--center X", "--center Y", "--center Z"), args.mm)
    size = parse.length(args.size, "--size", args.mm)
    speed = DEFAULT_SPEED if args.speed is None else parse.length(args.speed, "--speed", args.mm)
    pitch = None if args.pitch is None else parse.angle(args.pitch, "--pitch", args.deg)
    if (args.shape == "polyline") != (args.file is not None):
        raise InputError(
            "a polyline needs its FILE of 'u v' lines"
            if args.file is None
            else f"only a polyline takes a FILE; a {args.shape} is drawn from --center and --size"
        )
    points = read_polyline(args.file) if args.file is not None else None
    if args.preview is not None and args.record is not None:
        raise InputError("--preview draws the plan and moves nothing, so there is no run to --record")
    with session_for(args) as session:
        check_watch(session, args)  # before the backend opens
        robot = session.planning_robot()  # within the servos' own limits on the dynamixel backend
        q0 = session.backend().commanded_joints()
        with parse.unit_hints(session.robot, centre, args.mm), session.explained():
            drawing = plan_drawing(
                robot,
                q0,
                args.shape,
                centre,
                size,
                pitch=pitch,
                plane=args.plane,
                speed=speed,
                points=points,
            )
        stroke = drawing.stroke
        if args.preview is not None:
            preview(session.robot, drawing, args.preview)
            if args.json:
                output.emit_json(_draw_json(session.robot.name, drawing, None, None))
            else:
                print(f"wrote {args.preview}: the {args.shape} planned over the workspace (nothing moved)")
            return 0
        if not args.json:
            fast = f"up to {speed * 1000:.0f} mm/s" if speed <= 10.0 else "as fast as the joints' limits allow"
            print(
                f"drawing a {args.shape}: {stroke.length * 1000:.0f} mm in {stroke.trajectory.duration:.2f} s "
                f"at {fast}, after a {drawing.approach.trajectory.duration:.2f} s approach, "
                f"on {session.backend().name} (Ctrl-C stops)",
                flush=True,
            )
        arm = _arm_for(session)
        frame = np.concatenate([drawing.approach.trajectory.q, stroke.trajectory.q])
        watch = Watch.for_args(session, args, configurations=frame)
        with interrupt_cancels() as cancel, watch:
            arm.cancel = cancel
            result = arm.run_drawing(drawing)
        watch.write(session.robot, sys.stderr if args.json else sys.stdout)
        end = arm.position
    completed = result.approach.completed and result.stroke.completed
    if args.json:
        output.emit_json(_draw_json(session.robot.name, drawing, result.tracking, completed))
    else:
        if not completed:
            print("stopped before the end")
        t = result.tracking
        if t is not None and t.samples:
            print(
                f"tracking  {t.path_rms * 1000:.3f} mm RMS from the path (max {t.path_max * 1000:.3f} mm), "
                f"{t.time_rms * 1000:.3f} mm RMS from the plan at the same instant (MuJoCo's tool site, "
                f"{t.samples} samples)"
            )
            if t.sag_rms is not None and t.beyond_sag_rms is not None:
                print(
                    f"          the servos' sag under gravity predicts {t.sag_rms * 1000:.3f} mm RMS of it; "
                    f"{t.beyond_sag_rms * 1000:.3f} mm RMS beyond that (their lag, friction, the 100 Hz stream)"
                )
        print(f"tool at   {output.fmt_xyz(end, args.mm)}")
    return 0 if completed else EXIT_INTERRUPTED


def _draw_json(robot: str, drawing: Any, tracking: Any, completed: bool | None) -> dict[str, Any]:
    s = drawing.stroke
    return {
        "robot": robot,
        "shape": drawing.shape,
        "points": len(s.points),
        "length": s.length,
        "duration": s.trajectory.duration,
        "approach_duration": drawing.approach.trajectory.duration,
        "pitch": float(s.pitches[0]),
        "slowdown": s.slowdown,
        "completed": completed,
        "tracking": None if tracking is None else tracking._asdict(),
    }


# ---------------------------------------------------------------------- pick and place
def cmd_pick_place(args: argparse.Namespace) -> int:
    from robokin.api import Arm
    from robokin.backends.sim import SimBackend
    from robokin.cli.motion import Watch
    from robokin.tasks.pickplace import TOLERANCE
    from robokin.tasks.scene import pick_place_mjcf

    source = parse.lengths(args.source, ("--from X", "--from Y"), args.mm)
    target = parse.lengths(args.target, ("--to X", "--to Y"), args.mm)
    robot = parse.robot_from(args)
    hinted = [*source, 0.0] if parse.length_hint(robot, [*source, 0.0], args.mm) else [*target, 0.0]
    if args.record is not None:
        from robokin.viz.record import check_output

        check_output(args.record)  # before the simulator opens
    # "did you mean --mm?" when --from or --to needs it
    with (
        parse.unit_hints(robot, hinted, args.mm),
        SimBackend(robot, scene=pick_place_mjcf) as backend,
        Arm(robot, backend) as arm,
    ):
        watch = Watch.on(backend, record=args.record)
        with watch:
            report = arm.pick_and_place(source, target)
        watch.write(robot, sys.stderr if args.json else sys.stdout)
    if args.json:
        output.emit_json(
            {
                "robot": robot.name,
                "start": report.start.tolist(),
                "goal": report.goal.tolist(),
                "end": report.end.tolist(),
                "error": report.error,
                "lifted": report.lifted,
                "held": report.held,
                "success": report.success,
                "allowed_contacts": report.allowed,
            }
        )
    else:
        start = output.fmt_xyz(report.start[:2], args.mm)
        print(f"picked the cube at {start}, lifted it {report.lifted * 1000:.1f} mm")
        end = output.fmt_xyz(report.end, args.mm)
        print(f"placed it at {end} (MuJoCo): {report.error * 1000:.1f} mm from the goal")
        print(f"collision check: every move clear; allowed contacts: {report.allowed}")
    if not report.success:
        raise BackendError(
            f"the cube ended {report.error * 1000:.1f} mm from the goal at height {report.end[2] * 1000:.1f} mm; "
            f"it should rest within {TOLERANCE * 1000:.0f} mm of it"
        )
    return 0


# ---------------------------------------------------------------------- teach and replay
def cmd_teach(args: argparse.Namespace) -> int:
    from robokin.tasks.teach import check_rate, teach
    from robokin.tasks.teachfile import write_teach_file

    rate = None if args.rate is None else parse.number(args.rate, "--rate")
    check_rate(rate, None if args.rate is None else args.rate.strip())  # before the session opens the arm
    out = Path(args.output)
    _check_writable(out)  # before the session: what is taught is never lost to a file that cannot be written
    with session_for(args) as session:
        backend = session.backend()
        taught = teach(backend, sys.stdin, sys.stdout, rate=rate, keep_gripper=args.keep_gripper, degrees=args.deg)
        if not taught.waypoints:
            raise InputError("no waypoint was recorded, so nothing was saved; press Enter to record one")
        write_teach_file(out, taught, session.robot)
    print(f"saved {len(taught.waypoints)} waypoint(s) to {out}")
    return 0


def _check_grips(robot: Any, plan: Any) -> None:
    """InputError, before anything moves, when a gripper command of a replay is outside the range
    the backend allows (on the dynamixel backend the servo's own position limits may narrow it)."""
    from robokin import gripper

    for step in plan.steps:
        if step.gripper is not None and robot.gripper is not None:
            g = gripper.of(robot)
            if not g.lower - 1e-9 <= step.gripper <= g.upper + 1e-9:
                raise InputError(
                    f"the teach file moves the gripper to {step.gripper:.4f} m, outside the range this arm allows, "
                    f"{g.lower:.4f} to {g.upper:.4f} m"
                )


def _check_writable(out: Path) -> None:
    """InputError, before anything is taught, when the teach file ``out`` cannot be written."""
    shown = repr(str(out))
    if not str(out) or str(out) == "." or out.is_dir():
        raise InputError(f"cannot write {shown}: it is a folder; give a file name like moves.yaml")
    folder = out.parent if str(out.parent) else Path(".")
    if not folder.is_dir():
        raise InputError(f"cannot write {shown}: the folder {str(out.parent)!r} does not exist")
    existed = out.exists()
    try:
        with out.open("a", encoding="utf-8"):  # a probe that changes no file's content
            pass
    except (OSError, ValueError) as e:
        raise InputError(f"cannot write {shown}: {getattr(e, 'strerror', None) or e}") from None
    if not existed:
        with contextlib.suppress(OSError):
            os.remove(out)


def cmd_replay(args: argparse.Namespace) -> int:
    import numpy as np

    from robokin.cli.motion import Watch, check_watch
    from robokin.tasks.replay import plan_replay
    from robokin.tasks.teachfile import read_teach_file

    if args.dry_run and args.record is not None:
        raise InputError("--dry-run moves nothing, so there is no run to --record")
    with session_for(args) as session:
        check_watch(session, args)  # before the backend opens
        # the whole file is read and checked before the backend opens: a bad line reaches no servo
        taught = read_teach_file(args.file, session.robot)
        arm = _arm_for(session)
        with session.explained():
            plan = plan_replay(arm.robot, arm.commanded, taught, stop=args.stop)
        _check_grips(arm.robot, plan)
        how = "smooth" if plan.smooth else "stopping at each waypoint"
        moves = sum(1 for s in plan.steps if s.plan is not None)
        grips = sum(1 for s in plan.steps if s.gripper is not None)
        if not args.json:
            print(
                f"replay of {plan.waypoints} waypoint(s): {plan.duration:.2f} s of motion ({how}), {moves} move(s), "
                f"{grips} gripper command(s)"
                + (" (dry run: nothing moves)" if args.dry_run else f" on {arm.backend.name} (Ctrl-C stops)"),
                flush=True,
            )
        completed = True
        if not args.dry_run:
            planned = [step.plan.trajectory.q for step in plan.steps if step.plan is not None]
            frame = np.concatenate(planned) if planned else None
            watch = Watch.for_args(session, args, configurations=frame)
            with interrupt_cancels() as cancel, watch:
                arm.cancel = cancel
                results = arm.run_replay(plan)
            watch.write(session.robot, sys.stderr if args.json else sys.stdout)
            completed = len(results) == moves and all(r.completed for r in results)
        q = arm.joints
    if args.json:
        output.emit_json(
            {
                "robot": session.robot.name,
                "waypoints": plan.waypoints,
                "smooth": plan.smooth,
                "duration": plan.duration,
                "moves": moves,
                "gripper_commands": grips,
                "moved": not args.dry_run,
                "completed": completed,
                "q": [float(v) for v in q],
            }
        )
    elif not args.dry_run:
        print(("done" if completed else "stopped before the end") + f": joints {output.fmt_q(list(q), False)}")
    return 0 if completed else EXIT_INTERRUPTED
