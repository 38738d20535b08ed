"""Figures of one circle run, as the tuning study tabulates them [m, deg].

On the steady part of the circle (after the start transient, see
:func:`cnc_analysis.metrics.summary.steady_circle_indices`): largest
|contour error| (the summary's contour error on those samples; on a circle
it is the radial deviation r - R), circular deviation G, mismatch ellipse amplitude and tilt,
radius loss, the radial deviation where the circle crosses the X and the Y
axis, and the largest following error of each axis.
"""

from __future__ import annotations

import math

import numpy as np

from cnc_analysis.metrics.contour import run_contour_error
from cnc_analysis.metrics.iso230 import circle_metrics, harmonics, hysteresis, radial_deviation
from cnc_analysis.metrics.summary import circle_samples, steady_circle_indices


def axis_crossing_deviation(pts, center, radius) -> tuple[float, float]:
    """Radial deviation [m] where the circle crosses the X axis (0 and 180 deg)
    and the Y axis (90 and 270 deg), the larger magnitude of each pair, from
    the harmonic fit (orders 0..2) of ``r - R`` about the nominal centre (so
    the encoder's quantisation steps do not decide it)."""
    th, dr_m = radial_deviation(pts, np.asarray(center, dtype=float), radius)
    a0, a1, b1, a2, b2 = harmonics(th, dr_m, 2)

    def dr(t):
        return a0 + a1 * math.cos(t) + b1 * math.sin(t) + a2 * math.cos(2 * t) + b2 * math.sin(2 * t)

    dx = max(abs(dr(0.0)), abs(dr(math.pi)))
    dy = max(abs(dr(0.5 * math.pi)), abs(dr(1.5 * math.pi)))
    return float(dx), float(dy)


def circle_figures(result) -> dict:
    """The study's figures of one circle run [m, deg] (module doc)."""
    circ = steady_circle_indices(result)
    if circ is None:
        raise ValueError("the study needs a program with a full circle")
    on, arc, _ = circ
    pts = result.actual_xy[on]
    cm = circle_metrics(pts, arc.radius, arc.center)
    dev_x, dev_y = axis_crossing_deviation(pts, arc.center, arc.radius)
    n = result.n_program_samples
    return {
        "max_contour_error_m": float(np.max(np.abs(run_contour_error(result)[on]))),
        "circular_deviation_m": cm.circular_deviation_m,
        "ellipse_amplitude_m": cm.ellipse_amplitude_m,
        "ellipse_orientation_deg": cm.ellipse_orientation_deg,
        "radius_loss_m": arc.radius - cm.mean_radius_about_nominal_center_m,
        "deviation_x_axis_m": dev_x,
        "deviation_y_axis_m": dev_y,
        "max_following_error_x_m": float(np.max(np.abs(result.x.ferr_m[:n]))),
        "max_following_error_y_m": float(np.max(np.abs(result.y.ferr_m[:n]))),
        "steady_following_error_x_m": float(np.max(np.abs(result.x.ferr_m[on]))),
        "steady_following_error_y_m": float(np.max(np.abs(result.y.ferr_m[on]))),
        "saturated_samples": int(np.count_nonzero(result.x.saturated) + np.count_nonzero(result.y.saturated)),
        "fault": bool(result.x.fault_sample is not None or result.y.fault_sample is not None),
    }


def pair_figures(result, pair) -> dict | None:
    """Circular hysteresis H [m] of a CW/CCW pair (ISO 230-4), or None."""
    a, b = circle_samples(result), circle_samples(pair)
    if a is None or b is None:
        return None
    return {"hysteresis_m": hysteresis(a[0], b[0])}
