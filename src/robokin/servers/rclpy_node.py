"""One rclpy node of a server, with its own context and executor thread (rclpy imported here only,
when a node opens), and the interface packages that ``robokin ros build-interfaces`` builds.

The servers offer ROS 2 services and actions on a node of their own: the backends' ROS 2
transport (:mod:`robokin.backends.ros.rclpy_io`) has topics only. The discovery configuration is
the transport's (:func:`robokin.backends.ros.rclpy_io.discovery_settings`:
``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` and Fast DDS announcing every 0.5 s, unless configured
already); where nothing may leave loopback, run inside a network namespace with loopback alone
(``unshare -n``).
"""

from __future__ import annotations

import contextlib
import itertools
import os
import re
import threading
from types import ModuleType
from typing import Any

from robokin import extras
from robokin.errors import BackendError

#: seconds to wait for the executor thread when closing
CLOSE_TIMEOUT = 2.0
#: what to do when an interface package is missing
BUILD_HINT = "run `robokin ros build-interfaces` in this venv (it builds control_msgs and robot_kinematics)"

_count = itertools.count()


def interfaces(module: str, what: str) -> ModuleType:
    """``module`` of a package that ``robokin ros build-interfaces`` builds (``control_msgs.action``,
    ``robot_kinematics.srv``), or the error saying to build them."""
    extras.require("rclpy", what, "ros2")
    return extras.require(module, what, "ros2", hint=BUILD_HINT)


class RclpyNode:
    """A ROS 2 node of this process with its own context, spun by a thread of its own.

    ``node`` is the rclpy node (create services and action servers on it), spun by ``threads``
    threads (each running action goal keeps one); :meth:`close` ends everything (idempotent). With
    ``context``, the node joins that rclpy context (and its DDS participant) and leaves it open.
    """

    def __init__(self, node_name: str, *, what: str = "ROS 2", threads: int = 4, context: Any = None) -> None:
        rclpy = extras.require("rclpy", what, "ros2")
        from robokin.backends.ros.rclpy_io import discovery_settings

        discovery_settings()
        executors = extras.require("rclpy.executors", what, "ros2")
        signals = extras.require("rclpy.signals", what, "ros2")
        self._rclpy = rclpy
        self._own_context = context is None
        self.context = rclpy.context.Context() if context is None else context
        if self._own_context:
            rclpy.init(context=self.context, signal_handler_options=signals.SignalHandlerOptions.NO)
        name = re.sub(r"[^A-Za-z0-9_]", "_", node_name) or "robokin"
        try:
            self.node: Any = rclpy.create_node(
                f"{name}_{os.getpid()}_{next(_count)}", context=self.context, start_parameter_services=False
            )
            self._executor = executors.MultiThreadedExecutor(num_threads=threads, context=self.context)
            self._executor.add_node(self.node)
        except Exception as e:
            if self._own_context:
                rclpy.try_shutdown(context=self.context)
            raise BackendError(f"could not start a ROS 2 node: {e}") from None
        self._thread = threading.Thread(target=self._spin, name="robokin rclpy server", daemon=True)
        self._thread.start()
        self._closed = False

    def _spin(self) -> None:
        with contextlib.suppress(Exception):  # the context was shut down under the executor: it is closing
            self._executor.spin()

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        self._executor.shutdown(timeout_sec=CLOSE_TIMEOUT)
        self.node.destroy_node()
        if self._own_context:
            self._rclpy.try_shutdown(context=self.context)
        self._thread.join(CLOSE_TIMEOUT)
