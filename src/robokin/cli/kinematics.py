"""``robokin fk``, ``ik``, ``explain`` and ``models``.

``robokin fk`` of a built-in robot runs without NumPy (:func:`fk_without_numpy`, on the plain
Python kinematics of :mod:`robokin.builtin_fk`) when nothing about the command needs it: the
robot by name, no global option, every value within the joint limits. Anything else takes the
library's path (:func:`fk_with_numpy`); both print through :func:`print_fk`. This module imports
the library (and NumPy) only inside the commands that use it.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Sequence
from typing import Any

from robokin.cli import output, parse
from robokin.errors import InputError, RobokinError, UnsupportedError

#: the commands of this module, in the order of the help
COMMANDS = ("fk", "ik", "explain", "models")


def register(sub: Any, only: str | None = None) -> None:
    """Add the commands to ``sub``; with ``only`` (one of :data:`COMMANDS`), that one alone (a
    command line names one command: its parser needs no other)."""
    for name in COMMANDS if only is None else (only,):
        _REGISTER[name](sub)


def _register_fk(sub: Any) -> None:
    p = sub.add_parser("fk", help="forward kinematics: joint values -> tool pose")
    p.add_argument("q", nargs="+", metavar="Q", help="joint values (radians, or degrees with --deg)")
    p.add_argument("--deg", action="store_true", help="joint values are in degrees")
    p.add_argument("--json", action="store_true", help="print JSON (always metres and radians)")
    p.set_defaults(run=cmd_fk)


def _register_ik(sub: Any) -> None:
    p = sub.add_parser("ik", help="inverse kinematics: X Y Z PITCH (or --position / --pose) -> joint values")
    p.add_argument("target", nargs="*", metavar="X Y Z PITCH", help="tool position and pitch (+90° = pointing down)")
    p.add_argument("--position", nargs=3, metavar=("X", "Y", "Z"), help="a position-only target (numeric IK)")
    p.add_argument(
        "--pose",
        nargs=6,
        metavar=("X", "Y", "Z", "ROLL", "PITCH", "YAW"),
        help="a full pose target, URDF roll-pitch-yaw (closed form where the arm has one, else numeric)",
    )
    p.add_argument(
        "--solver",
        default="auto",
        choices=("auto", "closed-form", "numeric"),
        help="auto: the closed form where the arm has one, numeric otherwise",
    )
    p.add_argument("--mm", action="store_true", help="X Y Z are in millimetres")
    p.add_argument("--deg", action="store_true", help="PITCH and --near are in degrees")
    p.add_argument("--all", action="store_true", help="show every solution, allowed or not")
    p.add_argument("--near", nargs="+", metavar="Q", help="prefer the solution nearest these joint values")
    p.add_argument("--json", action="store_true", help="print JSON (always metres and radians)")
    p.set_defaults(run=cmd_ik)


def _register_explain(sub: Any) -> None:
    p = sub.add_parser("explain", help="the DH table, every transform and the closed form, derived symbolically")
    p.add_argument("--q", nargs="+", metavar="Q", help="also evaluate every matrix at these joint values")
    p.add_argument("--deg", action="store_true", help="--q values are in degrees")
    p.add_argument("--latex", action="store_true", help="print LaTeX instead of text")
    p.set_defaults(run=cmd_explain)


def _register_models(sub: Any) -> None:
    p = sub.add_parser("models", help="list the robots robokin knows")
    p.add_argument("--json", action="store_true")
    p.set_defaults(run=cmd_models)


_REGISTER = {"fk": _register_fk, "ik": _register_ik, "explain": _register_explain, "models": _register_models}


def cmd_fk(args: argparse.Namespace) -> int:
    code = fk_without_numpy(args)
    return fk_with_numpy(args) if code is None else code


def fk_with_numpy(args: argparse.Namespace) -> int:
    """``robokin fk`` by the library: any robot, any option, any values."""
    robot = parse.robot_from(args)
    q = parse.joint_values(args.q, robot, args.deg, strict=False)  # fk computes anything; notes say what looks wrong
    notes = parse.joint_notes(q, robot, args.deg)
    T = robot.fk(q)
    arm = robot.planar  # robot.pitch(q) without loading the IK dispatch
    pitch = None if arm is None else float(arm.pitch(q))
    violations = robot.check_limits(q)
    return print_fk(args, robot.name, robot.chain.tool_name, q, T, pitch, violations, notes)


#: the global options :func:`fk_without_numpy` serves only at their defaults
_GLOBAL_DEFAULTS = {"tool": None, "base": None, "scene": None, "no_table": False, "clearance": None, "payload": None}


def fk_without_numpy(args: argparse.Namespace) -> int | None:
    """``robokin fk`` of a built-in robot by the plain Python of :mod:`robokin.builtin_fk`, printed
    as :func:`fk_with_numpy` prints it; None where that path must answer: another robot (a file, an
    edited built-in file), a global option given, a value beyond a joint limit or that looks like
    degrees (the notes). Words that are not the right count of finite numbers are refused here, with
    the message the library's path gives (the same :func:`parse.numbers`)."""
    if args.robot is None or any(getattr(args, k, v) != v for k, v in _GLOBAL_DEFAULTS.items()):
        return None
    from robokin.builtin_fk import built_in

    kin = built_in(args.robot)
    if kin is None:
        return None
    values = parse.numbers(args.q, kin.joint_names, "degrees" if args.deg else "radians")
    q = [math.radians(v) if rev and args.deg else v for v, rev in zip(values, kin.revolute, strict=True)]
    if not kin.within_limits(q) or (
        not args.deg and any(rev and parse.degree_like(v) for v, rev in zip(q, kin.revolute, strict=True))
    ):
        return None
    entries = kin.fk(q)
    if not all(math.isfinite(e) for e in entries):
        return None
    T = [list(entries[i : i + 4]) for i in range(0, 16, 4)]
    return print_fk(args, kin.name, kin.tool_name, q, T, kin.pitch(q), (), ())


def print_fk(
    args: argparse.Namespace,
    name: str,
    tool_name: str,
    q: list[float],
    T: Any,
    pitch: float | None,
    violations: Sequence[Any],
    notes: Sequence[str],
) -> int:
    """What ``robokin fk`` prints: ``T`` (``T_world_tool``, a (4, 4) ndarray or 4 rows of 4 floats) for
    people, or JSON with ``--json``; the ``violations`` (``Violation``) and ``notes`` after."""
    if args.json:
        for note in notes:
            sys.stderr.write(f"robokin: note: {note}\n")
        output.emit_json(
            {
                "robot": name,
                "q": q,
                "position": [output.clean(float(T[i][3])) for i in range(3)],
                "pitch": pitch,
                "T": [[output.clean(float(v)) for v in row] for row in T],
                "violations": [v.as_dict() for v in violations],
            }
        )
        return 0
    page = output.Page()
    page.print(f"[bold]{name}[/bold]  q = {output.fmt_q(q, args.deg)}")
    x, y, z = (float(T[i][3]) for i in range(3))
    page.print(f"tool position  x = {x:.6f}  y = {y:.6f}  z = {z:.6f} m")
    page.print(f"               ({x * 1000:.2f}, {y * 1000:.2f}, {z * 1000:.2f}) mm")
    if pitch is not None:
        page.print(f"tool pitch     {math.degrees(pitch):.3f}° ({pitch:.6f} rad)   (+90° = pointing straight down)")
    page.matrix(T, f"T_world_{tool_name}")
    for v in violations:
        page.print(f"[yellow]note:[/yellow] {v.describe()} (fk still computed; the arm would refuse this)")
    for note in notes:
        page.print(f"[yellow]note:[/yellow] {note}")
    page.show()
    return 0


def no_closed_form(robot: Any, error: RobokinError, command: str = "ik") -> UnsupportedError:
    """The closed form's refusal of an X Y Z PITCH target, with the targets that work for ``robot``
    (the numeric solver takes a full pose or a position; a pitch alone needs the planar structure)."""
    targets = "--pose X Y Z ROLL PITCH YAW (a full pose) or --position X Y Z (numeric IK)"
    if command == "ik":
        return UnsupportedError(f"{error}; for {robot.name} give {targets}")
    return UnsupportedError(
        f"{error}; for {robot.name} find joint values with robokin ik {targets}, then robokin joints Q..."
    )


def cmd_ik(args: argparse.Namespace) -> int:
    robot = parse.robot_from(args)
    forms = [bool(args.target), args.position is not None, args.pose is not None]
    if sum(forms) != 1:
        raise InputError("give one target: X Y Z PITCH, or --position X Y Z, or --pose X Y Z ROLL PITCH YAW")
    words = args.target or args.position or args.pose
    names = ("X", "Y", "Z", "PITCH") if args.target else ("X", "Y", "Z", "ROLL", "PITCH", "YAW")[: len(words)]
    for i, w in enumerate(words):  # a word that is not a number is named before the values are counted
        parse.number(w, names[i] if i < len(names) else f"value {i + 1}")
    if args.target and len(args.target) != 4:
        raise InputError(f"a target is 4 values, X Y Z PITCH, got {len(args.target)}")
    x, y, z = parse.lengths(words[:3], ("X", "Y", "Z"), args.mm)
    near = None if args.near is None else parse.joint_values(args.near, robot, args.deg)
    with parse.unit_hints(robot, [x, y, z], args.mm):
        if not args.target:
            return _numeric_ik(robot, args, [x, y, z], words, near)
        pitch = parse.angle(args.target[3], "PITCH", args.deg)
        if args.solver == "numeric":
            return _numeric_ik(robot, args, [x, y, z], words, near, pitch=pitch)
        try:
            result = robot.ik([x, y, z], pitch, near=near, solver=args.solver)
        except RobokinError as e:
            if robot.has_closed_form or not isinstance(e, UnsupportedError):
                raise
            raise no_closed_form(robot, e) from None
        from robokin.collision.check import collision_free
        from robokin.motion.torque import rest_configuration

        result = collision_free(robot, result, robot.ik_near(near), rest=lambda q: rest_configuration(robot, q))
        if args.json:
            output.emit_json(
                {"robot": robot.name, "target": {"position": [x, y, z], "pitch": pitch}} | result.as_dict()
            )
        else:
            print_ik(robot, result, (x, y, z), pitch, args)
        result.require()
    return 0


def _numeric_ik(
    robot: Any, args: argparse.Namespace, xyz: list[float], words: list[str], near: Any, pitch: float | None = None
) -> int:
    """``--position``, ``--pose`` and ``--solver numeric``: one solve with the result's residuals."""
    from robokin.ik import numeric

    if args.pose is not None:
        from robokin.geometry import matrix_from_rpy, transform_from

        rpy = parse.angles(words[3:], ("ROLL", "PITCH", "YAW"), args.deg)
        target: Any = transform_from(matrix_from_rpy(rpy), xyz)
        result = robot.ik(target, near=near, solver=args.solver)
    elif pitch is not None:
        result = robot.ik(xyz, pitch, near=near, solver="numeric")
    else:
        result = robot.ik(xyz, near=near, mask="position", solver=args.solver)
    if args.json:
        output.emit_json({"robot": robot.name, "target": {"words": words}} | result.as_dict())
    else:
        con = output.console()
        con.print(f"[bold]{robot.name}[/bold]  {result.solver} IK ({result.mask} target)")
        con.print(f"q         {output.fmt_q([float(v) for v in result.q], args.deg)}")
        con.print(
            f"residual  {numeric.length_text(result.residual_position_m)}, "
            f"{math.degrees(result.residual_orientation_rad):.3g}°  "
            f"({result.iterations} iterations, {result.restarts} restarts)"
        )
    result.require()
    return 0


def print_ik(robot: Any, result: Any, xyz: tuple[float, float, float], pitch: float, args: argparse.Namespace) -> None:
    from rich.table import Table

    con = output.console()
    x, y, z = xyz
    con.print(
        f"[bold]{robot.name}[/bold]  target {output.fmt_xyz((x, y, z), getattr(args, 'mm', False))}, "
        f"pitch {math.degrees(pitch):.2f}° (+90° = pointing down)"
    )
    shown = [(i, s) for i, s in enumerate(result.solutions) if args.all or i == result.best_index]
    if not shown:
        return
    unit = "°" if args.deg else " rad"
    table = Table(show_edge=False)
    table.add_column("")
    table.add_column("branch")
    for name in robot.joint_names:
        table.add_column(f"{name}{unit}", justify="right")
    table.add_column("limits")
    table.add_column("collisions")
    for i, s in shown:
        mark = "best" if i == result.best_index else ""
        ok = "ok" if s.within_limits else "[red]breaks " + ", ".join(v.joint for v in s.violations) + "[/red]"
        clear = "clear" if s.collision is None else "[red]collides[/red]"
        table.add_row(mark, s.branch, *(output.fmt_angle(float(v), args.deg) for v in s.q), ok, clear)
    con.print(table)
    for _, s in shown:
        for v in s.violations:
            con.print(f"  {s.branch}: {v.describe()}")
        if s.collision is not None:
            con.print(f"  {s.branch}: collides: {s.collision}")
    if not args.all and len(result.solutions) > 1:
        con.print(f"{len(result.solutions) - 1} more solution(s): --all shows every branch")


def cmd_explain(args: argparse.Namespace) -> int:
    robot = parse.robot_from(args)
    q = None if args.q is None else parse.joint_values(args.q, robot, args.deg, strict=False)
    for note in [] if q is None else parse.joint_notes(q, robot, args.deg):
        sys.stderr.write(f"robokin: note: {note}\n")
    from robokin.explain import render

    print(render(robot, q, latex=args.latex))
    return 0


def cmd_models(args: argparse.Namespace) -> int:
    from robokin.loader import builtin_models, load

    rows: list[dict[str, Any]] = []
    for name in builtin_models():
        r = load(name)
        rows.append(
            {
                "name": name,
                "dof": r.dof,
                "joints": list(r.joint_names),
                "closed_form": r.has_closed_form,
                "description": r.description,
            }
        )
    if args.json:
        output.emit_json({"models": rows})
        return 0
    from rich.table import Table

    table = Table(title="built-in robots (or pass --robot PATH to a .toml or .urdf)")
    for col in ("name", "joints", "closed-form IK", "description"):
        table.add_column(col)
    for row in rows:
        table.add_row(row["name"], str(row["dof"]), "yes" if row["closed_form"] else "no", row["description"])
    output.console().print(table)
    return 0
