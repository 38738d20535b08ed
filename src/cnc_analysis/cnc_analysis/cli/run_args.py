"""The options every run command shares (cnc-batch, cnc-sim, cnc-replay,
cnc-advise) and the run they describe: the program, the machine, the
sampling, the planner and cross-coupling, read into one RunSpec; and the one
line a refused input gets."""

from __future__ import annotations

import argparse
import contextlib
import sys
import warnings
from pathlib import Path

from cnc_analysis.model.machine import load_machine
from cnc_axis_drive.params import CrossCouplingParams
from cnc_base import exits
from cnc_interp.drawing.options import add_dxf_arguments, dxf_options_from_args, is_dxf
from cnc_interp.interpolation.interpolators import SCHEMES, TS_RULES
from cnc_interp.planner import MODES as PLANNER_MODES
from cnc_interp.planner import PlannerConfig
from cnc_interp.planner.modes import modes_help
from cnc_interp.rs274.reader import parse_defines
from cnc_interp.rs274.varfile import read_parameter_file
from cnc_interp.runspec import InterpOptions, ProgramSource, RunSpec


def add_run_arguments(ap: argparse.ArgumentParser) -> None:
    """Options shared by cnc-batch and cnc-sim."""
    ap.add_argument(
        "--machine", default="paper", help="machine preset name (paper, mismatched) or a parameter YAML file"
    )
    ap.add_argument(
        "--program", default=None, help="G-code file or DXF drawing (.dxf) (default: the circle given by --diameter)"
    )
    ap.add_argument("--diameter", type=float, default=44.0, help="test circle diameter [mm] (default 44)")
    ap.add_argument("--cw", action="store_true", help="run the test circle clockwise (default CCW)")
    ap.add_argument(
        "--feed",
        type=float,
        default=2000.0,
        help="feed F of the test circle and of a DXF drawing's cuts [mm/min] (default 2000); "
        "a G-code program sets its own feeds with F",
    )
    ap.add_argument(
        "--ts-rule",
        choices=TS_RULES,
        default=None,
        help="sampling-period rule; default: the test circle by the paper's rule (Ts = BLU pi / F), a "
        "program at the preset's servo period (machine.servo_period_s), else by the paper's rule "
        "at most 1 ms",
    )
    ap.add_argument(
        "--ts", type=float, default=None, help="sampling period [ms] (--ts-rule fixed; alone it implies it)"
    )
    ap.add_argument("--chord-tol", type=float, default=1.0, help="chord error tolerance [um] for --ts-rule chord")
    ap.add_argument("--scheme", choices=SCHEMES, default="exact", help="circular interpolation scheme")
    ap.add_argument("--no-quantize", action="store_true", help="do not quantise setpoints to BLU words")
    ap.add_argument(
        "--accel", type=float, default=None, help="trapezoidal ramps with this acceleration [mm/s^2] (default off)"
    )
    ap.add_argument("--settle", type=float, default=0.1, help="hold the end point this long [s] after the program")
    ap.add_argument("--kpy-ratio", type=float, default=None, help="set Kpy = ratio * Kpx")
    g = ap.add_argument_group("motion planning (docs/planner.md)")
    g.add_argument(
        "--planner",
        choices=PLANNER_MODES,
        default="none",
        help=modes_help() + "; limits from the preset's limits: section",
    )
    g.add_argument(
        "--blend-tol",
        type=float,
        default=None,
        help="G64 P [mm] for blocks without one (default: the preset's path_tol_m); "
        "junction-deviation: grbl's junction deviation",
    )
    g.add_argument(
        "--naive-tol",
        type=float,
        default=None,
        help="G64 Q [mm]: merge collinear runs within it (default: the preset's)",
    )
    g.add_argument(
        "--lookahead", type=int, default=0, help="look-ahead window [blocks]; 0 = the whole program (default)"
    )
    g.add_argument("--amax", type=float, default=None, help="override both axes' acceleration limit [mm/s^2]")
    g.add_argument("--jmax", type=float, default=None, help="override both axes' jerk limit [mm/s^3]; 0 = none")
    ap.add_argument(
        "--kcc",
        type=float,
        default=None,
        help="cross-coupled contour control gain (Koren), 0 = off; corrections from the encoders of sample k-1 "
        "(default: the machine preset's cross_coupling: section, else off)",
    )
    g = ap.add_argument_group("G-code (with --program)")
    g.add_argument(
        "--define",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="set a named parameter before the program runs, e.g. --define '_hal[plasmac.cut-feed-rate]=2000' "
        "(repeatable)",
    )
    g.add_argument(
        "--tool-table",
        default=None,
        metavar="FILE",
        help="LinuxCNC tool table (T1 P1 D0.2 ...): G41/G42 compensate by D/2 of the tool in use [mm]",
    )
    g.add_argument(
        "--kerf",
        type=float,
        default=None,
        metavar="MM",
        help="kerf width [mm] for G41/G42 without a D word or tool table entry (compensates by half)",
    )
    g.add_argument(
        "--subroutine-path",
        action="append",
        default=[],
        metavar="DIR",
        help="directory searched for O-word subroutine files <name>.ngc after the program's own (repeatable)",
    )
    g.add_argument("--block-delete", action="store_true", help="skip blocks that start with '/' (block delete on)")
    g.add_argument(
        "--machine-units",
        choices=("mm", "inch"),
        default=None,
        help="machine units ([TRAJ]LINEAR_UNITS) in which the tool table, #5161-#5390 and #5410 are "
        "read, as rs274 does (default: the preset's machine.linear_units, else mm)",
    )
    g.add_argument(
        "--parameter-file",
        default=None,
        metavar="FILE",
        help="LinuxCNC parameter file (NUMBER VALUE lines, machine units): numbered parameters at the "
        "start (default: the preset's machine.parameter_file)",
    )
    add_dxf_arguments(ap)


def cross_coupling_from_args(args, machine=None):
    """The cross-coupling parameters of ``--kcc``; without ``--kcc``, the
    machine preset's ``cross_coupling:`` section; None when off (``--kcc 0``)."""
    if args.kcc is None:
        return None if machine is None else machine.cross_coupling
    if not args.kcc:
        return None
    mc = None if machine is None else machine.cross_coupling
    try:
        return CrossCouplingParams(
            kcc=args.kcc, delay_samples=1, **({} if mc is None else {"max_correction_m": mc.max_correction_m})
        )
    except ValueError as exc:
        raise ValueError(f"--kcc: {exc}") from None


def gcode_options(args, machine=None) -> dict:
    """The G-code reader's options from the command line (and the machine's
    maximum feed ``fmax_mm_min``: rapids run at it, faster feeds are clamped)."""

    if args.kerf is not None and not (args.kerf >= 0 and args.kerf < float("inf")):
        raise ValueError(f"--kerf must be a width >= 0 [mm], got {args.kerf}")
    opts = dict(
        defines=parse_defines(args.define),
        tool_table=args.tool_table,
        kerf_mm=args.kerf,
        subroutine_path=list(args.subroutine_path),
        block_delete=args.block_delete,
    )
    units = getattr(args, "machine_units", None) or getattr(machine, "linear_units", "mm")
    if units != "mm":
        opts["native_units"] = units
    pfile = getattr(args, "parameter_file", None) or getattr(machine, "parameter_file", "")
    if pfile and not getattr(args, "parameter_file", None) and not Path(pfile).exists():
        warnings.warn(
            f"the preset's parameter file {pfile} does not exist (LinuxCNC makes it at its first run): "
            "starting with all numbered parameters 0",
            stacklevel=2,
        )
        pfile = ""
    if pfile:
        opts["parameters"] = {str(k): v for k, v in read_parameter_file(pfile).items()}
    if machine is not None:  # the preset's controller keys where the command line gives none
        if opts["tool_table"] is None and machine.tool_table:
            opts["tool_table"] = machine.tool_table
        opts["subroutine_path"] += list(machine.subroutine_path)
        opts["max_feed_mm_min"] = machine.fmax_mm_min
        opts["rapid_feed_mm_min"] = machine.fmax_mm_min
    return opts


def program_source_from_args(args, machine=None) -> ProgramSource:
    """``--program`` (read now, with the G-code options; a DXF drawing
    converted with the DXF flags at ``--feed``) or the test circle of
    ``--diameter``, ``--feed``, ``--cw``."""
    if args.program and is_dxf(args.program):
        return ProgramSource.dxf(args.program, args.feed, dxf_options_from_args(args))
    if args.program:
        return ProgramSource.gcode(args.program, **gcode_options(args, machine))
    return ProgramSource.circle(args.diameter, args.feed, ccw=not args.cw)


def with_kpy_ratio(machine, kpy_ratio: float | None):
    """``machine`` with Kpy = ``kpy_ratio`` Kpx (``--kpy-ratio``), or as it is for None."""
    if kpy_ratio is None:
        return machine
    if not kpy_ratio > 0:
        raise ValueError(f"--kpy-ratio must be > 0, got {kpy_ratio}")
    if not abs(machine.x.kp_bit_per_m * kpy_ratio) < float("inf"):  # a finite ratio whose Kpy overflows
        raise ValueError(f"--kpy-ratio {kpy_ratio:g} makes Kpy overflow; give a ratio near 1 (e.g. 0.5 to 2)")
    try:
        return machine.replace_axis("y", kp_bit_per_m=machine.x.kp_bit_per_m * kpy_ratio)
    except ValueError as exc:  # a Kpy the drive model cannot take (DriveParams names the key)
        raise ValueError(f"--kpy-ratio {kpy_ratio:g}: {exc}") from None


def check_window(window: int) -> None:
    if window < 1:
        raise ValueError(f"--window must be >= 1 [samples], got {window}")


def machine_from_args(args):
    return with_kpy_ratio(load_machine(args.machine), args.kpy_ratio)


def planner_from_args(args, machine):
    """The :class:`PlannerConfig` of ``--planner`` and its options (mm
    converted to m here), or None for ``none``; the limits come from the
    machine preset."""
    if getattr(args, "planner", "none") == "none":
        return None
    lim = machine.limits
    if lim is None:
        raise ValueError(
            f"--planner {args.planner}: machine {machine.name!r} ({machine.source}) has no limits: section "
            "(per-axis vmax_m_s, amax_m_s2; see docs/planner.md)"
        )
    for opt, v in (("--blend-tol", args.blend_tol), ("--naive-tol", args.naive_tol)):
        if v is not None and not v >= 0:
            raise ValueError(f"{opt} must be >= 0 [mm], got {v}")
    if args.lookahead < 0:
        raise ValueError(f"--lookahead must be >= 0 [blocks] (0 = whole program), got {args.lookahead}")
    if args.amax is not None:
        if not args.amax > 0:
            raise ValueError(f"--amax must be > 0 [mm/s^2], got {args.amax}")
        lim = lim.replace(amax_m_s2=(args.amax * 1e-3,) * 2)
    if args.jmax is not None:
        if not args.jmax >= 0:
            raise ValueError(f"--jmax must be >= 0 [mm/s^3] (0 = no jerk limit), got {args.jmax}")
        lim = lim.replace(jmax_m_s3=(args.jmax * 1e-3,) * 2 if args.jmax > 0 else None)
    return PlannerConfig(
        args.planner,
        lim,
        None if args.blend_tol is None else args.blend_tol * 1e-3,
        None if args.naive_tol is None else args.naive_tol * 1e-3,
        args.lookahead,
    )


#: the longest Ts the paper's rule gives a program on a preset without a servo period: LinuxCNC's default
#: [EMCMOT]SERVO_PERIOD (a program whose fastest feed is F10 would get Ts = 75 ms by the rule alone)
PROGRAM_TS_MAX_S = 1e-3


def default_sampling(args, machine=None) -> tuple[str, float | None, float | None]:
    """``(ts_rule, ts_s, ts_max_s)`` of the options: ``--ts-rule`` as given
    (``--ts`` alone means fixed); without either, the test circle by the
    paper's rule, a program at the preset's ``machine.servo_period_s`` (a
    controller's fixed servo period) or, without one, by the paper's rule
    at most :data:`PROGRAM_TS_MAX_S`."""
    ts = None if args.ts is None else args.ts * 1e-3
    rule = getattr(args, "ts_rule", None)
    if rule is not None:
        return rule, ts, None
    if ts is not None:
        return "fixed", ts, None
    if not getattr(args, "program", None):
        return "paper", None, None
    sp = getattr(machine, "servo_period_s", None)
    if sp:
        return "fixed", float(sp), None
    return "paper", None, PROGRAM_TS_MAX_S


def interp_options(args, machine=None) -> InterpOptions:
    """The options in SI units: ``--ts`` [ms], ``--chord-tol`` [um] and
    ``--accel`` [mm/s^2] are converted here, once; the planner's need the
    machine (its limits)."""
    rule, ts_s, ts_max = default_sampling(args, machine)
    return InterpOptions(
        planner=None if machine is None else planner_from_args(args, machine),
        ts_rule=rule,
        ts_s=ts_s,
        ts_max_s=ts_max,
        chord_tol_m=args.chord_tol * 1e-6,
        scheme=args.scheme,
        quantize_setpoints=not args.no_quantize,
        accel_m_s2=None if args.accel is None else args.accel * 1e-3,
        settle_s=args.settle,
    )


def run_spec_from_args(args, blu_m: tuple[float, float], machine=None, **graph) -> RunSpec:
    """The run of the options (``graph``: ``mode``, ``window`` of cnc-sim;
    ``machine`` for the program's feed clamp and the planner's limits)."""
    return RunSpec(program_source_from_args(args, machine), interp_options(args, machine), blu_m, **graph)


def fail(prog: str, exc: Exception) -> int:
    """One line naming the bad input, and the exit status of a refusal."""
    print(f"{prog}: error: {exc}", file=sys.stderr)
    return exits.USAGE


def print_warnings(caught, prog: str) -> None:
    for w in caught:
        print(f"{prog}: warning: {w.message}", file=sys.stderr)


@contextlib.contextmanager
def warnings_as_lines(prog: str):
    """Within the block every warning is printed at once as one line
    ``PROG: warning: MESSAGE`` (not Python's form with a file, line and
    source line); the previous warning filters and printer come back after."""

    def show(message, category, filename, lineno, file=None, line=None):
        print(f"{prog}: warning: {message}", file=sys.stderr)

    with warnings.catch_warnings():
        warnings.simplefilter("always")
        warnings.showwarning = show
        yield
