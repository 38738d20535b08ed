"""G-code reading speed: blocks per second of ``cnc_interp.rs274.reader.parse_gcode``
on CAM-like programs of 10^4, 10^5 and 10^6 blocks (lines and arcs with F
and S words, as a laser post writes them), against a baseline run in the
same process: a bare regex tokenizer over the same text (the least any
reader must do). Linear time shows as a constant per-block cost: the
``linearity`` figure is (time per block at 10^6) / (time per block at 10^4).
Times are CPU times of this process (``time.process_time``), which a loaded
machine disturbs far less than wall-clock time (also printed).

Prints one line per size; the last line is one JSON object.
"""

from __future__ import annotations

import json
import math
import re
import time

from cnc_interp.rs274.reader import parse_gcode

SIZES = tuple(int(s) for s in __import__("os").environ.get("GCODE_BENCH_SIZES", "10000,100000,1000000").split(","))
_TOKEN = re.compile(r"([A-Z])([+-]?(?:\d+\.?\d*|\.\d+))")


def program(n_blocks: int) -> str:
    """``n_blocks`` lines: a polygon approximating circles, with an arc every 8th block."""
    out = ["G21 G90 G17", "G64 P0.01 Q0.01", "M4 S600", "F1800"]
    r = 20.0
    px = py = 0.0  # the previous point (the centre of each arc's I J)
    for k in range(n_blocks - 5):
        a = 2 * math.pi * (k % 720) / 720
        x, y = r * math.cos(a), r * math.sin(a)
        if k % 8 == 7:
            out.append(f"G3 X{x:.4f} Y{y:.4f} I{-px:.4f} J{-py:.4f}")
        else:
            out.append(f"G1 X{x:.4f} Y{y:.4f} S{600 + k % 50}")
        px, py = x, y
    out.append("M2")
    return "\n".join(out) + "\n"


def baseline(text: str) -> int:
    n = 0
    for line in text.splitlines():
        for m in _TOKEN.finditer(line):
            float(m.group(2))
            n += 1
    return n


def main() -> dict:
    rows = []
    for n in SIZES:
        text = program(n)
        w0, t0 = time.perf_counter(), time.process_time()
        parsed = parse_gcode(text, "bench.ngc")
        t_read, w_read = time.process_time() - t0, time.perf_counter() - w0
        t0 = time.process_time()
        baseline(text)
        t_base = time.process_time() - t0
        row = {"blocks": n, "segments": len(parsed.program.segments), "read_cpu_s": round(t_read, 3),
               "read_wall_s": round(w_read, 3), "blocks_per_s": round(n / t_read), "baseline_cpu_s": round(t_base, 3),
               "ratio_to_baseline": round(t_read / t_base, 1)}
        rows.append(row)
        print(f"{n:>9} blocks: read {t_read:7.2f} s CPU ({w_read:.2f} s wall, {n / t_read:,.0f} blocks/s), "
              f"bare tokenizer {t_base:6.2f} s, ratio {t_read / t_base:.1f}")
    lin = (rows[-1]["read_cpu_s"] / rows[-1]["blocks"]) / (rows[0]["read_cpu_s"] / rows[0]["blocks"])
    result = {"bench": "gcode_read", "sizes": rows, "linearity": round(lin, 2)}
    print(json.dumps(result))
    return result


if __name__ == "__main__":
    main()
