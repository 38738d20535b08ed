"""Circle-test metrics on synthetic data of known answer."""

import math

import numpy as np
import pytest

from cnc_analysis.metrics.contour import contour_error
from cnc_analysis.metrics.iso230 import circle_metrics, fit_circle, hysteresis
from cnc_interp.program.geometry import Arc, Line, Program


def ring(r, c=(0.0, 0.0), n=2000, amp=0.0, orient_deg=45.0, noise=0.0, seed=0):
    th = np.linspace(0, 2 * np.pi, n, endpoint=False)
    dr = amp * np.cos(2 * (th - math.radians(orient_deg)))
    rng = np.random.default_rng(seed)
    rr = r + dr + noise * rng.standard_normal(n)
    return np.column_stack([c[0] + rr * np.cos(th), c[1] + rr * np.sin(th)])


def test_fit_recovers_centre_and_radius():
    pts = ring(0.022, (0.003, -0.001), noise=1e-7)
    cx, cy, r = fit_circle(pts)
    assert (cx, cy, r) == pytest.approx((0.003, -0.001, 0.022), abs=1e-8)


def _lm_fit(pts):
    """The geometric fit by MINPACK's Levenberg-Marquardt (scipy), the reference."""
    from scipy.optimize import least_squares

    m = pts.mean(axis=0)
    q = pts - m

    def res(v):
        return np.hypot(q[:, 0] - v[0], q[:, 1] - v[1]) - v[2]

    r0 = float(np.mean(np.hypot(q[:, 0], q[:, 1])))
    fit = least_squares(res, np.array([0.0, 0.0, r0]), method="lm", xtol=1e-15, ftol=1e-15, gtol=1e-15)
    return fit.x[0] + m[0], fit.x[1] + m[1], abs(fit.x[2]), float(np.sum(res(fit.x) ** 2))


@pytest.mark.parametrize("span_deg, amp, noise, seed", [
    (360, 0.0, 1e-7, 1), (360, 5e-6, 0.0, 2), (360, 40e-6, 2e-6, 3),  # rings: exact, elliptic, noisy
    (90, 0.0, 1e-6, 4), (20, 0.0, 1e-7, 5), (180, 1e-5, 1e-6, 6),  # arcs: quarter, short, half and noisy
])
def test_fit_is_the_least_squares_optimum_scipy_finds(span_deg, amp, noise, seed):
    """fit_circle (Gauss-Newton from the algebraic fit) and scipy's
    Levenberg-Marquardt reach the same circle, and no nearby circle has a
    smaller sum of squared radial residuals."""
    rng = np.random.default_rng(seed)
    th = np.linspace(0.0, math.radians(span_deg), 1500, endpoint=span_deg < 360) + rng.uniform(0, 2 * math.pi)
    rr = 0.022 + amp * np.cos(2 * (th - 0.7)) + noise * rng.standard_normal(th.size)
    pts = np.column_stack([0.003 + rr * np.cos(th), -0.001 + rr * np.sin(th)])
    cx, cy, r = fit_circle(pts)
    lx, ly, lr, lcost = _lm_fit(pts)
    # the same circle to 0.01 nm (the reports print 0.1 nm); the optimum is that flat in a noisy ring
    assert (cx, cy, r) == pytest.approx((lx, ly, lr), abs=1e-11 if span_deg >= 90 else 1e-10)

    def cost(x, y, rad):
        return float(np.sum((np.hypot(pts[:, 0] - x, pts[:, 1] - y) - rad) ** 2))

    assert cost(cx, cy, r) <= lcost * (1 + 1e-9) + 1e-30
    for d in ((1e-9, 0, 0), (0, -1e-9, 0), (0, 0, 1e-9)):
        assert cost(cx, cy, r) <= cost(cx + d[0], cy + d[1], r + d[2])


@pytest.mark.parametrize("orient", [45.0, -45.0, 10.0])
def test_ellipse_amplitude_and_tilt(orient):
    cm = circle_metrics(ring(0.022, amp=5e-6, orient_deg=orient), 0.022)
    assert cm.ellipse_amplitude_m == pytest.approx(5e-6, rel=1e-3)
    assert cm.ellipse_orientation_deg == pytest.approx(orient, abs=0.1)
    assert cm.circular_deviation_m == pytest.approx(10e-6, rel=1e-3)
    assert cm.radial_deviation_max_m == pytest.approx(5e-6, rel=1e-3)
    assert cm.radial_deviation_min_m == pytest.approx(-5e-6, rel=1e-3)


def test_hysteresis_of_two_radii():
    h = hysteresis(ring(0.022 + 2e-6), ring(0.022 - 1e-6))
    assert h == pytest.approx(3e-6, rel=1e-6)


def test_contour_error_lines_and_arcs_signed_outside():
    f = 0.03
    sq = Program((
        Line((0, 0), (0.01, 0), f), Arc((0.01, 0), (0.02, 0.01), (0.01, 0.01), True, f),
        Line((0.02, 0.01), (0.02, 0.02), f), Line((0.02, 0.02), (0, 0.02), f), Line((0, 0.02), (0, 0), f),
    ))
    pts = np.array([[0.005, -1e-6], [0.005, 1e-6], [0.01 + 0.01 * math.sqrt(0.5) + 2e-6 * math.sqrt(0.5), 0.01 - 0.01 * math.sqrt(0.5) - 2e-6 * math.sqrt(0.5)], [0.021, 0.015]])
    ce = contour_error(sq, pts)
    assert ce == pytest.approx([1e-6, -1e-6, 2e-6, 1e-3], abs=1e-12)
