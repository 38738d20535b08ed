"""The report of a run: diagnostics in plain words and one self-contained
HTML file (figures embedded as base64 PNG, no external references).

- the findings come from :func:`cnc_analysis.advice.diagnosis.diagnose`;
- :func:`render_html` builds the page; every piece of text put into it goes
  through :func:`html.escape`;
- :func:`write_run_artifacts` writes ``plots/`` and ``report.html`` into an
  existing run directory (the batch CLI and the ROS runner call it).
"""

from __future__ import annotations

import base64
import datetime as _dt
import html
import json
import math
import platform
import re
import subprocess
import sys
from importlib.metadata import version
from pathlib import Path

import matplotlib
import numpy as np
import scipy

from cnc_analysis.advice.advisor import advise_result
from cnc_analysis.advice.diagnosis import diagnose
from cnc_analysis.metrics.circle import pair_figures
from cnc_analysis.metrics.interpolator_error import interpolator_figures
from cnc_analysis.metrics.motion import motion_figures
from cnc_analysis.metrics.run_summary import LatencyHistogram, LatencyReport, RunSummary
from cnc_analysis.metrics.summary import scheduling_text, summarize
from cnc_analysis.model.machine import AXES
from cnc_analysis.presentation.motion_plots import energy_plot, feed_plot
from cnc_analysis.presentation.motion_report import motion_diagnosis, motion_section
from cnc_analysis.presentation.plots import plot_run
from cnc_axis_drive.params import PARAM_SPECS
from cnc_base.files import write_atomic
from cnc_base.jsonfmt import json_default
from cnc_base.units import UM, fmt_um
from cnc_interp.program.geometry import Arc


def _f(v, fmt="{:.4g}") -> str:
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        return fmt.format(float(v)) if math.isfinite(v) else str(v)
    return str(v)


# ----------------------------------------------------------------------------
# provenance


def package_version() -> str:
    """This package's version: installed metadata, else its package.xml."""
    try:
        return version("cnc_analysis")
    except Exception:  # noqa: BLE001  (not installed: running from the source tree)
        pass
    here = Path(__file__).resolve().parent
    for cand in (here.parent / "package.xml", here.parents[2] / "share" / "cnc_analysis" / "package.xml"):
        try:
            m = re.search(r"<version>([^<]+)</version>", cand.read_text())
        except OSError:
            continue
        if m:
            return m.group(1).strip()
    return "unknown"


def git_revision() -> str | None:
    """``git describe --always --dirty`` of the source tree, if it is one."""
    try:
        r = subprocess.run(
            ["git", "describe", "--always", "--dirty"],
            cwd=Path(__file__).resolve().parent,
            capture_output=True,
            text=True,
            timeout=5,
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return r.stdout.strip() or None if r.returncode == 0 else None


def software_versions() -> dict:
    v = {
        "cnc_analysis": package_version(),
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "matplotlib": matplotlib.__version__,
        "python": platform.python_version(),
        "platform": platform.platform(),
    }
    rev = git_revision()
    if rev:
        v["source revision (git)"] = rev
    return v


# ----------------------------------------------------------------------------
# HTML

_CSS = """
body{font-family:system-ui,-apple-system,"Segoe UI",Helvetica,Arial,sans-serif;max-width:1200px;margin:1.5em auto;
padding:0 1em;color:#222;line-height:1.4}
h1{font-size:1.5em}h2{font-size:1.2em;border-bottom:1px solid #ccc;padding-bottom:.2em;margin-top:1.6em}
table{border-collapse:collapse;margin:.5em 0}td,th{border:1px solid #ccc;padding:.2em .6em}
th{background:#f0f0f0;text-align:left}td.n{text-align:right;font-variant-numeric:tabular-nums}
tr.diff td{background:#fff4d6}figure{margin:1em 0}figure img{max-width:100%;border:1px solid #ddd}
figcaption{font-size:.9em;color:#555}ul.diag li{margin:.3em 0}pre{background:#f7f7f7;padding:.6em;overflow:auto;
font-size:.85em}.meta{color:#555;font-size:.9em}
"""

_FIG_CAPTIONS = {
    "trajectory": "Programmed path, setpoints and actual (table) path: whole part and the detail where the contour "
    "error is largest (as the paper's Fig. 5/6).",
    "polar": "Radial deviation about the least-squares centre, magnified about the nominal radius (ballbar style), "
    "with the least-squares circle and the G band.",
    "contour": "Contour error along the path (signed, positive outside), of the table and of the setpoints.",
    "axes": "Following error and DAC output of each axis against time, with saturation and fault markers.",
    "trajectory_pair": "The other direction: programmed and actual trajectory.",
    "contour_pair": "The other direction: contour error along the path.",
    "axes_pair": "The other direction: following error and DAC output.",
    "feed": "Feed along the path: programmed F, planned (setpoints) and achieved (table).",
    "energy": "Laser energy per mm along the path against its nominal S/F (above 1: overburn where the head slows).",
}


def _e(s) -> str:
    return html.escape(str(s), quote=True)


def _table(header, rows, num_cols=None, diff_rows=()) -> str:
    num_cols = set(range(1, len(header))) if num_cols is None else set(num_cols)
    h = "".join(f"<th>{_e(c)}</th>" for c in header)
    body = []
    for i, r in enumerate(rows):
        cls = ' class="diff"' if i in diff_rows else ""
        cells = "".join(
            f'<td class="n">{_e(c)}</td>' if j in num_cols else f"<td>{_e(c)}</td>" for j, c in enumerate(r)
        )
        body.append(f"<tr{cls}>{cells}</tr>")
    return f"<table><thead><tr>{h}</tr></thead><tbody>{''.join(body)}</tbody></table>"


def _img(path: Path) -> str:
    data = base64.b64encode(Path(path).read_bytes()).decode("ascii")
    return f'<img alt="{_e(Path(path).stem)}" src="data:image/png;base64,{data}">'


def _machine_rows(machine):
    dx, dy = machine.x.to_dict(), machine.y.to_dict()
    rows, diff = [], []
    for i, (name, (unit, desc, *_)) in enumerate(PARAM_SPECS.items()):
        rows.append([name, unit, _f(dx.get(name), "{:.6g}"), _f(dy.get(name), "{:.6g}"), desc])
        if dx.get(name) != dy.get(name):
            diff.append(i)
    return rows, diff


def _derived_rows(s: RunSummary):
    def row(label, key, scale=1.0, fmt="{:.3f}"):
        vals = [getattr(s.axis(a), key) for a in AXES]
        return [label] + [_f(None if v is None else v * scale, fmt) for v in vals]

    return [
        row("Kp [bit/m]", "kp_bit_per_m", 1.0, "{:.6g}"),
        row(f"BLU [{UM}]", "blu_m", 1e6),
        row("B_eq [N m s/rad]", "b_eq_nm_s_per_rad", 1.0, "{:.5g}"),
        row("tau velocity loop [ms]", "tau_s", 1e3, "{:.4f}"),
        row("K_omega [rad/s per V]", "k_omega_rad_s_per_v", 1.0, "{:.3f}"),
        row("K_s servo gain [1/s]", "ks_per_s", 1.0, "{:.3f}"),
        row("top speed at Umax [mm/min]", "vmax_m_s", 6e4, "{:.0f}"),
        row(f"F/K_s steady following error [{UM}]", "steady_following_error_at_feed_m", 1e6),
        row(f"max following error [{UM}]", "max_following_error_m", 1e6),
        row("max |DAC| [V]", "max_abs_dac_v", 1.0, "{:.4f}"),
        row("max |current| [A]", "max_abs_current_a", 1.0, "{:.4f}"),
        row("saturated samples", "saturated_samples", 1.0, "{:.0f}"),
        ["fault at sample"] + [_f(s.axis(a).fault_sample) for a in AXES],
    ]


def _iso_rows(circles):
    """Rows of the ISO 230-4 table, one column per :class:`CircleSummary`."""

    def r(label, key, nd=3):
        return [label] + [fmt_um(getattr(c.metrics, key), nd) for c in circles]

    return [
        ["points"] + [str(c.metrics.n_points) for c in circles],
        ["nominal radius [mm]"] + [f"{c.metrics.nominal_radius_m * 1e3:.3f}" for c in circles],
        ["start transient skipped [ms]"] + [f"{c.transient_skipped_s * 1e3:.0f}" for c in circles],
        ["LSC radius [mm]"] + [f"{c.metrics.lsc_radius_m * 1e3:.6f}" for c in circles],
        r(f"LSC centre X [{UM}]", "center_x_m"),
        r(f"LSC centre Y [{UM}]", "center_y_m"),
        r(f"LSC centre offset [{UM}]", "center_offset_m"),
        r(f"radial deviation F max [{UM}]", "radial_deviation_max_m"),
        r(f"radial deviation F min [{UM}]", "radial_deviation_min_m"),
        r(f"circular deviation G [{UM}]", "circular_deviation_m"),
        [f"radius loss (mean radius about nominal centre) [{UM}]"] + [fmt_um(c.radius_loss_m) for c in circles],
        r(f"2nd-harmonic (mismatch) ellipse [{UM}]", "ellipse_amplitude_m"),
        ["ellipse major axis [deg]"] + [f"{c.metrics.ellipse_orientation_deg:.1f}" for c in circles],
    ]


def _prediction_rows(s: RunSummary):
    c = s.circle
    assert c is not None, "the closed forms are those of the summary's circle test"
    p = c.predicted
    return [
        [
            f"radius loss [{UM}], sampled loop R (1 - |G(e^jwTs)|), mean of X and Y",
            fmt_um(c.radius_loss_m),
            fmt_um(p.radius_loss_m),
        ],
        [f"radius loss of X alone / Y alone [{UM}]", "-", f"{fmt_um(p.radius_loss_x_m)} / {fmt_um(p.radius_loss_y_m)}"],
        [f"radius loss, continuous loop K_s/(tau s^2 + s + K_s) [{UM}]", "-", fmt_um(p.radius_loss_continuous_m)],
        [
            f"45-deg mismatch ellipse (F/2)|1/K_sx - 1/K_sy| [{UM}]",
            fmt_um(c.metrics.ellipse_amplitude_m),
            fmt_um(p.mismatch_ellipse_m),
        ],
        [
            f"X following error, max vs F/K_sx [{UM}]",
            fmt_um(s.x.max_following_error_m),
            fmt_um(s.x.steady_following_error_at_feed_m),
        ],
        [
            f"Y following error, max vs F/K_sy [{UM}]",
            fmt_um(s.y.max_following_error_m),
            fmt_um(s.y.steady_following_error_at_feed_m),
        ],
    ]


def _program_rows(program, limit=200):
    rows = []
    for i, seg in enumerate(program.segments[:limit]):
        kind = (
            ("G0" if getattr(seg, "rapid", False) else "G1")
            if not isinstance(seg, Arc)
            else ("G3" if seg.ccw else "G2")
        )
        extra = (
            f"centre ({seg.center[0] * 1e3:.4f}, {seg.center[1] * 1e3:.4f}) R {seg.radius * 1e3:.4f}"
            if isinstance(seg, Arc)
            else ""
        )
        rows.append(
            [
                str(i),
                kind,
                f"({seg.start[0] * 1e3:.4f}, {seg.start[1] * 1e3:.4f})",
                f"({seg.end[0] * 1e3:.4f}, {seg.end[1] * 1e3:.4f})",
                extra,
                f"{seg.feed_m_s * 6e4:.1f}",
                str(getattr(seg, "line_no", "") or ""),
            ]
        )
    return rows


def _latency_svg(hist: LatencyHistogram, late_after_s: float, width: int = 640, height: int = 160) -> str:
    """The latency histogram as an inline SVG (log count scale, as
    LinuxCNC's latency-histogram shows it); the late threshold as a red line."""
    counts = list(hist.counts) + [hist.over]
    nb = len(counts)
    top = max(1.0, math.log10(max(counts) + 1))
    bw = (width - 40) / nb
    bars = []
    for i, n in enumerate(counts):
        h = (height - 30) * math.log10(n + 1) / top
        x = 30 + i * bw
        color = "#c33" if i == nb - 1 else "#47a"
        bars.append(
            f'<rect x="{x:.1f}" y="{height - 20 - h:.1f}" width="{max(bw - 1, 1):.1f}" height="{h:.1f}" '
            f'fill="{color}"><title>{_e(_bin_label(hist, i, nb))}: {n}</title></rect>'
        )
    xl = 30 + (late_after_s / hist.bin_s) * bw
    top_us = hist.bin_s * (nb - 1) * 1e6
    return (
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" role="img" '
        f'aria-label="latency histogram">{"".join(bars)}'
        f'<line x1="{xl:.1f}" y1="5" x2="{xl:.1f}" y2="{height - 20}" stroke="#c00" stroke-dasharray="4 3"/>'
        f'<text x="30" y="{height - 5}" font-size="11">0</text>'
        f'<text x="{width - 130}" y="{height - 5}" font-size="11">{top_us:.0f} {_e(UM[0])}s | over</text>'
        f'<text x="{xl + 3:.1f}" y="15" font-size="11" fill="#c00">late</text></svg>'
    )


def _bin_label(hist: LatencyHistogram, i: int, nb: int) -> str:
    b = hist.bin_s * 1e6
    return f"over {b * (nb - 1):.0f} us" if i == nb - 1 else f"{b * i:.0f}..{b * (i + 1):.0f} us"


def _latency_parts(lat: LatencyReport) -> list[str]:
    us = lambda v: f"{v * 1e6:.1f}"  # noqa: E731
    assert lat.histogram is not None, "a latency report of samples has its histogram"
    rows = [
        ["p50", us(lat.p50_s)],
        ["p99", us(lat.p99_s)],
        ["p99.9", us(lat.p99_9_s)],
        ["max", us(lat.max_s)],
        ["mean", us(lat.mean_s)],
    ]
    out = [
        "<h2>Real-time latency</h2>",
        f"<p>Lateness of each of the {lat.samples} samples: the wall time it was published minus the time it "
        f"fell due (k Ts after the start), as LinuxCNC's latency-histogram measures its servo thread. "
        f"<b>{lat.late_samples}</b> samples ({lat.late_fraction * 100:.3f} %) were late, more than "
        f"{us(lat.late_after_s)} {_e(UM[0])}s (one Ts) after due.</p>",
        _table(["lateness", f"[{UM[0]}s]"], rows),
        f"<figure>{_latency_svg(lat.histogram, lat.late_after_s)}<figcaption>samples per "
        f"{us(lat.histogram.bin_s)} {_e(UM[0])}s bin (log scale); the dashed line is the late threshold, "
        f"the last bar the samples beyond the range</figcaption></figure>",
    ]
    if lat.worst_overruns:
        out.append(
            _table(
                ["overrun: sample", "due [ms]", f"lateness [{UM[0]}s]"],
                [[str(w.sample), f"{w.due_s * 1e3:.3f}", us(w.lateness_s)] for w in lat.worst_overruns],
            )
        )
    return out


def _drive_latency_parts(reports, scheduling) -> list[str]:
    """Realtime: each drive's receive lateness (arrival of setpoint k after
    t0 + k Ts) and the scheduling each servo-path node got."""
    us = lambda v: f"{v * 1e6:.1f}"  # noqa: E731
    out: list[str] = []
    rows = [
        [f"{ax} drive", str(r.samples), us(r.p50_s), us(r.p99_s), us(r.p99_9_s), us(r.max_s), str(r.late_samples)]
        for ax, r in reports.items()
        if r is not None and r.samples
    ]
    if rows:
        out.append("<h2>Drive receive lateness</h2>")
        out.append(
            "<p>When each setpoint reached the drive, after it fell due (t0 + k Ts): the publisher's "
            "lateness plus the middleware's delivery. A sample is late when it arrives more than one Ts "
            "after due.</p>"
        )
        out.append(
            _table(
                ["drive", "samples", "p50 [us]", "p99 [us]", "p99.9 [us]", "max [us]", "late"],
                rows,
            )
        )
    if scheduling:
        out.append(
            _table(
                ["servo-path node", "scheduling"], [[_e(n), _e(scheduling_text(st))] for n, st in scheduling.items()]
            )
        )
    return out


def render_html(
    result,
    summary: RunSummary,
    plot_paths: dict | None = None,
    *,
    pair_summary: RunSummary | None = None,
    diagnostics: list[str] | None = None,
    interpolator: dict | None = None,
    hysteresis_m: float | None = None,
    now: _dt.datetime | None = None,
    command: list[str] | None = None,
    advice=None,
    motion: dict | None = None,
) -> str:
    """The report page as a string. ``plot_paths``: ``{name: {'png': path}}``
    (embedded as base64 PNG); ``advice``: an :class:`~cnc_analysis.advice.advisor.Advice`
    for the "Gain advice" section."""
    now = now or _dt.datetime.now(_dt.UTC)
    s = summary
    prog, mach = result.program, result.machine
    title = f"Contouring report: {prog.name} on {mach.name}"
    diags = (
        diagnostics
        if diagnostics is not None
        else diagnose(s, pair_summary=pair_summary, interpolator=interpolator, hysteresis_m=hysteresis_m)
    )
    if motion is not None and diagnostics is None:
        diags = list(diags) + motion_diagnosis(motion, result.config.get("planner"))
    parts = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        f"<title>{_e(title)}</title><style>{_CSS}</style></head><body>",
        f"<h1>{_e(title)}</h1>",
        f'<p class="meta">{_e(now.isoformat(timespec="seconds"))} &middot; F {s.program.feed_m_s * 6e4:.0f} mm/min'
        f" &middot; Ts {s.sampling.ts_ns / 1e3:.3f} {_e(UM[0])}s ({_e(s.sampling.options.get('ts_rule', '?'))} rule)"
        f" &middot; scheme {_e(s.sampling.options.get('scheme', '?'))} &middot; {s.sampling.n_samples} samples</p>",
        "<h2>Diagnosis</h2>",
        '<ul class="diag">',
        *[f"<li>{_e(d)}</li>" for d in diags],
        "</ul>",
    ]
    if advice is not None:
        parts += [
            "<h2>Gain advice</h2>",
            "<p>Each axis' servo gain K_s estimated from this run's circle, and the change that "
            "re-matches them (also: <code>cnc-advise</code>).</p>",
            '<ul class="diag">',
            *[f"<li>{_e(ln)}</li>" for ln in advice.text.splitlines()],
            "</ul>",
        ]
    ce = s.contour_error
    parts += [
        "<h2>Contour error</h2>",
        "<p>Signed perpendicular distance from the table to the programmed path, positive outside.</p>",
        _table(
            ["", f"max |e| [{UM}]", f"RMS [{UM}]", f"max outside [{UM}]", f"max inside [{UM}]", "samples"],
            [
                [
                    "table",
                    fmt_um(ce.max_abs_m),
                    fmt_um(ce.rms_m),
                    fmt_um(ce.max_outside_m),
                    fmt_um(ce.max_inside_m),
                    str(ce.samples),
                ]
            ],
        ),
    ]
    lat = s.graph.latency if s.graph is not None else None
    if lat is not None and lat.samples:
        parts += _latency_parts(lat)
    if s.graph is not None:
        parts += _drive_latency_parts(s.graph.drive_latency, s.graph.scheduling)
    if interpolator:
        parts.append(
            _table(
                ["interpolator (no servo)", "value"],
                [
                    ["scheme", interpolator["scheme"]],
                    [f"max radial drift on arcs [{UM}]", fmt_um(interpolator["max_radial_drift_m"])],
                    [f"chord error [{UM}]", fmt_um(interpolator["chord_error_m"])],
                    [
                        f"setpoints' largest contour error (with BLU rounding) [{UM}]",
                        fmt_um(interpolator["setpoint_max_abs_m"]),
                    ],
                ],
            )
        )
    if motion is not None:
        parts.append(motion_section(motion, result.config.get("planner")))
    circles = [c for c in (s.circle, pair_summary.circle if pair_summary is not None else None) if c]
    if circles:
        parts += ["<h2>Circle test (ISO 230-4)</h2>", _table([""] + [c.direction for c in circles], _iso_rows(circles))]
        if hysteresis_m is not None:
            parts.append(
                f"<p>circular hysteresis H (CW against CCW, common LSC centre): "
                f"<b>{_e(fmt_um(hysteresis_m))} {_e(UM)}</b></p>"
            )
        parts += [
            "<h2>Closed-form predictions and simulation</h2>",
            _table(["quantity", "simulated", "closed form"], _prediction_rows(s)),
        ]
    if plot_paths:
        parts.append("<h2>Figures</h2>")
        order = ["trajectory", "polar", "contour", "axes", "trajectory_pair", "contour_pair", "axes_pair"]
        for name in sorted(plot_paths, key=lambda n: order.index(n) if n in order else len(order)):
            p = plot_paths[name].get("png")
            if p is None:
                continue
            parts.append(f"<figure>{_img(p)}<figcaption>{_e(_FIG_CAPTIONS.get(name, name))}</figcaption></figure>")
    rows, diff = _machine_rows(mach)
    parts += [
        f"<h2>Machine parameters: {_e(mach.name)}</h2>",
        f'<p class="meta">from {_e(mach.source or "(built in code)")}; rows that differ between the axes are '
        f"highlighted; Fmax {mach.fmax_mm_min:g} mm/min</p>",
        _table(["parameter", "unit", "X", "Y", "meaning"], rows, num_cols={2, 3}, diff_rows=diff),
        "<h2>Derived figures</h2>",
        _table(["", "X", "Y"], _derived_rows(s)),
    ]
    sampling = s.sampling.to_dict()
    cfg = {**sampling, **{k: v for k, v in result.config.items() if k not in sampling}}
    parts += [
        "<h2>Provenance</h2>",
        _table(["configuration", "value"], [[k, _f(v, "{:.6g}")] for k, v in cfg.items()], num_cols=set()),
        f"<p>program <b>{_e(prog.name)}</b>, source {_e(prog.source or '(generated)')}, "
        f"{len(prog.segments)} segments, {prog.length * 1e3:.3f} mm (coordinates in mm, feed in mm/min)</p>",
        _table(["#", "move", "start", "end", "arc", "F", "line"], _program_rows(prog), num_cols={0, 5, 6}),
    ]
    if len(prog.segments) > 200:
        parts.append(f"<p>... and {len(prog.segments) - 200} more segments</p>")
    vers = software_versions()
    if command is None:
        command = list(sys.argv)
    parts += [
        _table(["software", "version"], list(vers.items()), num_cols=set()),
        f"<p>command: <code>{_e(' '.join(command))}</code></p>",
        f"<p>report written {_e(now.isoformat(timespec='seconds'))}</p>",
        "<details><summary>summary (JSON)</summary>",
        f"<pre>{_e(json.dumps(s.to_dict(), indent=2, default=json_default))}</pre></details>",
        "</body></html>",
    ]
    return "\n".join(parts)


def write_run_artifacts(
    result, summary: RunSummary, out_dir, pair=None, *, formats=("png", "svg"), now: _dt.datetime | None = None
) -> dict:
    """Write every plot into ``out_dir/plots/`` and ``out_dir/report.html``.

    ``out_dir`` must exist (the caller owns it and its summary.json);
    ``pair`` is the run of the same circle in the other direction, overlaid
    on the polar plot and used for the hysteresis H. Returns
    ``{'plots': {name: {fmt: Path}}, 'report': Path}``.
    """
    out = Path(out_dir)
    if not out.is_dir():
        raise ValueError(f"output directory {out} does not exist")
    fm = tuple(formats)
    if "png" not in fm:
        fm = ("png",) + fm  # the report embeds the PNGs
    plots = plot_run(result, out / "plots", pair, formats=fm)

    motion = motion_figures(result)
    plots["feed"] = feed_plot(result, motion, out / "plots", formats=fm)
    if motion["energy"]["worst_ratio"] is not None:
        plots["energy"] = energy_plot(result, motion, out / "plots", formats=fm)
    paths = {name: dict(pd.paths) for name, pd in plots.items()}
    pair_summary = summarize(pair) if pair is not None else None
    hyst = summary.circle.hysteresis_m if summary.circle is not None else None  # a program that runs both ways
    if pair is not None:
        pf = pair_figures(result, pair)
        hyst = pf["hysteresis_m"] if pf else None
    interp = interpolator_figures(result)
    # the advisor's estimate and recommendation with its closed-form prediction (no re-simulation here)
    try:
        advice = advise_result(result, verify=False) if result.program.circle() is not None else None
    except ValueError:  # e.g. an interrupted run that never reached its steady circle
        advice = None
    page = render_html(
        result,
        summary,
        paths,
        pair_summary=pair_summary,
        interpolator=interp,
        hysteresis_m=hyst,
        now=now,
        advice=advice,
        motion=motion,
    )
    rp = out / "report.html"
    write_atomic(rp, page, "report")
    return {"plots": paths, "report": rp}
