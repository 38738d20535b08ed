"""Offline analysis of recorded runs, and side-by-side comparison of two runs
or of a run and a measured point cloud.

- ``cnc-analyze BAG [--out DIR] [--no-plots]`` reads a bag this project
  recorded (the bag directory, its ``.mcap`` file, or a run directory holding
  ``bag/``), rebuilds the run (:func:`cnc_analysis.io.bags.result_from_bag`) and prints the
  summary the live analysis node printed: the same :func:`summarize` on the
  same samples, plus the same graph figures (messages received, missing,
  duplicates), so ``DIR/summary.json`` equals the run's live
  ``summary.json``. A bag whose recording was interrupted is analysed over
  its complete prefix (the samples that have a setpoint and both feedbacks),
  and the tool says so.
- ``cnc-compare A B [--out DIR] [--labels a,b]``: A and B each a run (as
  above) or a measured contour (``.csv``, ``.igs``/``.iges``, see
  :mod:`measured`). Prints the ISO 230-4 figures of both and B - A; with
  ``--out`` writes ``radial_comparison.png/.svg`` (radial deviation against
  angle, both on the same axes) and ``comparison.json``.

Radial deviation here, for either kind of input, is
``dr_i = |p_i - c_LSC| - R_nominal`` about the input's own least-squares
centre (ISO 230-4; a CMM frame does not share the machine's origin), at the
angle ``theta_i = atan2(y_i - c_y, x_i - c_x)`` from +X (the frames are taken
as parallel). The programmed circle is ``dr = 0``. For a run, the points are
the table positions on the test circle after the start transient, exactly
those of the summary (:func:`summary.circle_samples`).
"""

from __future__ import annotations

import json
import math
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from cnc_analysis.cli.run_args import fail
from cnc_analysis.io.bag_recovery import mcap_file
from cnc_analysis.io.bags import HAVE_BIT, BagContents, graph_extra, result_from_bag
from cnc_analysis.io.measured import measured_circle_report, read_points
from cnc_analysis.io.outdir import make_new_dir, refuse_existing
from cnc_analysis.live.cli import HOST, add_live_arguments, check_live_arguments
from cnc_analysis.metrics import iso230
from cnc_analysis.metrics.iso230 import fit_circle, hysteresis
from cnc_analysis.metrics.run_summary import GraphSummary, RunSummary
from cnc_analysis.metrics.summary import circle_samples, format_summary, summarize
from cnc_analysis.model.result import SimResult
from cnc_base import exits
from cnc_base.cli import ArgumentParser
from cnc_base.files import add_input_limit_argument, guard_stdout, read_input_bytes, write_atomic
from cnc_base.jsonfmt import json_default
from cnc_base.units import UM
from cnc_interp.program.geometry import MM
from cnc_ros import contract as c

MEASURED_SUFFIXES = (".csv", ".txt", ".igs", ".iges")

#: summary keys that hold wall-clock figures or paths (not results of the run)
NON_RESULT_KEYS = ("wall_s", "max_late_s", "late_samples", "bag", "stalled")


# ----------------------------------------------------------------------------
# where the bag is


def resolve_bag(path) -> tuple[Path, Path | None]:
    """``(bag_dir, run_dir)`` for a bag directory, its ``.mcap`` file or a run
    directory holding ``bag/`` (``run_dir`` None for a bare bag). Raises
    ValueError naming ``path``."""
    p = Path(path)
    if not p.exists():
        raise ValueError(f"{p}: no such file or directory")
    if p.is_file():
        if p.suffix == ".mcap" and mcap_file(p.parent) == p:
            p = p.parent  # the bag's .mcap on its own: its directory is the bag
        else:
            raise ValueError(
                f"{p} is not a rosbag2 bag of this project (give the bag directory, its .mcap file "
                "or the run directory)"
            )
    # a bag directory: metadata.yaml, or an .mcap alone (a recording killed before it wrote one)
    for d in (p, p / "bag"):
        if d.is_dir() and ((d / "metadata.yaml").is_file() or mcap_file(d) is not None):
            run = d.parent if (d.parent / "run_info.json").is_file() else None
            return d, run
    raise ValueError(
        f"{p} is neither a rosbag2 bag directory (no metadata.yaml, no .mcap) nor a run directory holding bag/"
    )


# ----------------------------------------------------------------------------
# cnc-analyze


@dataclass
class OfflineRun:
    """A recorded run read back: its result, the bag's contents and the
    summary the live analysis would have written for these samples."""

    path: Path  # as given
    bag_dir: Path
    run_dir: Path | None
    result: SimResult  # of the complete prefix
    bag: BagContents
    summary: RunSummary
    n_complete: int
    n_samples: int

    @property
    def incomplete(self) -> bool:
        return self.n_complete < self.n_samples

    @property
    def interrupted(self) -> bool:
        return self.summary.interrupted


def graph_figures(bag, bag_dir: Path, n_ok: int) -> GraphSummary:
    """The graph part (``graph``, ``gaps``, ``received``, ``interrupted``) of
    the live summary (:meth:`AnalysisNode.finish`), from the bag.

    The node counts a message as received when its sample index k is in
    range, and as a duplicate when that k was already held; so received =
    (samples holding the message) + duplicates, and out-of-range = all
    messages - received. ``interrupted`` is the live summary's flag when the
    bag holds that summary; a bag without one was interrupted (its recorder
    stopped before the summary, closed or not), unless it is still being
    recorded or its summary may have been lost with a corrupt chunk.

    Gaps are counted among the samples that were sent, as the node counts
    them: all of them for a finished run, else as many as the interpolator
    announced when it was stopped, else up to the highest sample recorded
    (a bag still being recorded, an interrupted one): the samples not yet
    sent are no gaps.
    """
    s = bag.samples
    n = s.n
    received = {t: int(np.count_nonzero(s.have & b)) + int(bag.duplicates[t]) for t, b in HAVE_BIT.items()}
    out_of_range = sum(int(bag.counts.get(t, 0)) - received[t] for t in HAVE_BIT)
    if bag.summary is not None:
        interrupted = RunSummary.from_dict(bag.summary).interrupted
    else:
        interrupted = bag.state in ("unclosed", "closed")
    end = bag.program_end or {}
    held = np.flatnonzero(s.have)
    stored_to = int(held[-1]) + 1 if held.size else 0
    if end.get("interrupted") and "samples_sent" in end:
        sent = int(end["samples_sent"])
    elif interrupted or bag.state == "recording":
        sent = stored_to
    else:
        sent = None
    return graph_extra(
        n,
        n_ok,
        received,
        bag.duplicates,
        out_of_range,
        bag.program_end,
        bag_dir.resolve(),
        interrupted,
        run_id=str(bag.info.get("run_id", "")),
        sent=sent,
        drives=bag.drives,
    )


def analyze_bag(path) -> OfflineRun:
    """Read a recorded run and summarise it as the live analysis did."""
    bag_dir, run_dir = resolve_bag(path)
    try:
        result, bag = result_from_bag(bag_dir)
    except ValueError:
        raise
    except Exception as exc:  # rosbags' reader errors, a damaged mcap
        raise ValueError(f"{bag_dir}: cannot read the bag: {type(exc).__name__}: {exc}") from exc
    n_ok = int(result.k.size)
    summary = summarize(result, graph=graph_figures(bag, bag_dir, n_ok))
    # through JSON, as the live summary.json is (tuples become lists)
    summary = RunSummary.from_dict(json.loads(json.dumps(summary.to_dict(), default=json_default)))
    return OfflineRun(Path(path), bag_dir, run_dir, result, bag, summary, n_ok, bag.samples.n)


def summary_differences(a: dict, b: dict, rel: float = 1e-12, skip=NON_RESULT_KEYS) -> list[str]:
    """Dotted keys where two summaries differ: numbers beyond ``rel``
    (relative, absolute for zero), other values unequal, keys on one side
    only. Keys named in ``skip`` are left out."""
    out: list[str] = []

    def walk(x, y, where):
        if isinstance(x, dict) and isinstance(y, dict):
            for k in sorted(set(x) | set(y)):
                if k in skip:
                    continue
                w = f"{where}.{k}" if where else str(k)
                if k not in x or k not in y:
                    out.append(w)
                else:
                    walk(x[k], y[k], w)
        elif isinstance(x, (list, tuple)) and isinstance(y, (list, tuple)):
            if len(x) != len(y):
                out.append(where)
            else:
                for i, (p, q) in enumerate(zip(x, y)):
                    walk(p, q, f"{where}[{i}]")
        elif isinstance(x, bool) or isinstance(y, bool):
            if x is not y:
                out.append(where)
        elif isinstance(x, (int, float)) and isinstance(y, (int, float)):
            if not (x == y or abs(x - y) <= rel * max(abs(x), abs(y))):
                out.append(where)
        elif x != y:
            out.append(where)

    walk(a, b, "")
    return out


def format_graph(run: OfflineRun) -> str:
    """The recording figures: messages per topic, duplicates, completeness."""
    g = run.summary.graph
    assert g is not None, "analyze_bag summarises with the graph figures"
    names = {c.TOPIC_SETPOINT: "setpoints", c.feedback_topic("x"): "X feedback", c.feedback_topic("y"): "Y feedback"}
    rec = ", ".join(f"{names.get(t, t)} {v}" for t, v in g.received.items())
    dup = sum(g.duplicates.values())
    lines = [
        f"recorded  {rec}; duplicates {dup}, out of range {g.out_of_range}, "
        f"complete samples {run.n_complete} of {run.n_samples}"
    ]
    if run.bag.state == "recording":
        lines.append(
            f"INCOMPLETE: the bag is still being recorded; analysed what it holds so far, samples "
            f"0..{run.n_complete - 1} ({run.n_complete} of the run's {run.n_samples})"
        )
    elif run.bag.state == "corrupt":
        lines.append(
            f"INCOMPLETE: the bag has a corrupt chunk (above); analysed the complete prefix, samples "
            f"0..{run.n_complete - 1} ({run.n_complete} of {run.n_samples}, {run.n_complete / run.n_samples:.1%})"
        )
    elif run.incomplete or run.interrupted:
        why = "interrupted" if run.interrupted else "finished with gaps"
        lines.append(
            f"INCOMPLETE: the run was {why}; analysed the complete prefix, samples 0..{run.n_complete - 1} "
            f"({run.n_complete} of {run.n_samples}, {run.n_complete / run.n_samples:.1%})"
        )
    return "\n".join(lines)


def _check_against(run: OfflineRun) -> list[str]:
    """Lines saying whether the live summary (in the bag, in the run
    directory) agrees with the one computed here."""
    lines = []
    live = []
    if run.bag.summary is not None:
        live.append(("the summary recorded in the bag", run.bag.summary))
    if run.run_dir is not None and (run.run_dir / "summary.json").is_file():
        try:
            live.append(
                (
                    str(run.run_dir / "summary.json"),
                    json.loads(read_input_bytes(run.run_dir / "summary.json", "run summary")),
                )
            )
        except (OSError, ValueError):
            lines.append(f"warning: {run.run_dir / 'summary.json'} could not be read")
    for name, s in live:
        d = summary_differences(run.summary.to_dict(), s)
        if d:
            lines.append(
                f"warning: differs from {name} in {len(d)} figure(s): {', '.join(d[:8])}"
                + (" ..." if len(d) > 8 else "")
            )
        else:
            lines.append(f"agrees with {name} (every figure, to 1e-12 relative)")
    return lines


@guard_stdout("cnc-analyze")
def analyze_main(argv=None) -> int:
    ap = ArgumentParser(
        prog="cnc-analyze",
        description="Summarise a recorded run from its bag: the same table and summary.json as the live run.",
    )
    add_input_limit_argument(ap)
    ap.add_argument("bag", type=Path, help="bag directory, its .mcap file, or a run directory holding bag/")
    ap.add_argument(
        "--out",
        type=Path,
        default=None,
        help="write summary.json, plots/ (PNG, SVG) and report.html into this new directory",
    )
    ap.add_argument("--no-plots", action="store_true", help="with --out, write summary.json only")

    add_live_arguments(ap)  # --live: the bag played to Foxglove at machine speed
    args = ap.parse_args(argv)
    try:
        refuse_existing(args.out)
        live_port = check_live_arguments(args)
        run = analyze_bag(args.bag)
    except ValueError as exc:
        return fail("cnc-analyze", exc)
    print(f"cnc-analyze: {run.bag_dir}" + (f" (run directory {run.run_dir})" if run.run_dir else ""))
    if run.bag.recovered:
        print(f"cnc-analyze: {run.bag.recovered}")
    print()
    print(format_summary(run.summary))
    print(format_graph(run))
    for ln in _check_against(run):
        print(ln)
    if args.out is not None:
        try:
            make_new_dir(args.out)
        except ValueError as exc:
            return fail("cnc-analyze", exc)
        write_atomic(
            args.out / "summary.json", json.dumps(run.summary.to_dict(), indent=2, default=json_default), "summary"
        )
        print(f"\nwrote {args.out / 'summary.json'}")
        if not args.no_plots:
            from cnc_analysis.presentation.report import write_run_artifacts  # matplotlib only when plots are drawn

            art = write_run_artifacts(run.result, run.summary, args.out)
            print(f"wrote {len(art['plots'])} plots into {args.out / 'plots'} and {art['report']}")
    if live_port is not None:
        from cnc_analysis.live.playback import play  # lazy: foxglove-sdk loads only with --live

        print(
            f"\ncnc-analyze: live view on ws://{HOST}:{live_port}: playing the bag at machine speed (Ctrl-C stops it)",
            flush=True,
        )
        try:
            n = play(
                run.result,
                json.loads(json.dumps(run.summary.to_dict(), default=json_default)),
                live_port,
                args.live_wait,
                args.live_magnify,
                log=lambda m: print(f"cnc-analyze: {m}", flush=True),
            )
        except KeyboardInterrupt:
            print("\ncnc-analyze: live view stopped", file=sys.stderr)
            return 130
        except ValueError as exc:
            return fail("cnc-analyze", exc)
        print(f"cnc-analyze: played {n} samples")
    return _analysis_status(run)


def _analysis_status(run: OfflineRun) -> int:
    """0, or INCOMPLETE when the bag lost samples: a corrupt chunk was skipped, or
    the run it records finished with gaps (as the analysis node exits after such
    a run). The prefix of an interrupted run, or of a bag still being recorded, is
    everything that exists: 0."""
    g = run.summary.graph
    if run.bag.state == "corrupt" or (
        g is not None and g.gaps and not run.interrupted and run.bag.state != "recording"
    ):
        return exits.INCOMPLETE
    return exits.OK


# ----------------------------------------------------------------------------
# cnc-compare


@dataclass
class Side:
    """One input of a comparison: a recorded run or a measured contour.

    ``pts`` are the circle points (N, 2) [m] the ISO figures are taken from
    (None for a run without a test circle); ``figures`` the table's values
    in SI units (None where the input has no such figure).
    """

    label: str
    kind: str  # 'run' or 'measured'
    path: Path
    pts: np.ndarray | None
    nominal_radius_m: float | None
    nominal_center_m: tuple[float, float]
    figures: dict
    describe: str
    direction: str | None = None
    extra: dict = field(default_factory=dict)


#: the table rows: key, label, scale to the printed unit, format
FIGURES = (
    ("n_points", "circle points", 1.0, "{:.0f}"),
    ("nominal_radius_m", "nominal radius [mm]", 1e3, "{:.6f}"),
    ("lsc_radius_m", "LSC radius [mm]", 1e3, "{:.6f}"),
    ("center_offset_m", f"LSC centre offset [{UM}]", 1e6, "{:.4f}"),
    ("radius_loss_m", f"radius loss [{UM}]", 1e6, "{:.4f}"),
    ("radial_deviation_max_m", f"radial deviation F max [{UM}]", 1e6, "{:.4f}"),
    ("radial_deviation_min_m", f"radial deviation F min [{UM}]", 1e6, "{:.4f}"),
    ("circular_deviation_m", f"circular deviation G [{UM}]", 1e6, "{:.4f}"),
    ("ellipse_amplitude_m", f"ellipse amplitude [{UM}]", 1e6, "{:.4f}"),
    ("ellipse_orientation_deg", "ellipse major axis [deg]", 1.0, "{:.2f}"),
    ("contour_error_max_abs_m", f"max |contour error| [{UM}]", 1e6, "{:.4f}"),
    ("contour_error_rms_m", f"RMS contour error [{UM}]", 1e6, "{:.4f}"),
)

CIRCLE_KEYS = (
    "n_points",
    "nominal_radius_m",
    "lsc_radius_m",
    "center_offset_m",
    "radial_deviation_max_m",
    "radial_deviation_min_m",
    "circular_deviation_m",
    "ellipse_amplitude_m",
    "ellipse_orientation_deg",
)


def side_from_run(path, label: str) -> Side:
    run = analyze_bag(path)
    s = run.summary
    figs = dict.fromkeys(k for k, *_ in FIGURES)
    figs["contour_error_max_abs_m"] = s.contour_error.max_abs_m
    figs["contour_error_rms_m"] = s.contour_error.rms_m
    pts = None
    r_nom = None
    centre = (0.0, 0.0)
    direction = None
    c = s.circle
    if c is not None:
        got = circle_samples(run.result)
        assert got is not None, "the summary has a circle: so has its result"
        pts, arc, _ = got
        r_nom, centre, direction = arc.radius, (float(arc.center[0]), float(arc.center[1])), c.direction
        for k in CIRCLE_KEYS:
            figs[k] = getattr(c.metrics, k)
        figs["radius_loss_m"] = c.radius_loss_m
    desc = f"run {run.bag_dir}: {s.program.name} on {s.machine.name}, {run.n_complete} samples"
    if run.incomplete or run.interrupted:
        desc += f" (INCOMPLETE: complete prefix of {run.n_complete} of {run.n_samples} samples)"
    return Side(
        label, "run", Path(path), pts, r_nom, centre, figs, desc, direction, {"summary": s, "result": run.result}
    )


def side_from_points(path, label: str, diameter_mm: float, center_mm=(0.0, 0.0), diameter_from: str = "") -> Side:
    pts = read_points(path)
    rep = measured_circle_report(pts, diameter_mm, center_mm)
    m = rep.metrics.to_dict()
    figs = dict.fromkeys(k for k, *_ in FIGURES)
    for k in CIRCLE_KEYS:
        figs[k] = m[k]
    # as the summary defines it: nominal radius minus the mean radius about the nominal centre
    figs["radius_loss_m"] = m["nominal_radius_m"] - m["mean_radius_about_nominal_center_m"]
    centre = (center_mm[0] * MM, center_mm[1] * MM)
    desc = (
        f"measured {path}: {len(pts)} points, nominal D {diameter_mm:g} mm{diameter_from}, "
        f"centre ({center_mm[0]:g}, {center_mm[1]:g}) mm"
    )
    return Side(label, "measured", Path(path), pts, 0.5 * diameter_mm * MM, centre, figs, desc)


def is_measured(path) -> bool:
    p = Path(path)
    return p.is_file() and p.suffix.lower() != ".mcap"


def radial_deviation(side: Side) -> tuple[np.ndarray, np.ndarray]:
    """``(theta_deg, dr_m)`` of the side's circle points about their own LSC
    centre, sorted by angle in [0, 360) (module docstring)."""
    p = np.asarray(side.pts, dtype=float)
    assert side.nominal_radius_m is not None, "a side with circle points has their nominal radius"
    cx, cy, _ = fit_circle(p)
    th, dr = iso230.radial_deviation(p, (cx, cy), side.nominal_radius_m)
    th = np.degrees(th) % 360.0
    order = np.argsort(th, kind="stable")
    return th[order], dr[order]


def _with_breaks(th: np.ndarray, v: np.ndarray, gap_deg: float) -> tuple[np.ndarray, np.ndarray]:
    """NaN between neighbours further apart than ``gap_deg`` (an arc with no
    points, such as the skipped start transient, is not bridged by a line)."""
    cut = np.nonzero(np.diff(th) > gap_deg)[0] + 1
    return np.insert(th, cut, np.nan), np.insert(v, cut, np.nan)


def profile_difference(a: Side, b: Side, bin_deg: float = 1.0) -> dict:
    """B - A of the mean radial deviation in equal angle bins that both
    inputs have points in (no interpolation across empty bins)."""
    n = int(round(360.0 / bin_deg))
    means = []
    for s in (a, b):
        th, dr = radial_deviation(s)
        idx = np.minimum((th / bin_deg).astype(np.int64), n - 1)
        cnt = np.bincount(idx, None, n)
        tot = np.bincount(idx, dr, n)
        means.append((cnt, np.divide(tot, cnt, out=np.full(n, np.nan), where=cnt > 0)))
    both = (means[0][0] > 0) & (means[1][0] > 0)
    d = means[1][1][both] - means[0][1][both]
    centre_deg = (np.arange(n) + 0.5) * bin_deg
    return {
        "bin_deg": bin_deg,
        "common_bins": int(both.sum()),
        "theta_deg": centre_deg[both],
        "difference_m": d,
        "rms_m": float(np.sqrt(np.mean(d**2))) if d.size else None,
        "max_abs_m": float(np.max(np.abs(d))) if d.size else None,
    }


def draw_radial_comparison(
    a: Side, b: Side, out_dir, *, stem: str = "radial_comparison", formats=("png", "svg"), bin_deg: float = 1.0
):
    """Radial deviation of both inputs against angle on the same axes (the
    programmed circle at 0), and below it B - A in common angle bins.
    Returns a :class:`plots.PlotData` with the arrays as drawn."""
    from cnc_analysis.presentation.plots import (  # matplotlib only when plots are drawn
        C_ACT,
        C_ALT,
        C_PROG,
        PlotData,
        line_data,
        new_figure,
        plain_text,
        save_figure,
    )

    fig = new_figure(11.0, 6.8)
    ax, axd = fig.subplots(2, 1, sharex=True, gridspec_kw={"height_ratios": [2.2, 1.0]})
    ax.axhline(0.0, color=C_PROG, lw=1.0, label="programmed circle (dr = 0)")
    series = {}
    for s, col in ((a, C_ACT), (b, C_ALT)):
        th, dr = radial_deviation(s)
        gap = max(5.0 * float(np.median(np.diff(th))) if th.size > 2 else 0.0, 2.0)
        x, y = _with_breaks(th, dr * 1e6, gap)
        g = s.figures["circular_deviation_m"]
        (ln,) = ax.plot(x, y, color=col, lw=1.1, label=plain_text(f"{s.label} ({s.kind}): G = {g * 1e6:.3f} {UM}"))
        xd, yd = line_data(ln)
        series[s.label] = {"theta_deg": xd, "dr_um": yd}
    pdiff = profile_difference(a, b, bin_deg)
    (ld,) = axd.plot(
        pdiff["theta_deg"],
        pdiff["difference_m"] * 1e6,
        color="0.3",
        lw=0.9,
        marker=".",
        ms=2.5,
        label=plain_text(f"{b.label} \u2212 {a.label}, mean per {bin_deg:g}\u00b0 bin"),
    )
    axd.axhline(0.0, color=C_PROG, lw=0.8)
    series["difference"] = {"theta_deg": line_data(ld)[0], "dr_um": line_data(ld)[1]}
    ax.set_ylabel(f"radial deviation r \u2212 R about the LSC centre [{UM}]")
    axd.set_ylabel(f"difference [{UM}]")
    axd.set_xlabel("angle about the least-squares centre, from +X [deg]")
    axd.set_xlim(0.0, 360.0)
    axd.set_xticks(np.arange(0, 361, 45))
    for x_ in (ax, axd):
        x_.grid(True, alpha=0.3)
        x_.legend(loc="best", fontsize=8)
    title = plain_text(f"Radial deviation against angle: {a.label} and {b.label}")
    fig.suptitle(title, fontsize=12)
    paths = save_figure(fig, out_dir, stem, formats)
    meta = {
        "units": {"theta": "deg", "dr": "um"},
        "bin_deg": bin_deg,
        "nominal_radius_m": {a.label: a.nominal_radius_m, b.label: b.nominal_radius_m},
    }
    return PlotData("radial_comparison", title, paths, series, meta)


def _wrap_deg(d: float) -> float:
    """An orientation difference in (-90, 90] (an ellipse axis is a line)."""
    w = (d + 90.0) % 180.0 - 90.0
    return 90.0 if w == -90.0 else w


def compare_sides(a: Side, b: Side) -> dict:
    """The comparison as plain data: each figure of A and B and B - A."""
    rows = {}
    for key, *_ in FIGURES:
        va, vb = a.figures.get(key), b.figures.get(key)
        diff = None
        if va is not None and vb is not None:
            diff = _wrap_deg(vb - va) if key == "ellipse_orientation_deg" else vb - va
        rows[key] = {"a": va, "b": vb, "b_minus_a": diff}
    out = {
        "comparison_version": 1,
        "inputs": {
            "a": {
                "label": a.label,
                "kind": a.kind,
                "path": str(a.path),
                "describe": a.describe,
                "direction": a.direction,
            },
            "b": {
                "label": b.label,
                "kind": b.kind,
                "path": str(b.path),
                "describe": b.describe,
                "direction": b.direction,
            },
        },
        "figures": rows,
        "units": "SI (m); ellipse_orientation_deg in degrees; n_points a count",
    }
    if a.pts is not None and b.pts is not None:
        pd = profile_difference(a, b)
        out["profile_difference"] = {k: pd[k] for k in ("bin_deg", "common_bins", "rms_m", "max_abs_m")}
        assert a.nominal_radius_m is not None and b.nominal_radius_m is not None, "sides with circle points"
        if (
            a.kind == b.kind == "run"
            and a.direction != b.direction
            and abs(a.nominal_radius_m - b.nominal_radius_m) < 1e-9
            and math.dist(a.nominal_center_m, b.nominal_center_m) < 1e-9
        ):
            out["hysteresis_m"] = hysteresis(a.pts, b.pts)
    return out


def format_comparison(cmp: dict) -> str:
    a, b = cmp["inputs"]["a"], cmp["inputs"]["b"]
    w = max(14, len(a["label"]) + 2, len(b["label"]) + 2)
    lines = [f"A  {a['label']}: {a['describe']}", f"B  {b['label']}: {b['describe']}", ""]
    lines.append(f"{'ISO 230-4 circle test':<34}{a['label']:>{w}}{b['label']:>{w}}{'B - A':>{w}}")

    def cell(v, scale, fmt):
        if v is None:
            return f"{'-':>{w}}"
        t = fmt.format(v * scale)
        if t.startswith("-") and float(t) == 0.0:
            t = t[1:]  # no '-0.0000' for a difference below the printed digits
        return f"{t:>{w}}"

    for key, label, scale, fmt in FIGURES:
        r = cmp["figures"][key]
        lines.append(
            f"{label:<34}{cell(r['a'], scale, fmt)}{cell(r['b'], scale, fmt)}{cell(r['b_minus_a'], scale, fmt)}"
        )
    pd = cmp.get("profile_difference")
    if pd and pd["common_bins"]:
        lines.append("")
        lines.append(
            f"radial deviation B - A over {pd['common_bins']} common {pd['bin_deg']:g}-degree bins: "
            f"RMS {pd['rms_m'] * 1e6:.4f} {UM}, max |.| {pd['max_abs_m'] * 1e6:.4f} {UM}"
        )
    if cmp.get("hysteresis_m") is not None:
        lines.append(
            f"circular hysteresis H of the {a['direction']}/{b['direction']} pair: {cmp['hysteresis_m'] * 1e6:.4f} {UM}"
        )
    return "\n".join(lines)


def _parse_pair(text: str, what: str, conv=str) -> tuple:
    parts = [p.strip() for p in text.split(",")]
    if len(parts) != 2 or not all(parts):
        raise ValueError(f"{what} must be two values separated by a comma, got {text!r}")
    try:
        return tuple(conv(p) for p in parts)
    except ValueError:
        raise ValueError(f"{what} must be two numbers separated by a comma, got {text!r}") from None


def _default_labels(a: Path, b: Path) -> tuple[str, str]:
    def name(p: Path) -> str:
        p = Path(p)
        if p.name == "bag" or p.suffix == ".mcap":
            p = p.parent if p.name == "bag" else p.parent.parent if p.parent.name == "bag" else p.parent
        return p.name or str(p)

    la, lb = name(a), name(b)
    return (f"{la} (A)", f"{lb} (B)") if la == lb else (la, lb)


@guard_stdout("cnc-compare")
def compare_main(argv=None) -> int:
    ap = ArgumentParser(
        prog="cnc-compare",
        description="Compare two runs (bags or run directories), or a run and a measured contour (CSV, IGES), "
        "on the ISO 230-4 circle figures and the radial deviation against angle.",
    )
    add_input_limit_argument(ap)
    ap.add_argument("a", type=Path, help="run (bag, run directory) or measured contour (.csv, .igs, .iges)")
    ap.add_argument("b", type=Path, help="the same kinds as A")
    ap.add_argument(
        "--out",
        type=Path,
        default=None,
        help="write radial_comparison.png/.svg and comparison.json into this new directory",
    )
    ap.add_argument("--labels", default=None, help="names of A and B in the table and plot, 'a,b'")
    ap.add_argument(
        "--diameter",
        type=float,
        default=None,
        help="nominal diameter of a measured contour [mm] (default: the run's programmed circle when "
        "the other input is a run, else 44)",
    )
    ap.add_argument("--center", default="0,0", help="nominal centre of a measured contour 'x,y' [mm] (default 0,0)")
    args = ap.parse_args(argv)
    try:
        refuse_existing(args.out)
        labels = _parse_pair(args.labels, "--labels") if args.labels else _default_labels(args.a, args.b)
        if labels[0] == labels[1]:
            raise ValueError(f"--labels must name A and B differently, got {args.labels!r}")
        center = _parse_pair(args.center, "--center", float)
        if not all(math.isfinite(v) and abs(v) <= 1e6 for v in center):
            raise ValueError(f"--center must be two finite numbers [mm] within +-1e6, got {args.center!r}")
        if args.diameter is not None and not (math.isfinite(args.diameter) and args.diameter > 0):
            raise ValueError(f"--diameter must be > 0 [mm], got {args.diameter}")
        paths = (args.a, args.b)
        for p in paths:
            if not p.exists():
                raise ValueError(f"{p}: no such file or directory")
        sides: list[Side | None] = [None, None]
        for i, p in enumerate(paths):
            if not is_measured(p):
                sides[i] = side_from_run(p, labels[i])
        notes = []
        for i, p in enumerate(paths):
            if sides[i] is not None:
                continue
            other = sides[1 - i]
            if args.diameter is not None:
                d, src = args.diameter, ""
                if (
                    other is not None
                    and other.nominal_radius_m is not None
                    and abs(2 * other.nominal_radius_m / MM - d) > 1e-6 * d
                ):
                    notes.append(
                        f"warning: --diameter {d:g} mm differs from the programmed diameter "
                        f"{2 * other.nominal_radius_m / MM:g} mm of {other.label}"
                    )
            elif other is not None and other.nominal_radius_m is not None:
                d, src = 2 * other.nominal_radius_m / MM, f" (from {other.label})"
            else:
                d, src = 44.0, " (default)"
            sides[i] = side_from_points(p, labels[i], d, center, src)
        a, b = sides
        assert a is not None and b is not None, "each input was read as a run or as measured points"
        cmp = compare_sides(a, b)
    except ValueError as exc:  # MeasuredDataError is a ValueError and names the file and line
        print(f"cnc-compare: error: {exc}", file=sys.stderr)
        return exits.USAGE
    print(format_comparison(cmp))
    for n in notes:
        print(n, file=sys.stderr)
    if args.out is not None:
        try:
            make_new_dir(args.out)
        except ValueError as exc:
            return fail("cnc-compare", exc)
        if a.pts is not None and b.pts is not None:
            pd = draw_radial_comparison(a, b, args.out)
            cmp["plot"] = {k: str(v) for k, v in pd.paths.items()}
            print(f"\nwrote {pd.paths['png']} and {pd.paths['svg']}")
        else:
            no = [s.label for s in (a, b) if s.pts is None]
            print(f"\nno radial plot: {', '.join(no)} has no test circle")
        write_atomic(args.out / "comparison.json", json.dumps(cmp, indent=2, default=json_default), "comparison")
        print(f"wrote {args.out / 'comparison.json'}")
    return 0


# ----------------------------------------------------------------------------


def main(argv=None) -> int:
    """``python -m cnc_analysis.cli.offline analyze|compare ...`` (the console
    scripts without an install)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    cmds = {"analyze": analyze_main, "compare": compare_main}
    if not argv or argv[0] not in cmds:
        print("usage: python -m cnc_analysis.cli.offline {analyze,compare} ...", file=sys.stderr)
        return exits.USAGE
    return cmds[argv[0]](argv[1:])


__all__ = [
    "OfflineRun",
    "Side",
    "analyze_bag",
    "analyze_main",
    "compare_main",
    "compare_sides",
    "draw_radial_comparison",
    "profile_difference",
    "radial_deviation",
    "resolve_bag",
    "side_from_points",
    "side_from_run",
    "summary_differences",
]

if __name__ == "__main__":
    sys.exit(main())
