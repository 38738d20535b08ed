"""Real-time mode: the catch-up schedule, the latency statistics and the
verdict, against numpy on known lateness arrays (no ROS)."""

import math

import numpy as np
import pytest

from cnc_interp.node.realtime import CatchUpSchedule, latency_report, realtime_verdict

TS = 376_991e-9  # the paper's Ts [s]


def drive_schedule(sched, wakes):
    """Releases at the given wall times (s): [(now, range)]."""
    out, k = [], 0
    for now in wakes:
        r = sched.release(now, k)
        out.append((now, r))
        k = r.stop
    return out, k


def test_on_time_wakes_release_one_sample_each():
    sched = CatchUpSchedule(TS, n=100, burst=16)
    rel, k = drive_schedule(sched, [i * TS + 20e-6 for i in range(100)])
    assert k == 100 and all(len(r) == 1 and r.start == i for i, (_, r) in enumerate(rel))


def test_catch_up_after_a_stall_never_bunches_more_than_the_burst():
    burst, n = 16, 2000
    sched = CatchUpSchedule(TS, n=n, burst=burst)
    # on time for 100 samples, then the core is away for 50 ms (about 133 samples), then back
    wakes = [i * TS for i in range(100)] + [100 * TS + 0.050 + j * 1e-6 for j in range(40)]
    wakes += [wakes[-1] + (j + 1) * TS for j in range(2000)]
    rel, k = drive_schedule(sched, wakes)
    sizes = [len(r) for _, r in rel]
    assert max(sizes) == burst  # it did catch up in full bursts ...
    assert all(s <= burst for s in sizes)  # ... never more
    # and every sample went out exactly once, in order, none before it was due
    ks = [k for _, r in rel for k in r]
    assert ks == list(range(len(ks))) and ks[-1] == n - 1
    assert all(sched.due_time_s(k) <= now for now, r in rel for k in r)
    # after the stall it is back on schedule: the last releases are single samples
    assert all(s == 1 for s in [s for s in sizes if s][-100:])


def test_flow_limit_caps_the_release():
    sched = CatchUpSchedule(1e-3, n=1000, burst=256)
    assert sched.release(0.5, 0, limit_k=99) == range(0, 100)
    assert sched.release(0.5, 100, limit_k=99) == range(100, 100)  # the window is full: nothing


def test_due_count_and_wake_times():
    sched = CatchUpSchedule(1e-3, n=10, burst=4)
    assert sched.due_count(-1e-9) == 0 and sched.due_count(0.0) == 1 and sched.due_count(2.5e-3) == 3
    assert sched.due_count(100.0) == 10
    assert sched.wake_s(3) == pytest.approx(3e-3) and sched.wake_s(10) == math.inf
    own = CatchUpSchedule(1e-3, n=4, burst=4, due_s=np.array([0.0, 0.01, 0.011, 0.5]))
    assert own.release(0.0105, 0) == range(0, 2) and own.wake_s(2) == 0.011
    with pytest.raises(ValueError, match="burst"):
        CatchUpSchedule(1e-3, n=4, burst=0)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_latency_report_equals_numpy(seed):
    rng = np.random.default_rng(seed)
    lat = rng.gamma(2.0, 30e-6, size=20_000)  # a jitter distribution around 60 us
    spikes = rng.choice(lat.size, 37, replace=False)
    lat[spikes] = rng.uniform(0.5e-3, 3e-3, size=spikes.size)  # overruns
    rep = latency_report(lat, TS)
    assert rep["samples"] == lat.size
    assert rep["p50_s"] == np.percentile(lat, 50)
    assert rep["p99_s"] == np.percentile(lat, 99)
    assert rep["p99_9_s"] == np.percentile(lat, 99.9)
    assert rep["max_s"] == lat.max() and rep["mean_s"] == pytest.approx(lat.mean())
    late = lat > TS
    assert rep["late_samples"] == np.count_nonzero(late) >= 1
    assert rep["late_fraction"] == np.count_nonzero(late) / lat.size
    # the histogram: bins of Ts/10 over 4 Ts and an overflow, summing to every sample
    h = rep["histogram"]
    assert h["bin_s"] == pytest.approx(TS / 10) and len(h["counts"]) == 40
    edges = np.arange(41) * h["bin_s"]
    assert h["counts"] == [int(np.count_nonzero((lat >= a) & (lat < b))) for a, b in zip(edges[:-1], edges[1:])]
    assert h["over"] == np.count_nonzero(lat >= edges[-1])
    assert sum(h["counts"]) + h["over"] == lat.size
    # the overruns are named, worst first
    worst = rep["worst_overruns"]
    order = np.argsort(-lat)[: len(worst)]
    assert [w["sample"] for w in worst] == list(order)
    assert [w["lateness_s"] for w in worst] == list(lat[order])
    assert worst[0]["due_s"] == pytest.approx(order[0] * TS)


def test_latency_report_of_an_on_time_run_names_no_overruns():
    lat = np.full(1000, 50e-6)
    rep = latency_report(lat, TS)
    assert rep["late_samples"] == 0 and rep["worst_overruns"] == [] and rep["max_s"] == 50e-6
    assert rep["histogram"]["counts"][1] == 1000  # 50 us is in the bin 37.7..75.4 us


def test_verdict_refuses_more_late_samples_than_allowed():
    lat = np.full(10_000, 40e-6)
    lat[:10] = 2e-3  # 0.1 % late
    rep = latency_report(lat, TS)
    assert realtime_verdict(rep, 0.001) is None  # exactly the allowed fraction: good
    why = realtime_verdict(rep, 0.0009)
    assert why is not None and "\n" not in why
    assert "10 of 10000 samples late (0.100 %" in why and "sample 0" in why
    assert realtime_verdict(None, 0.01) is not None  # no figures: never called good
