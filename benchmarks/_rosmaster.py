"""Shared by the ROS benchmarks: a free loopback port and a real rosmaster on it."""

from __future__ import annotations

import socket
import subprocess
import time


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def start_master(env: dict[str, str]) -> subprocess.Popen[bytes]:
    from robokin.backends.ros.rospy_io import check_master
    from robokin.errors import BackendError

    uri = env["ROS_MASTER_URI"]
    master = subprocess.Popen(
        ["rosmaster", "--core", "-p", uri.rsplit(":", 1)[1]],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    deadline = time.monotonic() + 20.0
    while True:
        try:
            check_master(uri, 0.5)
            return master
        except BackendError:
            if time.monotonic() > deadline:
                master.kill()
                raise
            time.sleep(0.05)  # the master is starting: ask again, until the deadline
