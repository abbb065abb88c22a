"""The collision check of planned moves: robokin against coal on the same shapes, in one run.

    python benchmarks/bench_check.py [--quick]

Moves: joint moves of the OMX from home to targets on and around a desk (2 s each, the default
scene plus a mug and a book), and a few that are refused. robokin: ``first_contact`` (the check
every plan passes: adaptive subdivision of the motion, bounds in tiers, exact distances where
needed). coal, called the way its users check a path: the motion sampled so that no point moves
more than 1 mm between samples (robokin's own ``densify``), and at every sample every checked pair
tested with ``coal.collide`` and a security margin equal to the clearance margin, on preallocated
collision objects whose transforms are set per sample; stopping at the first sample in collision.
Both must agree on which moves are refused before anything is timed.
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "src"))

import robokin  # noqa: E402
from robokin import accel  # noqa: E402
from robokin.collision import check  # noqa: E402
from robokin.collision.pairs import FIXED, SELF, TABLE_PAIR  # noqa: E402
from robokin.extras import installed  # noqa: E402
from robokin.motion.torque import predicted_path  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from run import time_runs  # noqa: E402  (the suite's timing: gc off, warm-up, repeats)

perf_counter = time.perf_counter
DURATION = 2.0
TARGETS = [  # (x, y, z, pitch): tool targets on the desk; the last two are refused (the mug, the table)
    (0.2, 0.0, 0.1, math.pi / 2),
    (0.15, -0.12, 0.08, math.pi / 2),
    (0.22, 0.08, 0.15, 0.0),
    (0.12, 0.15, 0.12, math.pi / 4),
    (0.25, 0.0, 0.2, 0.0),
    (-0.12, -0.15, 0.15, 0.0),
]


def scene() -> robokin.Scene:
    return robokin.load_scene(ROOT / "examples" / "desk.toml")


def moves(robot: robokin.Robot) -> list[Any]:
    home = robot.pose("home")
    out = []
    for x, y, z, w in TARGETS:
        q = robot.ik([x, y, z], w, near=home).best
        if q is not None:
            out.append(_unchecked_move(robot, home, q))
    # refused ones: into the mug, and the tool under the table
    for q in (np.array([1.1, 0.5, 0.1, 0.9]), np.array([0.0, 0.9, 0.0, 0.9])):
        out.append(_unchecked_move(robot, home, q))
    return out


def _unchecked_move(robot: robokin.Robot, a: np.ndarray, b: np.ndarray) -> Any:
    """A 2 s quintic joint move from ``a`` to ``b``, sampled at 100 Hz (built without the check)."""
    from robokin.motion.trajectory import Trajectory

    t = np.linspace(0.0, DURATION, int(DURATION * 100) + 1)
    s = t / DURATION
    f = 10 * s**3 - 15 * s**4 + 6 * s**5
    df = (30 * s**2 - 60 * s**3 + 30 * s**4) / DURATION
    return Trajectory(t, a + f[:, None] * (b - a), df[:, None] * (b - a))


class CoalChecker:
    """The same pairs as robokin's check, as coal collision objects."""

    def __init__(self, robot: robokin.Robot) -> None:
        import coal

        self.coal = coal
        self.robot = robot
        world = robot.world
        self.model = robot.collision
        self.pairs = self.model.pairs(world)
        self.margin = world.margin
        moving = list(self.model.shapes) + list(world.carried)
        self.moving = [coal.CollisionObject(_geometry(coal, s)) for s in moving]
        fixed = [coal.CollisionObject(_geometry(coal, s)) for s in world.fixed]
        for obj, s in zip(fixed, world.fixed, strict=True):
            obj.setTransform(_transform(coal, s.pose))
        table = coal.CollisionObject(coal.Halfspace(np.array([0.0, 0.0, 1.0]), world.table_z))
        self.others = []
        for t, a, b in zip(self.pairs.type, self.pairs.a, self.pairs.b, strict=True):
            if t == SELF:
                self.others.append((int(a), self.moving[int(b)], int(b)))
            elif t == FIXED:
                self.others.append((int(a), fixed[int(b)], -1))
            else:
                assert t == TABLE_PAIR
                self.others.append((int(a), table, -1))
        self.request = coal.CollisionRequest()
        self.request.security_margin = self.margin

    def first_hit(self, traj: Any) -> float | None:
        """The time of the first sample (1 mm apart) where a pair comes within the margin."""
        tt, qq = check.densify(self.robot, traj.t, traj.q, check.MAX_STEP)
        poses = self.model.world_poses(qq)
        coal = self.coal
        for k in range(len(tt)):
            for obj, T in zip(self.moving, poses[k], strict=True):
                obj.setTransform(_transform(coal, T))
            for a, other, _ in self.others:
                result = coal.CollisionResult()
                if coal.collide(self.moving[a], other, self.request, result):
                    return float(tt[k])
        return None


def _geometry(coal: Any, s: robokin.Shape) -> Any:
    h = s.half
    if s.kind == "box":
        return coal.Box(*(2.0 * h))
    if s.kind == "sphere":
        return coal.Sphere(float(h[0]))
    if s.kind == "capsule":
        return coal.Capsule(float(h[0]), float(2.0 * h[1]))
    return coal.Cylinder(float(h[0]), float(2.0 * h[1]))


def _transform(coal: Any, T: np.ndarray) -> Any:
    out = coal.Transform3s()
    out.setRotation(np.ascontiguousarray(T[:3, :3]))
    out.setTranslation(np.ascontiguousarray(T[:3, 3]))
    return out


def _time(fn: Any, repeats: int) -> float:
    """The median seconds per call (benchmarks/run.py's timing: gc off, a warm-up call)."""
    return statistics.median(time_runs(fn, repeats, warmup=1))


def run(quick: bool) -> list[dict[str, Any]]:
    """Two rows: the median time to check one planned 2 s move, robokin against coal; and the plan with
    the path its servos carry the arm along, as every move is checked."""
    compiled = installed("numba")  # the fast extra: the compiled path from the start
    accel.use(compiled)
    robot = robokin.load("omx").with_scene(scene())
    trajs = moves(robot)
    peer = CoalChecker(robot)
    ours = [check.first_contact(robot, tr.t, tr.q) for tr in trajs]
    theirs = [peer.first_hit(tr) for tr in trajs]
    for c, h, tr in zip(ours, theirs, trajs, strict=True):
        if (c is None) != (h is None):
            raise SystemExit(f"robokin and coal disagree on a move to {tr.q[-1].round(3)}: {c} vs {h}")
        if c is not None and h is not None and abs(c.first - h) > 0.02:
            raise SystemExit(f"robokin and coal disagree on when a move is first blocked: {c.first} vs {h}")
    refused = sum(c is not None for c in ours)
    repeats = 5 if quick else 15
    per_move, per_move_numpy = [], []
    for tr in trajs:  # interleaved: the accelerated path (when installed), the NumPy reference
        per_move.append(_time(lambda tr=tr: check.first_contact(robot, tr.t, tr.q), repeats))
        accel.use(False)
        per_move_numpy.append(_time(lambda tr=tr: check.first_contact(robot, tr.t, tr.q), max(3, repeats // 3)))
        accel.use(compiled)
    t_ours, t_numpy = statistics.median(per_move), statistics.median(per_move_numpy)

    def both(tr: Any) -> None:  # what validate_trajectory checks: the plan, then where the servos carry it
        if check.first_contact(robot, tr.t, tr.q) is None:
            check.first_contact(robot, tr.t, predicted_path(robot, tr))

    t_both = statistics.median([_time(lambda tr=tr: both(tr), repeats) for tr in trajs])
    t_coal = statistics.median([_time(lambda tr=tr: peer.first_hit(tr), 1 if quick else 3) for tr in trajs])
    pairs = peer.pairs.count
    path = "numba kernels (the fast extra)" if compiled else "NumPy"
    return [
        {
            "metric": f"collision check of a planned 2 s move ({len(trajs)} moves, {refused} refused; {pairs} pairs)",
            "robokin": f"{t_ours * 1e3:.1f} ms ({path}; NumPy alone {t_numpy * 1e3:.1f} ms)",
            "peer": f"coal 3.0.3 collide + margin at 1 mm samples {t_coal * 1e3:.0f} ms",
            "ratio": t_coal / t_ours,
            "target": "< 5 ms",
            "met": t_ours < 0.005,
            "per_move_ms": [round(x * 1e3, 2) for x in per_move],
            "per_move_numpy_ms": [round(x * 1e3, 2) for x in per_move_numpy],
        },
        {
            "metric": "the same moves, and where their servos carry the arm (motion.torque.predicted_path)",
            "robokin": f"{t_both * 1e3:.1f} ms ({path}; the plan and the predicted path, as every move is checked)",
            "peer": f"coal, the plan alone {t_coal * 1e3:.0f} ms",
            "ratio": t_coal / t_both,
            "target": "< 5 ms (for the plan)",
            "met": t_both < 0.005,
        },
    ]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args(argv)
    for row in run(args.quick):
        print(row)
    return 0


if __name__ == "__main__":
    sys.exit(main())
