"""Plots: every figure for a circle run and a part run, checked by what was
drawn (the arrays read back from the artists), not only by the files."""

import inspect
import math
import re

import numpy as np
import pytest

from cnc_analysis.metrics.contour import run_contour_error
from cnc_analysis.metrics.iso230 import fit_circle, hysteresis
from cnc_analysis.metrics.summary import circle_samples, summarize
from cnc_analysis.model.machine import load_machine
from cnc_analysis.presentation import plots
from cnc_analysis.simulation.batch import simulate
from cnc_interp.program.geometry import MM, MM_PER_MIN, Arc, Line, Program, circle_program

TS = dict(ts_rule="fixed", ts_s=1e-3)


def part_program(name="part: plate 20 x 12 with R3 corner"):
    """A CCW plate 20 x 12 mm with one R3 fillet, one lead-in (G0) move."""
    f = 2000 * MM_PER_MIN
    m = MM
    return Program((
        Line((-5 * m, -5 * m), (0, 0), f, rapid=True),
        Line((0, 0), (20 * m, 0), f),
        Line((20 * m, 0), (20 * m, 9 * m), f),
        Arc((20 * m, 9 * m), (17 * m, 12 * m), (17 * m, 9 * m), True, f),
        Line((17 * m, 12 * m), (0, 12 * m), f),
        Line((0, 12 * m), (0, 0), f),
    ), name=name)


@pytest.fixture(scope="module")
def mism():
    return load_machine("mismatched")


@pytest.fixture(scope="module")
def ccw(mism):
    return simulate(circle_program(44, 2000, ccw=True), mism, **TS)


@pytest.fixture(scope="module")
def cw(mism):
    return simulate(circle_program(44, 2000, ccw=False), mism, **TS)


@pytest.fixture(scope="module")
def part():
    return simulate(part_program(), load_machine("paper"), **TS)


def _files_ok(pd):
    assert set(pd.paths) == {"png", "svg"}
    png = pd.paths["png"].read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 5000
    svg = pd.paths["svg"].read_text()
    assert svg.lstrip().startswith("<?xml") and "<svg" in svg


# ----------------------------------------------------------------------------
# polar


def test_polar_draws_the_radial_deviations_at_the_stated_magnification(ccw, tmp_path):
    pd = plots.polar_plot(ccw, tmp_path)
    _files_ok(pd)
    pts, arc, _ = circle_samples(ccw)
    cx, cy, r_lsc = fit_circle(pts)
    dr = np.hypot(pts[:, 0] - cx, pts[:, 1] - cy) - arc.radius
    run = pd.series["CCW"]
    M = pd.meta["magnification"]
    np.testing.assert_allclose(run["dr_um"], dr * 1e6, atol=1e-6)
    np.testing.assert_allclose(run["rho_mm"], arc.radius * 1e3 + M * dr * 1e3, rtol=1e-12)
    np.testing.assert_allclose(run["theta_rad"], np.arctan2(pts[:, 1] - cy, pts[:, 0] - cx), atol=1e-12)
    # the magnification stated in the title is the one used
    m = re.search("\u00d7([0-9.]+) about the nominal radius", pd.title)
    assert m and float(m.group(1)) == M
    assert M == plots.nice_floor(M)  # a 1-2-5 number
    # the least-squares circle and the G band match the ISO 230-4 figures
    cm = summarize(ccw).circle.metrics
    assert pd.meta["center_m"] == pytest.approx((cm.center_x_m, cm.center_y_m), abs=1e-12)
    assert run["lsc_rho_mm"] == pytest.approx(arc.radius * 1e3 + M * (r_lsc - arc.radius) * 1e3, rel=1e-9)
    lo, hi = run["band_rho_mm"]
    assert (hi - lo) / M * 1e3 == pytest.approx(cm.circular_deviation_m * 1e6, rel=1e-9)
    assert pd.meta["runs"]["CCW"]["g_m"] == pytest.approx(cm.circular_deviation_m, rel=1e-9)
    assert (lo - arc.radius * 1e3) / M * 1e3 == pytest.approx(cm.radial_deviation_min_m * 1e6, rel=1e-9)
    # the band encloses every drawn point
    assert run["rho_mm"].min() >= lo - 1e-9 and run["rho_mm"].max() <= hi + 1e-9
    # the mismatch ellipse fills a good part of the plot, and stays off the centre
    assert 0.1 < (hi - lo) / (arc.radius * 1e3) <= 0.5 + 1e-9


@pytest.mark.slow
def test_polar_explicit_magnification_and_pair_overlay(ccw, cw, tmp_path):
    pd = plots.polar_plot(ccw, tmp_path, pair=cw, magnification=40)
    _files_ok(pd)
    assert pd.meta["magnification"] == 40
    assert "\u00d740 about" in pd.title
    assert set(pd.series) == {"CCW", "CW"}
    p1, arc, _ = circle_samples(ccw)
    p2, _, _ = circle_samples(cw)
    cx, cy, _ = fit_circle(np.vstack([p1, p2]))  # the common centre, as for H
    assert pd.meta["center_m"] == pytest.approx((cx, cy), abs=1e-12)
    for label, p in (("CCW", p1), ("CW", p2)):
        dr = np.hypot(p[:, 0] - cx, p[:, 1] - cy) - arc.radius
        np.testing.assert_allclose(pd.series[label]["dr_um"], dr * 1e6, atol=1e-6)
        np.testing.assert_allclose(pd.series[label]["rho_mm"], arc.radius * 1e3 + 40 * dr * 1e3, rtol=1e-12)
    assert pd.meta["hysteresis_m"] == pytest.approx(hysteresis(p1, p2), rel=1e-12)
    # the mismatch ellipse flips its tilt with the direction: Y lags, so the
    # CCW run bulges at 135 deg and the CW run at 45 deg
    for label, bulge in (("CCW", 135.0), ("CW", 45.0)):
        th, dr = pd.series[label]["theta_rad"], pd.series[label]["dr_um"]
        near = np.abs(((np.degrees(th) - bulge + 180) % 360) - 180) < 5
        far = np.abs(((np.degrees(th) - bulge - 90 + 180) % 360) - 180) < 5
        assert dr[near].mean() > 50 and dr[far].mean() < -50


def test_polar_needs_a_circle(part, tmp_path):
    with pytest.raises(ValueError, match="no full circle"):
        plots.polar_plot(part, tmp_path)


# ----------------------------------------------------------------------------
# trajectory


@pytest.mark.slow
@pytest.mark.parametrize("which", ["ccw", "part"])
def test_trajectory_detail_holds_the_largest_error(which, request, tmp_path):
    res = request.getfixturevalue(which)
    pd = plots.trajectory_plot(res, tmp_path)
    _files_ok(pd)
    ce = run_contour_error(res)
    k = int(np.nanargmax(np.abs(ce)))
    assert pd.meta["max_error_sample"] == k
    assert pd.meta["max_error_m"] == ce[k]
    p = res.actual_xy[k]
    xmin, xmax, ymin, ymax = pd.meta["window_m"]
    for q in (p, np.asarray(pd.meta["foot_point_m"])):
        assert xmin < q[0] < xmax and ymin < q[1] < ymax
    c = np.asarray(pd.meta["window_center_m"])
    # the drawn actual path passes through the max-error sample (um about the centre)
    drawn = pd.series["detail_actual_um"]
    assert np.nanmin(np.hypot(*(drawn - (p - c) * 1e6).T)) < 1e-6
    # the drawn error vector is the contour error, from the path to the table
    e = pd.series["detail_error_um"]
    assert math.hypot(*(e[1] - e[0])) == pytest.approx(abs(ce[k]) * 1e6, rel=2e-3)
    # the whole path is drawn in mm: the programmed end points are on it
    whole = pd.series["whole_programmed_mm"]
    for seg in res.program.segments:
        if not getattr(seg, "rapid", False):
            assert np.nanmin(np.hypot(*(whole - np.asarray(seg.end) * 1e3).T)) < 1e-9


# ----------------------------------------------------------------------------
# following error and DAC


@pytest.mark.slow
def test_axis_plot_draws_signals(part, tmp_path):
    pd = plots.axis_plot(part, tmp_path)
    _files_ok(pd)
    np.testing.assert_array_equal(pd.series["t_s"], part.t_s)
    np.testing.assert_allclose(pd.series["x_dac"], part.x.dac_v)
    np.testing.assert_allclose(pd.series["y_ferr"], part.y.ferr_m * pd.meta["ferr_scale"])
    assert pd.meta["ferr_unit"] == "\u00b5m"  # 318 um at this feed
    assert not any(k.endswith("_saturated_t_s") or k.endswith("_fault_t_s") for k in pd.series)


@pytest.mark.slow
def test_axis_plot_marks_saturation_and_fault(tmp_path):
    # X at 38.8 m/min is over the drive's top speed at 10 V (31.4 m/min): the
    # DAC saturates once the following error passes 5 mm (Kp Kc = 2 V/mm),
    # then the error runs away over the alarm limit, raised here to 8 mm
    prog = Program((Line((0, 0), (0.2, 0.05), 40000 * MM_PER_MIN),), name="fast line")
    res = simulate(prog, load_machine("paper").replace_axis("x", ferror_limit_m=0.008), **TS)
    assert res.x.saturated.any() and res.x.fault_sample is not None
    pd = plots.axis_plot(res, tmp_path)
    _files_ok(pd)
    np.testing.assert_allclose(pd.series["x_saturated_t_s"], res.t_s[res.x.saturated])
    assert pd.series["x_fault_t_s"] == res.t_s[res.x.fault_sample]
    assert pd.meta["ferr_unit"] == "mm"
    assert pd.meta["ferror_limit_m"] == 0.008
    assert res.y.fault_sample is None and "y_fault_t_s" not in pd.series


# ----------------------------------------------------------------------------
# contour error along the path


def test_contour_plot_circle_against_angle(ccw, tmp_path):
    pd = plots.contour_plot(ccw, tmp_path)
    _files_ok(pd)
    assert pd.meta["x_unit"] == "deg"
    x, e = pd.series["x"], pd.series["error_um"]
    assert x.min() >= -1.0 and x.max() <= 360.0 + 1e-9 and x.max() > 355.0
    ce = run_contour_error(ccw)
    assert np.max(np.abs(e)) == pytest.approx(np.nanmax(np.abs(ce)) * 1e6, rel=1e-12)
    assert pd.meta["max_abs_error_m"] == pytest.approx(summarize(ccw).contour_error.max_abs_m, rel=1e-12)
    # the angle is the travelled angle of the table about the centre
    a = np.degrees(np.unwrap(np.arctan2(ccw.y.load_m, ccw.x.load_m)))
    # (clipped to the circle's end: the table overshoots it while settling)
    np.testing.assert_allclose(x, np.clip(a - a[0], 0.0, 360.0), atol=1e-6)
    assert 0 < pd.meta["skip_until"] < 20  # the start transient, shaded


def test_contour_plot_part_against_path_length(part, tmp_path):
    pd = plots.contour_plot(part, tmp_path)
    _files_ok(pd)
    assert pd.meta["x_unit"] == "mm"
    x, e = pd.series["x"], pd.series["error_um"]
    ce = run_contour_error(part)
    ok = np.isfinite(ce)
    assert x.size == ok.sum()  # the rapid lead-in is left out
    np.testing.assert_allclose(e, ce[ok] * 1e6)
    L = part.program.length * 1e3
    assert x.min() >= 5 * math.sqrt(2) - 1e-6 and x.max() <= L + 1e-6  # from the end of the lead-in
    assert np.all(np.diff(x) > -0.05)  # the table moves forward along the path
    assert pd.meta["max_abs_error_m"] == pytest.approx(summarize(part).contour_error.max_abs_m, rel=1e-12)


def test_plot_run_part_has_no_polar(part, tmp_path):
    a = plots.plot_run(part, tmp_path / "part", formats=("png",))
    assert set(a) == {"trajectory", "contour", "axes"}
    assert all(set(p.paths) == {"png"} and p.paths["png"].is_file() for p in a.values())


@pytest.mark.slow
def test_user_text_cannot_break_the_figure(tmp_path):
    prog = part_program(name="part $x_1$ 50% <b>")
    res = simulate(prog, load_machine("paper"), **TS)
    pd = plots.contour_plot(res, tmp_path)
    assert "\\$x_1\\$" in pd.title and pd.paths["png"].is_file()


def test_nice_numbers():
    assert [plots.nice_floor(v) for v in (69.0, 5022.0, 1.0, 0.3, 2.0)] == [50.0, 5000.0, 1.0, 0.2, 2.0]
    assert [plots.nice_step(v) for v in (160.0, 2.19, 4.0)] == [50.0, 1.0, 1.0]
    with pytest.raises(ValueError):
        plots.nice_floor(0.0)


def test_no_pyplot_global_state():
    src = inspect.getsource(plots)
    assert not re.search(r"import\s+matplotlib\.pyplot|from\s+matplotlib\s+import\s+pyplot", src)
