"""Spinning and ``main`` shared by the project's nodes (ros2/examples shape).

Works on rclpy 7.x (Jazzy) and 9.x (Kilted): ``rclpy.init()`` with
``try/finally rclpy.try_shutdown()``. Both have rclpy's EventsExecutor.

Profiling (docs/performance.md): with ``CNC_PROFILE_DIR=<dir>`` in the
environment every node writes ``<dir>/<node>.cpu.json`` when it ends (the
CPU seconds of its process, all threads, and its wall time); with
``CNC_PROFILE=cprofile`` as well, its executor thread runs under cProfile and
``<dir>/<node>.pstats`` holds the profile (``bench/profile_nodes.py`` runs a
graph so and prints the cost per sample); ``CNC_PROFILE=cprofile-cpu`` times
the functions by the thread's CPU time instead of the wall clock (time blocked
in the middleware's wait, or waiting for the GIL, then counts nothing). A node
with a ``profile_extra()`` method adds what it returns to its ``.cpu.json``
(the analysis: its bag writer thread's CPU).

A node that hangs tells where: ``kill -USR1 <pid>`` prints the Python stack
of every thread of its process to its stderr (:mod:`faulthandler`), and the
node goes on.
"""

from __future__ import annotations

import faulthandler
import json
import os
import signal
import sys
import threading
import time
from pathlib import Path

import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions

from cnc_base import exits
from cnc_ros.parent_watch import parent_gone, watch_parent


def make_executor(context):
    """rclpy's EventsExecutor where this rclpy has it (Jazzy 7.1 and Kilted
    have it; much less overhead per callback), else the SingleThreadedExecutor.
    ``CNC_EXECUTOR=single`` forces the latter. Results do not depend on it."""
    if os.environ.get("CNC_EXECUTOR", "") != "single":
        try:
            from rclpy.experimental import EventsExecutor  # only in rclpy >= 9 (Kilted)

            return EventsExecutor(context=context)
        except ImportError:
            pass
    return SingleThreadedExecutor(context=context)


_STOP: dict = {"signal": None, "wake": None}
_PARENT: dict = {"pid": None}


def _on_signal(signum, frame):
    """SIGINT/SIGTERM: set the flag the spin loop reads, and complete the
    future the EventsExecutor spins on, so that it returns now: rclpy's
    EventsExecutor (7.1 on Jazzy, 9.1 on Kilted) ignores ``timeout_sec`` while callbacks keep coming (an
    analysis in a lockstep stream always has the next sample queued, and a
    Ctrl-C was read only at the end of the program)."""
    _STOP["signal"] = signum
    wake = _STOP["wake"]
    if wake is not None and not wake.done():
        wake.set_result(signum)


SPIN_SLICE_S = 0.02  # EventsExecutor: the longest stretch handled in C++ before the flags are read again [s]
BURST_SLICE_S = 0.002  # batched wake-ups: how long one burst of queued messages is handled [s]
BUSY_FRACTION = 0.5  # ... and a burst that kept the thread this busy means more are queued: no pause


def spin_until_done(nodes, context) -> None:
    """Spin ``nodes`` (one, or those composed in one process) until the
    ``done`` flag of every one is set, a SIGINT/SIGTERM arrives
    (between callbacks, never inside one) or the context shuts down.

    With rclpy's EventsExecutor the callbacks run from its C++ event loop for
    up to :data:`SPIN_SLICE_S` at a time (``spin_until_future_complete`` on a
    future that only a signal completes), so the flags are read every 20 ms, not after
    every message: a Python round of ``spin_once`` per message added 50-80 %
    to the CPU each message costs (measured in docs/performance.md). rclpy
    7.1's and 9.1's EventsExecutor keeps handling callbacks past that timeout while
    more keep coming; a signal therefore completes the future as well, and
    the spin returns after the callback it interrupted. With
    the SingleThreadedExecutor, ``spin_once`` for at most 0.1 s. Either way the wait blocks in the middleware (no busy
    polling), so an idle node uses no CPU and still sees its flags.

    Batched wake-ups: a node whose ``spin_batch_s`` is > 0 (the analysis in
    realtime mode) is not woken per message. It sleeps ``spin_batch_s``
    while the middleware queues what arrives, then handles the queue in a
    burst of :data:`BURST_SLICE_S`; a burst that kept its thread busy more
    than :data:`BUSY_FRACTION` of the slice (by the thread's CPU clock) is
    followed by the next at once, so a node that is behind catches up at full
    speed. A message handled in a burst costs about a quarter of one that
    wakes the process alone (docs/performance.md)."""
    from rclpy.task import Future  # lazy: rclpy loads only when this is used

    ex = make_executor(context)
    for n in nodes:
        ex.add_node(n)
    batched = not isinstance(ex, SingleThreadedExecutor)
    wake = Future()  # completed by a signal (_on_signal): ends a spin that has work without a pause
    _STOP["wake"] = wake  # (a signal before this point: the loop below does not start)
    i = 0
    try:
        while context.ok() and not all(n.done for n in nodes) and _STOP["signal"] is None:
            pause = max(getattr(n, "spin_batch_s", 0.0) for n in nodes)
            if batched and pause > 0:
                c0 = time.thread_time()
                ex.spin_until_future_complete(wake, timeout_sec=BURST_SLICE_S)
                if time.thread_time() - c0 < BUSY_FRACTION * BURST_SLICE_S:
                    time.sleep(pause)
            elif batched:
                ex.spin_until_future_complete(wake, timeout_sec=SPIN_SLICE_S)
            else:
                ex.spin_once(timeout_sec=0.1)
            i += 1
            if (batched or i % 64 == 0) and parent_gone(_PARENT["pid"]):
                _STOP["signal"] = signal.SIGTERM  # the runner died: stop as on SIGTERM
    finally:
        _STOP["wake"] = None
        for n in nodes:
            ex.remove_node(n)


def _profiled_spin(nodes, context, name: str) -> None:
    """:func:`spin_until_done`, measured when ``CNC_PROFILE_DIR`` is set."""
    out = os.environ.get("CNC_PROFILE_DIR")
    if not out:
        spin_until_done(nodes, context)
        return

    prof = None
    mode = os.environ.get("CNC_PROFILE", "")
    if mode in ("cprofile", "cprofile-cpu"):
        import cProfile  # lazy: the profiler loads only when this is used

        # the thread's CPU clock: what a function costs, not how long it was waited on
        prof = cProfile.Profile(time.thread_time_ns, 1e-9) if mode == "cprofile-cpu" else cProfile.Profile()
    # the process' CPU seconds against the monotonic clock, every 20 ms, so that the
    # CPU of the streaming alone (from the interpolator's program_end) can be read off
    trace: list[tuple[float, float]] = []
    stop = threading.Event()

    def sample():
        while not stop.wait(0.02):
            trace.append((time.monotonic(), time.process_time()))

    sampler = threading.Thread(target=sample, daemon=True)
    t0, c0 = time.monotonic(), time.process_time()
    trace.append((t0, c0))
    sampler.start()
    try:
        if prof is not None:
            prof.runcall(spin_until_done, nodes, context)
        else:
            spin_until_done(nodes, context)
    finally:
        stop.set()
        sampler.join()
        trace.append((time.monotonic(), time.process_time()))
        wall, cpu = time.monotonic() - t0, time.process_time() - c0
        d = Path(out)
        d.mkdir(parents=True, exist_ok=True)
        stem = name if len(nodes) != 1 else nodes[0].get_name()  # a composed process: by its own name
        extra = {k: v for n in nodes if hasattr(n, "profile_extra") for k, v in n.profile_extra().items()}
        (d / f"{stem}.cpu.json").write_text(
            json.dumps({"node": stem, "cpu_s": cpu, "wall_s": wall, "trace_monotonic_cpu_s": trace, **extra})
        )
        if prof is not None:
            prof.dump_stats(str(d / f"{stem}.pstats"))


def run_node(factory, name: str, args=None) -> int:
    """``main`` of every node: init, build, spin, clean shutdown on Ctrl-C.

    A bad parameter (``ValueError`` while building) prints a clear error and
    exits 2 before anything starts.
    """
    return run_nodes(lambda: [factory()], name, args)


def run_nodes(build, name: str, args=None) -> int:
    """:func:`run_node` of several nodes in one process (a composition, as
    ``cnc_bringup.servo`` runs the servo path): ``build()`` returns the nodes,
    one executor spins them all until every one is done, and the process'
    exit code is the first non-zero one of theirs."""
    try:
        # our own handlers: a signal only sets a flag the spin loop reads, so a
        # callback (a bag write, say) is never cut in half
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
        signal.signal(signal.SIGINT, _on_signal)
        signal.signal(signal.SIGTERM, _on_signal)
        faulthandler.register(signal.SIGUSR1, all_threads=True)  # kill -USR1: every thread's stack, to stderr
        _PARENT["pid"] = watch_parent()
        if parent_gone(_PARENT["pid"]):
            _STOP["signal"] = signal.SIGTERM
    except RuntimeError as exc:  # rcl refuses the arguments or the parameter file
        print(f"{name}: error: {exc}", file=sys.stderr)
        return exits.USAGE
    nodes: list = []
    code = 0
    stopped = False  # stopped from outside (SIGINT, SIGTERM, the runner's death): a clean stop, exit 0
    crashed = True  # until the spin ends normally: an exception in a callback is not a finished run
    try:
        try:
            nodes = list(build())
        except (ValueError, ParameterException) as exc:
            crashed = False
            print(f"{name}: error: {exc}", file=sys.stderr)
            return exits.USAGE
        _profiled_spin(nodes, nodes[0].context, name)
        crashed = False
        code = next((c for c in (getattr(n, "exit_code", 0) for n in nodes) if c), 0)
        if _STOP["signal"] is not None or not all(getattr(n, "done", True) for n in nodes):
            stopped = True  # exit 0, as ros2/examples nodes do; the summary says "interrupted"
            code = 0
    except (KeyboardInterrupt, ExternalShutdownException):
        crashed = False
        stopped = True
    finally:
        for node in nodes:
            close = getattr(node, "close", None)
            if close is not None:
                close(interrupted=crashed or stopped)
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown()
    return code
