"""``cnc-batch``: the batch simulation of a program on a machine preset,
without ROS; prints the summary table (and writes summary.json with --out)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from cnc_analysis.cli.option_checks import check_run_options
from cnc_analysis.cli.run_args import (
    add_run_arguments,
    cross_coupling_from_args,
    fail,
    machine_from_args,
    run_spec_from_args,
    warnings_as_lines,
)
from cnc_analysis.io.bag_writer import write_result_bag
from cnc_analysis.io.outdir import make_new_dir, refuse_existing, write_failed
from cnc_analysis.metrics.sanity import fault_problem, motion_problem
from cnc_analysis.metrics.summary import format_summary, summarize
from cnc_analysis.simulation.batch import simulate_spec
from cnc_base import exits
from cnc_base.cli import ArgumentParser
from cnc_base.files import add_input_limit_argument, guard_stdout, write_atomic
from cnc_base.jsonfmt import json_default
from cnc_base.timing import BATCH


def write_outputs(args, spec, result, s) -> None:
    """cnc-batch's files in ``args.out``, each complete or absent."""
    write_atomic(args.out / "summary.json", json.dumps(s.to_dict(), indent=2, default=json_default), "summary")
    print(f"\nwrote {args.out / 'summary.json'}")
    if args.bag:
        # brought up to date once a second of machine time, as the recording node does: a write
        # error (a full disk) keeps what was checkpointed, a readable prefix
        every = max(1, round(1e9 / float(result.ts_ns)))
        bag = write_result_bag(result, spec.replace(mode=BATCH), args.out / "bag", checkpoint_every=every)
        print(f"wrote {bag}")
    if not args.no_plots:
        from cnc_analysis.presentation.report import write_run_artifacts  # keeps matplotlib out of this import

        art = write_run_artifacts(result, s, args.out)
        print(f"wrote {len(art['plots'])} plots into {args.out / 'plots'} and {art['report']}")


@guard_stdout("cnc-batch")
def batch_main(argv=None) -> int:
    ap = ArgumentParser(prog="cnc-batch", description=__doc__)
    add_input_limit_argument(ap)
    add_run_arguments(ap)
    ap.add_argument(
        "--out",
        type=Path,
        default=None,
        help="write summary.json, plots/ (PNG, SVG) and report.html into this new directory",
    )
    ap.add_argument("--no-plots", action="store_true", help="with --out, write summary.json only (no plots, no report)")
    ap.add_argument(
        "--bag",
        action="store_true",
        help="with --out, also write the run as the bag its graph run records (DIR/bag, for cnc-analyze, "
        "cnc-replay, ros2 bag, Foxglove)",
    )
    args = ap.parse_args(argv)
    try:
        check_run_options(args)
        refuse_existing(args.out)
        if args.bag and args.out is None:
            raise ValueError("--bag needs --out DIR (the bag goes to DIR/bag)")
        machine = machine_from_args(args)
        with warnings_as_lines("cnc-batch"):  # the G-code reader's and the stability check's (badly damped)
            spec = run_spec_from_args(args, machine.blu_m, machine)
            result = simulate_spec(spec, machine, cross_coupling=cross_coupling_from_args(args, machine))
    except ValueError as exc:
        return fail("cnc-batch", exc)
    s = summarize(result)
    print(format_summary(s))
    fault, still = fault_problem(result), motion_problem(result)
    if fault:
        print(f"cnc-batch: warning: {fault}", file=sys.stderr)
    if args.out is not None:
        try:
            make_new_dir(args.out)
        except ValueError as exc:
            return fail("cnc-batch", exc)
        try:
            write_outputs(args, spec, result, s)
        except OSError as exc:  # a full disk: what is written is complete, the rest absent
            return write_failed("cnc-batch", exc, args.out)
    if still:
        print(f"cnc-batch: error: {still}", file=sys.stderr)
        return exits.NO_MOTION
    return 0


if __name__ == "__main__":
    sys.exit(batch_main())
