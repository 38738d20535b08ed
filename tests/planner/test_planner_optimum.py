"""Arcs at the time optimum (cnc_interp/planner/arc_ladder.py): at cruise on
an arc the tangential acceleration is 0, so the normal one may take all of
amax; the speed reaches min(F, sqrt(amax R), the per-axis vmax) instead of
the fixed split's sqrt((sqrt 3/2) amax R). Checked against the closed form,
by finite differences of the setpoints (vmax and amax per axis) and against
toppra's optimum on the same path."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cnc_interp.interpolation.interpolators import Interpolator
from cnc_interp.planner import MachineLimits, PlannerConfig
from plannerutil import assert_within_limits, gcode

MM = 1e-3


def circle(r_mm, feed_mm_min):
    return gcode(f"G21 G90 G17 G0 X{r_mm} Y0\nG3 X{r_mm} Y0 I{-r_mm} J0 F{feed_mm_min}\nM2\n")


def cruise_speeds(it, seg=1):
    """Path speed by finite differences over the middle half of the arc's samples."""
    idx = np.flatnonzero(it.segment == seg)
    mid = idx[len(idx) // 4: 3 * len(idx) // 4]
    v = np.hypot(*np.diff(it.pos_unquantised, axis=0).T) / it.ts_s
    return v[mid]


@pytest.mark.parametrize("mode", ["blend", "exact-stop"])
@pytest.mark.parametrize("r_mm, vmax, amax", [
    (6.0, (0.12, 0.12), (1.2, 1.2)),      # the circle: sqrt(amax R) = 84.9 mm/s binds (fixed split: 79.0)
    (2.0, (0.3, 0.3), (2.0, 3.0)),        # unequal amax: the smaller binds where the normal is along Y
    (3.0, (0.05, 0.2), (2.0, 2.0)),       # per-axis vmax binds: where the tangent is along X, 50 mm/s
])
def test_cruise_on_a_circle_is_the_closed_form(r_mm, vmax, amax, mode):
    lim = MachineLimits(vmax, amax)
    R = r_mm * MM
    it = Interpolator(circle(r_mm, 60000), 250_000, planner=PlannerConfig(mode, lim), settle_s=0.0)
    assert_within_limits(it, lim)
    v_norm = math.sqrt(min(amax) * R)
    v = cruise_speeds(it)
    if v_norm <= min(vmax) * math.sqrt(2) / 2:  # the normal acceleration binds everywhere on the circle
        assert np.all(v <= v_norm * (1 + 1e-6)) and np.all(v >= 0.99 * v_norm)
        assert v_norm > 1.05 * math.sqrt(math.sqrt(3) / 2 * min(amax) * R)  # faster than the fixed split
    else:  # vmax of X binds where the tangent is along X (position angle 90 and 270 degrees)
        p = it.pos_unquantised[1:]
        sel = np.flatnonzero(it.segment[1:] == 1)
        ang = np.arctan2(p[sel, 1], p[sel, 0])
        vx = np.abs(np.diff(it.pos_unquantised[:, 0]) / it.ts_s)[sel]
        near = np.abs(np.abs(ang) - math.pi / 2) < 0.02
        assert near.any()
        assert np.all(vx[near] <= vmax[0] * (1 + 1e-6)) and np.all(vx[near] >= 0.99 * vmax[0])


def test_the_circle_is_near_toppra():
    from cnc_interp.planner import plan
    from cnc_interp.planner.reference import toppra_time_s

    pytest.importorskip("toppra")
    lim = MachineLimits((0.12, 0.12), (1.2, 1.2))
    prog = circle(6.0, 60000)
    pl = plan(prog, PlannerConfig("exact-stop", lim))
    t_opt = toppra_time_s(pl, step_m=2e-4, min_points=20)
    assert 0.99 * t_opt <= pl.motion_time_s <= 1.03 * t_opt
    # the fixed split, rest to rest on the circle: T = L/vc + vc/a_t, vc = sqrt(k amax R), a_t = amax sqrt(1 - k^2)
    L, k = 2 * math.pi * 6e-3, math.sqrt(3) / 2
    vc = math.sqrt(k * 1.2 * 6e-3)
    t_split = L / vc + vc / (1.2 * math.sqrt(1 - k * k))
    t_arc = float(np.sum(pl.durations[pl.pieces.is_arc]))
    assert t_arc < 0.95 * t_split


def test_laser_part_at_the_linuxcnc_preset_beats_linuxcnc():
    from pathlib import Path

    from cnc_analysis.model.machine import load_machine
    from plannerutil import program

    m = load_machine("linuxcnc")
    part = Path(__file__).resolve().parents[2] / "src/cnc_bringup/cnc_bringup/programs/laser_part.ngc"
    it = Interpolator(program(part), 1_000_000, planner=PlannerConfig("blend", m.limits, path_tol_m=5e-5),
                      settle_s=0.0)
    assert_within_limits(it, m.limits)
    assert (it.n_samples - 1) * it.ts_s < 24.121  # LinuxCNC 2.9 measured, G64 P0.05, 1 ms
