"""``cnc-study``: sweep one or two parameters over circle tests; the paper's study.

The sweep itself is :func:`cnc_analysis.simulation.sweep.run_study`; this
module reads the options, prints the tables and writes study.csv/study.png.
"""

from __future__ import annotations

import csv
import math
import sys
import warnings
from pathlib import Path

import numpy as np

from cnc_analysis.cli.option_checks import check_run_options
from cnc_analysis.io.outdir import check_out_dir, make_out_dir, write_failed
from cnc_analysis.model.machine import load_machine
from cnc_analysis.presentation.progress import progress
from cnc_analysis.presentation.study_plot import plot_study
from cnc_analysis.simulation.planner_study import PLANNER_SWEEP, plot_pareto, run_planner_study
from cnc_analysis.simulation.sweep import DEFAULT_PLOT_METRICS, METRICS, SWEEP_PARAMS, StudyResult, run_study
from cnc_axis_drive.params import CrossCouplingParams
from cnc_base import exits
from cnc_base.cli import ArgumentParser
from cnc_base.files import add_input_limit_argument, atomic_output, guard_stdout
from cnc_interp.drawing.options import add_dxf_arguments, dxf_options_from_args, is_dxf
from cnc_interp.planner.modes import MODES, REGISTRY, modes_help
from cnc_interp.rs274.reader import read_program
from cnc_interp.runspec import ProgramSource

_CSV_SETTINGS = ("ks_x_per_s", "ks_y_per_s", "kpy_over_kpx", "feed_mm_min", "ts_ms", "kcc", "min_damping", "status")


def write_csv(study: StudyResult, path: Path) -> None:
    """One row per configuration; lengths in micrometres (``_um`` columns)."""
    cols = list(study.names) + [c for c in _CSV_SETTINGS if c not in study.names]
    mcols = list(METRICS) + ["ellipse_orientation_deg", "saturated_samples", "fault"]
    with atomic_output(path, "table") as tmp, open(tmp, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(cols + [m[:-2] + "_um" if m.endswith("_m") else m for m in mcols])
        for r in study.rows:
            vals = [r.get(c, "") for c in cols]
            for m in mcols:
                v = r.get(m, "")
                vals.append(f"{v * 1e6:.4f}" if m.endswith("_m") and v != "" else v)
            w.writerow(vals)


def format_table(study: StudyResult, metrics=DEFAULT_PLOT_METRICS) -> str:
    head = "".join(f"{n:>13}" for n in study.names) + f"{'K_sx':>9}{'K_sy':>9}{'status':>14}"
    head += "".join(f"{METRICS[m][0].split(' [')[0][:14]:>16}" for m in metrics)
    lines = [head + "   [um]"]
    for r in study.rows:
        s = (
            "".join(f"{r[n]:13.5g}" for n in study.names)
            + f"{r['ks_x_per_s']:9.2f}{r['ks_y_per_s']:9.2f}{r['status']:>14}"
        )
        s += "".join(f"{r.get(m, math.nan) * 1e6:16.3f}" for m in metrics)
        lines.append(s + ("   <- best" if r is study.best else ""))
    return "\n".join(lines)


MAX_CONFIGS = 100_000  # configurations per study: about 4 min of the parallel sweep at the paper's 11,000 samples


def parse_sweep(text: str, allowed=SWEEP_PARAMS) -> tuple[str, list]:
    """``name=a:b:n`` (n values from a to b) or ``name=v1,v2,...``."""
    if "=" not in text:
        raise ValueError(f"--sweep wants name=start:stop:count or name=v1,v2,..., got {text!r}")
    name, spec = text.split("=", 1)
    name = name.strip()
    if name not in allowed:
        raise ValueError(f"unknown sweep parameter {name!r}; choose from {', '.join(allowed)}")
    try:
        if ":" in spec:
            a, b, count = spec.split(":")
            n = int(count)
            if n < 1:
                raise ValueError
            if n > MAX_CONFIGS:
                raise OverflowError
            vals = list(np.linspace(float(a), float(b), n))
        else:
            vals = [float(v) for v in spec.split(",") if v.strip()]
    except OverflowError:
        raise ValueError(
            f"--sweep {name}: {n:,} values; a study runs at most {MAX_CONFIGS:,} configurations "
            "(each a whole circle simulation); use fewer points or split the range"
        ) from None
    except ValueError:
        raise ValueError(f"cannot read sweep values {spec!r} for {name}") from None
    if not vals or not all(math.isfinite(v) for v in vals):
        raise ValueError(f"sweep values for {name} must be finite numbers, got {spec!r}")
    return name, [float(v) for v in vals]


# ----------------------------------------------------------------- the paper's study

PAPER_RATIOS = (1.0, 1.2, 1.5)
# Breaz et al., section 3 (simulation, Fig. 5 and 6): deviation between the
# reference and the actual trajectory, read off a detail of the plot. Not
# reported for 1.2 (only the cut parts, Fig. 9 and 10: 1.5 is the most accurate).
PAPER_REPORTED_UM = {1.0: (10.0, 27.0), 1.2: (None, None), 1.5: (7.0, 7.0)}


def paper_study(show_progress: bool | None = None) -> list[dict]:
    """The paper's experiment: 44 mm circle, F = 2000 mm/min, Ts by eq. (24),
    Kpy/Kpx in {1.0, 1.2, 1.5}, on the paper's identical axes and on the
    mismatched-axis machine. Rows with the figures and the paper's."""
    out = []
    for name in ("paper", "mismatched"):
        with progress(total=3, desc=f"sweep {name}", unit="cfg", enabled=show_progress) as bar:
            st = run_study(load_machine(name), {"kpy_ratio": list(PAPER_RATIOS)}, progress=bar.update)
        for r in st.rows:
            px, py = PAPER_REPORTED_UM[round(r["kpy_ratio"], 3)]
            out.append({"machine": name, **r, "paper_x_um": px, "paper_y_um": py, "best": r is st.best})
    return out


def format_paper_table(rows: list[dict]) -> str:
    def um(v):
        return f"{v * 1e6:8.1f}"

    def pp(v):
        return f"{v:8.0f}" if v is not None else f"{'-':>8}"

    lines = [
        "circle D44 mm CCW, F 2000 mm/min, Ts = BLU pi / F = 0.377 ms (eq. 24); steady part of the circle; um",
        f"{'machine':<11}{'Kpy/Kpx':>8}{'K_sx':>8}{'K_sy':>8}{'dev X':>8}{'dev Y':>8}{'paper X':>8}{'paper Y':>8}"
        f"{'max|e|':>8}{'G':>8}{'ellipse':>8}{'tilt':>7}{'r.loss':>8}{'FE X':>8}{'FE Y':>8}",
    ]
    for r in rows:
        lines.append(
            f"{r['machine']:<11}{r['kpy_ratio']:8.2f}{r['ks_x_per_s']:8.1f}{r['ks_y_per_s']:8.1f}"
            f"{um(r['deviation_x_axis_m'])}{um(r['deviation_y_axis_m'])}{pp(r['paper_x_um'])}{pp(r['paper_y_um'])}"
            f"{um(r['max_contour_error_m'])}{um(r['circular_deviation_m'])}{um(r['ellipse_amplitude_m'])}"
            f"{r['ellipse_orientation_deg']:7.0f}{um(r['radius_loss_m'])}"
            f"{um(r['max_following_error_x_m'])}{um(r['max_following_error_y_m'])}"
        )
    lines.append("dev X / dev Y: radial deviation where the circle crosses the X / Y axis (harmonic fit);")
    lines.append(
        "max|e|: largest |contour error|; G: circular deviation (ISO 230-4); ellipse: 2nd harmonic, tilt [deg];"
    )
    lines.append("r.loss: radius loss; FE X / FE Y: largest following error of each axis.")
    lines.append("paper X / Y: the paper's simulated figures (Fig. 5: Kpy = Kpx, Fig. 6: Kpy = 1.5 Kpx).")
    return "\n".join(lines)


# ----------------------------------------------------------------- command


def program_for_feed(args):
    """``feed -> Program`` of ``--program`` (a DXF drawing is converted at
    each swept feed; G-code keeps its own F words), or None."""
    if not args.program:
        return None

    opts = dxf_options_from_args(args)
    told = set()

    def make(feed_mm_min: float):
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            src = (
                ProgramSource.dxf(args.program, feed_mm_min, opts)
                if is_dxf(args.program)
                else ProgramSource.gcode(args.program)
            )
            prog = src.build()
        for w in caught:
            if str(w.message) not in told:
                told.add(str(w.message))
                print(f"cnc-study: warning: {w.message}", file=sys.stderr)
        return prog

    return make


@guard_stdout("cnc-study")
def main(argv=None) -> int:
    ap = ArgumentParser(
        prog="cnc-study",
        description="Sweep one or two parameters over circle tests "
        "(batch simulation, all cores); writes study.csv and study.png, names the best setting.",
    )
    add_input_limit_argument(ap)
    ap.add_argument(
        "--paper", action="store_true", help="reproduce the paper's study (Kpy/Kpx 1.0, 1.2, 1.5 on both presets)"
    )
    ap.add_argument(
        "--machine", default="mismatched", help="machine preset (paper, mismatched) or a parameter YAML file"
    )
    ap.add_argument(
        "--sweep",
        action="append",
        default=[],
        metavar="NAME=A:B:N|V1,V2,...",
        help=f"parameter and values (once or twice); names: {', '.join(SWEEP_PARAMS)}",
    )
    ap.add_argument(
        "--program",
        default=None,
        help="G-code file or DXF drawing (.dxf) with a full circle, whose "
        "largest circle is measured (default: the test circle of --diameter)",
    )
    ap.add_argument("--diameter", type=float, default=44.0, help="circle diameter [mm]")
    ap.add_argument("--feed", type=float, default=2000.0, help="feed F [mm/min] when not swept")
    ap.add_argument("--cw", action="store_true", help="clockwise circle")
    ap.add_argument("--ts", type=float, default=None, help="fixed sampling period [ms] (default: the paper rule)")
    ap.add_argument("--kcc", type=float, default=None, help="cross-coupling gain for every configuration")
    ap.add_argument("--objective", default="circular_deviation_m", choices=list(METRICS), help="figure to minimise")
    ap.add_argument("--out", type=Path, default=None, help="write study.csv and study.png into this directory")
    add_dxf_arguments(ap)
    g = ap.add_argument_group("planner trade-off on a part (docs/planner.md)")
    g.add_argument(
        "--part",
        type=Path,
        default=None,
        help="G-code part: sweep the planner's amax [mm/s^2], jmax [mm/s^3], blend_tol [mm], feed [mm/min] "
        "with --sweep; prints cycle time, contour error and overburn, the Pareto front",
    )
    planned = [m for m in MODES if REGISTRY[m].plans]
    g.add_argument(
        "--planner",
        default="blend",
        choices=planned,
        help="planner of the --part study (default blend): " + modes_help(planned),
    )
    args = ap.parse_args(argv)
    warnings.simplefilter("default")
    try:
        check_run_options(args)  # --diameter, --feed, --ts, --kcc in the units typed, before any work
        if args.out is not None:
            check_out_dir(args.out)  # before any work: a study never writes into an existing directory
        if args.part is not None:
            return planner_study_main(args)
        if args.paper:
            rows = paper_study()
            print(format_paper_table(rows))
            if args.out is not None:
                make_out_dir(args.out)
                with atomic_output(args.out / "paper_study.csv", "table") as tmp, open(tmp, "w", newline="") as fh:
                    keys = [
                        "machine",
                        "kpy_ratio",
                        "ks_x_per_s",
                        "ks_y_per_s",
                        *METRICS,
                        "ellipse_orientation_deg",
                        "paper_x_um",
                        "paper_y_um",
                    ]
                    w = csv.DictWriter(fh, keys, extrasaction="ignore")
                    w.writeheader()
                    w.writerows(rows)
                print(f"wrote {args.out / 'paper_study.csv'}")
            return 0
        if not args.sweep:
            args.sweep = ["kpy_ratio=1.0:2.0:21"]
        parsed = [parse_sweep(s) for s in args.sweep]
        sweeps = dict(parsed)
        if len(sweeps) < len(parsed):
            twice = sorted({n for n, _ in parsed if sum(m == n for m, _ in parsed) > 1})
            raise ValueError(
                f"--sweep {', '.join(twice)} given more than once; give each parameter once "
                "(values as a:b:n or v1,v2,...)"
            )
        cc = CrossCouplingParams(kcc=args.kcc) if args.kcc is not None else None
        n_cfg = math.prod(len(v) for v in sweeps.values())
        if n_cfg > MAX_CONFIGS:
            raise ValueError(
                f"--sweep: {' x '.join(f'{len(v):,}' for v in sweeps.values())} = {n_cfg:,} configurations; "
                f"a study runs at most {MAX_CONFIGS:,}; use fewer points"
            )
        with progress(total=n_cfg, desc="sweep", unit="cfg") as bar:
            study = run_study(
                load_machine(args.machine),
                sweeps,
                diameter_mm=args.diameter,
                feed_mm_min=args.feed,
                ccw=not args.cw,
                ts_rule="fixed" if args.ts else "paper",
                ts_s=args.ts * 1e-3 if args.ts else None,
                objective=args.objective,
                cross_coupling=cc,
                progress=bar.update,
                program_for_feed=program_for_feed(args),
            )
    except ValueError as exc:
        print(f"cnc-study: error: {exc}", file=sys.stderr)
        return exits.USAGE
    print(format_table(study))
    for r in study.rows:
        if r["status"] == "unstable":
            print(f"refused: {r['message']}")
        elif r["status"] in ("faulted", "no motion"):
            vals = ", ".join(f"{n} = {r[n]:g}" for n in study.names)
            print(f"not a result ({vals}): {r['message']}")
    print(study.best_text())
    if args.out is not None:
        try:
            make_out_dir(args.out)
        except ValueError as exc:
            print(f"cnc-study: error: {exc}", file=sys.stderr)
            return exits.USAGE
        try:
            write_csv(study, args.out / "study.csv")
            with atomic_output(args.out / "study.png", "plot") as tmp:
                plot_study(study).savefig(tmp, dpi=120, format="png")
        except OSError as exc:  # a full disk: what is written is complete, the rest absent
            return write_failed("cnc-study", exc, args.out)
        print(f"wrote {args.out / 'study.csv'} and {args.out / 'study.png'}")
    return 0


def planner_study_main(args) -> int:
    """``cnc-study --part FILE --sweep amax=...``: see
    :mod:`cnc_analysis.simulation.planner_study`."""

    if not args.sweep:
        raise ValueError("--part needs at least one --sweep of " + ", ".join(PLANNER_SWEEP))
    sweeps = dict(parse_sweep(s, PLANNER_SWEEP) for s in args.sweep)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        prog = read_program(args.part)
    machine = load_machine(args.machine)
    n_cfg = math.prod(len(v) for v in sweeps.values())
    with progress(total=n_cfg, desc="planner sweep", unit="cfg") as bar:
        rows = run_planner_study(machine, prog, args.planner, sweeps, ts_s=(args.ts or 1.0) * 1e-3, progress=bar.update)
    names = list(sweeps)
    head = "".join(f"{n + ' [' + PLANNER_SWEEP[n][0] + ']':>18}" for n in names)
    print(head + f"{'cycle [s]':>11}{'max |e| [um]':>14}{'worst corner [um]':>19}{'overburn':>10}  Pareto")
    for r in rows:
        print(
            "".join(f"{r[n]:18.5g}" for n in names) + f"{r['cycle_s']:11.3f}{r['max_contour_error_m'] * 1e6:14.1f}"
            f"{r['worst_corner_m'] * 1e6:19.1f}{r['worst_overburn']:10.2f}  {'*' if r['pareto'] else ''}"
        )
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        with atomic_output(args.out / "planner_study.csv", "table") as tmp, open(tmp, "w", newline="") as fh:
            w = csv.DictWriter(
                fh, names + ["cycle_s", "max_contour_error_m", "worst_corner_m", "worst_overburn", "pareto"]
            )
            w.writeheader()
            w.writerows(rows)
        with atomic_output(args.out / "planner_study.png", "plot") as tmp:
            plot_pareto(rows, names).savefig(tmp, dpi=120, format="png")
        print(f"wrote {args.out / 'planner_study.csv'} and {args.out / 'planner_study.png'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
