"""Real-time mode: the wall-clock schedule of the samples and the latency
report (after LinuxCNC's ``latency-histogram``). No rclpy here.

Schedule
--------
Sample k falls due at ``t_k = k Ts`` after the start (or at a source's own
due times, as the bag replay's ``original`` timing). The publisher sleeps
until the next due time, then releases every sample that is due, the
*catch-up*: after a stall (another process had the core) it does not skip
samples and does not slip the schedule, it publishes the overdue ones at once,
but never more than ``burst`` (the lockstep window) in one go, so a stall
never turns into an unbounded bunch of messages that would overflow the
subscribers' queues; the next burst follows at the next release.

Lateness
--------
The lateness of sample k is ``l_k = t_pub,k - t_k`` (wall time it was handed
to the middleware minus its due time), the analogue of the "latency" that
LinuxCNC's latency test measures for its servo thread (how much later than
its period a thread ran). A sample is *late* (an overrun, in LinuxCNC's
words: the thread did not make its period) when ``l_k > late_after_s``,
by default one Ts: the next sample had already fallen due when it went out.

The report gives the percentiles p50, p99, p99.9 and the maximum of
``l_k`` (numpy's ``percentile``, linear interpolation), the count and
fraction of late samples, a histogram of fixed-width bins from 0 (bin
width ``Ts / 10`` and ``4 Ts`` of range by default, with an overflow count
as latency-histogram's "over" bin) and the worst overruns by name: sample
index, due time, lateness.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

HIST_BINS_PER_TS = 10
HIST_RANGE_TS = 4
WORST_LISTED = 10
DEFAULT_MAX_LATE_FRACTION = 0.001  # cnc-sim --mode realtime fails a run with more late samples


@dataclass(frozen=True)
class CatchUpSchedule:
    """Which samples to release at wall time ``now_s`` (seconds since the start).

    ``ts_s``: the sampling period; ``n``: the number of samples; ``burst``:
    the most samples one release may hand out; ``due_s``: optional due
    times of every sample (increasing), else ``k ts_s``."""

    ts_s: float
    n: int
    burst: int
    due_s: np.ndarray | None = None

    def __post_init__(self):
        if self.burst < 1:
            raise ValueError(f"burst must be >= 1 sample, got {self.burst}")

    def due_time_s(self, k: int) -> float:
        """``t_k``: when sample k falls due."""
        return float(self.due_s[k]) if self.due_s is not None else k * self.ts_s

    def due_count(self, now_s: float) -> int:
        """How many samples have fallen due by ``now_s`` (those with ``t_k <= now_s``)."""
        if self.due_s is not None:
            return int(np.searchsorted(self.due_s, now_s, side="right"))
        if now_s < 0:
            return 0
        return min(self.n, int(math.floor(now_s / self.ts_s)) + 1)

    def release(self, now_s: float, next_k: int, limit_k: int | None = None) -> range:
        """The samples to publish now: from ``next_k`` every sample due by
        ``now_s``, at most ``burst`` of them, none beyond ``limit_k``
        (flow control: the highest k the subscribers can take)."""
        hi = min(self.due_count(now_s), next_k + self.burst, self.n)
        if limit_k is not None:
            hi = min(hi, limit_k + 1)
        return range(next_k, max(next_k, hi))

    def wake_s(self, next_k: int) -> float:
        """When to wake for the next release: the due time of ``next_k``."""
        return self.due_time_s(next_k) if next_k < self.n else math.inf


def latency_report(
    lateness_s: np.ndarray,
    ts_s: float,
    late_after_s: float | None = None,
    due_s: np.ndarray | None = None,
    bin_s: float | None = None,
    range_s: float | None = None,
) -> dict:
    """The latency report of per-sample lateness ``l_k`` [s] (see the module
    docstring): a JSON-able dict in seconds."""
    lat = np.asarray(lateness_s, dtype=float)
    n = int(lat.size)
    late_after = ts_s if late_after_s is None else float(late_after_s)
    bin_w = ts_s / HIST_BINS_PER_TS if bin_s is None else float(bin_s)
    top = ts_s * HIST_RANGE_TS if range_s is None else float(range_s)
    nbins = max(1, int(round(top / bin_w)))
    edges = np.arange(nbins + 1) * bin_w
    if n == 0:
        return {"samples": 0, "late_samples": 0, "late_fraction": 0.0, "late_after_s": late_after, "ts_s": ts_s}
    counts, _ = np.histogram(np.clip(lat, 0.0, None), bins=edges)
    over = int(np.count_nonzero(lat >= edges[-1]))
    counts[-1] -= int(np.count_nonzero(lat == edges[-1]))  # np.histogram closes its last bin: that is "over" here
    late = lat > late_after
    order = np.argsort(-lat, kind="stable")[:WORST_LISTED]
    worst = [
        {
            "sample": int(k),
            "due_s": float(due_s[k]) if due_s is not None else float(k * ts_s),
            "lateness_s": float(lat[k]),
        }
        for k in order
        if late[k]
    ]
    p50, p99, p999 = (float(v) for v in np.percentile(lat, [50.0, 99.0, 99.9]))
    return {
        "samples": n,
        "ts_s": float(ts_s),
        "late_after_s": late_after,
        "late_samples": int(np.count_nonzero(late)),
        "late_fraction": float(np.count_nonzero(late) / n),
        "p50_s": p50,
        "p99_s": p99,
        "p99_9_s": p999,
        "max_s": float(np.max(lat)),
        "min_s": float(np.min(lat)),
        "mean_s": float(np.mean(lat)),
        "histogram": {
            "bin_s": bin_w,
            "counts": [int(v) for v in counts],
            "over": over,
            "under": int(np.count_nonzero(lat < 0)),
        },
        "worst_overruns": worst,
    }


def realtime_verdict(latency: dict | None, max_late_fraction: float) -> str | None:
    """None if a realtime run kept its schedule, else the one-line reason.

    A run is good when its late fraction (samples published more than
    ``late_after_s`` after their due time) is at most ``max_late_fraction``."""
    if not latency or not latency.get("samples"):
        return "no latency figures: the interpolator reported no realtime samples"
    frac = float(latency["late_fraction"])
    if frac > max_late_fraction:
        worst = latency.get("worst_overruns") or [{}]
        w = worst[0]
        where = f"; worst: sample {w['sample']}, {w['lateness_s'] * 1e3:.3f} ms late" if w else ""
        return (
            f"{latency['late_samples']} of {latency['samples']} samples late ({frac * 100:.3f} %, more than "
            f"{latency['late_after_s'] * 1e6:.0f} us after due), over the allowed {max_late_fraction * 100:.3f} %"
            f"{where}; p99 {latency['p99_s'] * 1e6:.0f} us"
        )
    return None
