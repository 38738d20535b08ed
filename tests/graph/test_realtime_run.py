"""cnc-sim --mode realtime end to end: the latency report in summary.json,
the terminal and report.html, and the refusal of a run that did not keep
its schedule (one line, exit code 4)."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from rosutil import ros_env

pytestmark = [pytest.mark.graph, pytest.mark.ros, pytest.mark.timeout(240)]

DOMAIN = str(int(os.environ["ROS_DOMAIN_ID"]))


def cnc_sim(*args, timeout=200):
    return subprocess.run([sys.executable, "-m", "cnc_bringup.runner", "--progress", "off", "--domain-id", DOMAIN, *args],
                          capture_output=True, text=True, timeout=timeout, env=ros_env())


def test_a_run_that_misses_its_schedule_is_refused_with_one_line(tmp_path):
    # Ts = 10 us (100 kHz): no Python graph publishes its samples within 10 us of their due time
    out = tmp_path / "rt"
    r = cnc_sim("--out", str(out), "--mode", "realtime", "--diameter", "0.5", "--feed", "3000", "--ts-rule", "fixed",
                "--ts", "0.01", "--settle", "0.005", "--max-late-fraction", "0.5", "--rt-priority", "off")
    assert r.returncode == 4, r.stderr[-3000:]
    errors = [ln for ln in r.stderr.splitlines() if "error" in ln]
    assert len(errors) == 1 and "realtime run not kept" in errors[0] and "--max-late-fraction" in errors[0]
    assert "over the allowed 0.500 %" in errors[0]
    s = json.loads((out / "summary.json").read_text())
    lat = s["latency"]
    assert lat["samples"] == s["sampling"]["n_samples"] and lat["late_fraction"] > 0.005
    assert lat["late_after_s"] == pytest.approx(1e-5) and lat["ts_s"] == pytest.approx(1e-5)
    assert lat["p50_s"] <= lat["p99_s"] <= lat["p99_9_s"] <= lat["max_s"]
    assert sum(lat["histogram"]["counts"]) + lat["histogram"]["over"] == lat["samples"]
    assert lat["worst_overruns"][0]["lateness_s"] == lat["max_s"]
    # the samples are the same as ever: every one arrived, none lost to the schedule
    assert s["gaps"] == 0
    # each drive's receive lateness: every sample, and never earlier than its publication could be
    for ax in ("x", "y"):
        d = s["drive_latency"][ax]
        assert d["samples"] == lat["samples"] and d["ts_s"] == pytest.approx(1e-5)
        assert d["min_s"] >= lat["min_s"] - 1e-6 and d["p50_s"] >= lat["p50_s"] - 1e-6
        assert f"{ax} drive receive lateness" in r.stdout
    # --rt-priority off: asked for nothing, and the run says so
    assert set(s["scheduling"]) == {"interpolator", "x_drive", "y_drive"}
    assert all(v["requested_priority"] == 0 and v["policy"] == "SCHED_OTHER" for v in s["scheduling"].values())
    assert "real-time scheduling: off" in r.stdout
    # the terminal table and the report show the latency, overruns named
    assert "realtime latency" in r.stdout and "overrun: sample" in r.stdout
    page = (out / "report.html").read_text()
    assert "Real-time latency" in page and "overrun: sample" in page and "<svg" in page
    assert "Drive receive lateness" in page and "normal (--rt-priority off)" in page
    assert f"{lat['late_samples']}</b> samples" in page
    # the same figures from the summary's own verdict function: not good at 0.5 %, good at 100 %
    from cnc_interp.node.realtime import realtime_verdict

    assert realtime_verdict(lat, 0.005) in errors[0]
    assert realtime_verdict(lat, 1.0) is None
    assert np.isfinite(lat["mean_s"])


def test_max_late_fraction_out_of_range_is_refused_before_start(tmp_path):
    r = cnc_sim("--out", str(tmp_path / "r"), "--mode", "realtime", "--max-late-fraction", "-1", timeout=60)
    assert r.returncode == 2 and "--max-late-fraction" in r.stderr
    assert not (tmp_path / "r").exists()


@pytest.mark.skipif(os.geteuid() != 0, reason="SCHED_FIFO needs root (or RLIMIT_RTPRIO) here")
@pytest.mark.parametrize("servo_process", ["one", "per-node"])
def test_a_realtime_run_puts_the_servo_path_at_sched_fifo(tmp_path, servo_process, sched_fifo_slot):
    out = tmp_path / "fifo"
    r = cnc_sim("--out", str(out), "--mode", "realtime", "--diameter", "2", "--feed", "3000", "--ts-rule", "fixed",
                "--ts", "1", "--settle", "0.02", "--rt-priority", "20", "--max-late-fraction", "100", "--no-plots",
                "--servo-process", servo_process)
    assert r.returncode == 0, r.stderr[-3000:]
    who = ("the servo path (the interpolator and both drives in one thread of one process)" if servo_process == "one"
           else "the interpolator's publisher and the drives")
    assert f"real-time scheduling: {who} at SCHED_FIFO 20" in r.stdout
    logs = sorted(p.name for p in (out / "logs").iterdir())
    assert logs == (["analysis.log", "servo.log"] if servo_process == "one"
                    else ["analysis.log", "interpolator.log", "x_drive.log", "y_drive.log"])
    s = json.loads((out / "summary.json").read_text())
    for node in ("interpolator", "x_drive", "y_drive"):
        st = s["scheduling"][node]
        assert st == {**st, "requested_priority": 20, "policy": "SCHED_FIFO", "priority": 20, "memory_locked": True}
    assert s["gaps"] == 0 and s["drive_latency"]["x"]["samples"] == s["sampling"]["n_samples"]


def test_bad_rt_priority_is_refused_before_start(tmp_path):
    r = cnc_sim("--out", str(tmp_path / "r"), "--mode", "realtime", "--rt-priority", "120", timeout=60)
    assert r.returncode == 2 and "--rt-priority" in r.stderr and "Traceback" not in r.stderr
    assert not (tmp_path / "r").exists()


@pytest.mark.skipif(os.geteuid() != 0, reason="SCHED_FIFO needs root (or RLIMIT_RTPRIO) here")
def test_a_servo_path_that_cannot_keep_ts_gives_up_real_time_priority_and_the_run_ends(tmp_path, sched_fifo_slot):
    # Ts = 1 us at SCHED_FIFO (36,400 samples): the publisher is always behind; once a sample is 0.5 s late it
    # drops to normal priority (said in the summary), so nothing starves and the run ends as usual. The run must
    # fall 0.5 s behind on a fast machine too: it does at anything above 1 + 0.5 s / 36,400 = 15 us a sample,
    # and the servo path took 70-86 us a sample on 2026-12-24 (a 1 mm circle at Ts = 10 us, 6,800 samples,
    # needed more than 84 us and once did not drop)
    out = tmp_path / "over"
    r = cnc_sim("--out", str(out), "--mode", "realtime", "--diameter", "0.5", "--feed", "3000", "--ts-rule", "fixed",
                "--ts", "0.001", "--settle", "0.005", "--no-plots")
    assert r.returncode == 4, r.stderr[-3000:]
    s = json.loads((out / "summary.json").read_text())
    assert s["gaps"] == 0 and s["received"] == s["sampling"]["n_samples"]
    st = s["scheduling"]["interpolator"]
    assert st["policy"] == "SCHED_OTHER" and "cannot keep Ts" in st["dropped"]
    assert s["latency"]["max_s"] > 0.5
