"""Scaling: time and peak memory of cnc-batch and of the offline analysis
(cnc-analyze of a bag) against the run's size, to show linear growth.

- samples: the 44 mm circle at F = 2000 mm/min on the paper machine, Ts set so
  the run has 10^4, 10^5, 10^6 samples;
- segments: a spiral of 10^3 .. 10^6 G-code moves of 0.5 mm each (a CAM
  chord; lines with an arc every seventh move), one sample per move (Ts =
  10.2 ms at F = 3000 mm/min): the program grows, not its density. (The
  contour error looks at the segments within the servo lag, 1.25 (4 F / K_s
  + 10 BLU) = 2.4 mm of path on the paper machine, so its work per sample is
  about that over the segment length: 5 here at any size, while a fixed
  contour cut into ever finer segments costs more per sample, see
  docs/reliability.md.)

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

``python bench/scale.py [--quick] [--only samples|segments]`` (``--quick``:
sizes up to 10^5 only; ``--only``: one series).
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


def spiral_gcode(n_seg: int, chord_mm: float = 0.5, feed: float = 3000.0, r0_mm: float = 5.0,
                 pitch_mm: float = 2.0) -> str:
    """An Archimedean spiral ``r = r0 + b theta`` (``b = pitch / 2 pi``) cut in
    ``n_seg`` moves whose ends are ``chord_mm`` apart along it (arc length
    ``r0 theta + b theta^2 / 2``); every seventh move a G3 arc of the
    radius at its end point."""
    b = pitch_mm / (2 * math.pi)
    lines = [f"G21 G90 G0 X{r0_mm:.6f} Y0", f"G1 F{feed:g}"]
    for i in range(1, n_seg + 1):
        th = (-r0_mm + math.sqrt(r0_mm * r0_mm + 2 * b * chord_mm * i)) / b
        r = r0_mm + b * th
        x, y = r * math.cos(th), r * math.sin(th)
        lines.append(f"G3 X{x:.6f} Y{y:.6f} R{r:.6f}" if i % 7 == 0 else f"G1 X{x:.6f} Y{y:.6f}")
    return "\n".join(lines) + "\nM2\n"


BATCH = "from cnc_analysis.cli.batch import batch_main"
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


def main(quick: bool = False, only: str | None = None) -> dict:
    sample_sizes = () if only == "segments" else (10**4, 10**5) if quick else (10**4, 10**5, 10**6)
    seg_sizes = () if only == "samples" else (10**3, 10**4, 10**5) if quick else (10**3, 10**4, 10**5, 10**6)
    with tempfile.TemporaryDirectory(prefix="cnc-scale-") as d:
        tmp = Path(d)
        load = {"start": os.getloadavg()[0]}
        print(f"load average {load['start']:.1f} on {os.cpu_count()} CPUs")
        print("samples: the 44 mm circle at 2000 mm/min, paper machine, Ts = 4.147 s / N")
        by_samples = series(tmp, "samples", sample_sizes, lambda n: [
            "--ts-rule", "fixed", "--ts", repr(CIRCLE_S / n * 1e3), "--settle", "0"])

        print("segments: a spiral of N moves of 0.5 mm (F 3000 mm/min, Ts 10.2 ms), one sample per move")

        def seg_args(n):
            p = tmp / f"spiral{n}.ngc"
            p.write_text(spiral_gcode(n))
            ts_ms = 0.51 / (3000.0 / 60.0) * 1e3  # one sample per move: ceil(0.5001 mm / 0.51 mm)
            return ["--program", str(p), "--ts-rule", "fixed", "--ts", repr(ts_ms), "--settle", "0"]

        load["after_samples"] = os.getloadavg()[0]
        by_segments = series(tmp, "segments", seg_sizes, seg_args)
        load["end"] = os.getloadavg()[0]
    res = {"cpus": os.cpu_count(), "load_avg_1min": load, "samples": by_samples, "segments": by_segments}
    for kind, rows, per in (("sample", by_samples, "samples"), ("segment", by_segments, "segments")):
        if len(rows) < 2:
            continue
        keys = ("batch_peak_bytes", "analyze_peak_bytes") + (("bag_bytes",) if kind == "sample" else ())
        for key in keys:
            res[f"{key.split('_')[0]}_bytes_per_{kind}"] = slope(rows, key, per)
        for cmd in ("batch", "analyze"):
            res[f"{cmd}_time_ratio_per_{kind}"] = (rows[-1][f"{cmd}_s"] / rows[-1][per]) / (rows[0][f"{cmd}_s"] / rows[0][per])
            # linearity without the start-up cost: the time per added unit over the last step against the one before
            steps = [(y[f"{cmd}_s"] - x[f"{cmd}_s"]) / (y[per] - x[per]) for x, y in zip(rows, rows[1:])]
            res[f"{cmd}_s_per_{kind}_last_step"] = steps[-1]
            res[f"{cmd}_step_ratio_per_{kind}"] = steps[-1] / steps[-2] if len(steps) > 1 else None
    print()
    for k, v in res.items():
        if "bytes_per" in k:
            print(f"{k:<34}{v:12.0f}")
    print("time per unit at the largest size over the smallest (1 = linear; the smallest carries start-up costs),")
    print("and per added unit over the last step against the step before (1 = linear, start-up excluded):")
    for k, v in res.items():
        if "_ratio_per_" in k:
            print(f"{k:<34}" + ("         n/a" if v is None else f"{v:12.3f}"))
    if by_samples:
        big = by_samples[-1]
        res["analyze_over_batch_time"] = big["analyze_s"] / big["batch_s"]
        res["analyze_over_batch_memory"] = (big["analyze_peak_bytes"] - big["analyze_base_bytes"]) \
            / (big["batch_peak_bytes"] - big["batch_base_bytes"])
        print(f"cnc-analyze over cnc-batch at {big['samples']:,} samples: time {res['analyze_over_batch_time']:.2f}, "
              f"memory above the imports {res['analyze_over_batch_memory']:.2f}")
    print(f"load average (1 min): {load['start']:.1f} at the start, {load['after_samples']:.1f} after the samples, "
          f"{load['end']:.1f} at the end, on {os.cpu_count()} CPUs")
    return res


if __name__ == "__main__":
    argv = sys.argv[1:]
    only = argv[argv.index("--only") + 1] if "--only" in argv else None
    if only not in (None, "samples", "segments"):
        sys.exit("bench/scale.py: --only takes samples or segments")
    print(json.dumps(main(quick="--quick" in argv, only=only)))
