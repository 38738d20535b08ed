"""The README's corner study of laser_part.ngc: planner none, exact-stop and
blend at two P values on the `linuxcnc` preset (Ts = 1 ms); prints the table
and writes docs/images/planner_energy.png and docs/images/planner_feed.png.

    .venv/bin/python docs/make_planner_study.py
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from cnc_analysis.metrics.contour import run_contour_error
from cnc_analysis.metrics.motion import motion_figures
from cnc_analysis.simulation.batch import simulate_interpolated
from cnc_analysis.model.machine import load_machine
from cnc_interp.rs274.reader import read_program
from cnc_interp.planner import PlannerConfig
from cnc_interp.runspec import InterpOptions

ROOT = Path(__file__).resolve().parents[1]


def main():
    m = load_machine("linuxcnc")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        prog = read_program(ROOT / "src/cnc_bringup/cnc_bringup/programs/laser_part.ngc")
    cases = [("none (paper)", None), ("exact-stop", PlannerConfig("exact-stop", m.limits)),
             ("blend P 0.01 mm", PlannerConfig("blend", m.limits, path_tol_m=1e-5)),
             ("blend P 0.05 mm", PlannerConfig("blend", m.limits, path_tol_m=5e-5))]
    fig = Figure(figsize=(8, 3.6), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    ffig = Figure(figsize=(8, 3.6), layout="constrained")
    FigureCanvasAgg(ffig)
    fax = ffig.add_subplot(1, 1, 1)
    print("| planner | cycle time [s] | max contour error [um] | worst corner: table from vertex [um] | worst energy per mm / nominal |")
    print("|---|---|---|---|---|")
    for name, cfg in cases:
        it = InterpOptions(ts_rule="fixed", ts_s=1e-3, planner=cfg).interpolator(prog, m.blu_m)
        r = simulate_interpolated(it, m)
        mf = motion_figures(r)
        ce = run_contour_error(r)[: r.n_program_samples]
        worst = max(mf["corners"], key=lambda c: c.actual_m)
        e = mf["energy"]
        print(f"| {name} | {mf['cycle_s']:.3f} | {np.nanmax(np.abs(ce)) * 1e6:.1f} | "
              f"{worst.actual_m * 1e6:.1f} (line {worst.line_no}) | {e['worst_ratio']:.2f} (line {e['worst_line']}) |")
        ax.plot(e["bin_centres_m"] * 1e3, e["ratio_to_nominal"], lw=0.8, drawstyle="steps-mid", label=name)
        f = mf["feed"]
        fax.plot(f["path_s_m"] * 1e3, f["achieved_m_s"] * 6e4, lw=0.7, label=name)
    ax.axhline(1.0, color="0.5", lw=0.8, ls="--")
    ax.set_xlabel("programmed path position [mm]")
    ax.set_ylabel("energy per mm / nominal S/F")
    ax.set_title("laser_part.ngc, linuxcnc preset, M3 constant power: energy per mm along the path", fontsize=9)
    ax.set_ylim(0, 4)
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    fax.set_xlabel("programmed path position [mm]")
    fax.set_ylabel("achieved feed [mm/min]")
    fax.set_title("laser_part.ngc, linuxcnc preset: achieved (table) feed along the path", fontsize=9)
    fax.legend(fontsize=7)
    fax.grid(alpha=0.3)
    out = ROOT / "docs" / "images"
    fig.savefig(out / "planner_energy.png", dpi=110)
    ffig.savefig(out / "planner_feed.png", dpi=110)
    print(f"wrote {out / 'planner_energy.png'} and {out / 'planner_feed.png'}")


if __name__ == "__main__":
    main()
