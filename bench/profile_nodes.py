"""Profile each node of a cnc-sim run per sample.

Runs one graph (default: the paper's 44 mm circle at the paper's Ts, lockstep)
with ``CNC_PROFILE_DIR`` set, so every node writes its CPU time (all its
threads) when it ends, and prints the CPU microseconds per sample of each
node. With ``--cprofile`` the executor threads run under cProfile (which
slows them: use it for the split, not the totals) and the top functions of
each node are printed by their own time per sample; with ``--cpu`` as well,
timed by the thread's CPU clock instead of the wall clock.

    python bench/profile_nodes.py [--cprofile [--cpu]] [--top 12] [-- cnc-sim options]

The last line is one JSON object: per node ``cpu_us_per_sample`` (and the
run's samples, wall time and load average).
"""

from __future__ import annotations

import argparse
import json
import os
import pstats
import random
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np


def profile(extra: list[str], cprofile: str) -> tuple[dict, dict, Path]:
    tmp = Path(tempfile.mkdtemp(prefix="cnc-profile-"))
    prof_dir = tmp / "profile"
    env = dict(os.environ, CNC_PROFILE_DIR=str(prof_dir), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               ROS_DOMAIN_ID=str(random.Random(os.getpid()).randint(150, 200) % 102))
    if cprofile:
        env["CNC_PROFILE"] = cprofile
    r = subprocess.run([sys.executable, "-m", "cnc_bringup.runner", "--out", str(tmp / "run"), "--no-plots",
                        "--progress", "off", *extra], capture_output=True, text=True, timeout=900, env=env)
    if r.returncode != 0:
        raise RuntimeError(f"cnc-sim failed ({r.returncode}):\n{r.stderr[-2000:]}")
    summary = json.loads((tmp / "run" / "summary.json").read_text())
    cpu = {json.loads(p.read_text())["node"]: json.loads(p.read_text()) for p in sorted(prof_dir.glob("*.cpu.json"))}
    return summary, cpu, tmp


def top_functions(pstats_path: Path, n_samples: int, top: int) -> list[tuple[float, float, str]]:
    """(own us per sample, cumulative us per sample, function) of the costliest functions."""
    st = pstats.Stats(str(pstats_path))
    rows = []
    for (file, line, fn), (_cc, _nc, tt, ct, _callers) in st.stats.items():
        where = f"{Path(file).name}:{line}({fn})" if file != "~" else fn
        rows.append((tt / n_samples * 1e6, ct / n_samples * 1e6, where))
    rows.sort(reverse=True)
    return rows[:top]


def main() -> dict:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cprofile", action="store_true", help="also run the executors under cProfile and list functions")
    ap.add_argument("--cpu", action="store_true",
                    help="with --cprofile: time the functions by the thread's CPU clock, not the wall clock")
    ap.add_argument("--top", type=int, default=12, help="functions listed per node (with --cprofile)")
    ap.add_argument("rest", nargs=argparse.REMAINDER, help="cnc-sim options after --")
    a = ap.parse_args()
    extra = [x for x in a.rest if x != "--"]
    load = os.getloadavg()
    mode = ("cprofile-cpu" if a.cpu else "cprofile") if a.cprofile else ""
    summary, cpu, tmp = profile(extra, mode)
    try:
        n = summary["sampling"]["n_samples"]
        end = summary["graph"]["program_end"]
        print(f"{n} samples, {end['machine_s']:.3f} s of machine time streamed in {end['wall_s']:.3f} s "
              f"({summary['sampling'].get('mode')}); load average {load[0]:.2f}")
        res = {"samples": n, "wall_s": end["wall_s"], "load_avg_1min": load[0], "nodes": {}}
        t0 = end.get("t0_monotonic_s")
        for name, d in cpu.items():
            tr = np.array(d["trace_monotonic_cpu_s"])
            if t0 is not None:
                # CPU spent while the samples streamed (start-up, JIT, summary excluded)
                c_a, c_b = np.interp([t0, t0 + end["wall_s"]], tr[:, 0], tr[:, 1])
                stream = float(c_b - c_a)
            else:  # an older interpolator: the whole process
                stream = d["cpu_s"]
            us = stream / n * 1e6
            res["nodes"][name] = {"cpu_us_per_sample": us, "stream_cpu_s": stream, "cpu_s": d["cpu_s"],
                                  "wall_s": d["wall_s"], "core_fraction": stream / end["wall_s"]}
            print(f"  {name:<14} {us:8.1f} us CPU per sample while streaming ({stream:.2f} s CPU, "
                  f"{100 * stream / end['wall_s']:.0f} % of a core; process total {d['cpu_s']:.2f} s)")
            for thread, t_s in (d.get("threads_cpu_s") or {}).items():
                if t_s is not None:  # a thread's CPU over the whole run (it streams for most of it)
                    res["nodes"][name].setdefault("threads_cpu_us_per_sample", {})[thread] = t_s / n * 1e6
                    print(f"  {'':<14} of which thread {thread}: {t_s / n * 1e6:.1f} us per sample (whole run)")
        if a.cprofile:
            for p in sorted((tmp / "profile").glob("*.pstats")):
                print(f"\n{p.stem}: own time per sample [us], cumulative [us], function")
                for own, cum, where in top_functions(p, n, a.top):
                    print(f"  {own:8.2f} {cum:9.2f}  {where}")
        print(json.dumps(res))
        return res
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
