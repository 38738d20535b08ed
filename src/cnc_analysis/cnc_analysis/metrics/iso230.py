"""Circle-test metrics after ISO 230-4, and the servo-mismatch ellipse.

- least-squares circle (LSC): centre and radius minimising the radial residuals;
- radial deviation F: ``r_i - R_nominal`` about the LSC centre, max and min;
- circular deviation G: ``max r_i - min r_i`` about the LSC centre (the radial
  width of the band holding the path, LSC-centred);
- circular hysteresis H: the largest radial difference, at the same angle,
  between a CW and a CCW run about their common LSC centre.

The radial deviation is also decomposed into harmonics of the angle theta::

    dr(theta) = a0 + a1 cos th + b1 sin th + a2 cos 2th + b2 sin 2th + ...

The second harmonic is the ellipse a servo mismatch draws: amplitude
``hypot(a2, b2)`` (half its peak-to-peak), major axis at
``0.5 atan2(b2, a2)``. A 45-degree tilt means the axes lag differently.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

_FIT_MAX_STEPS = 100  # Gauss-Newton steps of fit_circle (it converges in a few from the algebraic fit)


def fit_circle(pts: np.ndarray) -> tuple[float, float, float]:
    """Geometric least-squares circle ``(cx, cy, r)`` [m] through (N, 2) points.

    Minimises ``sum (|p_i - c| - r)^2``: the algebraic Kasa fit (linear in
    ``c`` and ``r^2 - |c|^2``) starts a Gauss-Newton iteration on the
    geometric residuals, whose Jacobian rows are ``-(p_i - c) / |p_i - c|``
    and ``-1``; each step is the least-squares solution of ``J dv = -res``,
    halved until the sum of squares does not grow, until the step is below
    1e-15 of the (normalised) coordinates. The same optimum as MINPACK's
    Levenberg-Marquardt (tests/analysis/test_iso230.py checks it against
    scipy's ``least_squares``), without importing scipy.optimize (0.7 s of
    start-up at the end of every run)."""
    p = np.asarray(pts, dtype=float)
    if p.ndim != 2 or p.shape[1] != 2 or p.shape[0] < 3:
        raise ValueError(f"a circle fit needs at least 3 points (N, 2), got shape {p.shape}")
    if not np.all(np.isfinite(p)):
        raise ValueError("circle fit points contain NaN or infinite values")
    m = p.mean(axis=0)
    q = p - m
    scale = float(np.sqrt(np.mean(np.sum(q * q, axis=1)))) or 1.0
    q = q / scale
    A = np.column_stack([2 * q[:, 0], 2 * q[:, 1], np.ones(len(q))])
    b = np.sum(q * q, axis=1)
    sol, *_ = np.linalg.lstsq(A, b, rcond=None)
    v = np.array([sol[0], sol[1], math.sqrt(max(sol[2] + sol[:2] @ sol[:2], 1e-30))])

    def res(v):
        return np.hypot(q[:, 0] - v[0], q[:, 1] - v[1]) - v[2]

    def jac(v):
        d = np.hypot(q[:, 0] - v[0], q[:, 1] - v[1])
        d = np.where(d == 0, 1e-30, d)
        return np.column_stack([-(q[:, 0] - v[0]) / d, -(q[:, 1] - v[1]) / d, -np.ones(len(q))])

    r = res(v)
    cost = float(r @ r)
    for _ in range(_FIT_MAX_STEPS):
        step, *_ = np.linalg.lstsq(jac(v), -r, rcond=None)
        t = 1.0
        while True:
            nv = v + t * step
            nr = res(nv)
            ncost = float(nr @ nr)
            if ncost <= cost or t < 1e-6:
                break
            t *= 0.5
        if ncost > cost:
            break  # no step lowers the sum of squares: the optimum
        done = float(np.max(np.abs(nv - v))) <= 1e-15 * (1.0 + float(np.max(np.abs(v))))
        v, r, cost = nv, nr, ncost
        if done:
            break
    cx, cy, rad = v
    return float(cx * scale + m[0]), float(cy * scale + m[1]), float(abs(rad) * scale)


def harmonics(theta: np.ndarray, dr: np.ndarray, order: int = 2) -> np.ndarray:
    """Least-squares ``[a0, a1, b1, a2, b2, ...]`` of ``dr(theta)``."""
    cols = [np.ones_like(theta)]
    for h in range(1, order + 1):
        cols += [np.cos(h * theta), np.sin(h * theta)]
    coef, *_ = np.linalg.lstsq(np.column_stack(cols), dr, rcond=None)
    return coef


@dataclass(frozen=True)
class CircleMetrics:
    """Circle-test figures [m, deg]; see the module docstring."""

    n_points: int
    nominal_radius_m: float
    center_x_m: float
    center_y_m: float
    lsc_radius_m: float
    mean_radius_about_nominal_center_m: float
    radial_deviation_max_m: float  # F max, about the LSC centre
    radial_deviation_min_m: float  # F min
    circular_deviation_m: float  # G
    ellipse_amplitude_m: float  # 2nd harmonic of dr
    ellipse_orientation_deg: float  # major axis, (-90, 90]
    center_offset_m: float  # LSC centre from the nominal centre

    def to_dict(self) -> dict:
        return asdict(self)


def polar_about(pts: np.ndarray, center) -> tuple[np.ndarray, np.ndarray]:
    """``(theta [rad] in (-pi, pi], r [m])`` of points (N, 2) about ``center``."""
    p = np.asarray(pts, dtype=float)
    return np.arctan2(p[:, 1] - center[1], p[:, 0] - center[0]), np.hypot(p[:, 0] - center[0], p[:, 1] - center[1])


def radial_deviation(pts: np.ndarray, center, radius_m: float) -> tuple[np.ndarray, np.ndarray]:
    """``(theta [rad], r - R [m])`` of points about ``center``: the radial
    deviation from a circle of radius ``radius_m`` (the one definition the
    metrics, the study and the plots share)."""
    th, r = polar_about(pts, center)
    return th, r - radius_m


def circle_metrics(pts: np.ndarray, nominal_radius_m: float, nominal_center=(0.0, 0.0)) -> CircleMetrics:
    """ISO 230-4 figures of a measured or simulated circle (N, 2) [m]."""
    p = np.asarray(pts, dtype=float)
    cx, cy, r = fit_circle(p)
    th, rad = polar_about(p, (cx, cy))
    coef = harmonics(th, rad - nominal_radius_m, 2)
    a2, b2 = coef[3], coef[4]
    orient = 0.5 * math.degrees(math.atan2(b2, a2))
    if orient <= -90.0:
        orient += 180.0
    rn = polar_about(p, nominal_center)[1]
    return CircleMetrics(
        n_points=int(p.shape[0]),
        nominal_radius_m=float(nominal_radius_m),
        center_x_m=cx,
        center_y_m=cy,
        lsc_radius_m=r,
        mean_radius_about_nominal_center_m=float(rn.mean()),
        radial_deviation_max_m=float(rad.max() - nominal_radius_m),
        radial_deviation_min_m=float(rad.min() - nominal_radius_m),
        circular_deviation_m=float(rad.max() - rad.min()),
        ellipse_amplitude_m=float(math.hypot(a2, b2)),
        ellipse_orientation_deg=float(orient),
        center_offset_m=float(math.hypot(cx - nominal_center[0], cy - nominal_center[1])),
    )


def radial_profile(pts: np.ndarray, center, n_bins: int = 720) -> tuple[np.ndarray, np.ndarray]:
    """Mean radius in ``n_bins`` equal angle bins about ``center``: (bin
    centres [rad] in [-pi, pi), radius [m]); empty bins are interpolated."""
    th, r = polar_about(pts, center)
    edges = np.linspace(-math.pi, math.pi, n_bins + 1)
    idx = np.clip(np.digitize(th, edges) - 1, 0, n_bins - 1)
    s = np.bincount(idx, r, n_bins)
    c = np.bincount(idx, None, n_bins)
    mid = 0.5 * (edges[1:] + edges[:-1])
    ok = c > 0
    if ok.sum() < 2:
        raise ValueError("too few points to build a radial profile")
    prof = np.interp(mid, mid[ok], s[ok] / c[ok], period=2 * math.pi)
    return mid, prof


def hysteresis(pts_cw: np.ndarray, pts_ccw: np.ndarray, n_bins: int = 720) -> float:
    """Circular hysteresis H [m] of a CW/CCW pair about their common LSC centre."""
    cx, cy, _ = fit_circle(np.vstack([pts_cw, pts_ccw]))
    _, r1 = radial_profile(pts_cw, (cx, cy), n_bins)
    _, r2 = radial_profile(pts_ccw, (cx, cy), n_bins)
    return float(np.max(np.abs(r1 - r2)))
