"""Round-trip latency of the kinematics services (``robokin ros kinematics --ros1``) on loopback.

It starts a rosmaster on 127.0.0.1 on a free port and the kinematics node in a child process,
then calls ``/kinematics/inverse_transformation`` ``--calls`` times (targets ``fk(q)`` of random
in-limit ``q``) from this process and reports the median and p99 round trip, for

- a persistent ``rospy.ServiceProxy`` (one TCP connection for every call), and
- a plain one (what the original project's client did: every call asks the master where the
  service is and opens a new connection);

and, for reference, the forward service (persistent) and the solver alone in this process. The
goal is a median and a p99 under 2 ms for the persistent inverse call. Run it in the ROS 1 venv::

    ROS_HOSTNAME=127.0.0.1 .venv-ros1/bin/python benchmarks/bench_ros_kinematics.py
"""

from __future__ import annotations

import argparse
import json
import os
import queue
import signal
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from _rosmaster import free_port, start_master  # benchmarks/ is this script's folder

import robokin

#: calls left out of the timing (connections opening, caches warming)
WARM_UP = 20
CLI = "import sys; from robokin.cli.main import main; sys.exit(main(sys.argv[1:]))"


def start_node(env: dict[str, str]) -> subprocess.Popen[str]:
    node = subprocess.Popen(
        [sys.executable, "-c", CLI, "ros", "kinematics", "--ros1"], env=env, stdout=subprocess.PIPE, text=True
    )
    lines: queue.Queue[str] = queue.Queue()
    assert node.stdout is not None
    stdout = node.stdout

    def read() -> None:
        for line in stdout:
            lines.put(line)

    threading.Thread(target=read, daemon=True).start()
    line = lines.get(timeout=60.0)
    if not line.startswith("serving "):
        raise RuntimeError(f"the kinematics node said {line!r}")
    return node


def stop(process: subprocess.Popen[str] | subprocess.Popen[bytes], sig: int = signal.SIGTERM) -> int | None:
    process.send_signal(sig)
    try:
        return process.wait(15)
    except subprocess.TimeoutExpired:
        process.kill()
        return None


def timed(call: Callable[[list[float]], Any], inputs: list[list[float]]) -> dict[str, float]:
    for x in inputs[:WARM_UP]:
        call(x)
    ms = []
    for x in inputs:
        t0 = time.perf_counter()
        call(x)
        ms.append((time.perf_counter() - t0) * 1e3)
    ms.sort()
    return {
        "calls": len(ms),
        "median_ms": statistics.median(ms),
        "p99_ms": ms[min(len(ms) - 1, round(0.99 * (len(ms) - 1)))],
        "min_ms": ms[0],
        "max_ms": ms[-1],
    }


def bench(calls: int) -> dict[str, dict[str, float]]:
    import rospy  # type: ignore[import-not-found,import-untyped,unused-ignore]

    from robokin.backends.ros.rospy_io import open_transport
    from robokin.servers.kinematics import FORWARD_SERVICE, INVERSE_SERVICE, transform_service

    robot = robokin.load("omx")
    rng = np.random.default_rng(0)
    Q = rng.uniform(robot.lower + 0.1, robot.upper - 0.1, size=(calls, robot.dof))
    targets = [[*robot.fk(q)[:3, 3].tolist(), float(robot.pitch(q))] for q in Q]
    joints = [q.tolist() for q in Q]

    env = dict(os.environ, ROS_MASTER_URI=f"http://127.0.0.1:{free_port()}")
    env.setdefault("ROS_HOSTNAME", "127.0.0.1")
    home = tempfile.mkdtemp(prefix="robokin-bench-ros-")
    env.update(ROS_HOME=home, ROS_LOG_DIR=str(Path(home) / "log"))
    os.environ.update(env)
    master = start_master(env)
    try:
        node = start_node(env)
        try:
            transport = open_transport("robokin_bench_kinematics", 5.0)
            cls = transform_service()
            rospy.wait_for_service(INVERSE_SERVICE, timeout=10)
            persistent = rospy.ServiceProxy(INVERSE_SERVICE, cls, persistent=True)
            plain = rospy.ServiceProxy(INVERSE_SERVICE, cls)
            forward = rospy.ServiceProxy(FORWARD_SERVICE, cls, persistent=True)
            out = {
                "inverse, persistent proxy": timed(persistent, targets),
                "inverse, plain proxy": timed(plain, targets),
                "forward, persistent proxy": timed(forward, joints),
                "inverse, solver alone": timed(lambda x: robot.ik(x[:3], x[3]).require(), targets),
            }
            for proxy in (persistent, plain, forward):
                proxy.close()
            transport.close()
        finally:
            code = stop(node, signal.SIGINT)
            if code != 0:
                raise RuntimeError(f"the kinematics node ended with {code} on SIGINT")
    finally:
        stop(master)
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--calls", type=int, default=200, help="timed calls per case (default 200)")
    p.add_argument("--json", type=Path, help="also write the results here")
    args = p.parse_args()
    rows = bench(args.calls)
    for name, r in rows.items():
        print(
            f"{name}: median {r['median_ms']:.3f} ms, p99 {r['p99_ms']:.3f} ms, "
            f"min {r['min_ms']:.3f} ms, max {r['max_ms']:.3f} ms over {r['calls']:.0f} calls"
        )
    best = rows["inverse, persistent proxy"]
    goal = best["median_ms"] < 2.0 and best["p99_ms"] < 2.0
    print(f"goal (persistent inverse median and p99 < 2 ms on loopback): {'met' if goal else 'NOT met'}")
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(rows, indent=1) + "\n")


if __name__ == "__main__":
    main()
