"""The advisor recovers the axes' servo gains from one circle run and
recommends the Kpy/Kpx that equalises them (1.5 on the mismatched machine)."""

import pytest

from cnc_analysis.advice.advisor import advise_points, advise_result
from cnc_analysis.metrics.stability import BadlyDampedWarning
from cnc_analysis.metrics.summary import circle_samples
from cnc_analysis.model.machine import load_machine
from cnc_analysis.simulation.batch import simulate
from cnc_interp.program.geometry import circle_program


@pytest.mark.parametrize("ccw", [True, False])
def test_recommends_the_ratio_that_equalises_the_gains(ccw):
    m = load_machine("mismatched")
    equal_ks = m.x.ks_per_s / m.y.ks_per_s
    res = simulate(circle_program(44, 2000, ccw=ccw), m)
    adv = advise_result(res)
    print("\n" + adv.text)
    assert adv.estimate.method == "phase"
    assert adv.estimate.ks_x_per_s == pytest.approx(m.x.ks_per_s, rel=0.01)
    assert adv.estimate.ks_y_per_s == pytest.approx(m.y.ks_per_s, rel=0.01)
    assert adv.action == "raise Kpy"
    assert abs(adv.recommended_kpy_over_kpx / equal_ks - 1) <= 0.05
    # predicted and re-simulated: the ellipse all but goes
    assert adv.predicted["ellipse_after_m"] < 0.05 * adv.predicted["ellipse_before_m"]
    assert adv.verified["ellipse_after_m"] < 0.05 * adv.verified["ellipse_before_m"]
    assert adv.verified["G_after_m"] < 0.1 * adv.verified["G_before_m"]


def test_point_cloud_with_one_known_gain():
    m = load_machine("mismatched")
    res = simulate(circle_program(), m)
    pts, arc, _ = circle_samples(res)
    adv = advise_points(pts, center=arc.center, radius_m=arc.radius, feed_m_s=arc.feed_m_s, ccw=True,
                        known_ks_per_s=m.x.ks_per_s, verify=False)  # no machine model: a measured cloud
    assert adv.estimate.method == "ellipse"
    assert adv.estimate.ks_y_per_s == pytest.approx(m.y.ks_per_s, rel=0.01)
    assert adv.factor == pytest.approx(m.x.ks_per_s / m.y.ks_per_s, rel=0.01) and adv.axis == "y"
    assert adv.predicted["ellipse_after_m"] < 0.05 * adv.predicted["ellipse_before_m"]
    with pytest.raises(ValueError, match="known servo gain"):
        advise_points(pts, center=arc.center, radius_m=arc.radius, feed_m_s=arc.feed_m_s, ccw=True)


def test_matched_axes_need_no_change():
    res = simulate(circle_program(), load_machine("paper"))
    adv = advise_result(res, verify=False)
    assert adv.action == "none"


def test_too_high_a_gain_falls_back_to_lowering_the_other_axis():
    m = load_machine("paper")
    # X made slow by a low gain; matching by raising it would need K_sx beyond the damping limit at 10 ms
    slow = m.replace_axis("x", ks_per_s=60.0).replace_axis("y", ks_per_s=160.0)
    with pytest.warns(BadlyDampedWarning, match="Y axis badly damped"):
        res = simulate(circle_program(), slow, ts_rule="fixed", ts_s=0.010)
    adv = advise_result(res, verify=False)
    print("\n" + adv.text)
    assert adv.action == "lower Kpy"
    assert adv.factor == pytest.approx(adv.estimate.ks_x_per_s / adv.estimate.ks_y_per_s, rel=1e-12)
    assert adv.machine_after.y.ks_per_s == pytest.approx(adv.machine_after.x.ks_per_s, rel=0.01)
    assert adv.predicted["ellipse_after_m"] < 0.01 * adv.predicted["ellipse_before_m"]
