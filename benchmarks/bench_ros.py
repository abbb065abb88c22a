"""ROS latency and joint-state rate against the served simulator (``python -m robokin.servers.simulator``).

For each ROS version it starts the served OMX in a child process (and, for ROS 1, a rosmaster on
127.0.0.1 on a free port), connects robokin's backend, and measures

- the joint-state rate the backend receives (messages per second over ``--states`` messages,
  and the spread of the intervals);
- the latency from sending a command (a 0.05 rad trapezoid-profile move of joint1, which
  starts at full acceleration) to the first joint state that shows joint1 10 µrad from where it
  was, over ``--moves`` moves; it includes the transport, up to one tick of the simulator (10 ms
  at 100 Hz) and the servo's first response (about 1.6 ms to 10 µrad at 8 rad/s²), as on a real arm.

Run each version in its own venv (see scripts/test-ros.sh)::

    ROS_HOSTNAME=127.0.0.1 .venv-ros1/bin/python benchmarks/bench_ros.py --ros1
    unshare -n bash -c 'ip link set lo up && ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST \\
        .venv-ros2/bin/python benchmarks/bench_ros.py --ros2'
"""

from __future__ import annotations

import argparse
import json
import os
import queue
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np
from _rosmaster import free_port, start_master  # benchmarks/ is this script's folder

import robokin
from robokin.backends.ros.base import RosBackend
from robokin.backends.ros.states import Sample
from robokin.motion import plan_joint_move

#: joint states left out of the rate (the first may arrive in a burst as the connection opens)
WARM_UP = 20
#: a joint state counts as "moving" once joint1 is this far (rad) from where it was
MOVED = 1e-5


def start_server(version: int, state_dir: str, rate: float) -> subprocess.Popen[str]:
    command = [sys.executable, "-m", "robokin.servers.simulator", f"--ros{version}", "--state-dir", state_dir]
    server = subprocess.Popen([*command, "--rate", str(rate)], stdout=subprocess.PIPE, text=True)
    lines: queue.Queue[str] = queue.Queue()
    assert server.stdout is not None
    stdout = server.stdout
    threading.Thread(target=lambda: [lines.put(line) for line in stdout], daemon=True).start()
    line = lines.get(timeout=60.0)
    if not line.startswith("serving "):
        raise RuntimeError(f"the served simulator said {line!r}")
    return server


def stop(process: subprocess.Popen[str] | subprocess.Popen[bytes]) -> None:
    process.send_signal(signal.SIGTERM)
    try:
        process.wait(15)
    except subprocess.TimeoutExpired:
        process.kill()


def measure_rate(backend: RosBackend, count: int) -> dict[str, float]:
    times: list[float] = []
    backend.states.listeners.append(lambda s: times.append(s.time))
    first = s = backend.states.wait_next(None)
    while s.number - first.number < count + WARM_UP:
        s = backend.states.wait_next(s)
    backend.states.listeners.clear()
    kept = times[WARM_UP : WARM_UP + count + 1]
    gaps = np.diff(kept) * 1000.0
    return {
        "rate_hz": count / (kept[-1] - kept[0]),
        "interval_ms_median": float(np.median(gaps)),
        "interval_ms_p99": float(np.percentile(gaps, 99)),
        "interval_ms_max": float(np.max(gaps)),
    }


def measure_latency(backend: RosBackend, moves: int) -> dict[str, float]:
    robot = backend.robot
    latencies: list[float] = []
    rng = np.random.default_rng(0)
    for k in range(moves):
        # a move sent just after a joint state arrives would always wait a whole tick: send at a
        # random phase of the server's ticks, as a user's command would come
        time.sleep(rng.uniform(0.0, 0.02))
        q0 = backend.read_joints()
        goal = q0.copy()
        goal[0] += 0.05 if k % 2 == 0 else -0.05
        moved = threading.Event()
        seen: list[float] = []

        def watch(s: Sample, q0: np.ndarray = q0, moved: threading.Event = moved, seen: list[float] = seen) -> None:
            if not moved.is_set() and abs(s.q[0] - q0[0]) > MOVED:
                seen.append(s.time)
                moved.set()

        backend.states.listeners.append(watch)
        try:
            backend.execute(plan_joint_move(robot, q0, goal, profile="trapezoid"))
        finally:
            backend.states.listeners.remove(watch)
        if not moved.is_set():
            raise RuntimeError("the arm never moved")
        latencies.append((seen[0] - backend.sent_at) * 1000.0)
    return {
        "latency_ms_median": statistics.median(latencies),
        "latency_ms_p90": float(np.percentile(latencies, 90)),
        "latency_ms_min": min(latencies),
        "latency_ms_max": max(latencies),
    }


def bench(version: int, states: int, moves: int, rate: float) -> list[dict[str, object]]:
    from robokin.backends.ros.ros1 import Ros1Backend
    from robokin.backends.ros.ros2 import Ros2Backend

    robot = robokin.load("omx")
    results: list[dict[str, object]] = []
    processes: list[subprocess.Popen[str] | subprocess.Popen[bytes]] = []
    with tempfile.TemporaryDirectory() as tmp:
        try:
            if version == 1:
                os.environ.setdefault("ROS_HOSTNAME", "127.0.0.1")
                os.environ["ROS_MASTER_URI"] = f"http://127.0.0.1:{free_port()}"
                os.environ["ROS_HOME"] = tmp
                processes.append(start_master(dict(os.environ)))
            processes.append(start_server(version, tmp, rate))
            modes = ["service", "topic"] if version == 1 else ["topic"]
            for mode in modes:
                t0 = time.monotonic()
                backend: RosBackend = Ros1Backend(robot, command=mode) if version == 1 else Ros2Backend(robot)
                with backend:
                    connect = time.monotonic() - t0
                    row: dict[str, object] = {"ros": version, "command": mode, "connect_s": connect}
                    row.update(measure_rate(backend, states))
                    row.update(measure_latency(backend, moves))
                    results.append(row)
        finally:
            for p in reversed(processes):
                stop(p)
    return results


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    which = p.add_mutually_exclusive_group(required=True)
    which.add_argument("--ros1", dest="version", action="store_const", const=1)
    which.add_argument("--ros2", dest="version", action="store_const", const=2)
    p.add_argument("--states", type=int, default=500, help="joint states to time (default 500)")
    p.add_argument("--moves", type=int, default=20, help="moves to time (default 20)")
    p.add_argument("--rate", type=float, default=100.0, help="the server's joint-state rate (default 100)")
    p.add_argument("--json", type=Path, help="also write the results here")
    args = p.parse_args()
    if args.version == 2 and sorted(name for _, name in socket.if_nameindex()) != ["lo"]:
        sys.exit("run the ROS 2 benchmark in a network namespace with loopback alone (see this file's docstring)")
    rows = bench(args.version, args.states, args.moves, args.rate)
    for r in rows:
        print(
            f"ROS {r['ros']} ({r['command']}): joint states {r['rate_hz']:.1f} Hz "
            f"(interval median {r['interval_ms_median']:.1f} ms, p99 {r['interval_ms_p99']:.1f} ms, "
            f"max {r['interval_ms_max']:.1f} ms); command to first joint-state change "
            f"median {r['latency_ms_median']:.1f} ms, p90 {r['latency_ms_p90']:.1f} ms, "
            f"min {r['latency_ms_min']:.1f} ms, max {r['latency_ms_max']:.1f} ms; connect {r['connect_s']:.2f} s"
        )
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(rows, indent=1) + "\n")


if __name__ == "__main__":
    main()
