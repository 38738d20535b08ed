"""Regenerate the README images in docs/images/ (see docs/plots.md).

    cd <repo> && PYTHONPATH=src/cnc_interp:src/cnc_axis_drive:src/cnc_analysis:src/cnc_bringup \
        .venv/bin/python docs/make_images.py

(after `make setup`: `.venv/bin/python docs/make_images.py`). It runs the main
job, the paper's 44 mm circle at F = 2000 mm/min with the default options of
`cnc-batch`, on the `paper` and on the `mismatched` machine, and draws the
trajectory detail and the magnified polar plot of each; for the mismatched
machine also the CW/CCW pair, where the ellipse flips its tilt; and the
sample drawing `laser_plate.dxf` cut on the paper machine (`LASER_PLATE`
below: its trajectory with the detail at the largest contour error, and the
contour error along the path).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from cnc_analysis.cli.run_args import add_run_arguments, machine_from_args, run_spec_from_args
from cnc_analysis.presentation import plots
from cnc_analysis.simulation.batch import simulate_spec

OUT = Path(__file__).resolve().parent / "images"
PROGRAMS = Path(__file__).resolve().parents[1] / "src" / "cnc_bringup" / "cnc_bringup" / "programs"
#: the README's DXF run: `cnc-batch --program laser_plate.dxf` with these options
LASER_PLATE = ["--program", str(PROGRAMS / "laser_plate.dxf"), "--layers", "CUT", "--kerf", "0.2",
               "--lead-in", "2", "--lead", "arc", "--lead-out", "1", "--ts-rule", "fixed", "--ts", "0.5"]
DPI = 80  # keeps each PNG well under 200 kB


def run(argv):
    """A batch run exactly as `cnc-batch ARGV` makes it."""
    ap = argparse.ArgumentParser()
    add_run_arguments(ap)
    args = ap.parse_args(argv)
    machine = machine_from_args(args)
    return simulate_spec(run_spec_from_args(args, machine.blu_m), machine)


def main() -> int:
    OUT.mkdir(parents=True, exist_ok=True)
    written = []
    for machine in ("paper", "mismatched"):
        res = run(["--machine", machine])
        written += plots.trajectory_plot(res, OUT, stem=f"{machine}_trajectory_detail", formats=("png",),
                                         dpi=DPI).paths.values()
        written += plots.polar_plot(res, OUT, stem=f"{machine}_polar", formats=("png",), dpi=DPI).paths.values()
    res = run(["--machine", "mismatched"])
    cw = run(["--machine", "mismatched", "--cw"])
    written += plots.polar_plot(res, OUT, pair=cw, stem="mismatched_polar_cw_ccw", formats=("png",),
                                dpi=DPI).paths.values()
    res = run(LASER_PLATE)
    written += plots.trajectory_plot(res, OUT, stem="laser_plate_trajectory", formats=("png",), dpi=DPI).paths.values()
    written += plots.contour_plot(res, OUT, stem="laser_plate_contour", formats=("png",), dpi=DPI).paths.values()
    for p in written:
        print(f"{p}  {p.stat().st_size / 1024:.0f} kB")
    return 0


if __name__ == "__main__":
    sys.exit(main())
