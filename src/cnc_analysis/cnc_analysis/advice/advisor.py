"""Tuning advisor: from one circle run, each axis' effective servo gain, the
mismatch, and the gain change that re-matches the axes.

Two estimates, depending on what the data hold:

``phase`` (a time series of command and actual per axis: a SimResult, a bag)
    Over the steady part of the circle each axis' position is fitted with
    ``a + b cos(w t) + c sin(w t)``, command and actual alike; their ratio is
    the axis' closed-loop response ``G(w)`` at the circle's ``w = F / R``. At
    such a low frequency a type-1 loop lags by ``arg G = -atan(w / K_s)`` to
    first order (for a ramp the sampled loop's lag is exactly ``1 / K_s``),
    so ``K_s,eff = w / tan(-arg G)``. Needs no known gain and gives both axes
    absolutely; feed-forward shows up as a higher effective gain, which is
    what matters for matching.

``ellipse`` (points only: a CMM point cloud, a ballbar trace)
    Without time there is no phase, but the 45-degree part of the radial
    error's second harmonic is the lag difference:
    ``b2 = s (F/2) (1/K_sx - 1/K_sy)`` (``s`` = +1 CCW, -1 CW; ``b2`` the
    ``sin 2 theta`` coefficient; see :mod:`cnc_analysis.metrics.predict`). That fixes
    only the difference of the two lags, so one gain must be known (the X
    axis' by default, from the machine's settings). The radius loss would fix
    the other, but at workshop feeds it is far below the encoder's BLU
    (0.8 um on the paper's circle), so it is not used.

The recommendation sets the slower axis' gain so both effective gains are
equal (``Kpy/Kpx`` times ``K_sx,eff / K_sy,eff``), or, if that raised gain
fails the stability check (damping ratio below 0.3), lowers the faster axis'
instead. The predicted improvement comes from the linear closed forms
(:func:`cnc_analysis.metrics.predict.steady_circle`) when the machine is known, and
the recommendation is checked by re-simulating it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from cnc_analysis.metrics.circle import circle_figures
from cnc_analysis.metrics.iso230 import circle_metrics
from cnc_analysis.metrics.predict import steady_circle
from cnc_analysis.metrics.sanity import circle_support_problem
from cnc_analysis.metrics.stability import UnstableSettingError, check_machine
from cnc_analysis.metrics.summary import circle_samples
from cnc_analysis.model.machine import Machine
from cnc_analysis.simulation.batch import simulate
from cnc_interp.program.geometry import MM_PER_MIN, circle_program


@dataclass(frozen=True)
class GainEstimate:
    method: str  # "phase" or "ellipse"
    ks_x_per_s: float
    ks_y_per_s: float
    ellipse_amplitude_m: float
    ellipse_orientation_deg: float
    ellipse_45_m: float  # signed sin(2 theta) coefficient b2 of the radial error
    circular_deviation_m: float
    note: str = ""

    @property
    def mismatch(self) -> float:
        """K_sx,eff / K_sy,eff: > 1 when Y is the slower axis."""
        return self.ks_x_per_s / self.ks_y_per_s


@dataclass(frozen=True)
class Advice:
    estimate: GainEstimate
    current_kpy_over_kpx: float | None
    recommended_kpy_over_kpx: float | None
    action: str
    factor: float  # multiply the named axis' Kp by this
    axis: str
    machine_after: Machine | None
    predicted: dict = field(default_factory=dict)  # before/after ellipse and G [m], linear closed forms
    verified: dict = field(default_factory=dict)  # re-simulated before/after
    text: str = ""


# ----------------------------------------------------------------- estimates


def _phasor(t, v, w):
    A = np.column_stack([np.ones_like(t), np.cos(w * t), np.sin(w * t)])
    c, *_ = np.linalg.lstsq(A, v, rcond=None)
    return complex(c[1], -c[2])  # v ~ Re(P e^{j w t})


def estimate_from_timeseries(
    t_s, cmd_xy, act_xy, omega_rad_s: float, *, radius_m: float, center=(0.0, 0.0), feed_m_s: float | None = None
) -> GainEstimate:
    """The ``phase`` estimate from the steady part of a circle (module doc)."""
    t = np.asarray(t_s, dtype=float)
    cmd = np.asarray(cmd_xy, dtype=float)
    act = np.asarray(act_xy, dtype=float)
    if t.ndim != 1 or cmd.shape != (t.size, 2) or act.shape != (t.size, 2) or t.size < 16:
        raise ValueError("t_s (N,), cmd_xy (N, 2) and act_xy (N, 2) with N >= 16 are needed")
    if t[-1] - t[0] < 0.5 * 2 * math.pi / omega_rad_s:
        raise ValueError("the time series must span at least half a revolution of the circle")
    ks = []
    for i in range(2):
        g = _phasor(t, act[:, i], omega_rad_s) / _phasor(t, cmd[:, i], omega_rad_s)
        lag = -math.atan2(g.imag, g.real)
        if not lag > 0:
            raise ValueError(
                f"{'XY'[i]} axis does not lag its command (phase {-lag:.3g} rad): cannot estimate its gain"
            )
        ks.append(omega_rad_s / math.tan(lag))
    cm = circle_metrics(act, radius_m, center)
    return GainEstimate(
        "phase",
        ks[0],
        ks[1],
        cm.ellipse_amplitude_m,
        cm.ellipse_orientation_deg,
        cm.ellipse_amplitude_m * math.sin(math.radians(2 * cm.ellipse_orientation_deg)),
        cm.circular_deviation_m,
        "effective gains from the phase lag of each axis' fundamental against its command",
    )


def estimate_from_points(
    points, *, center, radius_m: float, feed_m_s: float, ccw: bool, known_ks_per_s: float, known_axis: str = "x"
) -> GainEstimate:
    """The ``ellipse`` estimate from points alone, with one known gain (module doc)."""
    if known_axis not in ("x", "y"):
        raise ValueError(f"known_axis must be 'x' or 'y', got {known_axis!r}")
    if not (math.isfinite(known_ks_per_s) and known_ks_per_s > 0):
        raise ValueError(f"known_ks_per_s [1/s] must be > 0, got {known_ks_per_s!r}")
    why = circle_support_problem(points, center, radius_m)
    if why is not None:
        raise ValueError(f"no advice from these points: {why}")
    cm = circle_metrics(np.asarray(points, dtype=float), radius_m, center)
    b2 = cm.ellipse_amplitude_m * math.sin(math.radians(2 * cm.ellipse_orientation_deg))
    sg = 1.0 if ccw else -1.0
    d = 2.0 * sg * b2 / feed_m_s  # = 1/K_sx - 1/K_sy
    if known_axis == "x":
        ksx = known_ks_per_s
        inv = 1.0 / ksx - d
        ksy = 1.0 / inv if inv > 0 else math.inf
    else:
        ksy = known_ks_per_s
        inv = 1.0 / ksy + d
        ksx = 1.0 / inv if inv > 0 else math.inf
    if not (math.isfinite(ksx) and math.isfinite(ksy)):
        raise ValueError("the ellipse is too large for the known gain: the data do not fit a lag mismatch")
    return GainEstimate(
        "ellipse",
        ksx,
        ksy,
        cm.ellipse_amplitude_m,
        cm.ellipse_orientation_deg,
        b2,
        cm.circular_deviation_m,
        f"45-degree ellipse {b2 * 1e6:+.2f} um with K_s{known_axis} = {known_ks_per_s:.4g} 1/s known: "
        f"1/K_sx - 1/K_sy = 2 s b2 / F",
    )


def estimate_from_result(result) -> GainEstimate:
    """The ``phase`` estimate of a :class:`~cnc_analysis.model.result.SimResult` circle run."""
    circ = circle_samples(result)
    if circ is None:
        raise ValueError("the run has no full circle to analyse")
    arc = result.program.circle()
    i = result.program.segments.index(arc)
    skip = circ[2]
    on = np.nonzero(result.segment == i)[0]
    on = on[on < result.n_program_samples]
    t = result.t_s
    keep = on[t[on] >= t[on[0]] + skip]
    return estimate_from_timeseries(
        t[keep],
        result.command_xy[keep],
        result.actual_xy[keep],
        arc.feed_m_s / arc.radius,
        radius_m=arc.radius,
        center=arc.center,
        feed_m_s=arc.feed_m_s,
    )


# ----------------------------------------------------------------- advice


def _predict(machine: Machine, ts_ns: int, radius_m: float, feed_m_s: float, ccw: bool) -> dict:
    pts = steady_circle(machine.x, machine.y, ts_ns, radius_m, feed_m_s, ccw=ccw)
    cm = circle_metrics(pts, radius_m)
    return {"ellipse_amplitude_m": cm.ellipse_amplitude_m, "circular_deviation_m": cm.circular_deviation_m}


def advise(
    est: GainEstimate,
    *,
    machine: Machine | None = None,
    ts_ns: int | None = None,
    radius_m: float | None = None,
    feed_m_s: float | None = None,
    ccw: bool = True,
    verify: bool = True,
    min_damping: float = 0.3,
    tolerance: float = 0.005,
) -> Advice:
    """The gain change that equalises the effective gains of ``est``; with a
    ``machine`` (and ``ts_ns``, ``radius_m``, ``feed_m_s``) the predicted and
    the re-simulated improvement."""
    m = est.mismatch
    ratio0 = machine.y.kp_bit_per_m / machine.x.kp_bit_per_m if machine is not None else None
    if abs(m - 1.0) <= tolerance:
        return Advice(
            est,
            ratio0,
            ratio0,
            "none",
            1.0,
            "",
            machine,
            text=f"axes matched within {tolerance:.1%} (K_sx/K_sy = {m:.4f}): no gain change",
        )
    slow, fast = ("y", "x") if m > 1 else ("x", "y")
    up = m if m > 1 else 1.0 / m  # factor on the slower axis' Kp
    action, axis, factor = f"raise Kp{slow}", slow, up
    machine_after = None
    if machine is not None:
        machine_after = machine.replace_axis(slow, kp_bit_per_m=machine.axis(slow).kp_bit_per_m * up)
        if ts_ns is not None:
            try:
                rep = check_machine(machine_after, ts_ns, min_damping=min_damping, warn=False)
                ok = not rep.warnings
            except UnstableSettingError:
                ok = False
            if not ok:
                action, axis, factor = f"lower Kp{fast}", fast, 1.0 / up
                machine_after = machine.replace_axis(fast, kp_bit_per_m=machine.axis(fast).kp_bit_per_m / up)
    ratio1 = None
    if machine_after is not None:
        ratio1 = machine_after.y.kp_bit_per_m / machine_after.x.kp_bit_per_m
    predicted, verified = {}, {}
    have_model = machine is not None and ts_ns is not None and radius_m is not None and feed_m_s is not None
    if have_model:
        # narrowed as have_model says (machine_after is made whenever there is a machine)
        assert machine is not None and machine_after is not None
        assert ts_ns is not None and radius_m is not None and feed_m_s is not None
        b = _predict(machine, ts_ns, radius_m, feed_m_s, ccw)
        a = _predict(machine_after, ts_ns, radius_m, feed_m_s, ccw)
        predicted = {
            "ellipse_before_m": b["ellipse_amplitude_m"],
            "ellipse_after_m": a["ellipse_amplitude_m"],
            "G_before_m": b["circular_deviation_m"],
            "G_after_m": a["circular_deviation_m"],
        }
        if verify:
            verified = verify_advice(machine, machine_after, ts_ns, radius_m, feed_m_s, ccw)
    else:
        # the lag part of the ellipse goes; what is left of the 2nd harmonic stays
        rest = math.sqrt(max(est.ellipse_amplitude_m**2 - est.ellipse_45_m**2, 0.0))
        predicted = {
            "ellipse_before_m": est.ellipse_amplitude_m,
            "ellipse_after_m": rest,
            "G_before_m": est.circular_deviation_m,
            "G_after_m": max(est.circular_deviation_m - 2.0 * (est.ellipse_amplitude_m - rest), 0.0),
        }
    lines = [
        f"effective servo gains ({est.method} estimate): K_sx = {est.ks_x_per_s:.2f} 1/s, K_sy = {est.ks_y_per_s:.2f} 1/s "
        f"(K_sx/K_sy = {m:.4f}; {slow.upper()} is the slower axis)",
        f"mismatch ellipse {est.ellipse_amplitude_m * 1e6:.2f} um at {est.ellipse_orientation_deg:.0f} deg, "
        f"G = {est.circular_deviation_m * 1e6:.2f} um",
        f"recommendation: {action} by x{factor:.4f}"
        + (f" -> Kpy/Kpx = {ratio1:.4f} (now {ratio0:.4f})" if ratio1 is not None else f" (Kpy/Kpx x{m:.4f})"),
        f"predicted: ellipse {predicted['ellipse_before_m'] * 1e6:.2f} -> {predicted['ellipse_after_m'] * 1e6:.2f} um, "
        f"G {predicted['G_before_m'] * 1e6:.2f} -> {predicted['G_after_m'] * 1e6:.2f} um"
        + (" (linear closed form)" if have_model else " (the lag part of the ellipse removed)"),
    ]
    if verified:
        lines.append(
            f"re-simulated: ellipse {verified['ellipse_before_m'] * 1e6:.2f} -> {verified['ellipse_after_m'] * 1e6:.2f} um, "
            f"G {verified['G_before_m'] * 1e6:.2f} -> {verified['G_after_m'] * 1e6:.2f} um, "
            f"max |contour error| {verified['max_contour_error_before_m'] * 1e6:.2f} -> "
            f"{verified['max_contour_error_after_m'] * 1e6:.2f} um"
        )
    return Advice(est, ratio0, ratio1, action, factor, axis, machine_after, predicted, verified, "\n".join(lines))


def verify_advice(
    machine: Machine, machine_after: Machine, ts_ns: int, radius_m: float, feed_m_s: float, ccw: bool
) -> dict:
    """Re-simulate the circle on the machine before and after the change."""
    prog = circle_program(2e3 * radius_m, feed_m_s / MM_PER_MIN, ccw=ccw)
    out = {}
    for tag, mm in (("before", machine), ("after", machine_after)):
        f = circle_figures(simulate(prog, mm, ts_rule="fixed", ts_s=ts_ns * 1e-9))
        out[f"ellipse_{tag}_m"] = f["ellipse_amplitude_m"]
        out[f"G_{tag}_m"] = f["circular_deviation_m"]
        out[f"max_contour_error_{tag}_m"] = f["max_contour_error_m"]
    return out


def advise_result(result, verify: bool = True) -> Advice:
    """Advice from a simulated circle run (its own machine and Ts)."""
    arc = result.program.circle()
    if arc is None:
        raise ValueError("the run has no full circle to analyse")
    est = estimate_from_result(result)
    return advise(
        est,
        machine=result.machine,
        ts_ns=result.ts_ns,
        radius_m=arc.radius,
        feed_m_s=arc.feed_m_s,
        ccw=arc.ccw,
        verify=verify,
    )


def advise_points(
    points,
    *,
    center,
    radius_m: float,
    feed_m_s: float,
    ccw: bool,
    machine: Machine | None = None,
    known_ks_per_s: float | None = None,
    known_axis: str = "x",
    ts_ns: int | None = None,
    verify: bool = True,
) -> Advice:
    """Advice from a measured point cloud; the known gain defaults to the
    machine's ``known_axis`` K_s."""
    if known_ks_per_s is None:
        if machine is None:
            raise ValueError("a point cloud needs one known servo gain (known_ks_per_s) or the machine model")
        known_ks_per_s = machine.axis(known_axis).ks_per_s
    est = estimate_from_points(
        points,
        center=center,
        radius_m=radius_m,
        feed_m_s=feed_m_s,
        ccw=ccw,
        known_ks_per_s=known_ks_per_s,
        known_axis=known_axis,
    )
    return advise(est, machine=machine, ts_ns=ts_ns, radius_m=radius_m, feed_m_s=feed_m_s, ccw=ccw, verify=verify)
