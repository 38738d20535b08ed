"""The report of a run: diagnostics in plain words and one self-contained
HTML file (figures embedded as base64 PNG, no external references).

- :func:`diagnose` turns a :func:`~cnc_analysis.summary.summarize` dict into
  sentences a servo technician acts on (servo mismatch and the gain change
  that re-matches the axes, radius loss against its closed form, saturation,
  following-error faults, interpolator or quantisation error when it
  dominates);
- :func:`render_html` builds the page; every piece of text put into it goes
  through :func:`html.escape`;
- :func:`write_run_artifacts` writes ``plots/`` and ``report.html`` into an
  existing run directory (the batch CLI and the ROS runner call it).

Gain advice: the lag of an axis on a circle is ``w / K_s`` with
``K_s = Kp Kc K_omega Kg`` proportional to Kp, so the slow axis s re-matches
the fast axis f when ``Kp_s`` rises by ``K_sf / K_ss - 1`` or ``Kp_f`` falls by
``1 - K_ss / K_sf`` (DESIGN errata 4).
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
from pathlib import Path

import numpy as np

from cnc_interp.contract import json_default
from cnc_interp.geometry import Arc

AXES = ("x", "y")
UM = "\u00b5m"

# thresholds of the diagnostics
KS_MISMATCH_REL = 0.01  # |K_sx / K_sy - 1| above this is a mismatch
RADIUS_LOSS_AGREE_REL = 0.2  # simulated radius loss within 20 % of the closed form "agrees"
DOMINATES = 0.5  # a cause "dominates" when it is at least half the largest contour error


def fmt_um(v_m, nd: int = 3) -> str:
    """Metres as micrometres with ``nd`` decimals ('-' for None / NaN)."""
    if v_m is None or (isinstance(v_m, float) and not math.isfinite(v_m)):
        return "-"
    return f"{v_m * 1e6:.{nd}f}"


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
# figures the summary does not carry


def interpolator_figures(result) -> dict:
    """The interpolator's own error for ``result`` [m]: radial drift and
    chord error of its scheme on every arc (no servo, no quantisation), and
    the largest contour error of the setpoints as sent (with BLU rounding)."""
    from cnc_interp.interpolators import arc_error

    from .contour import contour_error

    scheme = result.config.get("scheme", "exact")
    ts = result.ts_ns * 1e-9
    drift = chord = 0.0
    for seg in result.program.segments:
        if isinstance(seg, Arc):
            e = arc_error(seg, ts, scheme, result.config.get("accel_m_s2"))
            drift = max(drift, e.max_radial_drift_m)
            chord = max(chord, e.chord_error_m)
    ce = contour_error(result.program, result.command_xy, result.segment)
    ok = np.isfinite(ce)
    return {
        "scheme": scheme,
        "max_radial_drift_m": float(drift),
        "chord_error_m": float(chord),
        "setpoint_max_abs_m": float(np.max(np.abs(ce[ok]))) if ok.any() else 0.0,
        "setpoints_quantised": result.config.get("blu_m") is not None,
        "blu_m": float(min(result.machine.blu_m)),
    }


def pair_figures(result, pair) -> dict | None:
    """Circular hysteresis H [m] of a CW/CCW pair (ISO 230-4), or None."""
    from .iso230 import hysteresis
    from .summary import circle_samples

    a, b = circle_samples(result), circle_samples(pair)
    if a is None or b is None:
        return None
    return {"hysteresis_m": hysteresis(a[0], b[0])}


# ----------------------------------------------------------------------------
# diagnostics


def diagnose(summary: dict, *, pair_summary: dict | None = None, interpolator: dict | None = None,
             hysteresis_m: float | None = None) -> list[str]:
    """Plain-word findings from a :func:`~cnc_analysis.summary.summarize`
    dict, most important first. ``pair_summary`` is the run in the other
    direction; ``interpolator`` the figures of :func:`interpolator_figures`
    (or ``summary['interpolator']`` when the summary carries them)."""
    out: list[str] = []
    ax = summary["axes"]
    ce = summary["contour_error"]
    circ = summary.get("circle")
    feed = summary["program"].get("feed_m_s", 0.0)
    ts_s = summary["sampling"]["ts_ns"] * 1e-9
    interp = interpolator if interpolator is not None else summary.get("interpolator")

    # faults first: the rest of the run is not valid after one
    for a in AXES:
        k = ax[a].get("fault_sample")
        if k is not None:
            out.append(
                f"{a.upper()} following-error fault at sample {k} (t = {k * ts_s:.4f} s): the following error "
                f"went over the alarm limit (largest {ax[a]['max_following_error_m'] * 1e3:.3f} mm) and the drive "
                f"disabled its output, so the contour after that sample is not valid. The steady following error "
                f"at this feed is F/K_s = {ax[a]['steady_following_error_at_feed_m'] * 1e3:.3f} mm: lower the feed, "
                f"raise K_s{a} or raise the limit."
            )
    n = summary["sampling"].get("n_samples") or 1
    for a in AXES:
        ns = ax[a].get("saturated_samples") or 0
        if ns:
            vmax = ax[a].get("vmax_m_s")
            why = (f"the feed {feed * 6e4:.0f} mm/min is above the {a.upper()} top speed at Umax "
                   f"({vmax * 6e4:.0f} mm/min): lower the feed"
                   if vmax and feed > vmax else
                   "the drive is asked for more than its +-Umax (steps in the command, high gain): lower the "
                   "feed, add acceleration ramps (--accel) or lower the gain")
            out.append(f"{a.upper()} DAC saturated on {ns} samples ({100.0 * ns / n:.1f} % of the run): {why}; "
                       f"while saturated the axis does not follow the linear servo model.")

    ksx, ksy = ax["x"]["ks_per_s"], ax["y"]["ks_per_s"]
    if abs(ksx / ksy - 1.0) > KS_MISMATCH_REL:
        slow, fast = ("y", "x") if ksy < ksx else ("x", "y")
        ks_s, ks_f = ax[slow]["ks_per_s"], ax[fast]["ks_per_s"]
        S, F = slow.upper(), fast.upper()
        msg = (f"servo mismatch: {S} lags {F} (K_s{slow} = {ks_s:.1f} 1/s vs K_s{fast} = {ks_f:.1f} 1/s); "
               f"raise Kp{slow} by about {100.0 * (ks_f / ks_s - 1.0):.0f} % or lower Kp{fast} by about "
               f"{100.0 * (1.0 - ks_s / ks_f):.0f} %")
        if circ:
            msg += (f". The circle shows the mismatch ellipse: {fmt_um(circ['ellipse_amplitude_m'], 1)} {UM} "
                    f"(closed form (F/2)|1/K_sx - 1/K_sy| = {fmt_um(circ['predicted']['mismatch_ellipse_m'], 1)} "
                    f"{UM}), major axis at {circ['ellipse_orientation_deg']:.0f} deg; its tilt flips between CW "
                    f"and CCW and it grows with the feed")
        tx, ty = ax["x"].get("tau_s"), ax["y"].get("tau_s")
        if tx and ty and abs(tx / ty - 1.0) > 0.05:
            msg += (f". The velocity loops differ too (tau_x = {tx * 1e3:.2f} ms, tau_y = {ty * 1e3:.2f} ms), so "
                    f"a small ellipse remains once K_s is matched")
        out.append(msg + ".")
    elif circ:
        ell = circ["ellipse_amplitude_m"]
        g = circ["circular_deviation_m"]
        tx, ty = ax["x"].get("tau_s"), ax["y"].get("tau_s")
        if ell <= max(0.5e-6, 0.1 * g):
            out.append(f"axes matched: K_sx = K_sy = {ksx:.1f} 1/s, no servo-mismatch ellipse "
                       f"({fmt_um(ell, 2)} {UM}).")
        elif tx and ty and abs(tx / ty - 1.0) > 0.05:
            out.append(f"an ellipse of {fmt_um(ell, 2)} {UM} (major axis {circ['ellipse_orientation_deg']:.0f} deg) "
                       f"although K_sx = K_sy = {ksx:.1f} 1/s: the velocity loops differ "
                       f"(tau_x = {tx * 1e3:.2f} ms, tau_y = {ty * 1e3:.2f} ms).")
        else:
            out.append(f"a second harmonic (ellipse) of {fmt_um(ell, 2)} {UM} in the radial deviation although both "
                       f"axes have K_s = {ksx:.1f} 1/s and the same tau: not a servo mismatch; look at the "
                       f"interpolator, quantisation or friction (below).")

    if circ:
        sim = circ["radius_loss_m"]
        pred = circ["predicted"]["radius_loss_m"]
        word = "radius loss" if sim >= 0 else "radius gain"
        if abs(sim - pred) <= max(RADIUS_LOSS_AGREE_REL * abs(pred), 0.05e-6):
            how = "as the closed form predicts" if abs(sim - pred) <= max(0.1 * abs(pred), 0.02e-6) else \
                "close to the closed form's"
            out.append(f"{word} of {fmt_um(abs(sim), 2)} {UM} from servo lag, {how} "
                       f"({fmt_um(pred, 2)} {UM}, R (1 - |G(e^jwTs)|)); it grows with the square of the feed.")
        else:
            out.append(f"{word} of {fmt_um(abs(sim), 2)} {UM}, where servo lag alone predicts a loss of "
                       f"{fmt_um(pred, 2)} {UM}: the difference comes from the interpolator, quantisation, "
                       f"saturation or friction (see below).")

    if interp:
        emax = ce["max_abs_m"]
        ie = max(interp.get("max_radial_drift_m", 0.0), interp.get("chord_error_m", 0.0))
        if emax > 0 and ie >= DOMINATES * emax:
            out.append(f"interpolator error dominates: the {interp.get('scheme', '?')} scheme drifts "
                       f"{fmt_um(interp.get('max_radial_drift_m', 0.0), 2)} {UM} radially (chord error "
                       f"{fmt_um(interp.get('chord_error_m', 0.0), 2)} {UM}) against a largest contour error of "
                       f"{fmt_um(emax, 2)} {UM}; use the exact or tustin scheme, or a shorter Ts.")
        elif emax > 0 and interp.get("setpoint_max_abs_m", 0.0) >= DOMINATES * emax and interp.get("setpoints_quantised"):
            out.append(f"setpoint quantisation is as large as the servo error: rounded to the "
                       f"{fmt_um(interp.get('blu_m'), 1)} {UM} BLU the setpoints lie up to "
                       f"{fmt_um(interp['setpoint_max_abs_m'], 2)} {UM} off the path, against a largest contour "
                       f"error of {fmt_um(emax, 2)} {UM}: the contour is at the resolution of the encoder "
                       f"(x4 quadrature gives a 4 times finer BLU).")

    if hysteresis_m is not None:
        out.append(f"circular hysteresis H = {fmt_um(hysteresis_m, 3)} {UM} between the CW and CCW runs.")
    if pair_summary and circ and pair_summary.get("circle"):
        c2 = pair_summary["circle"]
        if abs(ksx / ksy - 1.0) > KS_MISMATCH_REL:
            out.append(f"ellipse tilt {circ['direction']} {circ['ellipse_orientation_deg']:.0f} deg, "
                       f"{c2['direction']} {c2['ellipse_orientation_deg']:.0f} deg: flipped with the direction, "
                       f"as a servo mismatch does.")
    fx = ax["x"]["steady_following_error_at_feed_m"]
    fy = ax["y"]["steady_following_error_at_feed_m"]
    out.append(f"steady following error F/K_s: X {fmt_um(fx, 1)} {UM}, Y {fmt_um(fy, 1)} {UM} (tracking error "
               f"of each axis, not contour error: on a contour it shows only as the radius loss and, when the "
               f"axes differ, as the ellipse).")
    return out


# ----------------------------------------------------------------------------
# provenance


def package_version() -> str:
    """This package's version: installed metadata, else its package.xml."""
    try:
        from importlib.metadata import version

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
        r = subprocess.run(["git", "describe", "--always", "--dirty"], cwd=Path(__file__).resolve().parent,
                           capture_output=True, text=True, timeout=5)
    except (OSError, subprocess.SubprocessError):
        return None
    return r.stdout.strip() or None if r.returncode == 0 else None


def software_versions() -> dict:
    import matplotlib
    import scipy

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
}


def _e(s) -> str:
    return html.escape(str(s), quote=True)


def _table(header, rows, num_cols=None, diff_rows=()) -> str:
    num_cols = set(range(1, len(header))) if num_cols is None else set(num_cols)
    h = "".join(f"<th>{_e(c)}</th>" for c in header)
    body = []
    for i, r in enumerate(rows):
        cls = ' class="diff"' if i in diff_rows else ""
        cells = "".join(f'<td class="n">{_e(c)}</td>' if j in num_cols else f"<td>{_e(c)}</td>"
                        for j, c in enumerate(r))
        body.append(f"<tr{cls}>{cells}</tr>")
    return f"<table><thead><tr>{h}</tr></thead><tbody>{''.join(body)}</tbody></table>"


def _img(path: Path) -> str:
    data = base64.b64encode(Path(path).read_bytes()).decode("ascii")
    return f'<img alt="{_e(Path(path).stem)}" src="data:image/png;base64,{data}">'


def _machine_rows(machine):
    from cnc_axis_drive.params import PARAM_SPECS

    dx, dy = machine.x.to_dict(), machine.y.to_dict()
    rows, diff = [], []
    for i, (name, (unit, desc, *_)) in enumerate(PARAM_SPECS.items()):
        rows.append([name, unit, _f(dx.get(name), "{:.6g}"), _f(dy.get(name), "{:.6g}"), desc])
        if dx.get(name) != dy.get(name):
            diff.append(i)
    return rows, diff


def _derived_rows(s):
    ax = s["axes"]

    def row(label, key, scale=1.0, fmt="{:.3f}"):
        return [label] + [_f(None if ax[a].get(key) is None else ax[a][key] * scale, fmt) for a in AXES]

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
        ["fault at sample"] + [_f(ax[a].get("fault_sample")) for a in AXES],
    ]


def _iso_rows(circles):
    def r(label, key, nd=3):
        return [label] + [fmt_um(c[key], nd) for c in circles]

    return [
        ["points"] + [str(c["n_points"]) for c in circles],
        ["nominal radius [mm]"] + [f"{c['nominal_radius_m'] * 1e3:.3f}" for c in circles],
        ["start transient skipped [ms]"] + [f"{c['transient_skipped_s'] * 1e3:.0f}" for c in circles],
        ["LSC radius [mm]"] + [f"{c['lsc_radius_m'] * 1e3:.6f}" for c in circles],
        r(f"LSC centre X [{UM}]", "center_x_m"),
        r(f"LSC centre Y [{UM}]", "center_y_m"),
        r(f"LSC centre offset [{UM}]", "center_offset_m"),
        r(f"radial deviation F max [{UM}]", "radial_deviation_max_m"),
        r(f"radial deviation F min [{UM}]", "radial_deviation_min_m"),
        r(f"circular deviation G [{UM}]", "circular_deviation_m"),
        r(f"radius loss (mean radius about nominal centre) [{UM}]", "radius_loss_m"),
        r(f"2nd-harmonic (mismatch) ellipse [{UM}]", "ellipse_amplitude_m"),
        ["ellipse major axis [deg]"] + [f"{c['ellipse_orientation_deg']:.1f}" for c in circles],
    ]


def _prediction_rows(s):
    c = s["circle"]
    p = c["predicted"]
    ax = s["axes"]
    return [
        [f"radius loss [{UM}], sampled loop R (1 - |G(e^jwTs)|), mean of X and Y", fmt_um(c["radius_loss_m"]),
         fmt_um(p["radius_loss_m"])],
        [f"radius loss of X alone / Y alone [{UM}]", "-", f"{fmt_um(p['radius_loss_x_m'])} / {fmt_um(p['radius_loss_y_m'])}"],
        [f"radius loss, continuous loop K_s/(tau s^2 + s + K_s) [{UM}]", "-", fmt_um(p["radius_loss_continuous_m"])],
        [f"45-deg mismatch ellipse (F/2)|1/K_sx - 1/K_sy| [{UM}]", fmt_um(c["ellipse_amplitude_m"]),
         fmt_um(p["mismatch_ellipse_m"])],
        [f"X following error, max vs F/K_sx [{UM}]", fmt_um(ax["x"]["max_following_error_m"]),
         fmt_um(ax["x"]["steady_following_error_at_feed_m"])],
        [f"Y following error, max vs F/K_sy [{UM}]", fmt_um(ax["y"]["max_following_error_m"]),
         fmt_um(ax["y"]["steady_following_error_at_feed_m"])],
    ]


def _program_rows(program, limit=200):
    rows = []
    for i, seg in enumerate(program.segments[:limit]):
        kind = ("G0" if getattr(seg, "rapid", False) else "G1") if not isinstance(seg, Arc) else \
            ("G3" if seg.ccw else "G2")
        extra = f"centre ({seg.center[0] * 1e3:.4f}, {seg.center[1] * 1e3:.4f}) R {seg.radius * 1e3:.4f}" \
            if isinstance(seg, Arc) else ""
        rows.append([str(i), kind, f"({seg.start[0] * 1e3:.4f}, {seg.start[1] * 1e3:.4f})",
                     f"({seg.end[0] * 1e3:.4f}, {seg.end[1] * 1e3:.4f})", extra, f"{seg.feed_m_s * 6e4:.1f}",
                     str(getattr(seg, "line_no", "") or "")])
    return rows


def render_html(result, summary: dict, plot_paths: dict | None = None, *, pair_summary: dict | None = None,
                diagnostics: list[str] | None = None, interpolator: dict | None = None,
                hysteresis_m: float | None = None, now: _dt.datetime | None = None,
                command: list[str] | None = None) -> str:
    """The report page as a string. ``plot_paths``: ``{name: {'png': path}}``
    (embedded as base64 PNG)."""
    now = now or _dt.datetime.now(_dt.timezone.utc)
    s = summary
    prog, mach = result.program, result.machine
    title = f"Contouring report: {prog.name} on {mach.name}"
    diags = diagnostics if diagnostics is not None else diagnose(
        s, pair_summary=pair_summary, interpolator=interpolator, hysteresis_m=hysteresis_m)
    parts = [
        "<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">',
        f"<title>{_e(title)}</title><style>{_CSS}</style></head><body>",
        f"<h1>{_e(title)}</h1>",
        f'<p class="meta">{_e(now.isoformat(timespec="seconds"))} &middot; F {s["program"]["feed_m_s"] * 6e4:.0f} mm/min'
        f' &middot; Ts {s["sampling"]["ts_ns"] / 1e3:.3f} {_e(UM[0])}s ({_e(s["sampling"].get("ts_rule", "?"))} rule)'
        f' &middot; scheme {_e(s["sampling"].get("scheme", "?"))} &middot; {s["sampling"]["n_samples"]} samples</p>',
        "<h2>Diagnosis</h2>", '<ul class="diag">', *[f"<li>{_e(d)}</li>" for d in diags], "</ul>",
    ]
    ce = s["contour_error"]
    parts += ["<h2>Contour error</h2>",
              "<p>Signed perpendicular distance from the table to the programmed path, positive outside.</p>",
              _table(["", f"max |e| [{UM}]", f"RMS [{UM}]", f"max outside [{UM}]", f"max inside [{UM}]", "samples"],
                     [["table", fmt_um(ce["max_abs_m"]), fmt_um(ce["rms_m"]), fmt_um(ce["max_outside_m"]),
                       fmt_um(ce["max_inside_m"]), str(ce["samples"])]])]
    if interpolator:
        parts.append(_table(["interpolator (no servo)", "value"], [
            ["scheme", interpolator["scheme"]],
            [f"max radial drift on arcs [{UM}]", fmt_um(interpolator["max_radial_drift_m"])],
            [f"chord error [{UM}]", fmt_um(interpolator["chord_error_m"])],
            [f"setpoints' largest contour error (with BLU rounding) [{UM}]", fmt_um(interpolator["setpoint_max_abs_m"])],
        ]))
    circles = [c for c in (s.get("circle"), (pair_summary or {}).get("circle")) if c]
    if circles:
        parts += ["<h2>Circle test (ISO 230-4)</h2>",
                  _table([""] + [c["direction"] for c in circles], _iso_rows(circles))]
        if hysteresis_m is not None:
            parts.append(f"<p>circular hysteresis H (CW against CCW, common LSC centre): "
                         f"<b>{_e(fmt_um(hysteresis_m))} {_e(UM)}</b></p>")
        parts += ["<h2>Closed-form predictions and simulation</h2>",
                  _table(["quantity", "simulated", "closed form"], _prediction_rows(s))]
    if plot_paths:
        parts.append("<h2>Figures</h2>")
        order = ["trajectory", "polar", "contour", "axes", "trajectory_pair", "contour_pair", "axes_pair"]
        for name in sorted(plot_paths, key=lambda n: order.index(n) if n in order else len(order)):
            p = plot_paths[name].get("png")
            if p is None:
                continue
            parts.append(f"<figure>{_img(p)}<figcaption>{_e(_FIG_CAPTIONS.get(name, name))}</figcaption></figure>")
    rows, diff = _machine_rows(mach)
    parts += [f"<h2>Machine parameters: {_e(mach.name)}</h2>",
              f'<p class="meta">from {_e(mach.source or "(built in code)")}; rows that differ between the axes are '
              f"highlighted; Fmax {mach.fmax_mm_min:g} mm/min</p>",
              _table(["parameter", "unit", "X", "Y", "meaning"], rows, num_cols={2, 3}, diff_rows=diff),
              "<h2>Derived figures</h2>", _table(["", "X", "Y"], _derived_rows(s))]
    cfg = {**s.get("sampling", {}), **{k: v for k, v in result.config.items() if k not in s.get("sampling", {})}}
    parts += ["<h2>Provenance</h2>",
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
    parts += [_table(["software", "version"], list(vers.items()), num_cols=set()),
              f"<p>command: <code>{_e(' '.join(command))}</code></p>",
              f"<p>report written {_e(now.isoformat(timespec='seconds'))}</p>",
              "<details><summary>summary (JSON)</summary>",
              f"<pre>{_e(json.dumps(s, indent=2, default=json_default))}</pre></details>",
              "</body></html>"]
    return "\n".join(parts)


def write_run_artifacts(result, summary: dict, out_dir, pair=None, *, formats=("png", "svg"),
                        now: _dt.datetime | None = None) -> dict:
    """Write every plot into ``out_dir/plots/`` and ``out_dir/report.html``.

    ``out_dir`` must exist (the caller owns it and its summary.json);
    ``pair`` is the run of the same circle in the other direction, overlaid
    on the polar plot and used for the hysteresis H. Returns
    ``{'plots': {name: {fmt: Path}}, 'report': Path}``.
    """
    from .plots import plot_run
    from .summary import summarize

    out = Path(out_dir)
    if not out.is_dir():
        raise ValueError(f"output directory {out} does not exist")
    fm = tuple(formats)
    if "png" not in fm:
        fm = ("png",) + fm  # the report embeds the PNGs
    plots = plot_run(result, out / "plots", pair, formats=fm)
    paths = {name: dict(pd.paths) for name, pd in plots.items()}
    pair_summary = summarize(pair) if pair is not None else None
    hyst = (summary.get("circle") or {}).get("hysteresis_m")  # a program that runs both directions
    if pair is not None:
        pf = pair_figures(result, pair)
        hyst = pf["hysteresis_m"] if pf else None
    interp = interpolator_figures(result)
    page = render_html(result, summary, paths, pair_summary=pair_summary, interpolator=interp,
                       hysteresis_m=hyst, now=now)
    rp = out / "report.html"
    rp.write_text(page, encoding="utf-8")
    return {"plots": paths, "report": rp}
