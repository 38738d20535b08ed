"""Runs whose figures mean nothing physically are not called results
(cnc_analysis/metrics/sanity.py): a faulted axis is never a study's best
setting, a run that does not move exits with its own status, and the advisor
gives no advice from points that do not span a circle."""

import math

import numpy as np
import pytest

from cnc_analysis.metrics import sanity
from cnc_base import exits


def test_coverage_of_points_on_a_circle():
    a = np.linspace(0.0, 2 * math.pi, 360, endpoint=False)
    full = np.column_stack([np.cos(a), np.sin(a)])
    assert sanity.coverage_deg(full, (0.0, 0.0)) == pytest.approx(359.0)
    half = full[:180]
    assert sanity.coverage_deg(half, (0.0, 0.0)) == pytest.approx(179.0)
    # the largest gap decides, wherever it is
    assert sanity.coverage_deg(np.roll(full, 90, axis=0)[:270], (0.0, 0.0)) == pytest.approx(269.0)


def test_a_short_arc_has_no_support_and_a_full_circle_has():
    r = 0.022
    a = np.radians(np.linspace(0.0, 1.1, 20))  # the 1.1-degree arc of 20 points that fitted R 59.8 mm
    short = np.column_stack([r * np.cos(a), r * np.sin(a)])
    why = sanity.circle_support_problem(short, (0.0, 0.0), r)
    assert why is not None and "1.1 degrees" in why
    b = np.linspace(0.0, 2 * math.pi, 64, endpoint=False)
    full = np.column_stack([r * np.cos(b), r * np.sin(b)])
    assert sanity.circle_support_problem(full, (0.0, 0.0), r) is None
    assert "not on the" in sanity.circle_support_problem(full * 3, (0.0, 0.0), r)
    assert "at least 16" in sanity.circle_support_problem(full[:8], (0.0, 0.0), r)


def test_the_advisor_refuses_an_unsupported_fit():
    from cnc_analysis.advice.advisor import advise_points

    r = 0.022
    rng = np.random.default_rng(7)
    a = np.radians(np.linspace(0.0, 1.1, 20))
    pts = np.column_stack([r * np.cos(a), r * np.sin(a)]) + rng.normal(0, 2e-6, (20, 2))
    with pytest.raises(ValueError, match="no advice from these points"):
        advise_points(pts, center=(0.0, 0.0), radius_m=r, feed_m_s=2000 / 60000, ccw=True, known_ks_per_s=100.0)


def test_a_faulting_gain_is_never_the_best_setting():
    from cnc_analysis.model.machine import load_machine
    from cnc_analysis.simulation.sweep import run_study

    st = run_study(load_machine("paper"), {"ks_per_s": [0.001, 60.0, 105.0]}, diameter_mm=10, feed_mm_min=2000,
                   ts_rule="fixed", ts_s=1e-3)
    by_ks = {r["ks_per_s"]: r for r in st.rows}
    assert by_ks[0.001]["fault"] and by_ks[0.001]["status"] == "faulted", by_ks[0.001]
    assert "faulted" in by_ks[0.001]["message"]
    assert st.best is not None and st.best["ks_per_s"] != 0.001


def test_a_run_that_does_not_move_exits_with_its_status(capsys):
    from cnc_analysis.cli.batch import batch_main

    rc = batch_main(["--diameter", "1e-9", "--ts-rule", "fixed", "--ts", "1"])
    err = capsys.readouterr().err
    assert rc == exits.NO_MOTION, err
    assert "nothing can move" in err and "Traceback" not in err


def test_an_ordinary_run_is_a_result():
    from cnc_analysis.model.machine import load_machine
    from cnc_analysis.simulation.batch import simulate
    from cnc_interp.program.geometry import circle_program

    res = simulate(circle_program(10, 2000), load_machine("paper"), ts_rule="fixed", ts_s=1e-3)
    assert sanity.fault_problem(res) is None and sanity.motion_problem(res) is None
