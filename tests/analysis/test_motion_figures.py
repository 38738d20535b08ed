"""Motion figures against closed forms: energy per mm on a trapezoid, grbl's
M4 power law, the corner figure of a G64 P blend, limit use."""

import math
from types import SimpleNamespace

import numpy as np
import pytest

from cnc_analysis.metrics.motion import corners, energy_per_mm, laser_power
from cnc_interp.interpolation.interpolators import Interpolator
from cnc_interp.planner import MachineLimits, PlannerConfig
from cnc_interp.program.geometry import Line, Program
from cnc_interp.rs274.reader import parse_program

LIM = MachineLimits((0.2, 0.2), (2.0, 2.0))


def test_energy_per_mm_on_a_trapezoid_is_s_times_dt_over_ds():
    """M3 power S over one exact-stop line: E/L over a bin [s0, s1) is
    S (t(s1) - t(s0)) / (s1 - s0), t(s) = sqrt(2 s / a) on the ramp and
    1 / F per metre at cruise."""
    a, F, S = 2.0, 0.1, 100.0
    prog = Program((Line((0.0, 0.0), (0.02, 0.0), F),))
    it = Interpolator(prog, 100_000, planner=PlannerConfig("exact-stop", LIM), settle_s=0.0)
    step = np.zeros(it.n_samples)
    step[:-1] = np.hypot(*np.diff(it.pos_unquantised, axis=0).T)
    centres, epm = energy_per_mm(it.path_s, np.full(it.n_samples, S), it.ts_s, step, bin_m=5e-4)
    t = lambda s: math.sqrt(2 * s / a)  # noqa: E731
    for k in (1, 2, 3):  # ramp bins (the ramp ends at F^2 / 2a = 2.5 mm)
        s0, s1 = k * 5e-4, (k + 1) * 5e-4
        assert epm[k] == pytest.approx(S * (t(s1) - t(s0)) / 5e-4, rel=0.02)
    mid = (centres > 0.0026) & (centres < 0.017)
    assert np.allclose(epm[mid], S / F, rtol=0.01)


def test_m4_power_scales_with_speed_and_m3_does_not():
    segs = [SimpleNamespace(laser_mode="M4", power=80.0, feed_m_s=0.1, rapid=False),
            SimpleNamespace(laser_mode="M3", power=80.0, feed_m_s=0.1, rapid=False),
            SimpleNamespace(laser_mode="M3", power=80.0, feed_m_s=0.2, rapid=True),
            SimpleNamespace(laser_mode="off", power=80.0, feed_m_s=0.1, rapid=False)]
    prog = SimpleNamespace(segments=segs)
    seg = np.array([0, 0, 1, 2, 3])
    v = np.array([0.05, 0.2, 0.05, 0.2, 0.1])
    p, _ = laser_power(prog, seg, v)
    assert np.allclose(p, [40.0, 80.0, 80.0, 0.0, 0.0])


def test_corner_figure_of_a_blend_is_its_closed_form():
    """The setpoints' closest approach to the vertex of a 90-degree corner
    blended within P is R (sqrt 2 - 1), R = P / (1 - cos 45deg)."""
    P = 5e-5
    prog = parse_program("G21 G90 G1 X20 Y0 F6000\nG1 X20 Y10\nM2\n")
    it = Interpolator(prog, 50_000, planner=PlannerConfig("blend", LIM, path_tol_m=P), settle_s=0.0)
    res = SimpleNamespace(program=prog, command_xy=it.pos_unquantised, actual_xy=it.pos_unquantised,
                          segment=it.segment)
    vel = np.zeros(it.n_samples)
    vel[:-1] = np.hypot(*np.diff(it.pos_unquantised, axis=0).T) / it.ts_s
    (c,) = corners(res, vel)
    R = P / (1 - math.cos(math.pi / 4))
    v = math.sqrt(2.0 * R)  # the corner at the time optimum sqrt(amax R) (planner/arc_ladder.py)
    assert c.turn_deg == pytest.approx(90.0)
    assert c.planned_m == pytest.approx(R * (math.sqrt(2) - 1), abs=v * it.ts_s)
    assert c.planned_speed_m_s == pytest.approx(v, rel=0.01)


@pytest.mark.slow
def test_report_has_the_motion_section_and_plots(tmp_path):
    from cnc_analysis.metrics.summary import summarize
    from cnc_analysis.model.machine import load_machine
    from cnc_analysis.presentation.report import write_run_artifacts
    from cnc_analysis.simulation.batch import simulate_spec
    from cnc_interp.runspec import InterpOptions, ProgramSource, RunSpec

    prog = tmp_path / "l.ngc"
    prog.write_text("G21 G90 G1 X20 Y0 F3000\nG1 X20 Y10\nG1 X0 Y10\nM2\n")
    m = load_machine("linuxcnc")
    spec = RunSpec(ProgramSource.gcode(prog), InterpOptions(ts_rule="fixed", ts_s=1e-3,
                                                           planner=PlannerConfig("blend", m.limits)), m.blu_m)
    r = simulate_spec(spec, m)
    out = tmp_path / "run"
    out.mkdir()
    art = write_run_artifacts(r, summarize(r), out, formats=("png",))
    assert {"feed", "energy"} <= set(art["plots"])
    page = art["report"].read_text()
    assert "<h2>Motion</h2>" in page and "of amax" in page
    assert "planner <b>blend</b>" in page
    # limit use: the blended run keeps vmax and amax (no share above 100 %)
    import re

    shares = [int(x) for x in re.findall(r"<td>(\d+) %</td>", page)]
    assert shares and max(shares) <= 100


def test_planner_study_trades_cycle_time_for_error_and_marks_the_pareto_front(capsys, tmp_path):
    from cnc_analysis.cli.study import main as study_main
    from cnc_analysis.simulation.planner_study import pareto

    part = tmp_path / "p.ngc"
    part.write_text("G21 G90 G1 X20 Y0 F3000\nG1 X20 Y10\nG1 X0 Y10\n")
    assert study_main(["--part", str(part), "--machine", "linuxcnc", "--sweep", "amax=1000,4000",
                       "--sweep", "blend_tol=0.01,0.05", "--out", str(tmp_path / "o")]) == 0
    import csv

    rows = list(csv.DictReader((tmp_path / "o" / "planner_study.csv").read_text().splitlines()))
    assert len(rows) == 4 and (tmp_path / "o" / "planner_study.png").is_file()
    t = {(float(r["amax"]), float(r["blend_tol"])): float(r["cycle_s"]) for r in rows}
    assert t[(4000, 0.01)] < t[(1000, 0.01)] and t[(4000, 0.05)] <= t[(4000, 0.01)]
    # the front is what a brute-force dominance check says
    vals = [{k: float(r[k]) for k in ("cycle_s", "max_contour_error_m", "worst_overburn")} for r in rows]
    assert [r["pareto"] == "True" for r in rows] == pareto(vals)
    assert any(r["pareto"] == "True" for r in rows)


def test_planner_study_refuses_unknown_sweeps(capsys, tmp_path):
    from cnc_analysis.cli.study import main as study_main

    part = tmp_path / "p.ngc"
    part.write_text("G21 G90 G1 X20 Y0 F3000\n")
    assert study_main(["--part", str(part), "--machine", "linuxcnc", "--sweep", "kpy_ratio=1,2"]) == 2
    assert "unknown sweep parameter 'kpy_ratio'" in capsys.readouterr().err
