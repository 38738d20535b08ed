"""The end-of-run summary: :func:`summarize` builds the typed
:class:`~cnc_analysis.metrics.run_summary.RunSummary` of a run (its
``to_dict()`` is ``summary.json``), :func:`format_summary` its table for the
terminal.

The same function serves the batch simulation, the live analysis node and
the offline analysis of a bag, so all three print the same figures.
Values are SI (metres, seconds); the table shows micrometres.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import replace

import numpy as np

from cnc_analysis.metrics import predict
from cnc_analysis.metrics.contour import run_contour_error
from cnc_analysis.metrics.iso230 import circle_metrics, hysteresis
from cnc_analysis.metrics.run_summary import (
    AxisSummary,
    CirclePrediction,
    CircleSummary,
    ContourErrorSummary,
    GraphSummary,
    MachineRef,
    ProgramSummary,
    RunSummary,
    SamplingSummary,
)
from cnc_analysis.metrics.stability import settling_time_s
from cnc_analysis.model.machine import AXES
from cnc_analysis.model.result import SimResult
from cnc_interp.program.geometry import Arc

TRANSIENT_FRACTION = 1e-3  # the start transient is skipped until its slowest mode is down to this


def transient_skip_s(machine, ts_ns: int) -> float:
    """Start transient skipped by the circle metrics [s]: until the slowest
    closed-loop mode of either axis has decayed to 1e-3 of its start
    (:func:`stability.settling_time_s`; an underdamped loop decays with
    ``-1/(2 tau)``, slower than ``K_s``), and never less than 6 / min K_s
    (the first-order loop's 0.25 %)."""

    first_order = 6.0 / min(machine.x.ks_per_s, machine.y.ks_per_s)
    slowest = max(settling_time_s(machine.axis(a), ts_ns, TRANSIENT_FRACTION) for a in AXES)
    return max(first_order, slowest) if math.isfinite(slowest) else first_order


def circle_samples(
    result: SimResult, skip_s: float | None = None, arc: Arc | None = None
) -> tuple[np.ndarray, Arc, float] | None:
    """Table positions on the program's test circle (or on ``arc``) after the
    start transient (``skip_s``, default 6 / min K_s), or None without a circle."""
    got = steady_circle_indices(result, skip_s, arc)
    if got is None:
        return None
    keep, arc, skip_s = got
    return result.actual_xy[keep], arc, skip_s


def steady_circle_indices(
    result: SimResult, skip_s: float | None = None, arc: Arc | None = None
) -> tuple[np.ndarray, Arc, float] | None:
    """``(k, arc, skip_s)``: the sample indices of :func:`circle_samples`, the
    one rule for the steady part of a circle test."""
    arc = result.program.circle() if arc is None else arc
    if arc is None:
        return None
    i = next(j for j, s in enumerate(result.program.segments) if s is arc)
    if skip_s is None:
        skip_s = transient_skip_s(result.machine, result.ts_ns)
    on = np.nonzero(result.segment == i)[0]
    on = on[on < result.n_program_samples]
    if on.size < 8:
        return None
    t0 = on[0] * result.ts_ns * 1e-9
    keep = on[(on * result.ts_ns * 1e-9) >= t0 + skip_s]
    if keep.size < 8:
        keep = on
    return keep, arc, float(skip_s)


def summarize(result: SimResult, graph: GraphSummary | None = None) -> RunSummary:
    """The figures a user tunes with, of one run.

    Parameters
    ----------
    result : SimResult
        The run's samples (batch, graph or bag).
    graph : GraphSummary, optional
        What a graph run's analysis received
        (:func:`cnc_analysis.io.bags.graph_extra`): messages, gaps, lateness.

    Returns
    -------
    RunSummary
        Program, sampling, each axis (gains, following error, DAC), contour
        error, and for a circle test the ISO 230-4 figures beside the closed
        forms; ``to_dict()`` is ``summary.json``.
    """
    m = result.machine
    prog = result.program
    cut = ~prog.table.rapid
    ce = run_contour_error(result)
    sel = np.isfinite(ce)
    feed = max((s.feed_m_s for s in prog.segments if not getattr(s, "rapid", False)), default=0.0)
    axes = {}
    for ax in AXES:
        p = m.axis(ax)
        a = result.axis(ax)
        axes[ax] = AxisSummary(
            kp_bit_per_m=p.kp_bit_per_m,
            kff=p.kff,
            **p.derived(),
            steady_following_error_at_feed_m=p.following_error_m(feed),
            max_following_error_m=float(np.max(np.abs(a.ferr_m))),
            max_abs_dac_v=float(np.max(np.abs(a.dac_v))),
            max_abs_current_a=float(np.max(np.abs(a.current_a))),
            saturated_samples=int(np.count_nonzero(a.saturated)),
            fault_sample=a.fault_sample,
        )
    circle, pair_metrics, coupling = _circle(result), None, None
    if circle is not None:
        pair = prog.circle_pair()
        if pair is not None:
            got = [circle_samples(result, arc=a) for a in pair]
            both = [b for b in got if b is not None]
            if len(both) == len(got):
                circle = replace(circle, hysteresis_m=hysteresis(both[1][0], both[0][0]))
                pair_metrics = {("CCW" if a.ccw else "CW"): circle_metrics(p, a.radius, a.center) for p, a, _ in both}
        kcc = (result.config.get("cross_coupling") or {}).get("kcc", 0.0)
        if kcc:
            # cross-coupled control raises the radial loop gain about (1 + kcc) times: the
            # ellipse shrinks by about 1 / (1 + kcc) (tests/drive/test_crosscoupling.py has the exact form)
            pdx = circle.predicted
            circle = replace(
                circle,
                predicted=replace(
                    pdx,
                    mismatch_ellipse_m=pdx.mismatch_ellipse_m / (1.0 + kcc),
                    mismatch_ellipse_uncoupled_m=pdx.mismatch_ellipse_m,
                ),
            )
            coupling = result.config["cross_coupling"]
    return RunSummary(
        program=ProgramSummary(prog.name, prog.source, len(prog.segments), int(cut.sum()), prog.length, feed),
        sampling=SamplingSummary(
            result.ts_ns,
            int(result.k.size),
            int(result.n_program_samples),
            {k: v for k, v in result.config.items() if k != "ts_ns"},
        ),
        machine=MachineRef(m.name, m.source),
        x=axes["x"],
        y=axes["y"],
        contour_error=ContourErrorSummary(
            max_abs_m=float(np.max(np.abs(ce[sel]))) if sel.any() else 0.0,
            rms_m=float(np.sqrt(np.mean(ce[sel] ** 2))) if sel.any() else 0.0,
            max_outside_m=float(np.max(ce[sel])) if sel.any() else 0.0,
            max_inside_m=float(-np.min(ce[sel])) if sel.any() else 0.0,
            samples=int(sel.sum()),
        ),
        circle=circle,
        circle_pair=pair_metrics,
        cross_coupling=coupling,
        run_spec=None if result.spec is None else result.spec.to_dict(),
        graph=graph,
    )


def _circle(result: SimResult) -> CircleSummary | None:
    """The circle test of the program's circle with its closed forms (no
    hysteresis, no cross-coupling correction), None without a circle."""
    circ = circle_samples(result)
    if circ is None:
        return None
    m = result.machine
    pts, arc, skip = circ
    cm = circle_metrics(pts, arc.radius, arc.center)
    loss_x = predict.radius_loss_m(m.x, result.ts_ns, arc.radius, arc.feed_m_s)
    loss_y = predict.radius_loss_m(m.y, result.ts_ns, arc.radius, arc.feed_m_s)
    return CircleSummary(
        metrics=cm,
        direction="CCW" if arc.ccw else "CW",
        feed_m_s=arc.feed_m_s,
        omega_rad_s=arc.feed_m_s / arc.radius,
        transient_skipped_s=skip,
        radius_loss_m=arc.radius - cm.mean_radius_about_nominal_center_m,
        predicted=CirclePrediction(
            radius_loss_m=0.5 * (loss_x + loss_y),
            radius_loss_x_m=loss_x,
            radius_loss_y_m=loss_y,
            radius_loss_continuous_m=0.5
            * (
                predict.radius_loss_continuous_m(m.x, arc.radius, arc.feed_m_s)
                + predict.radius_loss_continuous_m(m.y, arc.radius, arc.feed_m_s)
            ),
            mismatch_ellipse_m=predict.mismatch_ellipse_m(arc.feed_m_s, m.x.ks_per_s, m.y.ks_per_s),
        ),
    )


def format_summary(s: RunSummary) -> str:
    """A readable table of a :class:`RunSummary` (micrometres)."""
    lines = []
    pr, sa = s.program, s.sampling
    lines.append(
        f"program   {pr.name}  ({pr.segments} segments, {pr.length_m * 1e3:.3f} mm, F {pr.feed_m_s * 6e4:.0f} mm/min)"
    )
    lines.append(
        f"machine   {s.machine.name}   Ts {sa.ts_ns / 1e3:.3f} us ({sa.ts_rule or '?'} rule), "
        f"scheme {sa.scheme or '?'}, {sa.n_samples} samples"
    )
    lines.append("")
    lines.append(f"{'axis':<34}{'X':>12}{'Y':>12}")

    def row(label, key, scale=1.0, fmt="{:12.4g}"):
        vals = []
        for a in AXES:
            v = getattr(s.axis(a), key)
            vals.append(" " * 11 + "-" if v is None else fmt.format(v * scale))
        lines.append(f"{label:<34}{vals[0]}{vals[1]}")

    row("Kp [bit/m]", "kp_bit_per_m")
    row("BLU [um]", "blu_m", 1e6, "{:12.3f}")
    row("tau velocity loop [ms]", "tau_s", 1e3, "{:12.4f}")
    row("K_omega [rad/s/V]", "k_omega_rad_s_per_v", 1.0, "{:12.3f}")
    row("K_s servo gain [1/s]", "ks_per_s", 1.0, "{:12.3f}")
    row("F/K_s following error [um]", "steady_following_error_at_feed_m", 1e6, "{:12.3f}")
    row("max following error [um]", "max_following_error_m", 1e6, "{:12.3f}")
    row("max |DAC| [V]", "max_abs_dac_v", 1.0, "{:12.4f}")
    row("saturated samples", "saturated_samples", 1.0, "{:12.0f}")
    faults = ["-" if s.axis(a).fault_sample is None else str(s.axis(a).fault_sample) for a in AXES]
    lines.append(f"{'fault at sample':<34}{faults[0]:>12}{faults[1]:>12}")
    ce = s.contour_error
    lines.append("")
    lines.append(
        f"contour error  max |e| {ce.max_abs_m * 1e6:.3f} um   RMS {ce.rms_m * 1e6:.3f} um   "
        f"outside {ce.max_outside_m * 1e6:.3f} um   inside {ce.max_inside_m * 1e6:.3f} um"
    )
    c = s.circle
    if c:
        cm, pdx = c.metrics, c.predicted
        lines.append("")
        lines.append(
            f"circle test (ISO 230-4), {c.direction}, R {cm.nominal_radius_m * 1e3:.3f} mm, "
            f"first {c.transient_skipped_s * 1e3:.0f} ms skipped, {cm.n_points} points"
        )
        lines.append(f"  {'':<36}{'simulated':>12}{'closed form':>14}")
        lines.append(f"  {'radius loss [um]':<36}{c.radius_loss_m * 1e6:12.4f}{pdx.radius_loss_m * 1e6:14.4f}")
        lines.append(
            f"  {'45-deg mismatch ellipse [um]':<36}{cm.ellipse_amplitude_m * 1e6:12.4f}"
            f"{pdx.mismatch_ellipse_m * 1e6:14.4f}"
        )
        lines.append(f"  {'ellipse major axis [deg]':<36}{cm.ellipse_orientation_deg:12.1f}")
        lines.append(f"  {'LSC radius [mm]':<36}{cm.lsc_radius_m * 1e3:12.6f}")
        lines.append(f"  {'LSC centre offset [um]':<36}{cm.center_offset_m * 1e6:12.4f}")
        lines.append(
            f"  {'radial deviation F max / min [um]':<36}{cm.radial_deviation_max_m * 1e6:12.4f}"
            f"{cm.radial_deviation_min_m * 1e6:14.4f}"
        )
        lines.append(f"  {'circular deviation G [um]':<36}{cm.circular_deviation_m * 1e6:12.4f}")
        if c.hysteresis_m is not None:
            lines.append(f"  {'circular hysteresis H (CW/CCW) [um]':<36}{c.hysteresis_m * 1e6:12.4f}")
        for d, pm in (s.circle_pair or {}).items():
            lines.append(
                f"  {d + ': G / ellipse / major axis':<36}{pm.circular_deviation_m * 1e6:12.4f}"
                f"{pm.ellipse_amplitude_m * 1e6:14.4f}{pm.ellipse_orientation_deg:10.1f} deg"
            )
    g = s.graph
    if g is not None:
        lines.append("")
        lines.append(f"samples received {g.received_samples}, gaps {g.gaps}")
    lat = g.latency if g is not None else None
    if lat and lat.samples:
        assert lat.p50_s is not None and lat.p99_s is not None and lat.p99_9_s is not None and lat.max_s is not None, (
            "a latency report of samples has its percentiles"
        )
        lines.append("")
        lines.append(
            f"realtime latency (publication after due time, {lat.samples} samples): "
            f"p50 {lat.p50_s * 1e6:.0f} us   p99 {lat.p99_s * 1e6:.0f} us   "
            f"p99.9 {lat.p99_9_s * 1e6:.0f} us   max {lat.max_s * 1e6:.0f} us"
        )
        lines.append(
            f"  late (more than {lat.late_after_s * 1e6:.0f} us): {lat.late_samples} samples "
            f"({lat.late_fraction * 100:.3f} %)"
        )
        for w in lat.worst_overruns[:3]:
            lines.append(f"  overrun: sample {w.sample} (due {w.due_s * 1e3:.3f} ms) {w.lateness_s * 1e6:.0f} us late")
    for ax, dl in (g.drive_latency if g is not None else {}).items():
        if dl is None or not dl.samples:
            continue
        assert dl.p50_s is not None and dl.p99_s is not None and dl.p99_9_s is not None and dl.max_s is not None, (
            "a latency report of samples has its percentiles"
        )
        lines.append(
            f"{ax} drive receive lateness (arrival after due time, {dl.samples} samples): "
            f"p50 {dl.p50_s * 1e6:.0f} us   p99 {dl.p99_s * 1e6:.0f} us   "
            f"p99.9 {dl.p99_9_s * 1e6:.0f} us   max {dl.max_s * 1e6:.0f} us; late {dl.late_samples} "
            f"({dl.late_fraction * 100:.3f} %)"
        )
    for node, st in (g.scheduling if g is not None else {}).items():
        lines.append(f"  scheduling of {node}: {scheduling_text(st)}")
    return "\n".join(lines)


def scheduling_text(st: Mapping) -> str:
    """One node's real-time scheduling (:mod:`cnc_ros.rt`'s record) in words."""
    if not st.get("requested_priority"):
        return "normal (--rt-priority off)"
    got = f"{st.get('policy')} {st.get('priority')}" if st.get("policy") == "SCHED_FIFO" else "normal"
    locked = ", memory locked" if st.get("memory_locked") else ""
    why = f" ({st['reason']})" if st.get("reason") else ""
    return f"{got}{locked}{why}"
