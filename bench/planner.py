"""Motion planner bench: cycle time against toppra's optimum on every shipped
program and on every LinuxCNC sample program that moves in XY
(/usr/share/linuxcnc/ncfiles, when installed), the LinuxCNC anchor on
laser_part.ngc, and the planning rate at 10^3 .. 10^6 blocks (it must stay
flat: the planner is linear in blocks).

    .venv/bin/python bench/planner.py [--quick] [--no-samples] [--only TEXT]

(a whole run takes about N minutes, see the README's benchmark row; --only
runs the programs whose name contains TEXT).

Prints tables and, as the last line, one JSON object.
"""

from __future__ import annotations

import argparse
import json
import math
import time
import warnings
from pathlib import Path

import numpy as np

from cnc_analysis.model.machine import load_machine
from cnc_interp.interpolation.interpolators import Interpolator
from cnc_interp.planner import PlannerConfig, plan
from cnc_interp.planner.reference import toppra_time_s
from cnc_interp.program.geometry import Line, Program
from cnc_interp.rs274.reader import GCodeError, read_gcode, read_program

ROOT = Path(__file__).resolve().parents[1]
PROGRAMS = sorted((ROOT / "src/cnc_bringup/cnc_bringup/programs").glob("*.ngc"))
NCFILES = Path("/usr/share/linuxcnc/ncfiles")
TOOLS = ROOT / "tests/gcode_samples/tools_inch.tbl"  # the rs274 oracle tests' reading of the samples
HAL = {"_hal[plasmac.cut-feed-rate]": 2000.0}
LINUXCNC = {"blend_p0.05_s": 24.121, "blend_p0.05_dev_mm": 0.0318, "as_is_s": 23.649}  # LinuxCNC 2.9, 1 ms


def read(path):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return read_program(path)


def linuxcnc_xy_samples():
    """``[(name, Program)]`` of every LinuxCNC sample the G-code reader runs,
    read as the rs274 oracle tests read them (native inch; the reader refuses
    every sample that moves other axes, tests/interp/test_rs274_oracle.py)."""
    out = []
    if not NCFILES.is_dir():
        return out
    for p in sorted(NCFILES.rglob("*.ngc")):
        name = str(p.relative_to(NCFILES))
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                prog = read_gcode(p, native_units="inch", tool_table=TOOLS,
                                  defines=HAL if name.startswith("plasmac/") else None).program
        except GCodeError:
            continue
        out.append((name, prog))
    return out


def zigzag(n: int) -> Program:
    """n lines of 0.5 .. 1.5 mm turning by 0 .. 60 degrees (a CAM-like polyline)."""
    rng = np.random.default_rng(1)
    ang = np.cumsum(rng.uniform(-math.pi / 3, math.pi / 3, n))
    step = rng.uniform(0.5e-3, 1.5e-3, n)
    pts = np.concatenate([[[0.0, 0.0]], np.cumsum(np.column_stack([step * np.cos(ang), step * np.sin(ang)]), 0)])
    pts = [tuple(p) for p in pts.tolist()]
    return Program(tuple(Line(pts[i], pts[i + 1], 0.1) for i in range(n)))


def distance_to_program(prog, pts):
    d = np.full(len(pts), np.inf)
    for sg in prog.segments:
        d = np.minimum(d, np.abs(sg.distance(pts)))
    return d


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="rates up to 10^5 blocks only")
    ap.add_argument("--no-samples", action="store_true", help="leave out LinuxCNC's sample programs (minutes of toppra)")
    ap.add_argument("--only", default=None, metavar="TEXT",
                    help="the toppra table for the programs whose name contains TEXT only (a subset)")
    args = ap.parse_args(argv)
    lim = load_machine("linuxcnc").limits
    out = {"toppra": [], "rates": [], "laser_part": {}}

    print("cycle time against toppra (LinuxCNC limits: 166.67 mm/s, 2000 mm/s^2)")
    print(f"{'program':48s} {'mode':11s} {'planner s':>10s} {'toppra s':>10s} {'ratio':>7s}")
    programs = [(p.name, read(p), 2e-4, 20) for p in PROGRAMS]
    if args.no_samples:
        print("(LinuxCNC samples left out: --no-samples)")
    else:
        samples = linuxcnc_xy_samples()
        if not samples:
            print(f"(LinuxCNC samples not installed: {NCFILES}; apt-get install linuxcnc-uspace)")
        # toppra converges from above as its grid shrinks: 0.2 mm and 20 points a piece as on the shipped
        # programs for the 23 small samples (under 100 blocks; plasmac/metric_wrench.ngc: 0.986 of a 1 mm
        # grid's time, 1.001 of a 0.2 mm one's); the large ones (3D_Chips.ngc: 4,680 blocks) on 1 mm, 5 a piece
        programs += [(f"linuxcnc/{name}", prog, *((2e-4, 20) if len(prog.segments) < 100 else (1e-3, 5)))
                     for name, prog in samples]
    if args.only:
        programs = [p for p in programs if args.only in p[0]]
        out["only"] = args.only
        print(f"(only the programs whose name contains {args.only!r}: {len(programs)})")
    t_table = time.perf_counter()
    for name, prog, step_m, min_points in programs:
        for mode in ("blend", "exact-stop"):
            pl = plan(prog, PlannerConfig(mode, lim))
            try:
                t_opt = toppra_time_s(pl, step_m=step_m, min_points=min_points)
            except RuntimeError as exc:  # toppra's LP found the grid infeasible somewhere
                print(f"{name:48s} {mode:11s} {pl.motion_time_s:10.3f}  toppra failed: {exc}", flush=True)
                out["toppra_failed"] = out.get("toppra_failed", []) + [f"{name} {mode}"]
                continue
            r = pl.motion_time_s / t_opt
            out["toppra"].append({"program": name, "mode": mode, "planner_s": pl.motion_time_s,
                                  "toppra_s": t_opt, "ratio": r, "toppra_step_mm": step_m * 1e3})
            print(f"{name:48s} {mode:11s} {pl.motion_time_s:10.3f} {t_opt:10.3f} {r:7.4f}", flush=True)
    out["toppra_table_s"] = time.perf_counter() - t_table
    worst = max(out["toppra"], key=lambda e: e["ratio"])
    out["toppra_worst_ratio"] = worst["ratio"]
    out["toppra_worst"] = f"{worst['program']} {worst['mode']}"
    print(f"worst ratio {worst['ratio']:.4f} ({worst['program']}, {worst['mode']}; acceptance <= 1.10, goal 1.05)\n")

    prog = read(ROOT / "src/cnc_bringup/cnc_bringup/programs/laser_part.ngc")
    print("laser_part.ngc at LinuxCNC's limits, Ts = 1 ms, no dwells (LinuxCNC 2.9: G64 P0.05 24.121 s, as is 23.649 s)")
    print(f"{'planner':26s} {'cycle s':>8s} {'max dev mm':>10s} {'plan ms':>8s} {'peak jerk m/s^3':>16s}")
    rows = [("none (paper, constant F)", None), ("exact-stop", PlannerConfig("exact-stop", lim)),
            ("blend P0.05", PlannerConfig("blend", lim, path_tol_m=5e-5)),
            ("blend P0.01", PlannerConfig("blend", lim, path_tol_m=1e-5)),
            ("blend P0.05 jmax 400", PlannerConfig("blend", lim.replace(jmax_m_s3=(400.0, 400.0)), path_tol_m=5e-5)),
            ("exact-stop jmax 400", PlannerConfig("exact-stop", lim.replace(jmax_m_s3=(400.0, 400.0)))),
            ("junction-deviation 0.01", PlannerConfig("junction-deviation", lim, path_tol_m=1e-5))]
    for name, cfg in rows:
        t0 = time.perf_counter()
        it = Interpolator(prog, 1_000_000, planner=cfg, settle_s=0.0)
        dt = time.perf_counter() - t0
        cyc = (it.n_samples - 1) * it.ts_s
        dev = float(np.max(distance_to_program(prog, it.pos_unquantised)))
        jerk = float(np.max(np.abs(np.diff(it.pos_unquantised, 3, axis=0)))) / it.ts_s ** 3
        out["laser_part"][name] = {"cycle_s": cyc, "max_dev_mm": dev * 1e3, "build_s": dt, "peak_jerk_m_s3": jerk}
        print(f"{name:26s} {cyc:8.3f} {dev * 1e3:10.4f} {dt * 1e3:8.1f} {jerk:16.4g}")
    out["laser_part"]["linuxcnc"] = LINUXCNC
    print()

    print("planning rate (blend, whole-program look-ahead), ratio to the rate at 10^3 blocks")
    sizes = [10 ** 3, 10 ** 4, 10 ** 5] + ([] if args.quick else [10 ** 6])
    base = None
    for n in sizes:
        prog = zigzag(n)
        cfg = PlannerConfig("blend", lim)
        t0 = time.perf_counter()
        pl = plan(prog, cfg)
        dt = time.perf_counter() - t0
        rate = n / dt
        base = base or rate
        out["rates"].append({"blocks": n, "plan_s": dt, "blocks_per_s": rate, "ratio_to_1e3": rate / base})
        print(f"{n:>8d} blocks  {dt:8.3f} s  {rate:10.0f} blocks/s  ratio {rate / base:5.2f}  ({pl.n_pieces} pieces)")
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
