"""Serving until told to stop, for every server here: start it, say it is ready, wait, close it.

:func:`serve_until_stopped` runs one server until an event is set; :func:`until_signal` runs a
serve function until SIGINT (Ctrl-C) or SIGTERM, printing the server's one-line description once
it is ready.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Callable
from typing import Any, Protocol, TypeVar


class Server(Protocol):
    """What a server here offers: started, described in one line, closed."""

    def start(self) -> None: ...

    def close(self) -> None: ...

    def describe(self) -> str: ...


S = TypeVar("S", bound=Server)


def serve_until_stopped(server: S, stop: threading.Event | None, ready: Callable[[S], None] | None) -> None:
    """Start ``server``, call ``ready`` with it, wait until ``stop`` is set (default: for ever),
    then close it (also when starting or ``ready`` fails)."""
    try:
        server.start()
        if ready is not None:
            ready(server)
        (stop or threading.Event()).wait()
    finally:
        server.close()


def until_signal(serve: Callable[[threading.Event, Callable[[Server], None]], None]) -> int:
    """Call ``serve(stop, ready)`` with an event that SIGINT and SIGTERM set and a ``ready`` that
    prints the server's description; returns 0 (the exit code) when stopped.

    Call it from the main thread: it sets the signal handlers for its duration.
    """
    stop = threading.Event()

    def on_signal(signum: int, frame: Any) -> None:
        stop.set()

    previous = {sig: signal.signal(sig, on_signal) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        serve(stop, lambda s: print(f"{s.describe()} (Ctrl-C stops)", flush=True))
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    return 0
