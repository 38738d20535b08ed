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
