"""Write the README's pictures into docs/img/: the OMX at home, its workspace, a GIF of a move, a joint plot.

    python scripts/make_pictures.py            # needs the viz extra: pip install -e ".[viz]"
    python scripts/make_pictures.py --out DIR

The move is a straight joint-space move from the home pose to the IK solution of a target 200 mm
ahead, 100 mm to the left and 50 mm up with the tool pointing down, timed by a quintic (zero
velocity and acceleration at both ends) written out below, so the pictures depend on nothing but
robokin's kinematics and its viz module. Each file is checked to stay under 1 MB.
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import numpy as np

import robokin
from robokin.viz import animate, plot_joints, plot_pose, plot_workspace

MAX_BYTES = 1_000_000


def quintic_move(start: np.ndarray, goal: np.ndarray, duration: float, rate: float) -> tuple[np.ndarray, ...]:
    """Times, positions and velocities of ``q(t) = start + s(t) (goal - start)`` with
    ``s = 10 u^3 - 15 u^4 + 6 u^5``, ``u = t / duration``."""
    t = np.linspace(0.0, duration, round(duration * rate) + 1)
    u = t / duration
    s = 10 * u**3 - 15 * u**4 + 6 * u**5
    ds = (30 * u**2 - 60 * u**3 + 30 * u**4) / duration
    d = goal - start
    return t, start + s[:, None] * d, ds[:, None] * d


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(Path(__file__).resolve().parent.parent / "docs" / "img"))
    out = Path(ap.parse_args().out)
    out.mkdir(parents=True, exist_ok=True)
    arm = robokin.load("omx")
    home = arm.pose("home")
    goal = arm.ik([0.2, 0.1, 0.05], math.pi / 2, near=home).require()
    t, q, qd = quintic_move(home, goal, duration=2.0, rate=100.0)

    jobs = {
        "omx-pose.png": lambda p: plot_pose(arm, home, p, title="omx at its home pose q = (0°, -57.3°, 57.3°, 0°)"),
        "omx-workspace.png": lambda p: plot_workspace(arm, p, pitch=math.pi / 2, samples=1_000_000),
        "omx-move.gif": lambda p: animate(arm, t, q, p, fps=15, dpi=72),
        "omx-joints.png": lambda p: plot_joints(arm, t, q, p, qd=qd, dpi=80),
    }
    for name, job in jobs.items():
        path = out / name
        t0 = time.perf_counter()
        job(path)
        size = path.stat().st_size
        print(f"{path}: {size / 1000:.0f} kB in {time.perf_counter() - t0:.2f} s")
        if size >= MAX_BYTES:
            raise SystemExit(f"{path} is {size} bytes, over the {MAX_BYTES}-byte budget for the README")


if __name__ == "__main__":
    main()
