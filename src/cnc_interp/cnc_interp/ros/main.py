"""Spinning and ``main`` shared by the project's nodes (ros2/examples shape).

Works on rclpy 7.x (Jazzy) and 9.x (Kilted): ``rclpy.init()`` with
``try/finally rclpy.try_shutdown()``.
"""

from __future__ import annotations

import os
import signal
import sys

import rclpy
from rclpy.signals import SignalHandlerOptions
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException


def make_executor(context):
    """rclpy's EventsExecutor where this rclpy has it (Kilted; much less
    overhead per callback), else the SingleThreadedExecutor (Jazzy).
    ``CNC_EXECUTOR=single`` forces the latter. Results do not depend on it."""
    if os.environ.get("CNC_EXECUTOR", "") != "single":
        try:
            from rclpy.experimental import EventsExecutor

            return EventsExecutor(context=context)
        except ImportError:
            pass
    from rclpy.executors import SingleThreadedExecutor

    return SingleThreadedExecutor(context=context)


_STOP = {"signal": None}


def _on_signal(signum, frame):
    _STOP["signal"] = signum


def spin_until_done(node, context) -> None:
    """Spin ``node`` until its ``done`` flag is set, a SIGINT/SIGTERM arrives
    (between callbacks, never inside one) or the context shuts down."""
    ex = make_executor(context)
    ex.add_node(node)
    try:
        while context.ok() and not node.done and _STOP["signal"] is None:
            ex.spin_once(timeout_sec=0.1)
    finally:
        ex.remove_node(node)


def run_node(factory, name: str, args=None) -> int:
    """``main`` of every node: init, build, spin, clean shutdown on Ctrl-C.

    A bad parameter (``ValueError`` while building) prints a clear error and
    exits 2 before anything starts.
    """
    try:
        # our own handlers: a signal only sets a flag the spin loop reads, so a
        # callback (a bag write, say) is never cut in half
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
        signal.signal(signal.SIGINT, _on_signal)
        signal.signal(signal.SIGTERM, _on_signal)
    except RuntimeError as exc:  # rcl refuses the arguments or the parameter file
        print(f"{name}: error: {exc}", file=sys.stderr)
        return 2
    node = None
    code = 0
    crashed = True  # until the spin ends normally: an exception in a callback is not a finished run
    try:
        try:
            node = factory()
        except (ValueError, ParameterException) as exc:
            crashed = False
            print(f"{name}: error: {exc}", file=sys.stderr)
            return 2
        spin_until_done(node, node.context)
        crashed = False
        code = getattr(node, "exit_code", 0)
        if _STOP["signal"] is not None or not getattr(node, "done", True):
            code = 130  # stopped from outside (SIGINT, SIGTERM)
    except (KeyboardInterrupt, ExternalShutdownException):
        crashed = False
        code = 130
    finally:
        if node is not None:
            close = getattr(node, "close", None)
            if close is not None:
                close(interrupted=crashed or code == 130)
            node.destroy_node()
        rclpy.try_shutdown()
    return code
