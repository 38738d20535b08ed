"""Pictures of a run: what a servo technician looks at.

- :func:`trajectory_plot`: programmed and actual path, whole and a zoomed
  detail around the largest contour error (the paper's Fig. 5/6);
- :func:`polar_plot`: radial deviation about the least-squares circle (LSC),
  magnified ballbar-style about the nominal radius, CW and CCW overlaid, with
  the LSC and the G band;
- :func:`axis_plot`: per-axis following error and DAC output against time,
  with saturation and fault markers;
- :func:`contour_plot`: contour error along the path (against the angle
  travelled for a circle test, against path length otherwise).

Each ``*_plot`` takes a :class:`~cnc_analysis.model.result.SimResult` (or anything
with the same fields: a result rebuilt from a bag works alike), extracts plain
arrays and hands them to a ``draw_*`` function that knows nothing about the
simulator, so measured data (a CMM point cloud, a recorded bag) can be drawn
the same way. Every function writes PNG and SVG and returns a
:class:`PlotData` with the arrays exactly as drawn (in plotted units), the
scale used and the file paths, so tests can check the content.

Figures are :class:`matplotlib.figure.Figure` objects on an Agg canvas; pyplot
and its global figure registry are never touched.

Magnified polar plot: a sample at radius ``r`` about the plot centre, with
radial deviation ``dr = r - R`` from the nominal radius ``R``, is drawn at::

    rho = R + M dr          [mm on the plot]

so the nominal circle is drawn true to size and deviations ``M`` times
enlarged; the radial ticks are labelled in micrometres of deviation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import cast

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.projections.polar import PolarAxes

from cnc_analysis.metrics.contour import contour_error, nearest_segment, run_contour_error
from cnc_analysis.metrics.iso230 import fit_circle, hysteresis, polar_about
from cnc_analysis.metrics.summary import circle_samples
from cnc_base.files import atomic_output
from cnc_base.units import UM
from cnc_interp.program.geometry import Arc
from cnc_interp.program.table import points_at

FORMATS = ("png", "svg")
DPI = 100
TIMES = "\u00d7"

# colours: X / CCW blue, Y / CW orange, programmed black, setpoints grey
C_ACT = "#1f77b4"
C_ALT = "#ff7f0e"
C_PROG = "black"
C_SET = "0.55"
C_BAD = "#d62728"


@dataclass(frozen=True)
class PlotData:
    """What one plot drew.

    ``series`` holds the arrays handed to matplotlib, in plotted units (read
    back from the artists); ``meta`` the scale and figures stated on the plot
    (magnification, window, units, title); ``paths`` the written files by
    format.
    """

    name: str
    title: str
    paths: dict = field(default_factory=dict)
    series: dict = field(default_factory=dict)
    meta: dict = field(default_factory=dict)


# ----------------------------------------------------------------------------
# helpers


def nice_floor(x: float) -> float:
    """The largest 1-2-5 number (``{1, 2, 5} 10^n``) not above ``x`` > 0."""
    if not (x > 0 and math.isfinite(x)):
        raise ValueError(f"nice_floor needs a finite number > 0, got {x!r}")
    e = math.floor(math.log10(x))
    for m in (5.0, 2.0, 1.0):
        v = m * 10.0**e
        if v <= x * (1 + 1e-12):
            return v
    return 10.0 ** (e - 1) * 5.0


def nice_step(span: float, n: int = 4) -> float:
    """The smallest 1-2-5 tick step giving at most ``n`` divisions over ``span`` > 0."""
    x = max(span, 1e-300) / n
    e = math.floor(math.log10(x))
    for m in (1.0, 2.0, 5.0, 10.0):
        if m * 10.0**e >= x * (1 - 1e-12):
            return m * 10.0**e
    return 10.0 ** (e + 1)


def new_figure(w_in: float, h_in: float) -> Figure:
    fig = Figure(figsize=(w_in, h_in), dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def save_figure(fig: Figure, out_dir, stem: str, formats=FORMATS, dpi: int = DPI) -> dict:
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = {}
    for fmt in formats:
        p = out / f"{stem}.{fmt}"
        meta = {"Date": None} if fmt == "svg" else {}
        with atomic_output(p, "plot") as tmp:  # a full disk leaves no half-written picture
            fig.savefig(tmp, format=fmt, dpi=dpi, metadata=meta)
        paths[fmt] = p
    return paths


def _offset_mm(v_m: float) -> str:
    """'− 12.3456 mm' or '+ 12.3456 mm': the text of ``X - x0``."""
    return f"\u2212 {v_m * 1e3:.4f} mm" if v_m >= 0 else f"+ {-v_m * 1e3:.4f} mm"


def plain_text(s) -> str:
    """User text (program and machine names) safe for matplotlib: a '$'
    would start mathtext."""
    return str(s).replace("$", r"\$")


def line_data(line) -> tuple[np.ndarray, np.ndarray]:
    """The data of a Line2D, as drawn."""
    return np.asarray(line.get_xdata(), dtype=float), np.asarray(line.get_ydata(), dtype=float)


def program_polyline(program, spacing_m: float, max_points: int = 2_000_000) -> np.ndarray:
    """Points (N, 2) [m] along the cutting moves of ``program`` at about
    ``spacing_m`` (``linspace(0, L, n)`` on each, ``n = max(2, ceil(L /
    spacing) + 1)``); a NaN row stands for each rapid, so it is not drawn."""
    t = program.table
    cut = ~t.rapid
    L = sum(t.length[cut].tolist()) or 1.0
    spacing = max(spacing_m, L / max_points)
    n = np.where(cut, np.maximum(2, np.ceil(t.length / spacing).astype(np.int64) + 1), 1)
    seg = np.repeat(np.arange(t.size), n)
    j = np.arange(seg.size) - np.repeat(np.cumsum(n) - n, n)  # 0 .. n_i - 1 within segment i
    length = t.length[seg]
    div = (n - 1)[seg]
    with np.errstate(invalid="ignore", divide="ignore"):
        s_at = np.where(j == div, length, j * (length / div))
    out = points_at(t, seg, np.where(cut[seg], s_at, 0.0))
    out[~cut[seg]] = np.nan
    return out


def path_position(program, pts: np.ndarray, segment_hint: np.ndarray, window: int = 2) -> tuple[np.ndarray, np.ndarray]:
    """For each point (N, 2) [m]: the cutting segment it is nearest to (among
    ``window`` segments either side of the hint, as the contour error does)
    and the path length [m] from the program start to its foot point on that
    segment. Samples commanded on a rapid give segment -1 and NaN.

    The foot point: on a line ``clip((p - s0) . d, 0, L)``; on an arc the
    angle from its start, ``(sg (atan2(p - c) - a0)) mod 2 pi`` (past the
    end: the nearer of end and start), clipped to the sweep, times R; on a
    full circle the angle unwrapped along the samples in time order, so that
    a point lagging behind the start is not counted as the end."""
    p = np.asarray(pts, dtype=float)
    t = program.table
    start_len = np.concatenate([[0.0], np.cumsum(t.length)])
    n = p.shape[0]
    which, _ = nearest_segment(program, p, segment_hint, window)
    s_out = np.full(n, np.nan)
    on = np.flatnonzero(which >= 0)
    i = which[on]
    qx, qy = p[on, 0], p[on, 1]
    arc = t.arc[i]
    sweep = np.abs(t.sweep[i])
    full = arc & (np.abs(sweep - 2 * math.pi) < 1e-9)
    s_local = np.full(on.size, np.nan)
    li = ~arc
    s_local[li] = np.clip(
        (qx[li] - t.sx[i[li]]) * t.dx[i[li]] + (qy[li] - t.sy[i[li]]) * t.dy[i[li]], 0.0, t.length[i[li]]
    )
    pa = arc & ~full
    if pa.any():
        k = i[pa]
        ang = np.arctan2(qy[pa] - t.cy[k], qx[pa] - t.cx[k])
        rel = (t.sg[k] * (ang - t.a0[k])) % (2 * math.pi)
        sw = sweep[pa]
        over = rel > sw
        rel = np.where(over & (rel - sw > 2 * math.pi - rel), 0.0, rel)
        s_local[pa] = np.clip(rel, 0.0, sw) * t.r[k]
    for c in np.unique(i[full]).tolist():  # full circles: in time order, one circle at a time
        m = full & (i == c)
        ang = np.arctan2(qy[m] - t.cy[c], qx[m] - t.cx[c])
        rel = t.sg[c] * (np.unwrap(ang) - t.a0[c])
        rel -= 2 * math.pi * np.round(rel[0] / (2 * math.pi))
        s_local[m] = np.clip(rel, 0.0, abs(t.sweep[c])) * t.r[c]
    s_out[on] = start_len[i] + s_local
    return which, s_out


def _circle_test(result):
    """``(points, arc, skip_s)`` of the circle test of ``result`` or None."""
    return circle_samples(result)


# ----------------------------------------------------------------------------
# trajectory: whole and detail (paper Fig. 5/6)


def trajectory_plot(
    result,
    out_dir,
    *,
    stem: str = "trajectory",
    half_width_m: float | None = None,
    formats=FORMATS,
    dpi: int = DPI,
    title: str | None = None,
) -> PlotData:
    """Programmed path, setpoints and actual (table) path of ``result``:
    the whole part, and a detail window centred on the largest contour error.

    The detail is a square of half-width ``half_width_m`` (default: four
    times the largest error, at least 25 um and three path steps) drawn in
    micrometres about its centre.
    """
    ce = run_contour_error(result)
    ok = np.isfinite(ce)
    if not ok.any():
        raise ValueError("the run has no contour error samples (only rapids?) to draw a detail of")
    k = int(np.nanargmax(np.where(ok, np.abs(ce), -np.inf)))
    step = (
        float(np.median(np.hypot(*np.diff(result.command_xy[: result.n_program_samples], axis=0).T)))
        if result.n_program_samples > 2
        else 0.0
    )
    return draw_trajectory(
        result.program,
        result.command_xy,
        result.actual_xy,
        k,
        float(ce[k]),
        out_dir,
        stem=stem,
        half_width_m=half_width_m,
        step_m=step,
        formats=formats,
        dpi=dpi,
        title=title or plain_text(f"{result.program.name} on {result.machine.name}"),
    )


def draw_trajectory(
    program,
    cmd_xy,
    act_xy,
    k_max: int,
    e_max_m: float,
    out_dir,
    *,
    stem="trajectory",
    half_width_m=None,
    step_m: float = 0.0,
    formats=FORMATS,
    dpi: int = DPI,
    title: str = "",
) -> PlotData:
    """Draw the whole path and the detail around sample ``k_max`` (contour
    error ``e_max_m``) from plain arrays (N, 2) [m]."""
    act = np.asarray(act_xy, dtype=float)
    cmd = np.asarray(cmd_xy, dtype=float)
    p_max = act[k_max]
    w = half_width_m or max(4.0 * abs(e_max_m), 25e-6, 3.0 * step_m)
    # the foot of the largest error on the programmed path (dense polyline
    # near the point; the error vector is drawn from it)
    dense = program_polyline(program, w / 200.0)
    good = np.all(np.isfinite(dense), axis=1)
    dd = np.where(good, np.hypot(dense[:, 0] - p_max[0], dense[:, 1] - p_max[1]), np.inf)
    foot = dense[int(np.argmin(dd))]
    c = 0.5 * (p_max + foot)
    lo, hi = c - w, c + w

    fig = new_figure(12.0, 5.6)
    ax0, ax1 = fig.subplots(1, 2, gridspec_kw={"width_ratios": [1.0, 1.25]})
    # whole part, mm
    coarse = program_polyline(program, program.length / 4000.0 if program.length > 0 else 1e-4)
    (l_prog0,) = ax0.plot(coarse[:, 0] * 1e3, coarse[:, 1] * 1e3, color=C_PROG, lw=1.0, label="programmed path")
    (l_act0,) = ax0.plot(act[:, 0] * 1e3, act[:, 1] * 1e3, color=C_ACT, lw=1.0, ls="--", label="actual (table)")
    ax0.plot([c[0] * 1e3], [c[1] * 1e3], "s", ms=11, mfc="none", mec=C_BAD, mew=1.5, label="detail window")
    ax0.set_aspect("equal", adjustable="datalim")
    ax0.set_xlabel("X [mm]")
    ax0.set_ylabel("Y [mm]")
    ax0.set_title("whole path (errors too small to see at this scale)", fontsize=10)
    ax0.grid(True, alpha=0.3)
    ax0.legend(loc="best", fontsize=8)

    # detail, um about the window centre
    def rel(p):
        return (p[:, 0] - c[0]) * 1e6, (p[:, 1] - c[1]) * 1e6

    def window(p, margin=1.2):
        m = np.all(np.isfinite(p), axis=1) & np.all(np.abs(p - c) <= margin * w, axis=1)
        # one neighbour either side so lines run through the frame edges
        m = m | np.roll(m, 1) | np.roll(m, -1)
        q = p.copy()
        q[~m] = np.nan
        return q

    pd = window(dense)
    pa = window(act)
    pc = window(cmd)
    (l_prog,) = ax1.plot(*rel(pd), color=C_PROG, lw=1.4, label="programmed path")
    n_in = int(np.count_nonzero(np.isfinite(pc[:, 0])))
    (l_set,) = ax1.plot(
        *rel(pc),
        ls="none",
        marker="+",
        ms=8 if n_in <= 40 else 5,
        color=C_SET,
        mew=1.2,
        label="setpoints (interpolated, BLU-quantised)",
    )
    n_in = int(np.count_nonzero(np.isfinite(pa[:, 0])))
    (l_act,) = ax1.plot(
        *rel(pa),
        color=C_ACT,
        lw=1.4,
        marker="." if n_in <= 80 else None,
        ms=5,
        label="actual (table)" + (", one dot per sample" if n_in <= 80 else ""),
    )
    ex = np.array([foot[0], p_max[0]])
    ey = np.array([foot[1], p_max[1]])
    (l_err,) = ax1.plot(
        (ex - c[0]) * 1e6,
        (ey - c[1]) * 1e6,
        color=C_BAD,
        lw=2.0,
        label=f"largest contour error {abs(e_max_m) * 1e6:.3f} {UM} ({'outside' if e_max_m > 0 else 'inside'})",
    )
    ax1.set_xlim(-w * 1e6, w * 1e6)
    ax1.set_ylim(-w * 1e6, w * 1e6)
    ax1.set_aspect("equal", adjustable="box")
    ax1.set_xlabel(f"X {_offset_mm(c[0])} [{UM}]")
    ax1.set_ylabel(f"Y {_offset_mm(c[1])} [{UM}]")
    ax1.set_title(
        f"detail at the largest contour error, window {2 * w * 1e6:.0f} {UM} wide (sample {k_max})", fontsize=10
    )
    ax1.grid(True, alpha=0.3)
    ax1.legend(loc="upper left", fontsize=8, framealpha=0.9)
    full_title = f"Programmed and actual trajectory: {title}" if title else "Programmed and actual trajectory"
    fig.suptitle(full_title, fontsize=12)
    paths = save_figure(fig, out_dir, stem, formats, dpi)
    series = {
        "whole_programmed_mm": np.column_stack(line_data(l_prog0)),
        "whole_actual_mm": np.column_stack(line_data(l_act0)),
        "detail_programmed_um": np.column_stack(line_data(l_prog)),
        "detail_setpoints_um": np.column_stack(line_data(l_set)),
        "detail_actual_um": np.column_stack(line_data(l_act)),
        "detail_error_um": np.column_stack(line_data(l_err)),
    }
    meta = {
        "window_center_m": (float(c[0]), float(c[1])),
        "window_half_width_m": float(w),
        "window_m": (float(lo[0]), float(hi[0]), float(lo[1]), float(hi[1])),  # xmin, xmax, ymin, ymax
        "max_error_sample": int(k_max),
        "max_error_point_m": (float(p_max[0]), float(p_max[1])),
        "max_error_m": float(e_max_m),
        "foot_point_m": (float(foot[0]), float(foot[1])),
        "units": {"whole": "mm", "detail": "um about window_center_m"},
    }
    return PlotData("trajectory", full_title, paths, series, meta)


# ----------------------------------------------------------------------------
# polar plot of radial deviation (ballbar style)


@dataclass(frozen=True)
class PolarRun:
    """One circle run for the polar plot: label ('CCW', 'CW', 'measured') and
    table points (N, 2) [m] in the order travelled."""

    label: str
    pts: np.ndarray


def polar_runs(result, pair=None) -> tuple[list[PolarRun], Arc, float]:
    """The circle-test points of ``result`` (and of ``pair``, the run in the
    other direction) after the start transient; the nominal arc and the
    transient skipped [s]."""
    circ = _circle_test(result)
    if circ is None:
        raise ValueError(f"program {result.program.name!r} has no full circle: no polar plot")
    pts, arc, skip = circ
    runs = [PolarRun("CCW" if arc.ccw else "CW", pts)]
    if pair is not None:
        c2 = _circle_test(pair)
        if c2 is None:
            raise ValueError(f"pair program {pair.program.name!r} has no full circle")
        pts2, arc2, _ = c2
        if (
            abs(arc2.radius - arc.radius) > 1e-9
            or math.hypot(arc2.center[0] - arc.center[0], arc2.center[1] - arc.center[1]) > 1e-9
        ):
            raise ValueError("the pair's circle differs from the run's circle (radius or centre)")
        label2 = "CCW" if arc2.ccw else "CW"
        if label2 == runs[0].label:
            label2 += " (2)"
        runs.append(PolarRun(label2, pts2))
    return runs, arc, skip


def polar_plot(
    result,
    out_dir,
    pair=None,
    *,
    stem: str = "polar",
    magnification: float | None = None,
    formats=FORMATS,
    dpi: int = DPI,
    title: str | None = None,
) -> PlotData:
    """Ballbar-style polar plot of the circle test of ``result`` (and of
    ``pair``, overlaid); see :func:`draw_polar`."""
    runs, arc, skip = polar_runs(result, pair)
    name = title or plain_text(f"{result.program.name.replace(' CCW', '').replace(' CW', '')} on {result.machine.name}")
    return draw_polar(
        runs,
        arc.radius,
        arc.center,
        out_dir,
        stem=stem,
        magnification=magnification,
        formats=formats,
        dpi=dpi,
        title=name,
        note=f"first {skip * 1e3:.0f} ms of each run skipped",
    )


def draw_polar(
    runs,
    nominal_radius_m: float,
    nominal_center=(0.0, 0.0),
    out_dir=".",
    *,
    stem="polar",
    magnification: float | None = None,
    formats=FORMATS,
    dpi: int = DPI,
    title: str = "",
    note: str = "",
) -> PlotData:
    """Radial deviation of ``runs`` (:class:`PolarRun`) about their LSC centre
    (one run: its own; two: their common centre, as for the hysteresis H),
    drawn at ``rho = R + M dr`` (module doc), with the nominal circle, the
    least-squares circle and the G band (the two concentric circles through
    the largest and smallest radius) of each run.

    ``magnification`` M defaults to the 1-2-5 number that shows the largest
    deviation band (including 0) as at most half the radius.
    """
    R = float(nominal_radius_m)
    if not runs:
        raise ValueError("draw_polar needs at least one run")
    allp = np.vstack([np.asarray(r.pts, dtype=float) for r in runs])
    cx, cy, _ = fit_circle(allp)
    per = []
    for r in runs:
        p = np.asarray(r.pts, dtype=float)
        th, rad = polar_about(p, (cx, cy))
        # the geometric LSC radius about a given centre is the mean radius
        # (d/dr sum (r_i - r)^2 = 0); with one run this is its own LSC
        r_lsc = float(np.mean(rad))
        per.append({"label": r.label, "theta": th, "dr": rad - R, "lsc_dr": r_lsc - R})
    dr_all = np.concatenate([q["dr"] for q in per])
    span = max(float(dr_all.max()), 0.0) - min(float(dr_all.min()), 0.0)
    M = float(magnification) if magnification is not None else nice_floor(0.5 * R / max(span, 1e-12))
    if not (M > 0 and math.isfinite(M)):
        raise ValueError(f"magnification must be a finite number > 0, got {magnification!r}")

    lo_um = min(float(dr_all.min()), 0.0) * 1e6
    hi_um = max(float(dr_all.max()), 0.0) * 1e6
    div = nice_step(hi_um - lo_um if hi_um > lo_um else 1.0, 4)
    ticks = np.arange(math.floor(lo_um / div - 1e-9), math.ceil(hi_um / div + 1e-9) + 1) * div

    def rho(dr_m):
        return R * 1e3 + M * np.asarray(dr_m) * 1e3  # mm on the plot

    fig = new_figure(7.6, 7.4)
    ax = cast(PolarAxes, fig.add_subplot(projection="polar"))  # what matplotlib makes for "polar"
    full = np.linspace(-math.pi, math.pi, 721)
    ax.plot(full, np.full_like(full, rho(0.0)), color=C_PROG, lw=1.0, label=f"nominal R = {R * 1e3:.3f} mm")
    lines: dict[str, Line2D] = {}  # per run its curve and its least-squares circle
    bands: dict[str, list[Line2D]] = {}  # per run its min and max radius
    colours = [C_ACT, C_ALT, "#2ca02c", "#9467bd"]
    for i, q in enumerate(per):
        col = colours[i % len(colours)]
        (ln,) = ax.plot(
            q["theta"],
            rho(q["dr"]),
            color=col,
            lw=1.2,
            label=f"{q['label']}: G = {(q['dr'].max() - q['dr'].min()) * 1e6:.3f} {UM}",
        )
        lines[q["label"]] = ln
        (lsc,) = ax.plot(
            full,
            np.full_like(full, rho(q["lsc_dr"])),
            color=col,
            lw=0.9,
            ls="--",
            label=f"{q['label']} least-squares circle, R {q['lsc_dr'] * 1e6:+.3f} {UM}",
        )
        band = [
            ax.plot(full, np.full_like(full, rho(edge)), color=col, lw=0.7, ls=":")[0]
            for edge in (q["dr"].min(), q["dr"].max())
        ]
        lines[q["label"] + " lsc"] = lsc
        bands[q["label"]] = band
        ax.fill_between(
            full,
            rho(q["dr"].min()),
            rho(q["dr"].max()),
            color=col,
            alpha=0.08,
            lw=0,
            label=f"{q['label']} G band (min / max radius)",
        )
    r_ticks = rho(ticks * 1e-6)
    ax.set_rorigin(0.0)
    ax.set_rlim(0.0, float(r_ticks[-1]) + 0.15 * (float(r_ticks[-1]) - float(r_ticks[0]) + 1e-9) + 0.02 * R * 1e3)
    ax.set_rticks(r_ticks)
    labels = [f"{t:+g}" if t else "0" for t in ticks]
    labels[-1] += f" {UM}"
    ax.set_yticklabels(labels, fontsize=8)
    for lbl in ax.get_yticklabels():
        lbl.set_bbox({"facecolor": "white", "alpha": 0.75, "edgecolor": "none", "pad": 0.6})
    ax.set_rlabel_position(100.0)
    ax.set_thetagrids(np.arange(0, 360, 45))
    ax.grid(True, alpha=0.4)
    centre_txt = "its LSC centre" if len(runs) == 1 else "the common LSC centre of both runs"
    full_title = (
        f"Radial deviation {TIMES}{M:g} about the nominal radius: {title}\n"
        f"radial ticks: deviation in {UM} ({div:g} {UM}/div), about {centre_txt}" + (f"; {note}" if note else "")
    )
    ax.set_title(full_title, fontsize=10, pad=14)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.05), ncol=2, fontsize=8, frameon=False)
    paths = save_figure(fig, out_dir, stem, formats, dpi)
    series = {}
    for q in per:
        th_d, rho_d = line_data(lines[q["label"]])
        series[q["label"]] = {
            "theta_rad": th_d,
            "rho_mm": rho_d,
            "dr_um": (rho_d - R * 1e3) / M * 1e3,
            "lsc_rho_mm": float(np.mean(line_data(lines[q["label"] + " lsc"])[1])),
            "band_rho_mm": tuple(float(np.mean(line_data(b)[1])) for b in bands[q["label"]]),
        }
    meta = {
        "magnification": M,
        "nominal_radius_m": R,
        "center_m": (float(cx), float(cy)),
        "um_per_div": div,
        "tick_um": ticks,
        "runs": {
            q["label"]: {
                "lsc_dr_m": float(q["lsc_dr"]),
                "dr_min_m": float(q["dr"].min()),
                "dr_max_m": float(q["dr"].max()),
                "g_m": float(q["dr"].max() - q["dr"].min()),
            }
            for q in per
        },
    }
    if len(runs) == 2:
        meta["hysteresis_m"] = hysteresis(runs[0].pts, runs[1].pts)
    return PlotData("polar", full_title, paths, series, meta)


# ----------------------------------------------------------------------------
# per-axis following error and DAC


def axis_plot(
    result, out_dir, *, stem: str = "axes", formats=FORMATS, dpi: int = DPI, title: str | None = None
) -> PlotData:
    """Following error (cmd - encoder) and DAC output of both axes against
    time, with the saturated samples, the fault trip and the end of the
    program marked."""
    m = result.machine
    axes = {}
    for ax in ("x", "y"):
        a = result.axis(ax)
        p = m.axis(ax)
        axes[ax] = {
            "ferr_m": a.ferr_m,
            "dac_v": a.dac_v,
            "saturated": a.saturated,
            "fault": a.fault,
            "fault_sample": a.fault_sample,
            "umax_v": p.umax_v,
            "ferror_limit_m": p.ferror_limit_m,
        }
    t_end = result.n_program_samples * result.ts_ns * 1e-9
    return draw_axes(
        result.t_s,
        axes,
        out_dir,
        stem=stem,
        t_program_end_s=t_end,
        formats=formats,
        dpi=dpi,
        title=title or plain_text(f"{result.program.name} on {result.machine.name}"),
    )


def draw_axes(
    t_s, axes: dict, out_dir, *, stem="axes", t_program_end_s=None, formats=FORMATS, dpi: int = DPI, title=""
) -> PlotData:
    """``axes``: ``{'x': {...}, 'y': {...}}`` with ``ferr_m``, ``dac_v``,
    ``saturated`` and ``fault`` arrays, and ``fault_sample``, ``umax_v``,
    ``ferror_limit_m`` (None or 0 when unknown)."""
    t = np.asarray(t_s, dtype=float)
    fmax = max(float(np.max(np.abs(a["ferr_m"]))) for a in axes.values()) if t.size else 0.0
    lim = max(float(a.get("ferror_limit_m") or 0.0) for a in axes.values())
    show_lim = lim > 0 and fmax > 0.5 * lim
    scale, unit = (1e3, "mm") if max(fmax, lim if show_lim else 0.0) >= 1e-3 else (1e6, UM)
    fig = new_figure(11.0, 6.4)
    a0, a1 = fig.subplots(2, 1, sharex=True)
    cols = {"x": C_ACT, "y": C_ALT}
    drawn = {}
    markers: dict[str, np.ndarray | float] = {}  # saturated samples' times, fault times [s]
    for name, a in axes.items():
        col = cols.get(name, None)
        (lf,) = a0.plot(t, np.asarray(a["ferr_m"]) * scale, color=col, lw=1.1, label=f"{name.upper()} following error")
        (ld,) = a1.plot(t, np.asarray(a["dac_v"]), color=col, lw=1.1, label=f"{name.upper()} DAC output")
        drawn[f"{name}_ferr"] = lf
        drawn[f"{name}_dac"] = ld
        sat = np.asarray(a["saturated"], dtype=bool)
        if sat.any():
            (ls,) = a1.plot(
                t[sat],
                np.asarray(a["dac_v"])[sat],
                ls="none",
                marker="x",
                ms=5,
                color=C_BAD,
                label=f"{name.upper()} saturated at \u00b1{a.get('umax_v', float('nan')):g} V "
                f"({int(sat.sum())} samples)",
            )
            markers[f"{name}_saturated_t_s"] = np.asarray(ls.get_xdata(), dtype=float)
        k = a.get("fault_sample")
        flt = np.asarray(a["fault"], dtype=bool)
        if k is not None or flt.any():
            k0 = int(k) if k is not None else int(np.nonzero(flt)[0][0])
            for axx in (a0, a1):
                axx.axvline(
                    t[k0],
                    color=C_BAD,
                    ls="--",
                    lw=1.4,
                    label=f"{name.upper()} fault: following error over limit (t = {t[k0]:.4f} s)"
                    if axx is a0
                    else None,
                )
            if flt.any():
                idx = np.nonzero(flt)[0]
                a1.axvspan(t[idx[0]], t[idx[-1]], color=C_BAD, alpha=0.08, lw=0, label=f"{name.upper()} drive disabled")
            markers[f"{name}_fault_t_s"] = float(t[k0])
    if show_lim:
        for sgn in (1, -1):
            a0.axhline(
                sgn * lim * scale,
                color="0.3",
                ls=":",
                lw=1.0,
                label=f"alarm limit \u00b1{lim * scale:g} {unit}" if sgn > 0 else None,
            )
    dmax = max(float(np.max(np.abs(a["dac_v"]))) for a in axes.values()) if t.size else 0.0
    umax = max(float(a.get("umax_v") or 0.0) for a in axes.values())
    if umax > 0 and dmax > 0.5 * umax:
        for sgn in (1, -1):
            a1.axhline(sgn * umax, color="0.3", ls=":", lw=1.0, label=f"\u00b1Umax = {umax:g} V" if sgn > 0 else None)
    if t_program_end_s is not None:
        for axx in (a0, a1):
            axx.axvline(
                t_program_end_s,
                color="0.4",
                ls="-.",
                lw=0.9,
                label="program end (then settling)" if axx is a0 else None,
            )
    a0.set_ylabel(f"following error cmd \u2212 encoder [{unit}]")
    a1.set_ylabel("DAC output [V]")
    a1.set_xlabel("time t = k Ts [s]")
    txt = f" (|U| \u2264 {umax:g} V)" if umax else ""
    a1.set_title(f"DAC output (velocity command){txt}", fontsize=10)
    a0.set_title("following (tracking) error per axis: not the contour error", fontsize=10)
    for axx in (a0, a1):
        axx.grid(True, alpha=0.3)
        axx.legend(loc="best", fontsize=8)
    full_title = f"Feed drives: {title}" if title else "Feed drives"
    fig.suptitle(full_title, fontsize=12)
    paths = save_figure(fig, out_dir, stem, formats, dpi)
    series: dict[str, np.ndarray | float] = {k: np.asarray(v.get_ydata(), dtype=float) for k, v in drawn.items()}
    series["t_s"] = np.asarray(drawn[next(iter(drawn))].get_xdata(), dtype=float)
    series.update(markers)
    meta = {
        "ferr_unit": unit,
        "ferr_scale": scale,
        "umax_v": umax,
        "ferror_limit_m": lim,
        "fault_t_s": {k[:-10]: v for k, v in markers.items() if k.endswith("_fault_t_s")},
    }
    return PlotData("axes", full_title, paths, series, meta)


# ----------------------------------------------------------------------------
# contour error along the path


def contour_plot(
    result, out_dir, *, stem: str = "contour", formats=FORMATS, dpi: int = DPI, title: str | None = None
) -> PlotData:
    """Contour error of the table (and of the setpoints, i.e. the
    interpolator's own error with BLU quantisation) along the path: against
    the angle travelled for a circle test, against path length otherwise."""
    prog = result.program
    ce = run_contour_error(result)
    ce_cmd = contour_error(prog, result.command_xy, result.segment)
    which, s = path_position(prog, result.actual_xy, result.segment)
    which_c, s_c = path_position(prog, result.command_xy, result.segment)
    circle = prog.circle() if prog.is_single_circle else None
    bounds = []
    skip_x = None
    if circle is not None:
        i = prog.segments.index(circle)
        start_len = sum(seg.length for seg in prog.segments[:i])
        x = np.where(which == i, (s - start_len) / circle.radius, np.nan) * 180 / math.pi
        xc = np.where(which_c == i, (s_c - start_len) / circle.radius, np.nan) * 180 / math.pi
        xlabel = f"angle travelled on the circle from its start [deg] ({'CCW' if circle.ccw else 'CW'})"
        circ = _circle_test(result)
        if circ is not None:
            skip_x = circ[2] * circle.feed_m_s / circle.radius * 180 / math.pi
        x_unit = "deg"
    else:
        x, xc = s * 1e3, s_c * 1e3
        xlabel = "path length from the program start [mm]"
        acc = 0.0
        for seg in prog.segments[:-1]:
            acc += seg.length
            bounds.append(acc * 1e3)
        x_unit = "mm"
    name = title or plain_text(f"{prog.name} on {result.machine.name}")
    return draw_contour(
        x,
        ce,
        xc,
        ce_cmd,
        out_dir,
        stem=stem,
        xlabel=xlabel,
        x_unit=x_unit,
        segment_bounds=bounds,
        skip_until=skip_x,
        formats=formats,
        dpi=dpi,
        title=name,
    )


def draw_contour(
    x,
    ce_m,
    x_cmd,
    ce_cmd_m,
    out_dir,
    *,
    stem="contour",
    xlabel="",
    x_unit="",
    segment_bounds=(),
    skip_until=None,
    formats=FORMATS,
    dpi: int = DPI,
    title="",
) -> PlotData:
    """Contour error [um] of the table against ``x``; ``ce_cmd_m`` of the
    setpoints for comparison (None to leave out)."""
    x = np.asarray(x, dtype=float)
    e = np.asarray(ce_m, dtype=float)
    ok = np.isfinite(x) & np.isfinite(e)
    fig = new_figure(11.0, 5.0)
    ax = fig.add_subplot()
    lc = None
    if ce_cmd_m is not None:
        xc = np.asarray(x_cmd, dtype=float)
        ec = np.asarray(ce_cmd_m, dtype=float)
        okc = np.isfinite(xc) & np.isfinite(ec)
        (lc,) = ax.plot(
            xc[okc], ec[okc] * 1e6, color="0.72", lw=0.6, label="setpoints (interpolator error + BLU quantisation)"
        )
    (la,) = ax.plot(x[ok], e[ok] * 1e6, color=C_ACT, lw=1.2, label="actual (table): servo + interpolator")
    k = int(np.argmax(np.where(ok, np.abs(e), -np.inf))) if ok.any() else None
    if k is not None:
        ax.plot(
            [x[k]],
            [e[k] * 1e6],
            "o",
            mfc="none",
            mec=C_BAD,
            ms=9,
            mew=1.5,
            label=f"largest |error| {abs(e[k]) * 1e6:.3f} {UM} at {x[k]:.1f} {x_unit}",
        )
    ax.axhline(0.0, color=C_PROG, lw=0.8)
    if len(segment_bounds):
        # one path (NaN between the boundaries), not an artist per boundary: a program may have 10^6 segments
        b = np.asarray(segment_bounds, dtype=float)
        bx = np.column_stack([b, b, np.full(b.size, np.nan)]).ravel()
        by = np.tile([0.0, 1.0, np.nan], b.size)
        ax.plot(bx, by, color="0.6", ls=":", lw=0.8, transform=ax.get_xaxis_transform(), scaley=False)
    if len(segment_bounds):
        ax.plot([], [], color="0.6", ls=":", lw=0.8, label="segment boundaries")
    if skip_until:
        ax.axvspan(0.0, skip_until, color="0.5", alpha=0.12, lw=0, label="start transient (left out of ISO 230-4)")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(f"contour error [{UM}] (+ outside)")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=3, fontsize=8, frameon=False)
    full_title = f"Contour error along the path: {title}" if title else "Contour error along the path"
    ax.set_title(full_title, fontsize=11)
    paths = save_figure(fig, out_dir, stem, formats, dpi)
    series = {"x": np.asarray(la.get_xdata(), dtype=float), "error_um": np.asarray(la.get_ydata(), dtype=float)}
    if lc is not None:
        series["x_setpoints"] = np.asarray(lc.get_xdata(), dtype=float)
        series["setpoint_error_um"] = np.asarray(lc.get_ydata(), dtype=float)
    meta = {
        "x_unit": x_unit,
        "xlabel": xlabel,
        "max_index": k,
        "max_abs_error_m": float(abs(e[k])) if k is not None else None,
        "skip_until": skip_until,
    }
    return PlotData("contour", full_title, paths, series, meta)


# ----------------------------------------------------------------------------


def plot_run(result, out_dir, pair=None, *, formats=FORMATS) -> dict:
    """Every plot of a run into ``out_dir``: ``{name: PlotData}``; the polar
    plot only when the program has a full circle."""
    out = {
        "trajectory": trajectory_plot(result, out_dir, formats=formats),
        "contour": contour_plot(result, out_dir, formats=formats),
        "axes": axis_plot(result, out_dir, formats=formats),
    }
    if result.program.circle() is not None and _circle_test(result) is not None:
        out["polar"] = polar_plot(result, out_dir, pair, formats=formats)
    if pair is not None:
        out["trajectory_pair"] = trajectory_plot(pair, out_dir, stem="trajectory_pair", formats=formats)
        out["contour_pair"] = contour_plot(pair, out_dir, stem="contour_pair", formats=formats)
        out["axes_pair"] = axis_plot(pair, out_dir, stem="axes_pair", formats=formats)
    return out
