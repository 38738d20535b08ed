"""The motion planner against the mathematics: the machine limits by finite
differences of the setpoints, the tolerance P, exact stops, the trapezoid and
blend closed forms, grbl's junction speed, and toppra's time optimum."""

import math
from pathlib import Path

import numpy as np
import pytest

from cnc_analysis.model.machine import load_machine
from cnc_interp.planner import MachineLimits, PlannerConfig, plan
from cnc_interp.program.geometry import Line, Program
from plannerutil import assert_exact_stops, assert_within_limits, distance_to_program, fd, gcode, interp, program

PROGRAMS = sorted((Path(__file__).resolve().parents[2] / "src/cnc_bringup/cnc_bringup/programs").glob("*.ngc"))
MM = 1e-3



LIMITS = {name: load_machine(name).limits for name in ("paper", "mismatched", "linuxcnc")}


@pytest.mark.parametrize("preset", sorted(LIMITS))
@pytest.mark.parametrize("mode", ["exact-stop", "blend"])
@pytest.mark.parametrize("path", PROGRAMS, ids=lambda p: p.name)
def test_setpoints_keep_the_axis_limits_and_the_tolerance(path, mode, preset):
    lim = LIMITS[preset]
    prog = program(path)
    it = interp(prog, mode, lim)
    assert_within_limits(it, lim)
    # the setpoints never leave the programmed path by more than P
    assert np.max(distance_to_program(prog, it.pos_unquantised)) <= lim.path_tol_m * (1 + 1e-9)
    # and they reach F somewhere on a long cut (the limits are not merely starved)
    assert np.max(it.planned_speed_m_s) == pytest.approx(max(min(s.feed_m_s, lim.v_iso_m_s) for s in prog.segments), rel=0.02)


@pytest.mark.parametrize("path", PROGRAMS, ids=lambda p: p.name)
def test_jerk_limited_exact_stop_keeps_jmax(path):
    lim = LIMITS["linuxcnc"].replace(jmax_m_s3=(40.0, 60.0))
    it = interp(program(path), "exact-stop", lim)
    assert_within_limits(it, lim, jerk=True)


def test_blended_path_of_the_part_stays_within_p_everywhere_not_only_at_samples():
    lim = LIMITS["linuxcnc"]
    prog = program(PROGRAMS[-1])
    pl = plan(prog, PlannerConfig("blend", lim, path_tol_m=0.1 * MM))
    pc = pl.pieces
    # its three line/line corners and the three radial lead-ins onto the circles (line/arc), two halves each
    assert np.count_nonzero(pc.blend) == 12
    p = np.repeat(np.arange(len(pc)), 50)
    s = np.tile(np.linspace(0, 1, 50), len(pc)) * pc.length[p]
    d = distance_to_program(prog, pc.point_at(p, s))
    assert np.max(d) <= 0.1 * MM * (1 + 1e-9)
    assert np.max(d) >= 0.99 * 0.1 * MM  # some corner uses the whole tolerance
    # tangent everywhere except at the plan's stops
    for (lo, hi) in pl.runs():
        for k in range(lo, hi):
            t_end = pc.tangent_at(np.array([k]), np.array([pc.length[k]]))[0]
            t_next = pc.tangent_at(np.array([k + 1]), np.array([0.0]))[0]
            assert np.allclose(t_end, t_next, atol=1e-6)
            assert np.allclose(pc.point_at(np.array([k]), np.array([pc.length[k]]))[0], pc.p0[k + 1], atol=1e-12)


@pytest.mark.parametrize("path", PROGRAMS, ids=lambda p: p.name)
def test_exact_stop_ends_every_block_on_its_target_at_rest(path):
    prog = program(path)
    it = interp(prog, "exact-stop", LIMITS["paper"])
    assert_exact_stops(prog, it)


def one_line(length_mm, angle_deg, feed_mm_min):
    a = math.radians(angle_deg)
    end = (length_mm * MM * math.cos(a), length_mm * MM * math.sin(a))
    return Program((Line((0.0, 0.0), end, feed_mm_min / 60e3),))


@pytest.mark.parametrize("angle_deg", [0.0, 30.0, 90.0])
def test_a_long_line_ramps_at_amax_and_cruises_at_f(angle_deg):
    """Trapezoid closed form: T = L/F + F/a, s(t) = a t^2 / 2 on the ramp,
    with a = min_i amax_i / |t_i| (the axis box)."""
    lim = MachineLimits((0.2, 0.25), (2.0, 3.0))
    L, F = 0.1, 0.1
    prog = one_line(L / MM, angle_deg, F * 60e3)
    t = np.array([math.cos(math.radians(angle_deg)), math.sin(math.radians(angle_deg))])
    a = min(lim.amax_m_s2[i] / abs(t[i]) for i in range(2) if abs(t[i]) > 1e-12)
    pl = plan(prog, PlannerConfig("exact-stop", lim))
    T = L / F + F / a
    assert pl.motion_time_s == pytest.approx(T, rel=1e-12)
    it = interp(prog, "exact-stop", lim)
    n = it.n_samples - 1
    assert n == math.ceil(T / it.ts_s - 1e-9)
    sigma = T / (n * it.ts_s)
    k = np.arange(1, n + 1)
    tk = k * it.ts_s * sigma
    ramp = tk < F / a
    s = np.hypot(*it.pos_unquantised[1:].T)
    assert np.allclose(s[ramp], 0.5 * a * tk[ramp] ** 2, atol=1e-12)
    cruise = (tk > F / a + 1e-9) & (tk < T - F / a - 1e-9)
    assert np.allclose(it.planned_speed_m_s[1:][cruise], F * sigma, rtol=1e-12)


def test_a_short_line_is_a_triangle():
    lim = MachineLimits((0.2, 0.2), (2.0, 2.0))
    L, F = 0.002, 0.1  # sqrt(a L) = 0.063 < F
    pl = plan(one_line(L / MM, 0.0, F * 60e3), PlannerConfig("exact-stop", lim))
    assert pl.motion_time_s == pytest.approx(2 * math.sqrt(L / 2.0), rel=1e-12)
    assert pl.profile.vp[0] == pytest.approx(math.sqrt(2.0 * L), rel=1e-12)


@pytest.mark.parametrize("radius_mm", [2.0, 5.0, 50.0])
def test_arc_speed_is_at_most_sqrt_of_amax_r(radius_mm):
    """On a circle v^2/R <= amax: at cruise, where the tangential
    acceleration is 0, the normal one may take all of amax
    (planner/arc_ladder.py): v = min(F, sqrt(amax R)), reached within 1 %."""
    lim = MachineLimits((0.3, 0.3), (2.0, 2.0))
    F = 0.25
    R = radius_mm * MM
    prog = gcode(f"G21 G90 G0 X{radius_mm} Y0\nG3 X{radius_mm} Y0 I{-radius_mm} J0 F{F * 60e3}\n")
    it = interp(prog, "exact-stop", lim)
    vc = min(F, math.sqrt(2.0 * R))
    cut = it.segment == 1
    assert np.max(it.planned_speed_m_s[cut]) <= vc * (1 + 1e-12)
    assert np.max(it.planned_speed_m_s[cut]) >= 0.99 * vc
    assert_within_limits(it, lim)


def test_a_90_degree_corner_has_the_closed_form_blend():
    """G64 P at a 90-degree corner: R = P / (1 - cos 45deg), the arc's
    farthest point exactly P from the lines, and the corner speed within
    1 % below sqrt(amax R) (the time optimum: no tangential acceleration
    at the corner's slowest point)."""
    lim = MachineLimits((0.2, 0.2), (2.0, 2.0))
    P = 0.05 * MM
    prog = gcode("G21 G90 G1 X50 Y0 F6000\nG1 X50 Y30\n")
    pl = plan(prog, PlannerConfig("blend", lim, path_tol_m=P))
    pc = pl.pieces
    assert np.count_nonzero(pc.blend) == 2
    R = P / (1 - math.cos(math.pi / 4))
    assert np.allclose(pc.radius[pc.blend], R, rtol=1e-12)
    assert np.allclose(pc.center[pc.blend], [50 * MM - R, R], atol=1e-15)
    # the two halves meet on the bisector, P from both lines
    mid = pc.p0[np.flatnonzero(pc.blend)[1]]
    assert 50 * MM - mid[0] == pytest.approx(P, rel=1e-9) and mid[1] == pytest.approx(P, rel=1e-9)
    k = np.flatnonzero(pc.blend)
    v_opt = math.sqrt(2.0 * R)
    v = pl.v_junction[k[1]]
    assert 0.99 * v_opt <= v <= v_opt
    # the blend is crossed at that one speed (no tangential acceleration on it)
    assert pl.v_junction[k[0]] == pytest.approx(v, rel=1e-12) and pl.v_junction[k[1] + 1] == pytest.approx(v, rel=1e-12)
    # and the time: two trapezoids from rest to v and back, against the closed forms
    d = R  # tangent distance at 90 degrees: R tan 45deg
    F = 0.1
    t_line = lambda L: (L - (F * F) / 4.0 - (F * F - v * v) / 4.0) / F + F / 2.0 + (F - v) / 2.0  # noqa: E731
    T = t_line(0.05 - d) + t_line(0.03 - d) + (math.pi / 2) * R / v
    assert pl.motion_time_s == pytest.approx(T, rel=1e-9)


C45 = math.sqrt(0.5)
ARC_CORNERS = {
    # a line into an arc turning the other way (offset circle R + rho), both sides
    "line/arc, arc away": "G21 G90 G1 X50 Y0 F6000\nG3 X70 Y0 I10 J0\n",
    "line/arc, arc away, left": "G21 G90 G1 X50 Y0 F6000\nG2 X70 Y0 I10 J0\n",
    # a line into an arc turning the same way as the 45-degree corner (R - rho)
    "line/arc, arc along": f"G21 G90 G1 X50 Y0 F6000\nG3 X{50 - 10 * C45 + 10 * C45:.12f} Y{10 * C45 + 10 * C45:.12f} "
                           f"I{-10 * C45:.12f} J{10 * C45:.12f}\n",
    "arc/line": "G21 G90 G0 X0 Y0\nG2 X20 Y20 I20 J0 F6000\nG1 X20 Y50\n",
    "arc/arc": "G21 G90 G0 X0 Y0\nG3 X10 Y10 I0 J10 F6000\nG3 X20 Y20 I0 J10\n",
}


@pytest.mark.parametrize("name", list(ARC_CORNERS))
def test_corners_with_arcs_are_blended_within_p(name):
    """A corner between a line and an arc, or two arcs: a blend circle of
    radius rho tangent to both (its centre rho from the line, |C - O| = R +- rho
    from an arc's centre), within P of the programmed path and using most of
    it, with the speed kept through the corner and the limits kept."""
    lim = MachineLimits((0.2, 0.2), (2.0, 2.0))
    P = 0.05 * MM
    prog = gcode(ARC_CORNERS[name])
    pl = plan(prog, PlannerConfig("blend", lim, path_tol_m=P))
    pc = pl.pieces
    assert np.count_nonzero(pc.blend) == 2
    k = np.flatnonzero(pc.blend)
    rho, C = pc.radius[k[0]], pc.center[k[0]]
    assert np.allclose(pc.radius[k], rho) and np.allclose(pc.center[k], C)
    cuts = [s for s in prog.segments if not getattr(s, "rapid", False)]
    for sg in cuts:  # tangent to both blocks
        if isinstance(sg, Line):
            assert abs(sg.signed_distance(C)) == pytest.approx(rho, rel=1e-9)
        else:
            assert abs(math.hypot(C[0] - sg.center[0], C[1] - sg.center[1]) - sg.radius) == pytest.approx(rho, rel=1e-9)
    # C1 through the corner, no stop there
    run = [r for r in pl.runs() if r[0] <= k[0] <= r[1]][0]
    assert run[0] < k[0] and k[1] < run[1]
    for q in range(run[0], run[1]):
        end = np.array([pc.length[q]])
        assert np.allclose(pc.point_at(np.array([q]), end)[0], pc.p0[q + 1], atol=1e-12)
        assert np.allclose(pc.tangent_at(np.array([q]), end)[0], pc.tangent_at(np.array([q + 1]), np.array([0.0]))[0],
                           atol=1e-6)
    v = min(0.1, math.sqrt(2.0 * rho))  # the time optimum (planner/arc_ladder.py), within 1 %
    assert 0.99 * v <= pl.v_junction[k[1]] <= v * (1 + 1e-12)
    p = np.repeat(k, 400)
    s = np.tile(np.linspace(0, 1, 400), 2) * pc.length[p]
    d = distance_to_program(prog, pc.point_at(p, s))
    assert 0.9 * P <= np.max(d) <= P
    it = interp(prog, "blend", lim, path_tol_m=P)
    assert_within_limits(it, lim)
    assert np.max(distance_to_program(prog, it.pos_unquantised)) <= P
    assert pl.motion_time_s < plan(prog, PlannerConfig("exact-stop", lim)).motion_time_s


def test_a_nearly_tangent_kink_between_arcs_is_blended_not_stopped():
    """Two 5 mm arcs of R 50 mm meeting with a kink of 0.001 degree (as the
    arcs of LinuxCNC's arcspiral.ngc do): the blend that fits in half the
    blocks is about as large as the arcs, far below P/(1 - cos(theta/2));
    the corner costs no stop, and the path and the limits hold."""
    lim = MachineLimits((0.2, 0.2), (2.0, 2.0))
    P = 0.05 * MM
    R = 50.0
    a1, kink = math.radians(5.73), math.radians(0.001)
    x1, y1 = R * math.cos(a1), R * math.sin(a1)
    # the second arc's centre moved so that its tangent at (x1, y1) turns by the kink
    c2 = (x1 - R * math.cos(a1 + kink), y1 - R * math.sin(a1 + kink))
    a2 = a1 + kink + math.radians(5.73)
    x2, y2 = c2[0] + R * math.cos(a2), c2[1] + R * math.sin(a2)
    prog = gcode(f"G21 G90 G0 X{R} Y0\nG3 X{x1:.12f} Y{y1:.12f} I{-R} J0 F6000\n"
                 f"G3 X{x2:.12f} Y{y2:.12f} I{c2[0] - x1:.12f} J{c2[1] - y1:.12f}\n")
    pl = plan(prog, PlannerConfig("blend", lim, path_tol_m=P))
    pc = pl.pieces
    assert np.count_nonzero(pc.blend) == 2
    assert np.count_nonzero(pl.v_junction[1:-1] == 0.0) == 1  # only the rapid/cut change stops
    assert 0.5 * R * MM < pc.radius[pc.blend][0] < 2 * R * MM
    p = np.repeat(np.flatnonzero(pc.blend), 200)
    s = np.tile(np.linspace(0, 1, 200), 2) * pc.length[p]
    assert np.max(distance_to_program(prog, pc.point_at(p, s))) <= P
    it = interp(prog, "blend", lim, path_tol_m=P)
    assert_within_limits(it, lim)


def test_grbl_junction_deviation_speed():
    """grbl: v^2 = a delta sin(phi/2) / (1 - sin(phi/2)), a along the
    junction unit vector (45 degrees at a square corner: sqrt 2 amax)."""
    lim = MachineLimits((0.2, 0.2), (2.0, 2.0))
    delta = 0.01 * MM
    prog = gcode("G21 G90 G1 X50 Y0 F6000\nG1 X50 Y30\n")
    pl = plan(prog, PlannerConfig("junction-deviation", lim, path_tol_m=delta))
    sh = math.sin(math.pi / 4)
    v = math.sqrt(2.0 * math.sqrt(2) * delta * sh / (1 - sh))
    assert pl.v_junction[1] == pytest.approx(v, rel=1e-12)
    # the velocity turns within one sample by 2 v sin(45deg) at most
    it = interp(prog, "junction-deviation", lim, path_tol_m=delta)
    dv = np.abs(np.diff(fd(it.pos_unquantised, it.ts_s, 1), axis=0))
    assert np.max(dv) <= v * (1 + 1e-9) + 2 * 2.0 * it.ts_s
    assert np.max(dv) >= 0.5 * v  # the corner is a velocity step, not a ramp


def test_lookahead_window_limits_the_speed_on_short_blocks():
    """Collinear 1 mm blocks: with N blocks of look-ahead the planner must be
    able to stop within the N blocks ahead of a junction, v_j <= sqrt(2 a N L),
    and peaks inside a block at sqrt(v_j^2 + a L); whole program: F."""
    lim = MachineLimits((0.2, 0.2), (2.0, 2.0))
    a, L = 2.0, 1 * MM
    segs = tuple(Line((i * MM, 0.0), ((i + 1) * MM, 0.0), 0.1) for i in range(200))
    prog = Program(segs)
    times = []
    for n in (1, 2, 0):
        pl = plan(prog, PlannerConfig("blend", lim, lookahead_blocks=n))
        vj = min(0.1, math.sqrt(2 * a * n * L)) if n else 0.1
        assert np.max(pl.v_junction) == pytest.approx(vj, rel=1e-9)
        assert np.max(pl.profile.vp) == pytest.approx(min(0.1, math.sqrt(vj * vj + a * L)), rel=1e-9)
        times.append(pl.motion_time_s)
    assert times[0] > times[1] > times[2] == pytest.approx(0.2 / 0.1 + 0.1 / a, rel=1e-9)


def test_q_straightens_a_zigzag_within_q():
    lim = MachineLimits((0.2, 0.2), (2.0, 2.0))
    pts = [(i * 0.05, 0.004 * (-1) ** i) for i in range(101)]
    text = "G21 G90 G0 X0 Y0.004\n" + "".join(f"G1 X{x} Y{y} F6000\n" for x, y in pts[1:])
    prog = gcode(text)
    without = plan(prog, PlannerConfig("blend", lim, path_tol_m=0.001 * MM, naive_tol_m=0.0))
    merged = plan(prog, PlannerConfig("blend", lim, path_tol_m=0.001 * MM, naive_tol_m=0.01 * MM))
    assert merged.motion_time_s < 0.8 * without.motion_time_s
    assert not np.any(merged.pieces.blend[1:-1])  # the inner corners vanished
    d = distance_to_program(prog, merged.pieces.p0)
    assert np.max(d) <= 0.01 * MM


def test_blend_beats_exact_stop_and_linuxcnc_on_the_part():
    """At LinuxCNC's limits and 1 ms, laser_part.ngc under G64 P0.05:
    LinuxCNC 2.9 took 24.121 s (measured headless, docs/planner.md)."""
    lim = LIMITS["linuxcnc"]
    prog = program(PROGRAMS[-1])
    blend = interp(prog, "blend", lim, ts_ns=1_000_000)
    stop = interp(prog, "exact-stop", lim, ts_ns=1_000_000)
    t_blend = (blend.n_samples - 1) * blend.ts_s
    assert t_blend < 24.121
    assert t_blend < (stop.n_samples - 1) * stop.ts_s


toppra = pytest.importorskip("toppra")


@pytest.mark.slow
@pytest.mark.parametrize("mode", ["blend", "exact-stop"])
@pytest.mark.parametrize("path", PROGRAMS, ids=lambda p: p.name)
def test_cycle_time_within_10_percent_of_toppra(path, mode):
    from cnc_interp.planner.reference import toppra_time_s

    pl = plan(program(path), PlannerConfig(mode, LIMITS["linuxcnc"]))
    t_opt = toppra_time_s(pl)
    assert pl.motion_time_s <= 1.10 * t_opt
    assert pl.motion_time_s >= 0.99 * t_opt  # toppra is the optimum: nothing legal is much faster


def test_toppra_agrees_with_the_trapezoid_closed_form():
    from cnc_interp.planner.reference import toppra_time_s

    lim = MachineLimits((0.2, 0.2), (2.0, 2.0))
    pl = plan(one_line(100.0, 0.0, 6000.0), PlannerConfig("exact-stop", lim))
    assert toppra_time_s(pl) == pytest.approx(0.1 / 0.1 + 0.1 / 2.0, rel=1e-3)


def test_block_tolerances_and_exact_stop_win_over_the_defaults():
    """Per-block G64 P (``path_tol_m``) and G61 (``exact_stop``), as the
    G-code reader sets them, override the planner's P; 0 means 'not given'."""
    from dataclasses import dataclass

    @dataclass(frozen=True)
    class CutLine(Line):
        path_tol_m: float = 0.0
        exact_stop: bool = False

    lim = MachineLimits((0.2, 0.2), (2.0, 2.0))
    pts = [(0, 0), (0.02, 0), (0.02, 0.02), (0, 0.02), (0, 0.04)]
    tols = [0.01 * MM, 0.01 * MM, 0.0, 0.0]
    stops = [False, False, True, False]
    segs = tuple(CutLine(pts[i], pts[i + 1], 0.1, path_tol_m=tols[i], exact_stop=stops[i]) for i in range(4))
    pl = plan(Program(segs), PlannerConfig("blend", lim, path_tol_m=0.05 * MM))
    pc = pl.pieces
    R = lambda p: p / (1 - math.cos(math.pi / 4))  # noqa: E731
    radii = sorted(set(np.round(pc.radius[pc.blend], 15)))
    # corner 1 between two blocks of P 0.01: R(0.01); corner 2 (P 0.01 and 'none'): the smaller, R(0.01);
    # corner 3 after a G61 block: an exact stop, no blend
    assert np.count_nonzero(pc.blend) == 4
    assert np.allclose(radii, [R(0.01 * MM)])
    assert np.count_nonzero(pl.v_junction[1:-1] == 0.0) == 1


def test_jerk_limited_long_line_takes_the_s_curve_closed_form():
    """Rest to rest with vmax, amax, jmax (v >= a^2/j, long enough to cruise):
    T = L/v + v/a + a/j."""
    lim = MachineLimits((0.2, 0.2), (2.0, 2.0), jmax_m_s3=(50.0, 50.0))
    L, F = 0.1, 0.1
    pl = plan(one_line(L / MM, 0.0, F * 60e3), PlannerConfig("exact-stop", lim))
    assert pl.motion_time_s == pytest.approx(L / F + F / 2.0 + 2.0 / 50.0, rel=1e-9)


@pytest.mark.parametrize("kink_rad", [2e-6, 1e-5, 4e-5])
@pytest.mark.parametrize("arc_word", ["G2", "G3"])
def test_a_nearly_tangent_line_arc_kink_is_blended_not_stopped(kink_rad, arc_word):
    """A 2.5 mm line into an arc of R 0.75 mm whose start tangent turns by a
    few microradians, as CAM output such as LinuxCNC's plasmatest.ngc has
    (28 of them): at the smallest radii the tangent points lie within
    rounding of the vertex, so the blend search must not need them; the
    kink blends within P and costs no stop."""
    lim = MachineLimits((0.2, 0.2), (2.0, 2.0))
    P = 0.05 * MM
    R, sweep = 0.75, 0.28
    cw = arc_word == "G2"
    t0 = kink_rad  # the arc's start tangent, turned left from the line's +x
    side = -1.0 if cw else 1.0  # the centre right (G2) or left (G3) of the tangent
    X, Y = 300.0, 200.0  # far from the origin, as on a sheet: the rounding of the coordinates counts
    cx, cy = X + 2.5 - side * R * math.sin(t0), Y + side * R * math.cos(t0)
    a0 = math.atan2(Y - cy, X + 2.5 - cx)
    a1 = a0 - sweep if cw else a0 + sweep
    x1, y1 = cx + R * math.cos(a1), cy + R * math.sin(a1)
    prog = gcode(f"G21 G90 G0 X{X} Y{Y}\nG1 X{X + 2.5} Y{Y} F6000\n"
                 f"{arc_word} X{x1:.12f} Y{y1:.12f} I{cx - X - 2.5:.12f} J{cy - Y:.12f}\nM2\n")
    pl = plan(prog, PlannerConfig("blend", lim, path_tol_m=P))
    pc = pl.pieces
    assert np.count_nonzero(pc.blend) == 2
    assert np.count_nonzero(pl.v_junction[1:-1] == 0.0) == 1  # only the rapid/cut change stops
    p = np.repeat(np.flatnonzero(pc.blend), 200)
    s = np.tile(np.linspace(0, 1, 200), 2) * pc.length[p]
    assert np.max(distance_to_program(prog, pc.point_at(p, s))) <= P
    assert_within_limits(interp(prog, "blend", lim, path_tol_m=P), lim)
