"""``robokin plot``, ``workspace`` and ``view``: pictures of the arm and a live viewer in the browser.

Everything here needs the ``viz`` extra (matplotlib, viser), imported only when one of these
commands runs.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from typing import Any

from robokin.cli import parse
from robokin.errors import InputError


def register(sub: Any) -> None:
    p = sub.add_parser("plot", help="picture of the arm at joint values: links, joints, every frame's axes")
    p.add_argument("q", nargs="+", metavar="Q", help="joint values (radians, or degrees with --deg)")
    p.add_argument("--deg", action="store_true", help="joint values are in degrees")
    p.add_argument("-o", "--output", required=True, metavar="FILE", help="picture to write (.png, .svg, .pdf, ...)")
    p.add_argument("--dpi", default="100", help="pixels per inch (default 100: 1200 x 620 pixels)")
    p.set_defaults(run=cmd_plot)

    p = sub.add_parser(
        "workspace",
        help="picture of where the tool can reach: clear of collisions, within and ignoring the joint limits",
    )
    p.add_argument("-o", "--output", required=True, metavar="FILE", help="picture to write (.png, .svg, .pdf, ...)")
    p.add_argument("--pitch", default=None, help="tool pitch to map (radians, or degrees with --deg); default: any")
    p.add_argument("--deg", action="store_true", help="--pitch is in degrees")
    p.add_argument("--samples", default="1000000", help="IK targets or random configurations to try (default 1e6)")
    p.add_argument("--dpi", default="100", help="pixels per inch (default 100: 1200 x 640 pixels)")
    p.add_argument(
        "--no-collisions",
        action="store_true",
        help="skip the collision check (faster; within the limits is then one colour, clear or not)",
    )
    p.set_defaults(run=cmd_workspace)

    p = sub.add_parser("view", help="live 3D viewer in the browser: sliders, a target gizmo and every IK branch")
    p.add_argument("--port", default="8080", help="TCP port (default 8080; 0 picks a free one)")
    p.add_argument("--host", default="127.0.0.1", help="address to serve on (default 127.0.0.1, this machine only)")
    p.add_argument("--allow-remote", action="store_true", help="allow a --host that other machines can reach")
    p.add_argument("--backend", default="none", help="where 'send' goes: none (only the drawing) or sim")
    p.set_defaults(run=cmd_view)


def _whole(text: str, what: str, low: int, high: int) -> int:
    x = parse.number(text, what)
    if x != math.floor(x) or not low <= x <= high:
        raise InputError(f"{what} must be a whole number from {low:,} to {high:,}, got {parse.shown(text)}")
    return int(x)


def _dpi(text: str) -> float:
    d = parse.number(text, "--dpi")
    if not 20.0 <= d <= 600.0:
        raise InputError(f"--dpi must be between 20 and 600, got {parse.shown(text)}")
    return d


def _wrote(path: str, fig: Any, seconds: float) -> None:
    w, h = (round(float(v)) for v in fig.get_size_inches() * fig.dpi)
    print(f"wrote {path} ({w} x {h} pixels) in {seconds:.2f} s")


def cmd_plot(args: argparse.Namespace) -> int:
    robot = parse.robot_from(args)
    q = parse.joint_values(args.q, robot, args.deg, strict=False)  # drawn anyway, with notes
    dpi = _dpi(args.dpi)
    from robokin.viz.arm import plot_pose
    from robokin.viz.figure import STILL_SUFFIXES, output_path

    output_path(args.output, STILL_SUFFIXES)
    t0 = time.perf_counter()
    fig = plot_pose(robot, q, args.output, dpi=dpi)
    _wrote(args.output, fig, time.perf_counter() - t0)
    for v in robot.check_limits(q):
        print(f"note: {v.describe()} (drawn anyway; the arm would refuse this)")
    for note in parse.joint_notes(q, robot, args.deg):
        print(f"note: {note}")
    return 0


def cmd_workspace(args: argparse.Namespace) -> int:
    robot = parse.robot_from(args)
    pitch = None if args.pitch is None else parse.angle(args.pitch, "--pitch", args.deg)
    samples = _whole(args.samples, "--samples", 1000, 50_000_000)
    dpi = _dpi(args.dpi)
    from robokin.viz.figure import STILL_SUFFIXES, output_path
    from robokin.viz.workspace import plot_workspace, workspace_map

    output_path(args.output, STILL_SUFFIXES)
    t0 = time.perf_counter()
    ws = workspace_map(robot, pitch=pitch, samples=samples, collisions=not args.no_collisions)
    fig = plot_workspace(robot, args.output, dpi=dpi, data=ws)
    print(ws.summary())
    _wrote(args.output, fig, time.perf_counter() - t0)
    return 0


def cmd_view(args: argparse.Namespace) -> int:
    from robokin.viz.viewer import check_host

    host = check_host(args.host, args.allow_remote)  # before anything is loaded or bound
    port = _whole(args.port, "--port", 0, 65535)
    robot = parse.robot_from(args)
    from robokin.viz.viewer import backend_sender, serve

    def announce(line: str) -> None:
        print(line, flush=True)

    if host != "127.0.0.1" and args.allow_remote:
        sys.stderr.write(f"robokin: warning: serving on {host}: anyone who reaches this port can move the arm\n")
    options: dict[str, Any] = {"host": host, "port": port, "allow_remote": args.allow_remote, "announce": announce}
    if args.backend == "none":  # no arm behind "send": it only moves the drawing
        serve(robot, **options)
        return 0
    from robokin.backends import open_backend

    with open_backend(args.backend, robot) as backend:
        serve(robot, send=backend_sender(robot, backend), backend_name=args.backend, q=backend.read_joints(), **options)
    return 0
