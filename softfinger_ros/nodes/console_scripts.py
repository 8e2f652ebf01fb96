# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
The nodes' console-script entry points: SIGINT and SIGTERM handled from their first line.

A node's module imports rclpy, numpy and scipy, which takes 1-2 s; a signal in that time would
interrupt an import with a KeyboardInterrupt traceback (SIGINT) or kill the process with status
143 (SIGTERM). So the entry points (setup.py) install :class:`StopRequest` first, with nothing
heavier than the standard library imported, and only then import the node and run it
(:func:`~softfinger_ros.nodes.runtime.run_node`, which checks the same request between its
start-up steps and in the spin loop): a signal at any time stops the node with status 0 and no
traceback, and a second one changes nothing. This module imports nothing of rclpy.
"""
from __future__ import annotations

import importlib
import signal

from softfinger_ros import one_blas_thread


class StopRequest:
    """
    The stop flag: SIGINT and SIGTERM only set it, and the node's code checks it.

    So no import or callback is interrupted (no KeyboardInterrupt inside rclpy, no publish on a
    shut-down context) and the node exits with status 0.
    """

    def __init__(self) -> None:
        self.requested = False
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, self._request)

    def _request(self, signum, frame) -> None:
        self.requested = True


_stop_request: StopRequest | None = None


def stop_request() -> StopRequest:
    """Return the process's StopRequest, installing its signal handlers on the first call."""
    global _stop_request
    if _stop_request is None:
        _stop_request = StopRequest()
    return _stop_request


def _run(module: str) -> None:
    stop = stop_request()                      # first: before any heavy import
    one_blas_thread()
    node_main = importlib.import_module(f'softfinger_ros.nodes.{module}').main
    try:
        if not stop.requested:
            node_main()
    finally:    # ignored while the interpreter shuts down, which would restore SIG_DFL
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, signal.SIG_IGN)


def solver_node() -> None:
    _run('solver_node')


def stability_node() -> None:
    _run('stability_node')


def manipulation_node() -> None:
    _run('manipulation_node')


def gripper_sim() -> None:
    _run('gripper_sim')
