"""``cnc-advise``: each axis' servo gain K_s from one circle run, the gain
change that re-matches the axes, and that change re-simulated.

Three inputs (the estimates are those of :mod:`cnc_analysis.advice.advisor`):

- a recorded run (a bag, its ``.mcap``, or a run directory of cnc-sim):
  phase estimate from the commanded and actual positions;
- ``--points FILE`` (CSV or IGES point cloud of a measured circle, with
  ``--diameter`` and ``--feed`` of the test and one known gain, by default the
  X axis' of ``--machine``): ellipse estimate;
- neither: a batch run with the options of ``cnc-batch`` (``--machine``,
  ``--feed``, ``--ts-rule`` ...), then the phase estimate of it.

The change is checked for stability and re-simulated before and after on the
machine model (the recorded drives, or ``--machine``) at the run's Ts.
"""

from __future__ import annotations

import argparse
import sys
import warnings
from pathlib import Path

from cnc_analysis.advice.advisor import advise_points, advise_result
from cnc_analysis.cli.offline import resolve_bag
from cnc_analysis.cli.option_checks import check_run_options
from cnc_analysis.cli.run_args import add_run_arguments, fail, machine_from_args, print_warnings, run_spec_from_args
from cnc_analysis.io.bags import result_from_bag
from cnc_analysis.io.measured import read_points
from cnc_analysis.simulation.batch import simulate_spec
from cnc_base.cli import ArgumentParser
from cnc_base.files import add_input_limit_argument, guard_stdout
from cnc_interp.program.geometry import MM, MM_PER_MIN


@guard_stdout("cnc-advise")
def main(argv=None) -> int:
    ap = ArgumentParser(prog="cnc-advise", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    add_input_limit_argument(ap)
    ap.add_argument(
        "run",
        nargs="?",
        type=Path,
        default=None,
        help="a recorded run: bag directory, its .mcap file or a cnc-sim run directory",
    )
    ap.add_argument("--points", type=Path, default=None, help="a measured circle: CSV or IGES point cloud [mm]")
    ap.add_argument("--center", default="0,0", help="with --points: nominal centre X,Y [mm] (default 0,0)")
    ap.add_argument(
        "--known-ks",
        type=float,
        default=None,
        help="with --points: the known servo gain K_s [1/s] of --known-axis (default: from --machine)",
    )
    ap.add_argument("--known-axis", choices=("x", "y"), default="x", help="with --points: the axis of the known gain")
    ap.add_argument("--no-verify", action="store_true", help="do not re-simulate the recommendation")
    add_run_arguments(ap)
    args = ap.parse_args(argv)
    warnings.simplefilter("default")
    try:
        check_run_options(args)  # --feed, --ts, --diameter ... in the units typed (was "ts_s ... [s]"), before any work
        if args.run is not None and args.points is not None:
            raise ValueError("give a recorded run or --points, not both")
        if args.points is not None:
            adv = _from_points(args)
        elif args.run is not None:
            bag_dir, _ = resolve_bag(args.run)
            result, _bag = result_from_bag(bag_dir)
            adv = advise_result(result, verify=not args.no_verify)
        else:
            machine = machine_from_args(args)
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                spec = run_spec_from_args(args, machine.blu_m)
                result = simulate_spec(spec, machine)
            print_warnings(caught, "cnc-advise")
            adv = advise_result(result, verify=not args.no_verify)
    except ValueError as exc:
        return fail("cnc-advise", exc)
    print(adv.text)
    return 0


def _from_points(args):
    try:
        cx, cy = (float(v) for v in args.center.split(","))
    except ValueError:
        raise ValueError(f"--center wants X,Y in mm, got {args.center!r}") from None
    if not args.feed > 0 or not args.diameter > 0:
        raise ValueError(f"--feed [mm/min] and --diameter [mm] must be > 0, got {args.feed}, {args.diameter}")
    pts = read_points(args.points)
    machine = machine_from_args(args)
    ts_ns = run_spec_from_args(args, machine.blu_m).interpolator.ts_ns  # the test's Ts by the run options' rule
    return advise_points(
        pts,
        center=(cx * MM, cy * MM),
        radius_m=0.5 * args.diameter * MM,
        feed_m_s=args.feed * MM_PER_MIN,
        ccw=not args.cw,
        machine=machine,
        known_ks_per_s=args.known_ks,
        known_axis=args.known_axis,
        ts_ns=ts_ns,
        verify=not args.no_verify,
    )


if __name__ == "__main__":
    sys.exit(main())
