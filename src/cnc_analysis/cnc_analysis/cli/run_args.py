"""``cnc-batch``: the batch simulation of a program on a machine preset,
without ROS; prints the summary table (and writes summary.json with --out)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from cnc_interp.ros.contract import json_default
from cnc_interp.geometry import circle_program
from cnc_interp.interpolators import SCHEMES, TS_RULES


def add_run_arguments(ap: argparse.ArgumentParser) -> None:
    """Options shared by cnc-batch and cnc-sim."""
    ap.add_argument("--machine", default="paper", help="machine preset name (paper, mismatched) or a parameter YAML file")
    ap.add_argument("--program", default=None, help="G-code file (default: the circle given by --diameter)")
    ap.add_argument("--diameter", type=float, default=44.0, help="test circle diameter [mm] (default 44)")
    ap.add_argument("--cw", action="store_true", help="run the test circle clockwise (default CCW)")
    ap.add_argument("--feed", type=float, default=2000.0, help="feed F [mm/min] (default 2000)")
    ap.add_argument("--ts-rule", choices=TS_RULES, default="paper", help="sampling-period rule (default paper: Ts = BLU pi / F)")
    ap.add_argument("--ts", type=float, default=None, help="sampling period [ms] for --ts-rule fixed")
    ap.add_argument("--chord-tol", type=float, default=1.0, help="chord error tolerance [um] for --ts-rule chord")
    ap.add_argument("--scheme", choices=SCHEMES, default="exact", help="circular interpolation scheme")
    ap.add_argument("--no-quantize", action="store_true", help="do not quantise setpoints to BLU words")
    ap.add_argument("--accel", type=float, default=None, help="trapezoidal ramps with this acceleration [mm/s^2] (default off)")
    ap.add_argument("--settle", type=float, default=0.1, help="hold the end point this long [s] after the program")
    ap.add_argument("--kpy-ratio", type=float, default=None, help="set Kpy = ratio * Kpx")
    ap.add_argument("--kcc", type=float, default=0.0,
                    help="cross-coupled contour control gain (Koren), 0 = off; corrections from the encoders of sample k-1")


def cross_coupling_from_args(args):
    """The cross-coupling parameters of ``--kcc``, or None when off."""
    if not args.kcc:
        return None
    from cnc_axis_drive.cross_coupling import CrossCouplingParams

    try:
        return CrossCouplingParams(kcc=args.kcc, delay_samples=1)
    except ValueError as exc:
        raise ValueError(f"--kcc: {exc}") from None


def program_from_args(args):
    if args.program:
        import warnings

        from cnc_interp.gcode import read_program

        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            prog = read_program(args.program, default_feed_mm_min=args.feed)
        for w in caught:
            print(f"warning: {w.message}", file=sys.stderr)
        return prog
    return circle_program(args.diameter, args.feed, ccw=not args.cw)


def machine_from_args(args):
    from cnc_analysis.simulation.machine import load_machine

    m = load_machine(args.machine)
    if args.kpy_ratio is not None:
        if not args.kpy_ratio > 0:
            raise ValueError(f"--kpy-ratio must be > 0, got {args.kpy_ratio}")
        m = m.replace_axis("y", kp_bit_per_m=m.x.kp_bit_per_m * args.kpy_ratio)
    return m


def interp_options(args) -> dict:
    return dict(
        ts_rule=args.ts_rule,
        ts_s=None if args.ts is None else args.ts * 1e-3,
        chord_tol_m=args.chord_tol * 1e-6,
        scheme=args.scheme,
        quantize_setpoints=not args.no_quantize,
        accel_m_s2=None if args.accel is None else args.accel * 1e-3,
        settle_s=args.settle,
    )


def batch_main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="cnc-batch", description=__doc__)
    add_run_arguments(ap)
    ap.add_argument("--out", type=Path, default=None,
                    help="write summary.json, plots/ (PNG, SVG) and report.html into this new directory")
    ap.add_argument("--no-plots", action="store_true", help="with --out, write summary.json only (no plots, no report)")
    ap.add_argument("--bag", action="store_true",
                    help="with --out, also write the run as the bag its graph run records (DIR/bag, for cnc-analyze, "
                         "cnc-replay, ros2 bag, Foxglove)")
    args = ap.parse_args(argv)
    from cnc_analysis.simulation.batch import simulate
    from cnc_analysis.metrics.summary import format_summary, summarize

    try:
        if args.out is not None and args.out.exists():
            raise ValueError(f"output directory {args.out} already exists; not overwriting it")
        if args.bag and args.out is None:
            raise ValueError("--bag needs --out DIR (the bag goes to DIR/bag)")
        prog = program_from_args(args)
        machine = machine_from_args(args)
        result = simulate(prog, machine, cross_coupling=cross_coupling_from_args(args), **interp_options(args))
    except ValueError as exc:
        print(f"cnc-batch: error: {exc}", file=sys.stderr)
        return 2
    s = summarize(result)
    print(format_summary(s))
    if args.out is not None:
        args.out.mkdir(parents=True)
        (args.out / "summary.json").write_text(json.dumps(s, indent=2, default=json_default))
        print(f"\nwrote {args.out / 'summary.json'}")
        if args.bag:
            from cnc_analysis.io.bag_writer import write_result_bag

            bag = write_result_bag(result, run_info_from_args(args, machine), args.out / "bag")
            print(f"wrote {bag}")
        if not args.no_plots:
            from cnc_analysis.presentation.report import write_run_artifacts

            art = write_run_artifacts(result, s, args.out)
            print(f"wrote {len(art['plots'])} plots into {args.out / 'plots'} and {art['report']}")
    return 0


def run_info_from_args(args, machine, mode: str = "batch") -> dict:
    """The run_info (:func:`cnc_interp.runspec.make_run_info`) of the options' run."""
    import warnings

    from cnc_interp.runspec import circle_spec, gcode_spec, make_run_info

    spec = gcode_spec(args.program, default_feed_mm_min=args.feed) if args.program else \
        circle_spec(args.diameter, args.feed, ccw=not args.cw)
    o = interp_options(args)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # given once already, when the program was read
        info, _ = make_run_info(spec, blu_m=machine.blu_m, ts_rule=o["ts_rule"], ts_s=o["ts_s"],
                                chord_tol_m=o["chord_tol_m"], scheme=o["scheme"],
                                quantize_setpoints=o["quantize_setpoints"], accel_m_s2=o["accel_m_s2"],
                                settle_s=o["settle_s"], mode=mode)
    return info


if __name__ == "__main__":
    sys.exit(batch_main())
