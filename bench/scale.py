"""Scaling: time and peak memory of cnc-batch and of the offline analysis
(cnc-analyze of a bag) against the run's size, to show linear growth.

- samples: the 44 mm circle at F = 2000 mm/min on the paper machine, Ts set so
  the run has 10^4, 10^5, 10^6 samples;
- segments: a closed contour of 10^3 .. 10^6 G-code moves (lines with an arc
  every seventh move), about one sample per move.

Each measurement runs in a fresh process (``python -c``) that reports its
own wall time and peak resident memory (``ru_maxrss``) and the resident
memory after its imports, so the figures are the command's own. The bytes
per sample (per segment) are the slope between the two largest sizes,
``(peak_b - peak_a) / (n_b - n_a)``; the "ratio" of each series is the time
per sample (segment) at the largest size over that at the smallest, measured
in this run (1 = linear growth); ``analyze_over_batch_*`` compares the offline
analysis with ``cnc-batch`` (the baseline, measured alongside) per sample at
the largest size, in time and in memory above the imports. The machine's
load average (1 min) is recorded before and after each series. The last line
is one JSON object.

``python bench/scale.py [--quick]`` (``--quick``: sizes up to 10^5 only).
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import tempfile
import textwrap
from pathlib import Path

CIRCLE_S = math.pi * 44.0 / 2000.0 * 60.0  # 4.147 s of machine time

CHILD = textwrap.dedent("""
    import json, resource, sys, time
    {imports}
    base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    t0 = time.perf_counter()
    rc = {call}
    wall = time.perf_counter() - t0
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    print(json.dumps({{"rc": rc, "wall_s": wall, "peak_bytes": peak, "base_bytes": base}}), file=sys.stderr)
""")


def child(imports: str, call: str, stdout_path: Path) -> dict:
    """Run ``call`` in a fresh interpreter; its figures from the last stderr line."""
    code = CHILD.format(imports=imports, call=call)
    with open(stdout_path, "w") as out:
        p = subprocess.run([sys.executable, "-c", code], stdout=out, stderr=subprocess.PIPE, text=True, timeout=3600)
    last = p.stderr.strip().splitlines()[-1] if p.stderr.strip() else ""
    try:
        r = json.loads(last)
    except ValueError:
        raise RuntimeError(f"child failed: {p.stderr[-2000:]}") from None
    if r["rc"] != 0:
        raise RuntimeError(f"child returned {r['rc']}: {p.stderr[-2000:]}")
    return r


def polygon_gcode(n_seg: int, radius_mm: float = 50.0, feed: float = 3000.0) -> str:
    lines = [f"G21 G90 G0 X{radius_mm:.6f} Y0", f"G1 F{feed:g}"]
    for i in range(1, n_seg + 1):
        a = 2 * math.pi * i / n_seg
        x, y = radius_mm * math.cos(a), radius_mm * math.sin(a)
        lines.append(f"G3 X{x:.6f} Y{y:.6f} R{radius_mm:.6f}" if i % 7 == 0 else f"G1 X{x:.6f} Y{y:.6f}")
    return "\n".join(lines) + "\nM2\n"


BATCH = "from cnc_analysis.cli.run_args import batch_main"
ANALYZE = "from cnc_analysis.cli.offline import analyze_main"


def series(tmp: Path, kind: str, sizes, args_of) -> list[dict]:
    rows = []
    for n in sizes:
        args = args_of(n)
        b = child(BATCH, f"batch_main({args!r})", tmp / f"{kind}{n}.batch.txt")
        out = tmp / f"{kind}{n}"
        w = child(BATCH, f"batch_main({args + ['--out', str(out), '--no-plots', '--bag']!r})", tmp / f"{kind}{n}.w.txt")
        a = child(ANALYZE, f"analyze_main([{str(out / 'bag')!r}])", tmp / f"{kind}{n}.analyze.txt")
        summ = json.loads((out / "summary.json").read_text())
        n_samples = summ["sampling"]["n_samples"]
        rows.append({"size": n, "samples": n_samples, "segments": summ["program"]["segments"],
                     "batch_s": b["wall_s"], "batch_peak_bytes": b["peak_bytes"], "batch_base_bytes": b["base_bytes"],
                     "analyze_s": a["wall_s"], "analyze_peak_bytes": a["peak_bytes"],
                     "analyze_base_bytes": a["base_bytes"], "bag_bytes": (out / "bag" / "bag.mcap").stat().st_size,
                     "bag_write_s": w["wall_s"]})
        print(f"  {kind} {n:>9,}: {n_samples:>9,} samples  batch {b['wall_s']:7.2f} s {b['peak_bytes'] / 1e6:8.1f} MB"
              f"   analyze {a['wall_s']:7.2f} s {a['peak_bytes'] / 1e6:8.1f} MB   bag {rows[-1]['bag_bytes'] / 1e6:8.1f} MB",
              flush=True)
    return rows


def slope(rows, key, per):
    a, b = rows[-2], rows[-1]
    return (b[key] - a[key]) / (b[per] - a[per])


def main(quick: bool = False) -> dict:
    sample_sizes = (10**4, 10**5) if quick else (10**4, 10**5, 10**6)
    seg_sizes = (10**3, 10**4, 10**5) if quick else (10**3, 10**4, 10**5, 10**6)
    with tempfile.TemporaryDirectory(prefix="cnc-scale-") as d:
        tmp = Path(d)
        load = {"start": os.getloadavg()[0]}
        print(f"load average {load['start']:.1f} on {os.cpu_count()} CPUs")
        print("samples: the 44 mm circle at 2000 mm/min, paper machine, Ts = 4.147 s / N")
        by_samples = series(tmp, "samples", sample_sizes, lambda n: [
            "--ts-rule", "fixed", "--ts", repr(CIRCLE_S / n * 1e3), "--settle", "0"])

        print("segments: a closed contour of N moves (R 50 mm, F 3000 mm/min), about one sample per move")

        def seg_args(n):
            p = tmp / f"poly{n}.ngc"
            p.write_text(polygon_gcode(n))
            seg_len_m = 2 * math.pi * 0.05 / n
            ts_ms = seg_len_m / (3000.0 / 60e3) * 1e3
            return ["--program", str(p), "--ts-rule", "fixed", "--ts", repr(ts_ms), "--settle", "0"]

        load["after_samples"] = os.getloadavg()[0]
        by_segments = series(tmp, "segments", seg_sizes, seg_args)
        load["end"] = os.getloadavg()[0]
    res = {
        "cpus": os.cpu_count(),
        "load_avg_1min": load,
        "samples": by_samples,
        "segments": by_segments,
        "batch_bytes_per_sample": slope(by_samples, "batch_peak_bytes", "samples"),
        "analyze_bytes_per_sample": slope(by_samples, "analyze_peak_bytes", "samples"),
        "bag_bytes_per_sample": slope(by_samples, "bag_bytes", "samples"),
        "batch_bytes_per_segment": slope(by_segments, "batch_peak_bytes", "segments"),
        "analyze_bytes_per_segment": slope(by_segments, "analyze_peak_bytes", "segments"),
        "batch_time_ratio_per_sample": (by_samples[-1]["batch_s"] / by_samples[-1]["samples"])
        / (by_samples[0]["batch_s"] / by_samples[0]["samples"]),
        "analyze_time_ratio_per_sample": (by_samples[-1]["analyze_s"] / by_samples[-1]["samples"])
        / (by_samples[0]["analyze_s"] / by_samples[0]["samples"]),
        "batch_time_ratio_per_segment": (by_segments[-1]["batch_s"] / by_segments[-1]["segments"])
        / (by_segments[0]["batch_s"] / by_segments[0]["segments"]),
        "analyze_time_ratio_per_segment": (by_segments[-1]["analyze_s"] / by_segments[-1]["segments"])
        / (by_segments[0]["analyze_s"] / by_segments[0]["segments"]),
    }
    # linearity without the start-up cost: the time per added unit over the last step against the one before
    for kind, rows, per in (("sample", by_samples, "samples"), ("segment", by_segments, "segments")):
        for cmd in ("batch", "analyze"):
            steps = [(b[f"{cmd}_s"] - a[f"{cmd}_s"]) / (b[per] - a[per]) for a, b in zip(rows, rows[1:])]
            res[f"{cmd}_s_per_{kind}_last_step"] = steps[-1]
            res[f"{cmd}_step_ratio_per_{kind}"] = steps[-1] / steps[-2] if len(steps) > 1 else None
    big = by_samples[-1]
    res["analyze_over_batch_time"] = big["analyze_s"] / big["batch_s"]
    res["analyze_over_batch_memory"] = (big["analyze_peak_bytes"] - big["analyze_base_bytes"]) \
        / (big["batch_peak_bytes"] - big["batch_base_bytes"])
    print()
    for k in ("batch_bytes_per_sample", "analyze_bytes_per_sample", "bag_bytes_per_sample",
              "batch_bytes_per_segment", "analyze_bytes_per_segment"):
        print(f"{k:<34}{res[k]:12.0f}")
    print("time per unit at the largest size over the smallest (1 = linear; the smallest carries start-up costs):")
    for k in ("batch_time_ratio_per_sample", "analyze_time_ratio_per_sample", "batch_time_ratio_per_segment",
              "analyze_time_ratio_per_segment"):
        print(f"{k:<34}{res[k]:12.3f}")
    print("time per added unit, last step over the step before (1 = linear, start-up excluded):")
    for k in ("batch_step_ratio_per_sample", "analyze_step_ratio_per_sample", "batch_step_ratio_per_segment",
              "analyze_step_ratio_per_segment"):
        print(f"{k:<34}" + ("         n/a" if res[k] is None else f"{res[k]:12.3f}"))
    print(f"cnc-analyze over cnc-batch at {big['samples']:,} samples: time {res['analyze_over_batch_time']:.2f}, "
          f"memory above the imports {res['analyze_over_batch_memory']:.2f}")
    print(f"load average (1 min): {load['start']:.1f} at the start, {load['after_samples']:.1f} after the samples, "
          f"{load['end']:.1f} at the end, on {os.cpu_count()} CPUs")
    return res


if __name__ == "__main__":
    print(json.dumps(main(quick="--quick" in sys.argv[1:])))
