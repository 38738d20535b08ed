"""Spinning and ``main`` shared by the project's nodes (ros2/examples shape).

Works on rclpy 7.x (Jazzy) and 9.x (Kilted): ``rclpy.init()`` with
``try/finally rclpy.try_shutdown()``.
"""

from __future__ import annotations

import os
import sys

import rclpy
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


def spin_until_done(node, context) -> None:
    """Spin ``node`` until its ``done`` flag is set or the context shuts down."""
    ex = make_executor(context)
    ex.add_node(node)
    try:
        while context.ok() and not node.done:
            ex.spin_once(timeout_sec=0.1)
    finally:
        ex.remove_node(node)


def run_node(factory, name: str, args=None) -> int:
    """``main`` of every node: init, build, spin, clean shutdown on Ctrl-C.

    A bad parameter (``ValueError`` while building) prints a clear error and
    exits 2 before anything starts.
    """
    rclpy.init(args=args)
    node = None
    code = 0
    try:
        try:
            node = factory()
        except (ValueError, ParameterException) as exc:
            print(f"{name}: error: {exc}", file=sys.stderr)
            return 2
        spin_until_done(node, node.context)
        code = getattr(node, "exit_code", 0)
        if not getattr(node, "done", True):
            code = 130  # the context was shut down from outside (SIGINT)
    except (KeyboardInterrupt, ExternalShutdownException):
        code = 130
    finally:
        if node is not None:
            close = getattr(node, "close", None)
            if close is not None:
                close(interrupted=code == 130)
            node.destroy_node()
        rclpy.try_shutdown()
    return code
