"""``robokin move``, ``joints``, ``home``, ``state``, ``gripper``, ``sim`` and ``shell``.

Every command that moves the arm plans and validates the whole motion first; on any problem it
prints one line and exits non-zero without sending anything. Heavy modules (MuJoCo,
prompt_toolkit) are imported only by the commands that run them.
"""

from __future__ import annotations

import argparse
import contextlib
import math
import signal
import sys
import threading
from collections.abc import Iterator
from typing import TYPE_CHECKING, Any

from robokin.cli import output, parse
from robokin.errors import InputError, RobokinError

if TYPE_CHECKING:
    from robokin.backends.base import Backend, Execution
    from robokin.geometry import Array
    from robokin.model import Robot
    from robokin.motion.plan import MotionPlan

PITCH_HELP = "tool pitch: +90° (+pi/2) points the tool straight down, 0 forward, -90° up (pitch = q2 + q3 + q4)"
EXIT_INTERRUPTED = 130
DEFAULT_BACKEND = "sim"


# ---------------------------------------------------------------------- sessions
class Session:
    """The robot and the backend that the commands of one process (or one shell) share.

    The backend is opened on first use and kept open until :meth:`close`.
    """

    def __init__(
        self,
        robot: Robot,
        backend: str = "sim",
        *,
        realtime: bool = False,
        port: str | None = None,
        baud: int | None = None,
        watch: bool = False,
    ) -> None:
        self.robot = robot
        self.backend_name = backend
        self.realtime = realtime
        self.port = port
        self.baud = baud
        #: only reading the arm (``robokin state``): a ROS backend is opened read-only, without the
        #: controller's lock, so it works while another process moves the arm
        self.watch = watch
        self.verbose = False
        self._backend: Backend | None = None

    def backend(self) -> Backend:
        if self._backend is None:
            from robokin.backends.base import open_backend

            self._backend = open_backend(self.backend_name, self.robot, **self._options())
        return self._backend

    def _options(self) -> dict[str, Any]:
        """The command-line options that apply to this backend; the others are refused."""
        options: dict[str, Any] = {}
        given = {"--realtime": self.realtime, "--port": self.port is not None, "--baud": self.baud is not None}
        accepted = {"sim": ("--realtime",), "dynamixel": ("--port", "--baud")}.get(self.backend_name, ())
        for flag, used in given.items():
            if used and flag not in accepted:
                raise InputError(f"{flag} does not apply to the {self.backend_name} backend")
        if self.realtime:
            options["realtime"] = True
        if self.port is not None:
            options["port"] = self.port
        if self.baud is not None:
            options["baudrate"] = self.baud
        if self.watch and self.backend_name in ("ros1", "ros2"):
            options["read_only"] = True
        return options

    @property
    def is_open(self) -> bool:
        return self._backend is not None

    def close(self) -> None:
        if self._backend is not None:
            self._backend.close()
            self._backend = None


@contextlib.contextmanager
def session_for(args: argparse.Namespace) -> Iterator[Session]:
    """The shell's session when a command runs inside ``robokin shell``, else a new one that is
    closed afterwards."""
    shared: Session | None = getattr(args, "session", None)
    wanted: str | None = getattr(args, "backend", None)
    if shared is not None:
        if wanted not in (None, shared.backend_name):
            raise InputError(
                f"this shell drives the {shared.backend_name} backend; start it with --backend {wanted} for that one"
            )
        yield shared
        return
    baud = getattr(args, "baud", None)
    session = Session(
        parse.robot_from(args),
        wanted or DEFAULT_BACKEND,
        realtime=getattr(args, "realtime", False),
        port=getattr(args, "port", None),
        baud=None if baud is None else _baud(baud),
        watch=getattr(args, "watch", False),
    )
    try:
        yield session
    finally:
        session.close()


@contextlib.contextmanager
def interrupt_cancels() -> Iterator[threading.Event]:
    """An event that Ctrl-C sets (instead of raising KeyboardInterrupt) while inside; a second
    Ctrl-C interrupts as usual."""
    cancel = threading.Event()
    if threading.current_thread() is not threading.main_thread():
        yield cancel
        return

    def handler(signum: int, frame: Any) -> None:
        if cancel.is_set():
            raise KeyboardInterrupt
        cancel.set()

    previous = signal.signal(signal.SIGINT, handler)
    try:
        yield cancel
    finally:
        signal.signal(signal.SIGINT, previous)


# ---------------------------------------------------------------------- registration
def _backend_options(p: argparse.ArgumentParser) -> None:
    from robokin.backends import backend_names  # names only: no backend module is imported

    p.add_argument(
        "--backend",
        choices=backend_names(),
        help=f"where the arm is (default: {DEFAULT_BACKEND}, the MuJoCo simulator)",
    )
    p.add_argument(
        "--realtime", action="store_true", help="sim: run physics at wall-clock speed, not as fast as it can"
    )
    p.add_argument("--port", help="dynamixel: the serial device (default: the robot file's, else /dev/ttyUSB0)")
    p.add_argument("--baud", metavar="BPS", help="dynamixel: the bus speed (default: the robot file's)")


def _baud(text: str) -> int:
    value = parse.number(text, "--baud")
    if value <= 0 or value != int(value):
        raise InputError(f"--baud must be a positive whole number of bits per second, got {parse.shown(text)}")
    return int(value)


def _move_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--duration", metavar="S", help="seconds (default: the shortest within the joints' limits)")
    p.add_argument("--profile", default="quintic", choices=("quintic", "trapezoid"), help="velocity profile")
    p.add_argument("--json", action="store_true", help="print JSON (always metres and radians)")
    p.add_argument("--gif", metavar="FILE", help="also write an animation of the planned move (needs robokin[viz])")
    p.add_argument(
        "--plot", metavar="FILE", help="also write the joints' angles and velocities against time, with their limits"
    )
    _backend_options(p)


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
    _backend_options(p)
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
    _backend_options(p)
    p.set_defaults(run=cmd_gripper)

    p = sub.add_parser("sim", help="the simulator: reset it, print its MuJoCo model, or serve it on ROS")
    sim = p.add_subparsers(dest="sim_command", metavar="reset|mjcf|serve", parser_class=type(p))
    sim.required = True
    r = sim.add_parser(
        "reset", help="start over: the arm back at its home pose (deletes $ROBOKIN_STATE_DIR/sim-ROBOT.json)"
    )
    r.set_defaults(run=cmd_sim_reset)
    r = sim.add_parser(
        "mjcf", help="print the MJCF model the simulator runs (for MuJoCo's viewer: python -m mujoco.viewer --mjcf=F)"
    )
    r.set_defaults(run=cmd_sim_mjcf)
    r = sim.add_parser("serve", help="serve the simulator as a ROS robot: joint states, trajectory topics, gripper")
    ros = r.add_mutually_exclusive_group(required=True)
    ros.add_argument("--ros1", dest="ros", action="store_const", const=1, help="on ROS 1 (rospy; needs a master)")
    ros.add_argument("--ros2", dest="ros", action="store_const", const=2, help="on ROS 2 (rclpy)")
    r.add_argument("--rate", default="100", help="joint states per second (default: 100)")
    r.set_defaults(run=cmd_sim_serve)

    p = sub.add_parser("shell", help="interactive shell: setPos, getPos, home, verbose, ... and every command")
    _backend_options(p)
    p.set_defaults(run=cmd_shell)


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
        q0 = session.backend().read_joints()
        with parse.unit_hints(session.robot, xyz, args.mm):
            try:
                plan = plan_pose_move(
                    session.robot, q0, xyz, pitch, line=args.line, duration=duration, profile=args.profile
                )
            except RobokinError as e:
                if session.robot.has_closed_form or type(e) is not RobokinError:
                    raise
                from robokin.cli.kinematics import no_closed_form

                raise no_closed_form(session.robot, e, "move") from None
        return run_plan(session, plan, args, target=(xyz, pitch))


def cmd_joints(args: argparse.Namespace) -> int:
    duration = _duration(args)
    from robokin.motion.plan import plan_joints

    with session_for(args) as session:
        q = parse.joint_values(args.q, session.robot, args.deg)
        q0 = session.backend().read_joints()
        plan = plan_joints(session.robot, q0, q, duration=duration, profile=args.profile)
        return run_plan(session, plan, args)


def cmd_home(args: argparse.Namespace) -> int:
    duration = _duration(args)
    from robokin.motion.plan import plan_joints

    with session_for(args) as session:
        goal = session.robot.pose(args.pose)
        q0 = session.backend().read_joints()
        plan = plan_joints(session.robot, q0, goal, duration=duration, profile=args.profile)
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
        show_plan(robot, plan, target, deg)
    traj = plan.trajectory
    _write_pictures(robot, plan, args)  # before moving: a bad path is refused and nothing moves
    with interrupt_cancels() as cancel:
        if not args.json:
            print(
                f"{plan.kind} move of {traj.duration:.2f} s on {backend.name} (Ctrl-C stops)"
                if traj.duration > 0
                else f"already there: no move on {backend.name}",
                flush=True,
            )
        with _progress_bar(traj.duration > 0 and not args.json) as progress:
            result = backend.execute(traj, progress=progress, cancel=cancel)
    end = backend.tool_pose()
    if args.json:
        output.emit_json(_move_json(robot, backend, plan, result, end, target))
    else:
        _print_move(robot, backend, plan, result, end, deg, getattr(args, "mm", False))
    return 0 if result.completed else EXIT_INTERRUPTED


def _write_pictures(robot: Robot, plan: MotionPlan, args: argparse.Namespace) -> None:
    """``--gif`` and ``--plot``: pictures of the planned trajectory (what the backend will be sent)."""
    gif, plot = getattr(args, "gif", None), getattr(args, "plot", None)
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


def _shown(q: Array | list[float], deg: bool) -> str:
    """Joint values as :func:`output.fmt_q` prints them, without "-0.0000" for tiny values."""
    if deg:
        return output.fmt_q([math.radians(round(math.degrees(float(v)), 3) + 0.0) for v in q], True)
    return output.fmt_q([round(float(v), 4) + 0.0 for v in q], False)


def _degrees(rad: float, digits: int = 2) -> str:
    return f"{round(math.degrees(rad), digits) + 0.0:.{digits}f}°"


def _errors(plan: MotionPlan, end: Array) -> tuple[float, float]:
    """Position (m) and rotation (rad) between the planned tool pose and ``end``."""
    import numpy as np

    dp = float(np.linalg.norm(end[:3, 3] - plan.target[:3, 3]))
    cos = (float(np.trace(plan.target[:3, :3].T @ end[:3, :3])) - 1.0) / 2.0
    return dp, math.acos(min(1.0, max(-1.0, cos)))


def _move_json(
    robot: Robot,
    backend: Backend,
    plan: MotionPlan,
    result: Execution,
    end: Array,
    target: tuple[list[float], float] | None,
) -> dict[str, Any]:
    dp, dr = _errors(plan, end)
    return {
        "robot": robot.name,
        "backend": backend.name,
        "kind": plan.kind,
        "completed": result.completed,
        "duration": plan.trajectory.duration,
        "target": None if target is None else {"position": target[0], "pitch": target[1]},
        "goal": [float(v) for v in plan.goal],
        "q": [float(v) for v in result.q],
        "position": [output.clean(float(v)) for v in end[:3, 3]],
        "T": [[output.clean(float(v)) for v in row] for row in end],
        "tool_pose_source": backend.tool_pose_source,
        "error": {"position": dp, "rotation": dr},
        "real_time_factor": result.real_time_factor,
    }


def _print_move(
    robot: Robot, backend: Backend, plan: MotionPlan, result: Execution, end: Array, deg: bool, mm: bool = False
) -> None:
    dp, dr = _errors(plan, end)
    if not result.completed:
        print(f"stopped after {result.motion_time:.2f} s of {plan.trajectory.duration:.2f} s")
    print(f"tool at   {output.fmt_xyz(end[:3, 3], mm)}   ({backend.tool_pose_source})")
    if result.completed:
        where = output.fmt_xyz(plan.target[:3, 3], mm)
        print(f"target    {where}   error {dp * 1000:.3f} mm, {math.degrees(dr):.3f}°")
    pitch = f", pitch {_degrees(float(robot.pitch(result.q)))}" if robot.has_closed_form else ""
    print(f"joints    {_shown(result.q, deg)}{pitch}")
    if backend.name == "sim" and result.motion_time > 0:
        rtf = result.real_time_factor
        print(f"simulated {result.motion_time:.2f} s in {result.wall_time:.3f} s ({rtf:.0f}x real time)")


def show_plan(robot: Robot, plan: MotionPlan, target: tuple[list[float], float] | None, deg: bool) -> None:
    """Verbose: every IK branch of the target and each transform of the chain at the goal."""
    import numpy as np

    from robokin.cli.kinematics import _print_ik
    from robokin.geometry import invert_transform

    if plan.ik is not None and target is not None:
        x, y, z = target[0]
        _print_ik(robot, plan.ik, (x, y, z), target[1], argparse.Namespace(all=True, deg=deg))
    frames = robot.fk_frames(plan.goal)
    con = output.console()
    names = ["base", *robot.joint_names, robot.chain.tool_name]
    for i in range(1, len(frames)):
        T = invert_transform(frames[i - 1]) @ frames[i]
        con.print(output.matrix_table(np.asarray(T), f"T_{names[i - 1]}_{names[i]}"))
    con.print(output.matrix_table(frames[-1], f"T_world_{robot.chain.tool_name}"))


def state_dict(session: Session) -> dict[str, Any]:
    """Where the arm is, as JSON-ready data (metres and radians). The gripper is given twice:
    ``gripper_width``, the opening between the fingers (0 = closed), and ``gripper_joint``, the
    gripper joint's value (each finger's travel, the robot file's ``[gripper]`` range); both None
    for a robot without a gripper."""
    from robokin import gripper

    backend = session.backend()
    robot = session.robot
    q = backend.read_joints()
    T = backend.tool_pose()
    g = backend.read_gripper()
    path = getattr(backend, "path", None)  # where a simulator keeps its state
    return {
        "robot": robot.name,
        "backend": backend.name,
        "q": [float(v) for v in q],
        "position": [output.clean(float(v)) for v in T[:3, 3]],
        "pitch": float(robot.pitch(q)) if robot.has_closed_form else None,
        "T": [[output.clean(float(v)) for v in row] for row in T],
        "tool_pose_source": backend.tool_pose_source,
        "gripper_width": None if g is None or robot.gripper is None else gripper.width(robot.gripper, g),
        "gripper_joint": g,
        "state_file": None if path is None else str(path),
    }


def _gripper_text(robot: Robot, width: float, joint: float) -> str:
    """ "29.00 mm open (gripper_left_joint at 19.00 mm)": the opening, then the joint it comes from."""
    name = robot.gripper.joint if robot.gripper is not None else "gripper joint"
    state = "closed" if abs(width) < 5e-5 else "open"
    return f"{round(width * 1000, 2) + 0.0:.2f} mm {state} ({name} at {round(joint * 1000, 2) + 0.0:.2f} mm)"


def print_state(data: dict[str, Any], deg: bool, robot: Robot | None = None, mm: bool = False) -> None:
    print(f"{data['robot']} on {data['backend']}")
    print(f"joints    {_shown(data['q'], deg)}")
    print(f"tool at   {output.fmt_xyz(data['position'], mm)}   ({data['tool_pose_source']})")
    if data["pitch"] is not None:
        print(f"pitch     {_degrees(data['pitch'])} (+90° = pointing down)")
    if data["gripper_width"] is not None and robot is not None:
        print(f"gripper   {_gripper_text(robot, data['gripper_width'], data['gripper_joint'])}")
    if data["state_file"] is not None:
        print(f"kept in   {data['state_file']} (robokin sim reset starts over)")


def cmd_state(args: argparse.Namespace) -> int:
    args.watch = True  # reading only: on ROS, no controller lock (see Session.watch)
    with session_for(args) as session:
        data = state_dict(session)
    if args.json:
        output.emit_json(data)
    else:
        print_state(data, args.deg, session.robot, args.mm)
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
        reached = session.backend().gripper(q)
    g = gripper.of(session.robot)
    opening = gripper.width(g, reached)
    if args.json:
        output.emit_json(
            {
                "robot": session.robot.name,
                "target_width": width,
                "width": opening,
                "target_joint": q,
                "gripper_joint": reached,
            }
        )
    else:
        print(f"gripper   {_gripper_text(session.robot, opening, reached)} (asked {width * 1000:.2f} mm)")
    return 0


def cmd_sim_reset(args: argparse.Namespace) -> int:
    shared: Session | None = getattr(args, "session", None)
    if shared is not None and shared.is_open and shared.backend_name == "sim":
        from robokin.backends.sim import SimBackend

        backend = shared.backend()
        if isinstance(backend, SimBackend):
            backend.reset()
        robot = shared.robot
    else:
        from robokin.backends.state import clear_state, state_path
        from robokin.locking import sim_lock

        robot = shared.robot if shared is not None else parse.robot_from(args)
        path = state_path(robot.name)
        lock = sim_lock(path, robot.name)
        lock.acquire()  # not while another process drives the simulated arm ("in use by PID n")
        try:
            clear_state(path)
        finally:
            lock.release()
    from robokin.backends.sim import initial_configuration

    print(f"simulator reset: {robot.name} stands at {_shown(initial_configuration(robot), False)}")
    return 0


def cmd_sim_serve(args: argparse.Namespace) -> int:
    from robokin.servers.simulator import serve_until_signal

    rate = parse.number(args.rate, "--rate")
    if rate <= 0:
        raise InputError(f"--rate must be a positive number of joint states per second, got {parse.shown(args.rate)}")
    return serve_until_signal(parse.robot_from(args), args.ros, rate=rate)


def cmd_sim_mjcf(args: argparse.Namespace) -> int:
    from robokin.backends.sim import tuned_mjcf

    robot = args.session.robot if getattr(args, "session", None) is not None else parse.robot_from(args)
    sys.stdout.write(tuned_mjcf(robot))
    return 0


def cmd_shell(args: argparse.Namespace) -> int:
    if getattr(args, "session", None) is not None:
        raise InputError("the shell is already running")
    from robokin import extras

    extras.require("prompt_toolkit", "robokin shell", "sim")  # exit code 7 with the pip hint
    from robokin.cli.shell import Shell

    baud = getattr(args, "baud", None)
    session = Session(
        parse.robot_from(args),
        args.backend or DEFAULT_BACKEND,
        realtime=args.realtime,
        port=getattr(args, "port", None),
        baud=None if baud is None else _baud(baud),
        watch=getattr(args, "watch", False),
    )
    try:
        return Shell(session, prefix=_global_options(args)).run()
    finally:
        session.close()


def _global_options(args: argparse.Namespace) -> list[str]:
    """The global options of this invocation, for the commands typed in the shell."""
    out = ["--robot", args.robot]
    if args.tool is not None:
        out += ["--tool", args.tool]
    if args.base is not None:
        out += ["--base", *args.base]
    return out
