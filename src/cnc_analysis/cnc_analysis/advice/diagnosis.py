"""Plain-word findings from a run's summary, most important first: faults,
saturation, servo mismatch and the gain change that re-matches the axes,
radius loss against its closed form, interpolator or quantisation error when
it dominates.

Gain advice: the lag of an axis on a circle is ``w / K_s`` with
``K_s = Kp Kc K_omega Kg`` proportional to Kp, so the slow axis s re-matches
the fast axis f when ``Kp_s`` rises by ``K_sf / K_ss - 1`` or ``Kp_f`` falls by
``1 - K_ss / K_sf`` (docs/errata.md#e4).
"""

from __future__ import annotations

from cnc_analysis.metrics.run_summary import RunSummary
from cnc_analysis.model.machine import AXES
from cnc_base.units import UM, fmt_um

# thresholds of the diagnostics
KS_MISMATCH_REL = 0.01  # |K_sx / K_sy - 1| above this is a mismatch
RADIUS_LOSS_AGREE_REL = 0.2  # simulated radius loss within 20 % of the closed form "agrees"
DOMINATES = 0.5  # a cause "dominates" when it is at least half the largest contour error


def diagnose(
    summary: RunSummary,
    *,
    pair_summary: RunSummary | None = None,
    interpolator: dict | None = None,
    hysteresis_m: float | None = None,
) -> list[str]:
    """Plain-word findings from a run's :class:`RunSummary`, most important
    first. ``pair_summary`` is the run in the other direction;
    ``interpolator`` the figures of :func:`interpolator_figures`."""
    out: list[str] = []
    ax = {a: summary.axis(a) for a in AXES}
    ce = summary.contour_error
    circ = summary.circle
    feed = summary.program.feed_m_s
    ts_s = summary.sampling.ts_s
    interp = interpolator

    # faults first: the rest of the run is not valid after one
    for a in AXES:
        k = ax[a].fault_sample
        if k is not None:
            out.append(
                f"{a.upper()} following-error fault at sample {k} (t = {k * ts_s:.4f} s): the following error "
                f"went over the alarm limit (largest {ax[a].max_following_error_m * 1e3:.3f} mm) and the drive "
                f"disabled its output, so the contour after that sample is not valid. The steady following error "
                f"at this feed is F/K_s = {ax[a].steady_following_error_at_feed_m * 1e3:.3f} mm: lower the feed, "
                f"raise K_s{a} or raise the limit."
            )
    n = summary.sampling.n_samples or 1
    for a in AXES:
        ns = ax[a].saturated_samples
        if ns:
            vmax = ax[a].vmax_m_s
            why = (
                f"the feed {feed * 6e4:.0f} mm/min is above the {a.upper()} top speed at Umax "
                f"({vmax * 6e4:.0f} mm/min): lower the feed"
                if vmax and feed > vmax
                else "the drive is asked for more than its +-Umax (steps in the command, high gain): lower the "
                "feed, add acceleration ramps (--accel) or lower the gain"
            )
            out.append(
                f"{a.upper()} DAC saturated on {ns} samples ({100.0 * ns / n:.1f} % of the run): {why}; "
                f"while saturated the axis does not follow the linear servo model."
            )

    ksx, ksy = ax["x"].ks_per_s, ax["y"].ks_per_s
    if abs(ksx / ksy - 1.0) > KS_MISMATCH_REL:
        slow, fast = ("y", "x") if ksy < ksx else ("x", "y")
        ks_s, ks_f = ax[slow].ks_per_s, ax[fast].ks_per_s
        S, F = slow.upper(), fast.upper()
        msg = (
            f"servo mismatch: {S} lags {F} (K_s{slow} = {ks_s:.1f} 1/s vs K_s{fast} = {ks_f:.1f} 1/s); "
            f"raise Kp{slow} by about {100.0 * (ks_f / ks_s - 1.0):.0f} % or lower Kp{fast} by about "
            f"{100.0 * (1.0 - ks_s / ks_f):.0f} %"
        )
        if circ:
            msg += (
                f". The circle shows the mismatch ellipse: {fmt_um(circ.metrics.ellipse_amplitude_m, 1)} {UM} "
                f"(closed form (F/2)|1/K_sx - 1/K_sy| = {fmt_um(circ.predicted.mismatch_ellipse_m, 1)} "
                f"{UM}), major axis at {circ.metrics.ellipse_orientation_deg:.0f} deg; its tilt flips between CW "
                f"and CCW and it grows with the feed"
            )
        tx, ty = ax["x"].tau_s, ax["y"].tau_s
        if tx and ty and abs(tx / ty - 1.0) > 0.05:
            msg += (
                f". The velocity loops differ too (tau_x = {tx * 1e3:.2f} ms, tau_y = {ty * 1e3:.2f} ms), so "
                f"a small ellipse remains once K_s is matched"
            )
        out.append(msg + ".")
    elif circ:
        ell = circ.metrics.ellipse_amplitude_m
        g = circ.metrics.circular_deviation_m
        tx, ty = ax["x"].tau_s, ax["y"].tau_s
        if ell <= max(0.5e-6, 0.1 * g):
            out.append(f"axes matched: K_sx = K_sy = {ksx:.1f} 1/s, no servo-mismatch ellipse ({fmt_um(ell, 2)} {UM}).")
        elif tx and ty and abs(tx / ty - 1.0) > 0.05:
            out.append(
                f"an ellipse of {fmt_um(ell, 2)} {UM} (major axis {circ.metrics.ellipse_orientation_deg:.0f} deg) "
                f"although K_sx = K_sy = {ksx:.1f} 1/s: the velocity loops differ "
                f"(tau_x = {tx * 1e3:.2f} ms, tau_y = {ty * 1e3:.2f} ms)."
            )
        else:
            out.append(
                f"a second harmonic (ellipse) of {fmt_um(ell, 2)} {UM} in the radial deviation although both "
                f"axes have K_s = {ksx:.1f} 1/s and the same tau: not a servo mismatch; look at the "
                f"interpolator, quantisation or friction (below)."
            )

    if circ:
        sim = circ.radius_loss_m
        pred = circ.predicted.radius_loss_m
        word = "radius loss" if sim >= 0 else "radius gain"
        if abs(sim - pred) <= max(RADIUS_LOSS_AGREE_REL * abs(pred), 0.05e-6):
            how = (
                "as the closed form predicts"
                if abs(sim - pred) <= max(0.1 * abs(pred), 0.02e-6)
                else "close to the closed form's"
            )
            out.append(
                f"{word} of {fmt_um(abs(sim), 2)} {UM} from servo lag, {how} "
                f"({fmt_um(pred, 2)} {UM}, R (1 - |G(e^jwTs)|)); it grows with the square of the feed."
            )
        else:
            out.append(
                f"{word} of {fmt_um(abs(sim), 2)} {UM}, where servo lag alone predicts a loss of "
                f"{fmt_um(pred, 2)} {UM}: the difference comes from the interpolator, quantisation, "
                f"saturation or friction (see below)."
            )

    if interp:
        emax = ce.max_abs_m
        ie = max(interp.get("max_radial_drift_m", 0.0), interp.get("chord_error_m", 0.0))
        if emax > 0 and ie >= DOMINATES * emax:
            out.append(
                f"interpolator error dominates: the {interp.get('scheme', '?')} scheme drifts "
                f"{fmt_um(interp.get('max_radial_drift_m', 0.0), 2)} {UM} radially (chord error "
                f"{fmt_um(interp.get('chord_error_m', 0.0), 2)} {UM}) against a largest contour error of "
                f"{fmt_um(emax, 2)} {UM}; use the exact or tustin scheme, or a shorter Ts."
            )
        elif (
            emax > 0 and interp.get("setpoint_max_abs_m", 0.0) >= DOMINATES * emax and interp.get("setpoints_quantised")
        ):
            out.append(
                f"setpoint quantisation is as large as the servo error: rounded to the "
                f"{fmt_um(interp.get('blu_m'), 1)} {UM} BLU the setpoints lie up to "
                f"{fmt_um(interp['setpoint_max_abs_m'], 2)} {UM} off the path, against a largest contour "
                f"error of {fmt_um(emax, 2)} {UM}: the contour is at the resolution of the encoder "
                f"(x4 quadrature gives a 4 times finer BLU)."
            )

    if hysteresis_m is not None:
        out.append(f"circular hysteresis H = {fmt_um(hysteresis_m, 3)} {UM} between the CW and CCW runs.")
    if pair_summary and circ and pair_summary.circle:
        c2 = pair_summary.circle
        if abs(ksx / ksy - 1.0) > KS_MISMATCH_REL:
            out.append(
                f"ellipse tilt {circ.direction} {circ.metrics.ellipse_orientation_deg:.0f} deg, "
                f"{c2.direction} {c2.metrics.ellipse_orientation_deg:.0f} deg: flipped with the direction, "
                f"as a servo mismatch does."
            )
    fx = ax["x"].steady_following_error_at_feed_m
    fy = ax["y"].steady_following_error_at_feed_m
    out.append(
        f"steady following error F/K_s: X {fmt_um(fx, 1)} {UM}, Y {fmt_um(fy, 1)} {UM} (tracking error "
        f"of each axis, not contour error: on a contour it shows only as the radius loss and, when the "
        f"axes differ, as the ellipse)."
    )
    return out
