"""Shared fixtures: robots and the independent reference data in tests/data."""

from __future__ import annotations

import os
import signal
import sys
from pathlib import Path

import numpy as np
import pytest

import robokin

DATA = Path(__file__).parent / "data"

# Ctrl-C as a terminal sends it: a shell without job control starts a background command (`cmd &`,
# nohup, some CI runners) with SIGINT ignored, which its children inherit, and then Python installs
# no KeyboardInterrupt, _thread.interrupt_main() does nothing and a robokin process started here
# ignores the SIGINT a test sends it. The tests of Ctrl-C need it handled as it is at a terminal.
if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)

# Hypothesis: no deadline anywhere (hypothesis's 200 ms per example is missed on a loaded 2-core
# machine, which fails a correct test), and under CI=true a fixed, repeatable set of examples: a
# failure in CI fails the same way on the next run and on a developer's machine with
# HYPOTHESIS_PROFILE=ci. Tests with their own @settings(max_examples=...) keep their counts.
# The ROS test environments (scripts/test-ros.sh) have no hypothesis, and no test there uses it.
try:
    from hypothesis import HealthCheck, settings
except ImportError:
    pass
else:
    settings.register_profile("dev", deadline=None)
    settings.register_profile(
        "ci",
        deadline=None,
        max_examples=200,
        derandomize=True,
        database=None,
        print_blob=True,
        suppress_health_check=[HealthCheck.too_slow],
    )
    settings.load_profile(
        os.environ.get("HYPOTHESIS_PROFILE") or ("ci" if os.environ.get("CI", "").lower() == "true" else "dev")
    )


@pytest.fixture(scope="session")
def omx() -> robokin.Robot:
    return robokin.load("omx")


@pytest.fixture(scope="session")
def ur5e() -> robokin.Robot:
    return robokin.load("ur5e")


def golden(name: str) -> tuple[np.ndarray, np.ndarray]:
    """(q (N, 4), T (N, 4, 4)) computed by pinocchio 4.1.0 from the URDF of the same name."""
    a = np.loadtxt(DATA / name, delimiter=",", skiprows=1)
    q = a[:, :4]
    T = np.zeros((len(a), 4, 4))
    T[:, :3, 3] = a[:, 4:7]
    T[:, :3, :3] = a[:, 7:16].reshape(-1, 3, 3)
    T[:, 3, 3] = 1.0
    return q, T


def pytest_sessionfinish(session: pytest.Session, exitstatus: int) -> None:
    """Under CI=true a skipped test is a missing install step: fail the run."""
    if os.environ.get("CI", "").lower() != "true":
        return
    reporter = session.config.pluginmanager.get_plugin("terminalreporter")
    skipped = reporter.stats.get("skipped", []) if reporter is not None else []
    if skipped and session.exitstatus == 0:
        names = ", ".join(r.nodeid for r in skipped[:5])
        sys.stderr.write(f"\nCI=true: {len(skipped)} test(s) skipped ({names}); install what they need\n")
        session.exitstatus = 1
