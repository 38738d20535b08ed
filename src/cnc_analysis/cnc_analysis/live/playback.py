"""``cnc-analyze BAG --live [PORT]``: a recorded run played to the live view
at machine speed (sample k shown k Ts after the first client subscribed, or
after ``--live-wait``), through the same channels and messages as a live
run; then its summary, and the server stops."""

from __future__ import annotations

import time

import numpy as np

from cnc_analysis.metrics.contour import contour_error, lag_window_m

BLOCK = 64  # samples per block, as the analysis node's contour error blocks


def play(
    result, summary: dict, port: int, wait_s: float, magnify: float, log=print, speed: float = 1.0, namespace: str = "/"
) -> int:
    """Serve ``result`` (a :class:`SimResult` of a bag) live; returns the
    number of samples played."""
    from cnc_analysis.live.server import LiveView  # lazy: foxglove-sdk loads only with --live

    view = LiveView(port, namespace, wait_s, magnify, log=log)
    try:
        program, ts_ns, n = result.program, int(result.ts_ns), int(result.k.size)
        segment = np.asarray(result.segment)
        path_s = result.path_s if result.path_s is not None else np.zeros(n)
        view.set_run(
            program,
            ts_ns,
            segment,
            path_s,
            getattr(getattr(result, "spec", None), "program", None) and result.spec.program.name or "",
        )
        lag = lag_window_m(result.machine, program)
        view.set_lag(lag)
        x, y = result.x, result.y
        table = np.column_stack([x.load_m, y.load_m])
        ce = contour_error(program, table, segment, path_s=result.path_s, lag_m=lag)
        cols = {
            "sp": np.column_stack([x.cmd_m, y.cmd_m]),
            "enc": np.column_stack([x.enc_m, y.enc_m]),
            "dac": np.column_stack([x.dac_v, y.dac_v]),
            "cur": np.column_stack([x.current_a, y.current_a]),
        }
        t_end = time.monotonic() + view.wait_s
        while not view.ready() and time.monotonic() < t_end:
            time.sleep(0.05)
        t0 = time.monotonic()
        for lo in range(0, n, BLOCK):
            hi = min(n, lo + BLOCK)
            delay = t0 + (hi - 1) * ts_ns * 1e-9 / speed - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            view.push(
                lo,
                cols["sp"][lo:hi],
                cols["enc"][lo:hi],
                table[lo:hi],
                cols["dac"][lo:hi],
                cols["cur"][lo:hi],
                ce[lo:hi],
                last=hi == n,
            )
        view.finish(summary, n, n, False)
        return n
    finally:
        view.close()
