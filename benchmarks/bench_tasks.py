"""Tasks: planning time of a drawing and of a replay, and how closely MuJoCo's tool tracks a drawing.

    python benchmarks/bench_tasks.py [--quick] [--json out.json]

Measures, on the OpenMANIPULATOR-X:

1. planning + validation of a heart given as a 200-point polyline (80 mm wide, 5 cm/s, 100 Hz:
   approach, dense path, IK with branch continuity, timing, IK at every sample, validation), and of
   the built-in heart (a 720-point curve);
2. planning + validation of the replay of 50 waypoints (one smooth spline, 100 Hz) and of the
   same 50 waypoints stopping at each, for a taught-like path (a random walk of ~0.15 rad per
   joint between waypoints) and for 50 random configurations far apart;
3. the tracking error of MuJoCo's tool site while drawing the heart at 5 and 10 cm/s (RMS and max
   distance to the path, and to the planned position at the same instant), and the simulator's
   real-time factor on the stroke.

Medians over repeated runs; progress on stderr, the report on stdout.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
from collections.abc import Callable
from typing import Any

import numpy as np

import robokin
from robokin.tasks.draw import plan_drawing
from robokin.tasks.replay import plan_replay
from robokin.tasks.shapes import shape_points
from robokin.tasks.teachfile import TeachFile, Waypoint

CENTRE = (0.2, 0.0, 0.05)
SIZE = 0.08


def median_ms(fn: Callable[[], Any], repeats: int) -> float:
    fn()  # warm-up
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        ts.append((time.perf_counter() - t0) * 1000.0)
    return statistics.median(ts)


def heart_200() -> np.ndarray:
    """The heart as a 200-point polyline (the built-in curve, every 720/200-th point)."""
    full = shape_points("heart", SIZE)
    idx = np.round(np.linspace(0, len(full) - 1, 200)).astype(int)
    return full[idx]


def drawing(arm: robokin.Robot, repeats: int) -> dict[str, Any]:
    home = arm.pose("home")
    pts = heart_200()
    out: dict[str, Any] = {}
    for name, kwargs in (("heart_200_points", {"points": pts}), ("heart_builtin_720", {})):
        shape = "polyline" if kwargs else "heart"
        d = plan_drawing(arm, home, shape, CENTRE, SIZE, speed=0.05, **kwargs)  # type: ignore[arg-type]
        ms = median_ms(lambda s=shape, k=kwargs: plan_drawing(arm, home, s, CENTRE, SIZE, speed=0.05, **k), repeats)
        out[name] = {
            "plan_ms": ms,
            "dense_points": len(d.stroke.points),
            "samples": len(d.stroke.trajectory.t),
            "stroke_s": d.stroke.trajectory.duration,
            "length_mm": d.stroke.length * 1000,
        }
        print(f"  {name}: {ms:.1f} ms", file=sys.stderr)
    return out


def _walk(arm: robokin.Robot, count: int) -> np.ndarray:
    """Waypoints like a taught path: a random walk of about 0.15 rad per joint between them."""
    rng = np.random.default_rng(0)
    q = arm.pose("home").copy()
    out = []
    for _ in range(count):
        q = np.clip(q + rng.normal(0.0, 0.15, arm.dof), arm.lower * 0.8, arm.upper * 0.8)
        out.append(q.copy())
    return np.array(out)


def replay(arm: robokin.Robot, repeats: int) -> dict[str, Any]:
    home = arm.pose("home")
    out: dict[str, Any] = {}
    sets = (
        ("walk", _walk(arm, 50)),
        ("random", arm.random_configurations(50, np.random.default_rng(4)) * 0.6),
    )
    for name, qs in sets:
        tf = TeachFile(arm.name, arm.joint_names, [Waypoint(q) for q in qs])
        smooth = plan_replay(arm, home, tf)
        stop = plan_replay(arm, home, tf, stop=True)
        out[name] = {
            "smooth_plan_ms": median_ms(lambda tf=tf: plan_replay(arm, home, tf), repeats),
            "smooth_motion_s": smooth.duration,
            "smooth": smooth.smooth,
            "stop_each_plan_ms": median_ms(lambda tf=tf: plan_replay(arm, home, tf, stop=True), repeats),
            "stop_each_motion_s": stop.duration,
        }
        print(f"  replay of 50 waypoints ({name}): {out[name]['smooth_plan_ms']:.1f} ms", file=sys.stderr)
    return out


def tracking(arm: robokin.Robot) -> dict[str, Any]:
    out = {}
    for speed in (0.05, 0.10):
        with tempfile.TemporaryDirectory() as tmp, robokin.connect("sim", arm, state_dir=tmp) as a:
            r = a.draw("heart", CENTRE, SIZE, speed=speed)
        t = r.tracking
        assert t is not None
        out[f"{speed * 100:.0f}_cm_per_s"] = {
            "path_rms_mm": t.path_rms * 1000,
            "path_max_mm": t.path_max * 1000,
            "time_rms_mm": t.time_rms * 1000,
            "time_max_mm": t.time_max * 1000,
            "samples": t.samples,
            "stroke_s": r.drawing.stroke.trajectory.duration,
            "real_time_factor": r.stroke.real_time_factor,
        }
        print(f"  tracking at {speed * 100:.0f} cm/s: {t.path_rms * 1000:.3f} mm RMS", file=sys.stderr)
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer repeats")
    ap.add_argument("--json", default=None, help="also write the results here")
    args = ap.parse_args()
    repeats = 5 if args.quick else 30
    arm = robokin.load("omx")
    results = {"drawing": drawing(arm, repeats), "replay": replay(arm, repeats), "tracking": tracking(arm)}
    d, rp, tr = results["drawing"], results["replay"], results["tracking"]
    print("robokin tasks benchmark (OMX, 100 Hz, medians)")
    for name, v in d.items():
        print(
            f"  plan {name:<18} {v['plan_ms']:7.1f} ms  ({v['dense_points']} dense points, {v['samples']} samples, "
            f"{v['length_mm']:.0f} mm in {v['stroke_s']:.2f} s)"
        )
    for name, v in rp.items():
        print(
            f"  replay 50 waypoints {name:<8} {v['smooth_plan_ms']:7.1f} ms  ({v['smooth_motion_s']:.1f} s of smooth "
            f"motion); stopping at each {v['stop_each_plan_ms']:.1f} ms ({v['stop_each_motion_s']:.1f} s)"
        )
    for name, v in tr.items():
        print(
            f"  tracking heart {name:<12} path {v['path_rms_mm']:.3f} mm RMS (max {v['path_max_mm']:.3f}), "
            f"vs plan at the same instant {v['time_rms_mm']:.3f} mm RMS (max {v['time_max_mm']:.3f}); "
            f"{v['samples']} MuJoCo samples, {v['real_time_factor']:.0f}x real time"
        )
    if args.json:
        with open(args.json, "w", encoding="utf-8") as f:
            json.dump(results, f, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
