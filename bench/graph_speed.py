"""Graph speed: end-to-end samples per second of the runner (cnc-sim) in
lockstep mode, next to a raw rclpy publish/subscribe baseline with the same
message type, QoS, flow control and number of processes, measured in the same
run; the real-time factor at Ts = 1 ms and at the paper's Ts; and the
realtime mode's lateness (p99, late fraction: samples published more than
one Ts after due, and the drives' receive lateness) at the paper's Ts and at
1 ms, at the paper's Ts with a CPU hog on one core (a normal-priority busy
loop pinned to core 0 that this script starts before the run and stops after
it; bounded to 120 s in any case), and at the paper's Ts with
``--rt-priority off`` (normal scheduling, for comparison).

Every mode runs cnc-sim's default, the servo path in one process
(``--servo-process one``), and lockstep and realtime at the paper's Ts once
more with ``--servo-process per-node`` for comparison.

Goals (issue 23): lockstep real-time factor >= 2.5 at the paper's Ts and
>= 1.2 times the raw baseline; realtime at the paper's Ts under 0.1 % late
with p99 under 1 Ts, under 1 % with the hog, under 0.01 % at 1 ms.

Measure on a quiet machine only: the script prints the 1-minute load average
at its start and end and marks the run NOT COMPARABLE when it starts above
1.0 (on 2 cores the four processes of a graph need both; anything else
running changes every figure). The end figure is for the record: the
benchmark's own graphs and hog raise it to 3-5 by themselves. The JSON has
``comparable`` for it.

Baseline graph (4 processes, like the real one): a source publishes
JointState setpoints no more than a window ahead of the sink's
acknowledgement; two relays answer each with a JointState (as the drives do);
a sink subscribes to all three raw and acknowledges every 8 samples it holds
complete (as the analysis does). No simulation, no bag, no contour error, no
/clock: only rclpy and the middleware with the graph's flow control.

    python bench/graph_speed.py [--window N] [--repeat 3]

Each figure is the median of ``--repeat`` runs: on a 2-core machine four
processes share the cores with the middleware's threads, and single runs
scatter by +-30 %.

The last line is one JSON object with ``graph_samples_per_s``,
``baseline_samples_per_s``, ``ratio``, ``rtf_ts_1ms``, ``rtf_ts_paper``,
``per_node`` (the lockstep figures with ``--servo-process per-node``),
``realtime`` (per case: ``p99_s``, ``late_fraction``, ``p50_s``, ``max_s``)
and ``load_avg`` (the 1-minute load average before and after: the figures
of a shared machine are only comparable at the same load).
"""

from __future__ import annotations

import argparse
import json
import os
import random
import shutil
import signal
import subprocess
import sys
import tempfile
from pathlib import Path

from cnc_ros import contract as c

ROLE_CODE = r'''
import sys, time
import rclpy
from rclpy.context import Context
from sensor_msgs.msg import JointState
from std_msgs.msg import UInt64
from cnc_ros import contract as c
from cnc_ros.main import make_executor

role, n, window = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
ctx = Context(); rclpy.init(context=ctx)
node = rclpy.create_node("bench_" + role, context=ctx)
dq = c.data_qos(window)
state = {"done": False, "t0": None}
if role == "source":
    pub = node.create_publisher(JointState, c.TOPIC_SETPOINT, dq)
    acks = {"a": -1}  # as the interpolator: the sink's acknowledgement covers the relays
    nxt = [0]
    msg = JointState(); msg.name = ["x", "y"]
    def pump():
        lim = min(n - 1, min(acks.values()) + window)
        while nxt[0] <= lim:
            k = nxt[0]
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(k * 1000, 10**9)
            msg.position = [k * 1e-6, -k * 1e-6]; msg.velocity = [0.03, 0.0]
            pub.publish(msg); nxt[0] += 1
    def on_ack(m):
        acks["a"] = max(acks["a"], m.data); pump()
        if min(acks.values()) >= n - 1: state["done"] = True
    node.create_subscription(UInt64, c.TOPIC_ANALYSIS_ACK, on_ack, c.ack_qos())
    def start():
        if state["t0"] is None and pub.get_subscription_count() >= 3 and node.count_publishers(c.TOPIC_ANALYSIS_ACK) >= 1 \
                and all(node.count_publishers(c.feedback_topic(a)) >= 1 for a in ("x", "y")):
            state["t0"] = time.monotonic(); pump()
    node.create_timer(0.05, start)
elif role in ("x", "y"):
    i = 0 if role == "x" else 1
    pub = node.create_publisher(JointState, c.feedback_topic(role), dq)
    fb = JointState(); fb.name = [role, role + "_load"]
    def cb(m):
        fb.header.stamp = m.header.stamp
        p = m.position[i]
        fb.position = [p, p]; fb.velocity = [0.0, 0.0]; fb.effort = [0.0, 0.0]
        pub.publish(fb)
        k = (m.header.stamp.sec * 10**9 + m.header.stamp.nanosec) // 1000
        if k >= n - 1: state["done"] = True
    node.create_subscription(JointState, c.TOPIC_SETPOINT, cb, dq)
else:
    pub = node.create_publisher(UInt64, c.TOPIC_ANALYSIS_ACK, c.ack_qos())
    have = bytearray(n); upto = [0]; acked = [-1]
    def mk(bit):
        def cb(raw):
            from cnc_ros.cdr import parse_joint_state
            sec, nsec, *_ = parse_joint_state(raw)
            k = (sec * 10**9 + nsec) // 1000
            have[k] |= bit
            while upto[0] < n and have[upto[0]] == 7: upto[0] += 1
            if upto[0] - 1 - acked[0] >= c.ACK_EVERY or upto[0] == n:
                acked[0] = upto[0] - 1; pub.publish(UInt64(data=acked[0]))
            if upto[0] == n: state["done"] = True
        return cb
    node.create_subscription(JointState, c.TOPIC_SETPOINT, mk(1), dq, raw=True)
    node.create_subscription(JointState, c.feedback_topic("x"), mk(2), dq, raw=True)
    node.create_subscription(JointState, c.feedback_topic("y"), mk(4), dq, raw=True)
ex = make_executor(ctx); ex.add_node(node)
t_end = time.monotonic() + 300
while not state["done"] and time.monotonic() < t_end:
    ex.spin_once(timeout_sec=0.1)
if role == "source":
    print("ELAPSED", time.monotonic() - state["t0"], flush=True)
t_linger = time.monotonic() + 1.0
while time.monotonic() < t_linger:
    ex.spin_once(timeout_sec=0.05)
node.destroy_node(); rclpy.try_shutdown(context=ctx)
'''


def _env() -> dict:
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(random.Random(os.getpid()).randint(150, 200) % 102)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    return env


def baseline(n: int, window: int) -> float:
    env = _env()
    procs = [subprocess.Popen([sys.executable, "-c", ROLE_CODE, role, str(n), str(window)], env=env,
                              stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True, start_new_session=True)
             for role in ("sink", "x", "y", "source")]
    try:
        out, _ = procs[-1].communicate(timeout=600)
        for p in procs[:-1]:
            p.wait(timeout=30)
    finally:
        for p in procs:
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGKILL)
                p.wait()
    line = [ln for ln in out.splitlines() if ln.startswith("ELAPSED")]
    if not line:
        raise RuntimeError("baseline source printed no timing")
    return n / float(line[0].split()[1])


def run_sim(args: list[str]) -> dict:
    """The summary of one cnc-sim run."""
    tmp = Path(tempfile.mkdtemp(prefix="cnc-bench-"))
    out = tmp / "run"
    try:
        r = subprocess.run([sys.executable, "-m", "cnc_bringup.runner", "--out", str(out), "--no-plots", "--progress", "off",
                            "--max-late-fraction", "100", *args], capture_output=True, text=True, timeout=900, env=_env())
        if r.returncode != 0:
            raise RuntimeError(f"cnc-sim failed ({r.returncode}):\n{r.stderr[-2000:]}")
        return json.loads((out / "summary.json").read_text())
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def graph(args: list[str]) -> tuple[int, float, float]:
    """(samples, machine seconds, wall seconds of the samples) of one cnc-sim run."""
    s = run_sim(args)
    end = s["graph"]["program_end"]
    return s["sampling"]["n_samples"], end["machine_s"], end["wall_s"]


HOG_CODE = """
import os, sys, time
os.sched_setaffinity(0, {0})
t_end = time.monotonic() + float(sys.argv[1])
while time.monotonic() < t_end:
    pass
"""


def realtime(args: list[str], hog: bool = False) -> dict:
    """The latency report of one ``--mode realtime`` run (with a CPU hog on core 0)."""
    p = None
    if hog:
        p = subprocess.Popen([sys.executable, "-c", HOG_CODE, "120"], start_new_session=True)
    try:
        s = run_sim(["--mode", "realtime", *args])
    finally:
        if p is not None:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()
    lat = dict(s["latency"])
    drives = [d for d in (s.get("drive_latency") or {}).values() if d]
    if drives:  # the worse of the two drives, per figure
        for key in ("p50_s", "p99_s", "p99_9_s", "max_s", "late_fraction"):
            lat[f"drive_{key}"] = max(d[key] for d in drives)
    return lat


def main() -> dict:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--window", type=int, default=c.DEFAULT_WINDOW)
    ap.add_argument("--repeat", type=int, default=3, help="runs of each measurement; the median is reported")
    a = ap.parse_args()
    import statistics

    def median_run(extra):
        runs = [graph([*extra, "--window", str(a.window)]) for _ in range(a.repeat)]
        return sorted(runs, key=lambda r: r[2])[len(runs) // 2]  # the median wall time

    load0 = os.getloadavg()[0]
    print(f"load average (1 min) at the start: {load0:.2f} on {os.cpu_count()} cores", flush=True)
    n_paper, machine_paper, wall_paper = median_run([])  # the paper's Ts (377 us)
    n_1ms, machine_1ms, wall_1ms = median_run(["--ts-rule", "fixed", "--ts", "1"])
    # one process per node, for comparison (the default is the servo path in one process)
    _, _, wall_pn = median_run(["--servo-process", "per-node"])
    _, machine_1ms_pn, wall_1ms_pn = median_run(["--ts-rule", "fixed", "--ts", "1", "--servo-process", "per-node"])
    base = statistics.median(baseline(n_paper, a.window) for _ in range(a.repeat))
    g = n_paper / wall_paper
    g_pn = n_paper / wall_pn

    keys = ("p50_s", "p99_s", "p99_9_s", "max_s", "late_fraction")
    keys = (*keys, *(f"drive_{k}" for k in keys))

    def median_rt(extra, hog=False):
        reps = [realtime([*extra, "--window", str(a.window)], hog) for _ in range(a.repeat)]
        return {key: statistics.median(r[key] for r in reps) for key in keys if all(key in r for r in reps)}

    rt = {
        "ts_paper": median_rt([]),
        "ts_1ms": median_rt(["--ts-rule", "fixed", "--ts", "1"]),
        "ts_paper_cpu_hog": median_rt([], hog=True),
        "ts_paper_rt_off": median_rt(["--rt-priority", "off"]),
        "ts_paper_per_node": median_rt(["--servo-process", "per-node"]),
    }
    load1 = os.getloadavg()[0]
    comparable = load0 <= 1.0
    res = {
        "samples": n_paper,
        "graph_samples_per_s": g,
        "baseline_samples_per_s": base,
        "ratio": g / base,
        "rtf_ts_1ms": machine_1ms / wall_1ms,
        "rtf_ts_paper": machine_paper / wall_paper,
        "per_node": {
            "graph_samples_per_s": g_pn,
            "ratio": g_pn / base,
            "rtf_ts_paper": machine_paper / wall_pn,
            "rtf_ts_1ms": machine_1ms_pn / wall_1ms_pn,
        },
        "realtime": rt,
        "ts_paper_s": machine_paper / n_paper,
        "load_avg": [load0, load1],
        "comparable": comparable,
    }
    print(f"graph (cnc-sim, lockstep, 44 mm circle)  {g:10.0f} samples/s   ({n_paper} samples)")
    print(f"raw rclpy baseline (same msgs, 4 procs)  {base:10.0f} samples/s")
    print(f"ratio                                    {g / base:10.2f}        (goal >= 1.2)")
    print(f"real-time factor at Ts = 1 ms            {res['rtf_ts_1ms']:10.2f}        ({machine_1ms:.3f} s in {wall_1ms:.3f} s)")
    print(f"real-time factor at the paper's Ts       {res['rtf_ts_paper']:10.2f}        ({machine_paper:.3f} s in {wall_paper:.3f} s; goal >= 2.5)")
    pn = res["per_node"]
    print(f"per-node (lockstep, a process per node)  {g_pn:10.0f} samples/s   ratio {pn['ratio']:.2f}, real-time factor "
          f"{pn['rtf_ts_paper']:.2f} at the paper's Ts, {pn['rtf_ts_1ms']:.2f} at 1 ms")
    ts_paper_us = machine_paper / n_paper * 1e6
    ts_us = {"ts_paper": ts_paper_us, "ts_1ms": 1000.0, "ts_paper_cpu_hog": ts_paper_us, "ts_paper_rt_off": ts_paper_us,
             "ts_paper_per_node": ts_paper_us}
    for case, r in rt.items():
        print(f"realtime {case:<18} p50 {r['p50_s'] * 1e6:8.0f} us  p99 {r['p99_s'] * 1e6:8.0f} us "
              f"({r['p99_s'] * 1e6 / ts_us[case]:.2f} Ts)  max {r['max_s'] * 1e3:8.2f} ms  "
              f"late {r['late_fraction'] * 100:7.3f} %")
        if "drive_p99_s" in r:
            print(f"  {'drives (receive)':<25} p50 {r['drive_p50_s'] * 1e6:8.0f} us  p99 {r['drive_p99_s'] * 1e6:8.0f} us "
                  f"({r['drive_p99_s'] * 1e6 / ts_us[case]:.2f} Ts)  max {r['drive_max_s'] * 1e3:8.2f} ms  "
                  f"late {r['drive_late_fraction'] * 100:7.3f} %")
    print(f"load average (1 min): {load0:.2f} at the start, {load1:.2f} at the end")
    if not comparable:
        print("NOT COMPARABLE: the load average was above 1.0 at the start; measure again on a quiet machine")
    print(json.dumps(res))
    return res


if __name__ == "__main__":
    main()
