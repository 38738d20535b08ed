"""Circle results against the closed forms: radius loss from |G(jw)| and the
45-degree mismatch ellipse. The loop's frequency response is computed here
independently with python-control from the paper's equations."""

import math

import control
import numpy as np
import pytest

from cnc_analysis.metrics.iso230 import circle_metrics
from cnc_analysis.metrics.predict import mismatch_ellipse_m, radius_loss_m
from cnc_analysis.model.machine import Machine
from cnc_analysis.simulation.batch import simulate
from cnc_interp.program.geometry import MM_PER_MIN, circle_program

PAPER_TS_NS = 376_991


def g_independent(p, ts_s, w):
    """|G(e^{jwTs})| of Kp Kc * ZOH[K_omega Kg / (s (tau s + 1))] in unity feedback."""
    plant = control.tf([p.k_omega * p.kg_m_per_rad], [p.tau_s, 1.0, 0.0])
    loop = control.feedback(p.kp_bit_per_m * p.kc_v_per_bit * control.c2d(plant, ts_s, "zoh"), 1)
    return abs(complex(loop(np.exp(1j * w * ts_s))))


def steady_points(res, skip_s=0.15):
    sel = (res.t_s >= skip_s) & (res.k < res.n_program_samples - 1)
    return res.actual_xy[sel]


@pytest.mark.parametrize(
    "diameter_mm,feed_mm_min,ts_s",
    [
        (44, 2000, 1e-3),
        (44, 2000, None),  # the paper's Ts = BLU pi / F
        (20, 6000, 1e-3),
        (20, 6000, None),
        (100, 10000, 1e-3),
        (10, 3000, 1e-3),
    ],
)
def test_steady_radius_matches_frequency_response(ideal_machine, diameter_mm, feed_mm_min, ts_s):
    prog = circle_program(diameter_mm, feed_mm_min)
    opts = dict(ts_rule="fixed", ts_s=ts_s) if ts_s else dict(ts_rule="paper")
    res = simulate(prog, ideal_machine, quantize_setpoints=False, **opts)
    if ts_s is None:
        assert res.ts_ns == round(4e-6 * math.pi / (feed_mm_min * MM_PER_MIN) * 1e9)
    R = diameter_mm * 0.5e-3
    # the interpolator rounds the feed so the circle is a whole number of samples
    n_steps = np.count_nonzero(res.segment[: res.n_program_samples] == 0) - 1
    w = 2 * math.pi / (n_steps * res.ts_ns * 1e-9)
    loss_closed = R * (1 - g_independent(ideal_machine.x, res.ts_ns * 1e-9, w))
    pts = steady_points(res)
    loss_sim = R - np.mean(np.hypot(pts[:, 0], pts[:, 1]))
    tol = 0.02 * loss_closed if loss_closed >= 2.5e-6 else 0.05e-6
    assert loss_sim == pytest.approx(loss_closed, abs=tol)
    # the core's own prediction agrees with the independent one
    assert radius_loss_m(ideal_machine.x, res.ts_ns, R, w * R) == pytest.approx(loss_closed, rel=1e-6, abs=1e-12)


@pytest.mark.parametrize("ratio", [1.2, 1.5, 0.8])
@pytest.mark.parametrize("ccw", [True, False])
def test_gain_mismatch_draws_the_45_degree_ellipse(ideal_params, ratio, ccw):
    m = Machine(ideal_params, ideal_params.replace(kp_bit_per_m=ideal_params.kp_bit_per_m * ratio))
    feed = 2000 * MM_PER_MIN
    res = simulate(circle_program(44, 2000, ccw=ccw), m, ts_rule="fixed", ts_s=1e-3, quantize_setpoints=False)
    cm = circle_metrics(steady_points(res), 0.022)
    expected = mismatch_ellipse_m(feed, m.x.ks_per_s, m.y.ks_per_s)
    assert expected == pytest.approx(0.5 * feed * abs(1 / m.x.ks_per_s - 1 / m.y.ks_per_s))
    assert cm.ellipse_amplitude_m == pytest.approx(expected, rel=0.03)
    # Y faster than X on a CCW circle: the path bulges along +45 degrees;
    # the tilt flips with the direction and with which axis lags
    y_faster = ratio > 1
    expected_sign = 1 if (y_faster == ccw) else -1
    assert cm.ellipse_orientation_deg == pytest.approx(45 * expected_sign, abs=1.0)


def test_identical_gains_draw_no_ellipse(ideal_machine):
    res = simulate(circle_program(44, 2000), ideal_machine, ts_rule="fixed", ts_s=1e-3, quantize_setpoints=False)
    cm = circle_metrics(steady_points(res), 0.022)
    assert cm.ellipse_amplitude_m < 0.1e-6


def test_mismatched_preset_rematched_by_kpy_1p5():
    from cnc_analysis.model.machine import load_machine

    m = load_machine("mismatched")
    ratio = m.x.ks_per_s / m.y.ks_per_s
    assert ratio == pytest.approx(1.5, rel=2e-3)
    m2 = m.replace_axis("y", kp_bit_per_m=m.x.kp_bit_per_m * ratio)
    assert m2.y.ks_per_s == pytest.approx(m2.x.ks_per_s, rel=1e-12)
    res1 = simulate(circle_program(), m, ts_rule="fixed", ts_s=1e-3)
    res2 = simulate(circle_program(), m2, ts_rule="fixed", ts_s=1e-3)
    e1 = circle_metrics(steady_points(res1), 0.022).ellipse_amplitude_m
    e2 = circle_metrics(steady_points(res2), 0.022).ellipse_amplitude_m
    assert e1 > 70e-6  # ~ (F/2)|1/Ksx - 1/Ksy| = 79.7 um
    assert e2 < 0.05 * e1
