"""The ISO 230-4 pair: one program running the circle CCW then CW gives each
direction's figures and the circular hysteresis H of the pair."""

import numpy as np
import pytest

from cnc_analysis.metrics.predict import mismatch_ellipse_m
from cnc_analysis.metrics.summary import format_summary, summarize
from cnc_analysis.model.machine import load_machine
from cnc_analysis.simulation.batch import simulate
from cnc_interp.rs274.reader import read_program

PAIR = "src/cnc_bringup/cnc_bringup/programs/circle44_ccw_cw.ngc"


@pytest.fixture(scope="module")
def pair_program():
    from pathlib import Path

    return read_program(Path(__file__).resolve().parents[2] / PAIR)


def test_program_holds_the_pair(pair_program):
    ccw, cw = pair_program.circle_pair()
    assert ccw.ccw and not cw.ccw and ccw.radius == pytest.approx(0.022) == cw.radius
    assert ccw.center == pytest.approx(cw.center)


def test_mismatch_shows_as_hysteresis_of_twice_the_ellipse(pair_program):
    m = load_machine("mismatched")
    s = summarize(simulate(pair_program, m, ts_rule="fixed", ts_s=1e-3))
    amp = mismatch_ellipse_m(2000e-3 / 60, m.x.ks_per_s, m.y.ks_per_s)
    ccw, cw = s.circle_pair["CCW"], s.circle_pair["CW"]
    # each direction draws the ellipse, tilted the other way
    assert ccw.ellipse_amplitude_m == pytest.approx(amp, rel=0.03)
    assert cw.ellipse_amplitude_m == pytest.approx(amp, rel=0.03)
    assert ccw.ellipse_orientation_deg == pytest.approx(-cw.ellipse_orientation_deg, abs=1.0)
    # r_ccw - r_cw = 2 A sin 2(theta - 45 deg): H = 2 A
    assert s.circle.hysteresis_m == pytest.approx(2 * amp, rel=0.03)
    assert "circular hysteresis H" in format_summary(s)


def test_matched_axes_have_no_hysteresis_but_quantisation(pair_program):
    s = summarize(simulate(pair_program, load_machine("paper"), ts_rule="fixed", ts_s=1e-3))
    assert s.circle.hysteresis_m < 5e-6  # about one 4 um BLU
    assert np.isfinite(s.circle_pair["CW"].circular_deviation_m)


@pytest.mark.slow
def test_report_states_the_pair_hysteresis(pair_program, tmp_path):
    from cnc_analysis.presentation.report import write_run_artifacts

    res = simulate(pair_program, load_machine("mismatched"), ts_rule="fixed", ts_s=1e-3)
    s = summarize(res)
    page = write_run_artifacts(res, s, tmp_path, formats=("png",))["report"].read_text()
    assert "circular hysteresis H" in page
    assert f"{s.circle.hysteresis_m * 1e6:.3f}" in page
