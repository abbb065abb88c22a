"""``python -m robokin.servers.ros2_interfaces [--force] [--jobs N] [--prefix DIR]``: what
``robokin ros build-interfaces`` does, for a venv without robokin's command on its path."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from robokin.errors import RobokinError
from robokin.servers.ros2_interfaces import build


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        prog="python -m robokin.servers.ros2_interfaces",
        description="build the ROS 2 interfaces robokin needs (control_msgs, robot_kinematics) into this venv",
    )
    p.add_argument("--force", action="store_true", help="build even when they are up to date")
    p.add_argument("--jobs", type=int, default=None, help="parallel compile jobs (default: the CPUs)")
    p.add_argument("--prefix", default=None, help="the ROS prefix to install into (default: this venv)")
    args = p.parse_args(argv)
    try:
        report = build(args.prefix, force=args.force, jobs=args.jobs, progress=lambda line: print(line, flush=True))
    except RobokinError as e:
        print(f"robokin: error: {e}", file=sys.stderr)
        return e.exit_code
    print(report.describe())
    return 0


if __name__ == "__main__":
    sys.exit(main())
