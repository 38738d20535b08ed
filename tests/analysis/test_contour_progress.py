"""The contour error picks the segment by progress along the path: a tangent
lead-in inside a hole (the usual laser lead-in) is not taken for the end of
the hole's circle."""

import math

import numpy as np
import pytest

from cnc_analysis.metrics.contour import contour_error, lag_window_m, run_contour_error
from cnc_analysis.model.machine import load_machine
from cnc_analysis.simulation.batch import simulate
from cnc_interp.program.geometry import MM_PER_MIN, Arc, Line, Program

R = 0.022
F = 2000 * MM_PER_MIN


def hole_with_inside_lead_in():
    # pierce at (11, -11) mm, quarter arc of radius 11 mm inside the hole, tangent to it at (22, 0) mm
    lead = Arc((0.011, -0.011), (R, 0.0), (0.011, 0.0), ccw=True, feed_m_s=F)
    hole = Arc((R, 0.0), (R, 0.0), (0.0, 0.0), ccw=True, feed_m_s=F, full_circle=True)
    return Program((Line((0.0, 0.0), (0.011, -0.011), F * 5, rapid=True), lead, hole), name="hole with lead-in")


def test_inside_lead_in_not_taken_for_the_end_of_the_circle():
    """Table points 50 um inside the circle over its last 10 degrees: the
    tangent lead-in (inside) is nearer than the circle there (36 um at -2 deg),
    but the table is 138 mm of path past it."""
    prog = hole_with_inside_lead_in()
    hole = prog.segments[2]
    th = np.radians(np.linspace(-10.0, -0.5, 40))
    pts = np.column_stack([(R - 50e-6) * np.cos(th), (R - 50e-6) * np.sin(th)])
    s_end = sum(sg.length for sg in prog.segments)
    path_s = s_end - R * (-th)  # where the commands are: on the circle, at these angles
    hint = np.full(th.size, 2)
    ce = contour_error(prog, pts, hint, path_s=path_s, lag_m=1e-3)
    assert np.allclose(ce, -50e-6, rtol=0, atol=1e-12)  # the circle's radial error (inside = negative)
    # without the progress rule the lead-in, two segments back, wins near the joint
    ce_window = contour_error(prog, pts, hint)
    assert np.min(np.abs(ce_window)) < 40e-6
    assert hole.distance(pts) == pytest.approx(np.full(th.size, -50e-6), abs=1e-12)


def test_simulated_hole_contour_error_is_the_radial_error_on_the_circle():
    machine = load_machine("mismatched")
    prog = hole_with_inside_lead_in()
    res = simulate(prog, machine, ts_rule="fixed", ts_s=1e-3, settle_s=0.0)
    lag = lag_window_m(machine, prog)
    on_hole = (res.segment == 2) & (res.path_s > res.path_s[res.segment == 2].min() + lag)
    pts = res.actual_xy
    radial = np.hypot(pts[:, 0], pts[:, 1]) - R
    assert np.allclose(run_contour_error(res)[on_hole], radial[on_hole], rtol=0, atol=1e-12)


def test_lag_window_is_a_few_following_errors(ideal_machine):
    prog = hole_with_inside_lead_in()
    lag = lag_window_m(ideal_machine, prog)
    assert lag == 4 * F / ideal_machine.x.ks_per_s + 10 * 4e-6
    assert 1e-3 < lag < 0.01 * prog.length
    assert math.isfinite(lag)
