"""Realtime lateness with and without a live-view client (docs/performance.md).

Runs ``cnc-sim --mode realtime`` on a 20 mm circle at Ts = 1 ms, alternately
without ``--live`` and with ``--live 0`` and a Foxglove-protocol client
(tests/foxglove_client.py) subscribed to every live channel, ``--runs`` times
each, and prints the interpolator's latency figures of each run, the CPU
seconds of the analysis process and of all four nodes (CNC_PROFILE_DIR), and
their medians, then one JSON line. Loopback only; takes about a minute per pair.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from foxglove_client import FoxgloveClient  # noqa: E402

ARGS = ["--diameter", "20", "--feed", "3000", "--ts-rule", "fixed", "--ts", "1", "--settle", "0.05", "--mode",
        "realtime", "--no-plots", "--progress", "off", "--max-late-fraction", "100"]


def one(out: Path, live: bool) -> dict:
    cmd = [sys.executable, "-m", "cnc_bringup.runner", *ARGS, "--out", str(out)]
    if live:
        cmd += ["--live", "0", "--live-wait", "10"]
    prof = out.parent / (out.name + "-cpu")
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", CNC_PROFILE_DIR=str(prof))
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
                         start_new_session=True)
    n_msgs = 0
    if live:
        url = None
        while url is None:
            line = p.stdout.readline()
            if not line:
                raise SystemExit(p.stderr.read())
            m = re.search(r"live view on (ws://127\.0\.0\.1:\d+)", line)
            url = m.group(1) if m else None
        cl = FoxgloveClient(url)
        topics = {f"/cnc/live/{n}" for n in ("path", "scene", "samples", "diagnostics", "summary")}
        cl.wait_for_topics(topics)
        cl.subscribe(topics)
        while not cl.closed and p.poll() is None:
            cl.pump(0.5)
        n_msgs = len(cl.messages)
        cl.close()
    p.communicate(timeout=120)
    s = json.loads((out / "summary.json").read_text())
    lat = s["latency"]
    cpu = {f.name.split(".")[0]: json.loads(f.read_text())["cpu_s"] for f in prof.glob("*.cpu.json")}
    return {"analysis_cpu_s": cpu.get("analysis"), "graph_cpu_s": sum(cpu.values()),"live": live, "p50_us": lat["p50_s"] * 1e6, "p99_us": lat["p99_s"] * 1e6, "max_ms": lat["max_s"] * 1e3,
            "late_fraction": lat["late_fraction"], "live_messages": n_msgs,
            "gaps": s["gaps"]}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--runs", type=int, default=3)
    a = ap.parse_args()
    res = {False: [], True: []}
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(a.runs):
            for live in (False, True):
                r = one(Path(tmp) / f"r{i}{int(live)}", live)
                res[live].append(r)
                print(json.dumps(r), flush=True)
    load = os.getloadavg()
    out = {"load_avg_1_5_15": load, "time_utc": time.strftime("%Y-%m-%d %H:%M", time.gmtime())}
    for live in (False, True):
        key = "with_client" if live else "without_live"
        out[key] = {f: statistics.median(r[f] for r in res[live]) for f in ("p50_us", "p99_us", "max_ms", "late_fraction",
                                                                       "analysis_cpu_s", "graph_cpu_s")}
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
