"""The DXF options of the command lines and of the interpolator node, and
``cnc-gcode part.dxf --out part.ngc`` (the G-code a drawing becomes).

One table (:data:`OPTIONS`) gives each option's command-line flag, node
parameter, default and meaning, so that ``cnc-batch``, ``cnc-sim``,
``cnc-study``, ``cnc-gcode`` and an interpolator node started on its own
(``ros2 run cnc_interp interpolator --ros-args -p program:=part.dxf``) read a
drawing with the same settings.
"""

from __future__ import annotations

import argparse
import sys
import warnings
from pathlib import Path
from typing import cast

from cnc_base import exits
from cnc_base.cli import ArgumentParser
from cnc_base.files import (
    OutputFileError,
    add_input_limit_argument,
    check_output_file,
    guard_stdout,
    write_atomic,
)
from cnc_base.units import M_TO_MM, shop_units
from cnc_interp.drawing.contours import CutOptions
from cnc_interp.drawing.to_gcode import DxfOptions, dxf_to_gcode

# field: (flag, node parameter, type, default, help); lengths in mm on the command line
OPTIONS = {
    "layers": ("--layers", "dxf_layers", str, "", "DXF layers to cut, comma-separated (default: all)"),
    "units": ("--dxf-units", "dxf_units", str, "", "drawing units, overriding $INSUNITS: mm, cm, m, inch, ft, um, mil"),
    "tol_mm": (
        "--dxf-tol",
        "dxf_tol_m",
        float,
        0.001,
        "largest distance of the arcs from an ellipse or spline [mm] (default 0.001)",
    ),
    "join_tol_mm": (
        "--join-tol",
        "dxf_join_tol_m",
        float,
        0.01,
        "end points closer than this are joined [mm] (default 0.01)",
    ),
    "kerf_mm": (
        "--kerf",
        "kerf_m",
        float,
        0.0,
        "kerf width [mm]: contours offset by half of it towards the scrap (default 0)",
    ),
    "kerf_by": (
        "--kerf-by",
        "kerf_by",
        str,
        "drawing",
        "where the kerf is compensated: drawing (the G-code carries "
        "the offset contours) or g41 (the drawn contours with G41.1/G42.1 D<kerf>; needs --lead arc)",
    ),
    "lead_in_mm": (
        "--lead-in",
        "lead_in_m",
        float,
        0.0,
        "lead-in length (line) or radius (arc) [mm] (default 0: none)",
    ),
    "lead_out_mm": ("--lead-out", "lead_out_m", float, 0.0, "lead-out length or radius [mm] (default 0: none)"),
    "lead": ("--lead", "lead_shape", str, "line", "lead shape: line (perpendicular) or arc (tangent quarter arc)"),
    "direction": (
        "--direction",
        "outer_direction",
        str,
        "ccw",
        "direction of outer contours, ccw or cw; holes the other way",
    ),
    "start_at": ("--start-at", "start_at", str, "midpoint", "contour start: midpoint (of the nearest edge) or vertex"),
}
#: the lengths: mm on the command line and in DxfOptions, metres as node parameters (REP 103)
LENGTH_FIELDS = ("tol_mm", "join_tol_mm", "kerf_mm", "lead_in_mm", "lead_out_mm")


def is_dxf(path) -> bool:
    return Path(str(path)).suffix.lower() == ".dxf"


def add_dxf_arguments(ap: argparse.ArgumentParser) -> None:
    """The DXF flags; one the parser has already (``--kerf`` of the G-code
    reader's cutter compensation, same meaning: the kerf width) is shared."""
    g = ap.add_argument_group("DXF drawings (--program part.dxf; docs/dxf.md)")
    for flag, _, typ, default, help_ in OPTIONS.values():
        if flag not in ap._option_string_actions:
            g.add_argument(flag, type=typ, default=default, help=help_)


def _options(get) -> DxfOptions:
    """DxfOptions from ``get(field)`` (a flag's or parameter's value)."""
    direction = str(get("direction")).lower()
    if direction not in ("ccw", "cw"):
        raise ValueError(f"--direction must be ccw or cw, got {direction!r}")
    cut = CutOptions(
        join_tol_mm=float(get("join_tol_mm")),
        outer_ccw=direction == "ccw",
        start_at=str(get("start_at")),
        lead=str(get("lead")),
        lead_in_mm=float(get("lead_in_mm")),
        lead_out_mm=float(get("lead_out_mm")),
        kerf_mm=float(get("kerf_mm")),
        kerf_by=str(get("kerf_by")),
    )
    layers = tuple(x.strip() for x in str(get("layers")).split(",") if x.strip())
    return DxfOptions(layers, str(get("units")) or None, float(get("tol_mm")), cut)


def _arg(args, f):
    v = getattr(args, OPTIONS[f][0][2:].replace("-", "_"))
    return OPTIONS[f][3] if v is None else v  # a shared flag whose default is None


def dxf_options_from_args(args) -> DxfOptions:
    return _options(lambda f: _arg(args, f))


def dxf_options_from_params(get_param) -> DxfOptions:
    """From the node's parameters (``get_param(name)`` gives the value; the
    lengths in metres, as :func:`node_parameters` declares them)."""

    def get(f):
        v = get_param(OPTIONS[f][1])
        return shop_units(v, M_TO_MM) if f in LENGTH_FIELDS else v

    return _options(get)


def node_parameters() -> dict:
    """``name: (default, description)`` of the interpolator node's DXF
    parameters: the command line's options, lengths in metres."""
    out = {}
    for f, (_, p, _, d, h) in OPTIONS.items():
        if f in LENGTH_FIELDS:
            d, h = cast(float, d) / M_TO_MM, h.replace("[mm]", "[m]").split(" (default")[0]  # a length field: a float
        out[p] = (d, h)
    return out


@guard_stdout("cnc-gcode")
def gcode_main(argv=None) -> int:
    """``cnc-gcode``: write the G-code that a DXF drawing becomes."""
    ap = ArgumentParser(
        prog="cnc-gcode",
        description="Write the G-code a DXF drawing becomes: the same "
        "program that --program part.dxf runs in cnc-batch, cnc-sim and cnc-study.",
    )
    add_input_limit_argument(ap)
    ap.add_argument("dxf", type=Path, help="the drawing (.dxf)")
    ap.add_argument("--out", type=Path, default=None, help="the G-code file to write (default: standard output)")
    ap.add_argument("--feed", type=float, default=2000.0, help="feed F [mm/min] (default 2000)")
    add_dxf_arguments(ap)
    args = ap.parse_args(argv)

    try:
        if args.out is not None:
            check_output_file(args.out, "G-code file")  # exists, a missing or read-only directory: before any work
        text, warn = dxf_to_gcode(args.dxf, dxf_options_from_args(args), args.feed)
    except ValueError as exc:
        print(f"cnc-gcode: error: {exc}", file=sys.stderr)
        return exits.USAGE
    for w in warn:
        print(f"cnc-gcode: warning: {w}", file=sys.stderr)
    if args.out is None:
        sys.stdout.write(text)
    else:
        try:
            write_atomic(args.out, text, "G-code file")
        except OutputFileError as exc:  # the disk filled, or the directory went away, meanwhile
            print(f"cnc-gcode: error: {exc}", file=sys.stderr)
            return exits.FAILED
        n = sum(1 for ln in text.splitlines() if ln.startswith(("G0 ", "G1 ", "G2 ", "G3 ")))
        print(f"wrote {args.out} ({n} moves)")
    return 0


if __name__ == "__main__":
    warnings.simplefilter("default")
    sys.exit(gcode_main())
