"""Interpolation schemes against their known drift formulas."""

import math

import numpy as np
import pytest

from cnc_interp.interpolation.interpolators import (
    SCHEMES,
    Interpolator,
    arc_error,
    arc_points,
    drift_per_revolution,
    path_steps,
    rotation_coefficients,
    sampling_period_ns,
)
from cnc_interp.program.geometry import MM_PER_MIN, Arc, Line, Program, circle_program

R = 0.022
FEED = 2000 * MM_PER_MIN


def one_rev(scheme, ts_s, radius=R, feed=FEED):
    arc = circle_program(2e3 * radius, feed / MM_PER_MIN).segments[0]
    return arc, arc_error(arc, ts_s, scheme)


@pytest.mark.parametrize("ts_s", [1e-3, 376.991e-6, 2e-4])
def test_euler_drifts_pi_f_ts_per_revolution(ts_s):
    arc, err = one_rev("euler", ts_s)
    f_eff = arc.length / (err.steps * ts_s)  # the feed the whole number of steps implies
    assert err.end_radial_drift_m == pytest.approx(math.pi * f_eff * ts_s, rel=0.01)
    assert err.end_radial_drift_m > 0  # outward spiral


@pytest.mark.parametrize("scheme", ["euler", "taylor2", "taylor3"])
@pytest.mark.parametrize("ts_s", [1e-3, 4e-3])
def test_drift_matches_gain_formula(scheme, ts_s):
    arc, err = one_rev(scheme, ts_s)
    alpha = 2 * math.pi / err.steps
    A, B = rotation_coefficients(scheme, alpha)
    expected = R * ((A * A + B * B) ** (err.steps / 2) - 1)
    assert err.end_radial_drift_m == pytest.approx(expected, rel=1e-6, abs=1e-13)  # + rounding of n steps
    assert drift_per_revolution(scheme, R, alpha) == pytest.approx(expected, rel=1e-9)
    leading = {"euler": math.pi * R * alpha, "taylor2": math.pi * R * alpha**3 / 4, "taylor3": -math.pi * R * alpha**3 / 12}
    assert expected == pytest.approx(leading[scheme], rel=0.02)


@pytest.mark.parametrize("scheme", ["exact", "recurrence", "direct", "tustin"])
def test_exact_schemes_drift_no_more_than_rounding(scheme):
    arc, err = one_rev(scheme, 1e-4)  # 41,000 steps: rounding would show if it accumulated badly
    assert err.max_radial_drift_m < 1e-12


def test_grbl_correction_bounds_drift_to_n_steps():
    ts = 4e-3
    arc, err = one_rev("grbl", ts)
    alpha = 2 * math.pi / err.steps
    bound = abs(R * ((1 - alpha**4 / 12 + alpha**6 / 36) ** 6 - 1))  # 12 steps of taylor3 = g^12
    assert err.max_radial_drift_m <= bound * 1.01 + 1e-15
    t3 = one_rev("taylor3", ts)[1]
    assert err.max_radial_drift_m < 0.05 * abs(t3.end_radial_drift_m)


@pytest.mark.parametrize("ts_s", [1e-3, 4e-3])
def test_chord_error_is_sagitta(ts_s):
    arc, err = one_rev("exact", ts_s)
    step = arc.length / err.steps
    assert err.chord_error_m == pytest.approx(R - math.sqrt(R * R - step * step / 4), rel=1e-6)
    assert err.chord_error_m == pytest.approx(step**2 / (8 * R), rel=1e-3)


def test_sampling_rules():
    prog = circle_program(44, 2000)
    ns = sampling_period_ns("paper", prog, blu_m=4e-6)
    assert ns == round(4e-6 * math.pi / FEED * 1e9) == 376_991
    assert isinstance(ns, int)
    tol = 0.2e-6
    ns = sampling_period_ns("chord", prog, chord_tol_m=tol)
    step = FEED * ns * 1e-9
    assert step**2 / (8 * R) == pytest.approx(tol, rel=1e-5)
    # a loose tolerance is capped at max_ts_s (10 ms by default)
    assert sampling_period_ns("chord", prog, chord_tol_m=10e-6) == 10_000_000
    assert sampling_period_ns("fixed", prog, ts_s=1e-3) == 1_000_000
    with pytest.raises(ValueError, match="ts_s"):
        sampling_period_ns("fixed", prog)
    with pytest.raises(ValueError, match="rule"):
        sampling_period_ns("nyquist", prog)


@pytest.mark.parametrize("scheme", SCHEMES)
def test_every_scheme_closes_the_circle(scheme):
    it = Interpolator(circle_program(44, 2000), 1_000_000, scheme, settle_s=0)
    assert np.allclose(it.pos[-1], it.pos[0], atol=1e-15)
    r = np.hypot(it.pos[:, 0], it.pos[:, 1])
    assert np.max(np.abs(r - R)) < 2e-4  # euler's spiral is the worst: pi F Ts = 0.1 mm


def test_arcs_any_angle_and_direction():
    # quarter arc CW from 90 deg to 0 deg about the origin, radius 10 mm
    arc = Arc((0.0, 0.01), (0.01, 0.0), (0.0, 0.0), ccw=False, feed_m_s=FEED)
    assert arc.sweep == pytest.approx(-math.pi / 2)
    assert arc.length == pytest.approx(0.01 * math.pi / 2)
    p = arc_points(arc, np.array([arc.length / 2]), "exact")[0]
    assert p == pytest.approx([0.01 / math.sqrt(2)] * 2)
    # CCW the long way round between the same points
    arc2 = Arc((0.0, 0.01), (0.01, 0.0), (0.0, 0.0), ccw=True, feed_m_s=FEED)
    assert arc2.sweep == pytest.approx(1.5 * math.pi)
    assert arc_points(arc2, np.array([arc2.length / 3]), "exact")[0] == pytest.approx([-0.01, 0.0], abs=1e-15)


def test_blu_quantisation_and_velocity():
    it = Interpolator(circle_program(44, 2000), 376_991, "exact", blu_m=4e-6)
    q = it.pos / 4e-6
    assert np.allclose(q, np.round(q), atol=1e-9)
    assert np.max(np.abs(it.pos - it.pos_unquantised)) <= 2e-6 + 1e-12
    speed = np.hypot(it.vel[:-1, 0], it.vel[:-1, 1])
    prog_speed = speed[: it.n_program_samples - 1]
    assert prog_speed == pytest.approx(FEED, rel=1e-3)
    assert np.all(speed[it.n_program_samples:] == 0)
    assert it.t_s[10] == 10 * 376_991e-9


def test_trapezoidal_ramps():
    prog = Program((Line((0, 0), (0.05, 0), FEED * 3),))
    a = 0.5  # m/s^2
    ts = 1e-3
    s = path_steps(0.05, FEED * 3, ts, a)
    v = np.diff(np.concatenate([[0.0], s])) / ts
    acc = np.diff(np.concatenate([[0.0], v, [0.0]])) / ts
    assert s[-1] == pytest.approx(0.05)
    assert v.max() <= FEED * 3 * (1 + 1e-9)
    assert np.max(np.abs(acc)) <= a * 1.05 + a * 0.0  # one sample of discretisation slack
    assert v[0] < 0.01 * FEED * 3 * 10
    it = Interpolator(prog, 1_000_000, accel_m_s2=a, settle_s=0)
    assert it.pos[-1] == pytest.approx([0.05, 0.0])


def test_bad_interpolator_input():
    prog = circle_program(44, 2000)
    with pytest.raises(ValueError, match="scheme"):
        Interpolator(prog, 1000, "magic")
    with pytest.raises(ValueError, match="ts_ns"):
        Interpolator(prog, 0)
    with pytest.raises(ValueError, match="diameter"):
        circle_program(-1, 2000)
    with pytest.raises(ValueError, match="feed"):
        circle_program(44, 0)
