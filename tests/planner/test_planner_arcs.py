"""Arcs under per-axis speed limits (cnc_interp/planner/arcs.py): chunks of at
most pi/32, each capped at the speed every direction of it allows, against a
dense sampling of the directions, the limits by finite differences, toppra's
optimum, and the look-ahead window counted in programmed blocks."""

import math

import numpy as np
import pytest

from cnc_interp.interpolation.interpolators import Interpolator
from cnc_interp.planner import MachineLimits, PlannerConfig, plan
from cnc_interp.planner.arcs import CHUNK_RAD, arc_speed_caps
from plannerutil import assert_within_limits, distance_to_program, gcode

MM = 1e-3


# a full circle of R 50 mm at F36000 (600 mm/s, beyond both axes' vmax), then a line
CIRCLE = "G21 G90 G0 X50 Y0\nG1 F36000\nG3 X50 Y0 I-50 J0\nG1 X80 Y40\nM2\n"


@pytest.mark.parametrize("vmax", [(0.2, 0.2), (0.25, 0.15)])
def test_each_chunk_is_capped_at_what_all_its_directions_allow(vmax):
    lim = MachineLimits(vmax, (2.0, 3.0))
    pl = plan(gcode(CIRCLE), PlannerConfig("blend", lim))
    pc = pl.pieces
    arc = np.flatnonzero(pc.is_arc & ~pc.blend)
    assert arc.size == 64  # 2 pi in chunks of pi/32
    assert np.all(pc.length[arc] / pc.radius[arc] <= CHUNK_RAD * (1 + 1e-9))
    # the chunks make the circle: continuous, tangent, ending on the programmed target
    for a, b in zip(arc[:-1], arc[1:]):
        assert np.allclose(pc.point_at(np.array([a]), pc.length[[a]]), pc.p0[[b]], atol=1e-12)
        assert pc.cap_after[a] == np.inf
    assert np.sum(pc.length[arc]) == pytest.approx(pl.pieces.length[arc].sum())
    caps = arc_speed_caps(pc, vmax)[arc]
    # brute force: the speed min_i vmax_i / |t_i| at 2001 directions of each chunk
    s = np.linspace(0.0, 1.0, 2001)
    for k, c in zip(arc, caps):
        t = np.abs(pc.tangent_at(np.full(s.size, k), s * pc.length[k]))
        with np.errstate(divide="ignore"):
            brute = np.min(np.minimum(vmax[0] / t[:, 0], vmax[1] / t[:, 1]))
        assert c == pytest.approx(brute, rel=1e-6)
    # a diagonal chunk is faster than the slower axis allows on a whole circle
    assert np.max(caps) > 1.2 * min(vmax)
    # the planned caps: never above what the directions allow; at it on most chunks (the ramps of the
    # time-optimal ladder, planner/arc_ladder.py, lower a few near the ends and where the caps change)
    assert np.all(pl.vcap[arc] <= caps * (1 + 1e-12))
    assert np.median(pl.vcap[arc] / caps) == pytest.approx(1.0, rel=1e-9)
    assert np.any(np.isclose(pl.vcap[arc], min(vmax), rtol=1e-9))


def test_split_circle_keeps_the_limits_and_is_near_toppra():
    from cnc_interp.planner.reference import toppra_time_s

    lim = MachineLimits((0.2, 0.2), (2.0, 2.0))
    prog = gcode(CIRCLE)
    it = Interpolator(prog, 1_000_000, planner=PlannerConfig("blend", lim), settle_s=0.0)
    assert_within_limits(it, lim)
    assert np.max(distance_to_program(prog, it.pos_unquantised)) <= lim.path_tol_m * (1 + 1e-9)
    pl = it.plan
    t_opt = toppra_time_s(pl, step_m=5e-4, min_points=5)
    assert 0.99 * t_opt <= pl.motion_time_s <= 1.05 * t_opt
    # the circle, from rest, takes less than its length at the isotropic speed min(vmax) would, ramps left out
    arc = pl.pieces.is_arc & ~pl.pieces.blend
    assert np.sum(pl.durations[arc]) < 2 * math.pi * 0.05 / 0.2


def test_lookahead_counts_programmed_blocks_not_chunks():
    """N = 1: at every junction inside the circle the machine can stop by
    the circle's end, v <= sqrt(2 sum a_k L_k) over the chunks left of it,
    and that is the binding cap somewhere (chunks do not shorten the window)."""
    lim = MachineLimits((0.2, 0.2), (2.0, 2.0))
    prog = gcode("G21 G90 G1 X5 Y0 F36000\nG3 X5 Y0 I-5 J0\nG1 X30 Y0\nM2\n")
    pl = plan(prog, PlannerConfig("blend", lim, lookahead_blocks=1))
    pc = pl.pieces
    arc = np.flatnonzero(pc.is_arc & ~pc.blend)
    rest = np.cumsum((2.0 * pl.acc[arc] * pc.length[arc])[::-1])[::-1]
    vj = pl.v_junction[arc]
    assert np.all(vj <= np.sqrt(rest) * (1 + 1e-12))
    whole = plan(prog, PlannerConfig("blend", lim))
    assert pl.motion_time_s > whole.motion_time_s  # the window of one block binds
    assert np.any(np.isclose(vj, np.sqrt(rest), rtol=1e-9) & (vj < pl.vcap[arc] * (1 - 1e-6)))


def test_a_small_arc_from_rest_trades_top_speed_for_ramps():
    """A programmed arc from rest to rest (exact stop) with v^2/R binding:
    for one share k of amax spent on v^2/R the trapezoid takes
    T(k) = L/vc + vc/a_t, vc = sqrt(k amax R), a_t = amax sqrt(1 - k^2)
    (long enough to cruise). The planner is at least as fast as the best of
    the shares it tries (sqrt 3/2, 0.6, 0.35) on the whole arc, here faster
    than the largest, since its ramping chunks take a smaller share than
    its cruising ones; and not faster than toppra's optimum (nothing legal
    is); the limits hold."""
    from cnc_interp.planner.plan import ARC_NORMAL_SHARE, ARC_NORMAL_SHARES_TRIED
    from cnc_interp.planner.reference import toppra_time_s

    a, R = 2.0, 2e-3
    lim = MachineLimits((0.2, 0.2), (a, a))
    prog = gcode("G21 G90 G0 X2 Y0\nG3 X-2 Y0 I-2 J0 F6000\nM2\n")  # a half circle, L = 2 pi mm
    L = math.pi * R

    def t_of(k):
        vc, at = math.sqrt(k * a * R), a * math.sqrt(1 - k * k)
        assert vc * vc / at <= L  # it cruises
        return L / vc + vc / at

    pl = plan(prog, PlannerConfig("exact-stop", lim))
    t_arc = np.sum(pl.durations[pl.pieces.is_arc])  # the rapid before it aside
    best = min(t_of(k) for k in (ARC_NORMAL_SHARE,) + ARC_NORMAL_SHARES_TRIED)
    assert best < 0.97 * t_of(ARC_NORMAL_SHARE)
    assert t_arc <= best * (1 + 1e-9)
    assert pl.motion_time_s >= 0.99 * toppra_time_s(pl, step_m=1e-4, min_points=5)
    it = Interpolator(prog, 500_000, planner=PlannerConfig("exact-stop", lim), settle_s=0.0)
    assert_within_limits(it, lim)
