"""The jerk limit of ``blend`` (the moving-average filter after interpolation,
cnc_interp/planner/jerk_filter.py) against the mathematics: per-axis vmax,
amax and jmax by finite differences of the setpoints on every shipped
program, the tolerance P, the filtered trapezoid against ruckig's
time-optimal S-curve, and the refusals."""

import math
from pathlib import Path

import numpy as np
import pytest

from cnc_analysis.model.machine import load_machine
from cnc_interp.planner import MachineLimits, PlannerConfig, plan
from cnc_interp.planner.jerk_filter import deviation_bound_m, window_samples
from cnc_interp.program.geometry import Line, Program
from plannerutil import assert_within_limits, distance_to_program, fd, gcode, interp, program

PROGRAMS = sorted((Path(__file__).resolve().parents[2] / "src/cnc_bringup/cnc_bringup/programs").glob("*.ngc"))
MM = 1e-3
JMAX = (600.0, 400.0)  # m/s^3, different per axis: the window is the larger 2 amax_i / jmax_i



@pytest.mark.parametrize("preset", ["paper", "mismatched", "linuxcnc"])
@pytest.mark.parametrize("path", PROGRAMS, ids=lambda p: p.name)
def test_jerk_filtered_blend_keeps_vmax_amax_jmax_and_p(path, preset):
    lim = load_machine(preset).limits.replace(jmax_m_s3=JMAX)
    prog = program(path)
    it = interp(prog, "blend", lim)
    L = it.plan.filter_samples
    assert L % 2 == 1 and L * it.ts_s >= max(2 * a / j for a, j in zip(lim.amax_m_s2, JMAX)) > (L - 2) * it.ts_s
    assert_within_limits(it, lim, jerk=True)
    assert np.max(distance_to_program(prog, it.pos_unquantised)) <= lim.path_tol_m * (1 + 1e-9)
    # not vacuous: without the filter the same plan's jerk is several times jmax, and the filter uses most of jmax
    raw = np.max(np.abs(fd(interp(prog, "blend", lim.replace(jmax_m_s3=None)).pos_unquantised, it.ts_s, 3)), axis=0)
    assert np.all(raw > 3 * np.asarray(JMAX))
    j = np.max(np.abs(fd(it.pos_unquantised, it.ts_s, 3)), axis=0) / np.asarray(JMAX)
    assert np.max(j) >= 0.45
    # it still reaches F on a long cut and ends on the program's end
    assert np.max(it.planned_speed_m_s) == pytest.approx(max(min(s.feed_m_s, lim.v_iso_m_s) for s in prog.segments),
                                                         rel=0.02)
    assert tuple(it.pos_unquantised[-1]) == prog.segments[-1].end


def test_filtered_trapezoid_is_the_s_curve_of_jerk_a_over_window():
    """A long line from rest to rest: the average over L samples of the
    trapezoid (ramp F/a) is the time-optimal S-curve with jerk a/(L Ts)
    (ruckig's, an independent solver): the ramp takes F/a + L Ts, the move
    T_plan + L Ts. The mean of L samples is the midpoint rule of the
    continuous average, so sample m is that S-curve at (m + 1/2) Ts within
    a Ts^2 / 24."""
    from ruckig import InputParameter, Result, Ruckig, Trajectory

    ts_ns, a, F, Lm = 1_000_000, 2.0, 0.1, 0.1
    ts = ts_ns * 1e-9
    n_win = 21
    lim = MachineLimits((0.2, 0.2), (a, a), jmax_m_s3=(2 * a / (n_win * ts),) * 2)
    assert window_samples(lim, ts) == n_win
    prog = Program((Line((0.0, 0.0), (Lm, 0.0), F),))
    t_plan = Lm / F + F / a
    it = interp(prog, "blend", lim, ts_ns=ts_ns)
    assert it.plan.motion_time_s == pytest.approx(t_plan, rel=1e-12)
    n_plan = math.ceil(t_plan / ts - 1e-9)
    assert it.n_samples - 1 == n_plan + n_win - 1  # the move ends T = L Ts later: the window
    tw = n_win * ts
    inp = InputParameter(1)
    inp.current_position, inp.current_velocity, inp.current_acceleration = [0.0], [0.0], [0.0]
    inp.target_position, inp.target_velocity, inp.target_acceleration = [Lm], [0.0], [0.0]
    inp.max_velocity, inp.max_acceleration, inp.max_jerk = [F], [a], [a / tw]
    tr = Trajectory(1)
    assert Ruckig(1).calculate(inp, tr) in (Result.Working, Result.Finished)
    assert tr.duration == pytest.approx(t_plan + tw, rel=1e-9)
    m = np.arange(1, it.n_samples)
    ref = np.array([tr.at_time(min((k + 0.5) * ts, tr.duration))[0][0] for k in m])
    assert np.max(np.abs(it.pos_unquantised[1:, 0] - ref)) <= a * ts * ts / 24 + 1e-12
    assert np.all(it.pos_unquantised[:, 1] == 0.0)
    # the jerk phases: a / (L Ts) exactly, the ramp from rest to F takes F/a + L Ts
    j = fd(it.pos_unquantised[:, 0], ts, 3)
    assert np.max(np.abs(j)) == pytest.approx(a / tw, rel=1e-6)
    v = fd(it.pos_unquantised[:, 0], ts, 1)
    t_reach = (np.flatnonzero(v >= F * (1 - 1e-12))[0] + 1) * ts
    assert t_reach == pytest.approx(F / a + tw, abs=1.5 * ts)


def test_the_filter_keeps_its_rounding_within_p_on_a_corner():
    """A 90-degree corner at F6000: the planner blends within P - delta
    (delta = A Ts^2 (L^2 - 1) / 24), the filtered setpoints stay within P and
    use more than P - delta (the filter really rounds)."""
    lim = MachineLimits((0.2, 0.2), (2.0, 2.0), jmax_m_s3=(200.0, 200.0))
    P = 0.1 * MM
    prog = gcode("G21 G90 G1 X50 Y0 F6000\nG1 X50 Y30\n")
    it = interp(prog, "blend", lim, path_tol_m=P)
    delta = deviation_bound_m(lim, it.ts_s)
    assert 0 < delta < P
    assert np.max(it.plan.pieces.radius[it.plan.pieces.blend]) == pytest.approx((P - delta) / (1 - math.sqrt(0.5)),
                                                                                rel=1e-9)
    d = np.max(distance_to_program(prog, it.pos_unquantised))
    assert P - delta < d <= P * (1 + 1e-9)
    assert_within_limits(it, lim, jerk=True)


def test_a_tolerance_the_filter_does_not_fit_is_refused_in_user_units():
    lim = MachineLimits((0.2, 0.2), (2.0, 2.0), jmax_m_s3=(1.0, 1.0))  # a window of 4 s
    prog = gcode("G21 G90 G1 X50 Y0 F6000\nG1 X50 Y30\n")
    with pytest.raises(ValueError, match=r"--jmax 1000 mm/s\^3: the jerk filter .* 4000 ms.* P = 0.05 mm"):
        interp(prog, "blend", lim, path_tol_m=0.05 * MM)
    ok = lim.replace(jmax_m_s3=(400.0, 400.0))
    interp(prog, "blend", ok, path_tol_m=0.05 * MM)
    with pytest.raises(ValueError, match=r"P = 0.001 mm \(G64 P at line 2\)"):
        interp(gcode("G21 G90 G1 X50 Y0 F6000\nG64 P0.001 G1 X50 Y30\n"), "blend", ok, path_tol_m=0.05 * MM)


@pytest.mark.parametrize("mode", ["blend", "exact-stop"])
def test_a_jerk_limit_no_motion_could_use_is_refused_naming_jmax(mode):
    """--jmax 1e-300: the ramp amax / jmax lasts 2e303 s; blend's jerk filter
    overflowed (OverflowError) and exact-stop failed inside ruckig before.
    The bound is the ramp, MAX_RAMP_S: just under it a plan is made."""
    from cnc_interp.planner.plan import MAX_RAMP_S

    prog = gcode("G21 G90 G1 X50 Y0 F6000\nG1 X50 Y30\n")
    lim = MachineLimits((0.2, 0.2), (2.0, 2.0), jmax_m_s3=(1e-303, 1e-303))
    with pytest.raises(ValueError, match=r"the jerk limit 1e-300 mm/s\^3 needs 2e\+303 s .* raise --jmax"):
        plan(prog, PlannerConfig(mode, lim), 1e-3)
    at = lim.replace(jmax_m_s3=(2.0 / (MAX_RAMP_S * 1.01),) * 2)  # a ramp of 1.01 MAX_RAMP_S
    with pytest.raises(ValueError, match="raise --jmax"):
        plan(prog, PlannerConfig(mode, at), 1e-3)
    from cnc_interp.planner.plan import check_jerk

    check_jerk(lim.replace(jmax_m_s3=(2.0 / (MAX_RAMP_S * 0.99),) * 2))  # within the bound: no refusal here


def test_junction_deviation_refuses_a_jerk_limit():
    lim = MachineLimits((0.2, 0.2), (2.0, 2.0), jmax_m_s3=(400.0, 400.0))
    with pytest.raises(ValueError, match="junction-deviation has no jerk limit"):
        PlannerConfig("junction-deviation", lim)


def test_plan_of_a_jerk_filtered_blend_needs_the_sampling_period():
    lim = MachineLimits((0.2, 0.2), (2.0, 2.0), jmax_m_s3=(400.0, 400.0))
    prog = gcode("G21 G90 G1 X50 Y0 F6000\nG1 X50 Y30\n")
    with pytest.raises(ValueError, match="ts_s"):
        plan(prog, PlannerConfig("blend", lim))
