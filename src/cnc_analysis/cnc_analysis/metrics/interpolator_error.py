"""The interpolator's own error, apart from the servo's: radial drift and
chord error of its scheme on every arc, and the contour error of the
setpoints as sent (with their BLU rounding)."""

from __future__ import annotations

import numpy as np

from cnc_analysis.metrics.contour import contour_error
from cnc_interp.interpolation.interpolators import arc_error
from cnc_interp.program.geometry import Arc


def interpolator_figures(result) -> dict:
    """The interpolator's own error for ``result`` [m]: radial drift and
    chord error of its scheme on every arc (no servo, no quantisation), and
    the largest contour error of the setpoints as sent (with BLU rounding)."""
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
