"""G5, G5.1 and G5.2/G5.3 (rs274/splines.py): the cut path against the
curves' definitions, evaluated here independently (Bernstein polynomials for
the Bezier curves G5 and G5.1, the Cox-de Boor recursion on LinuxCNC's knot
vector for G5.2), against rs274 (what it runs and refuses, the number of
control points of each NURBS_FEED and the spline's end point where a Z move
shows it), and bad input in one line with file:line."""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np
import pytest

from cnc_interp.program.geometry import Arc
from cnc_interp.rs274.reader import GCodeError, read_gcode
from cnc_interp.rs274.splines import SPLINE_TOL_MM
from rs274util import RS274, compare_moves, our_moves, run_rs274

MM = 1e-3
TOOLS = Path(__file__).resolve().parents[1] / "gcode_samples" / "tools_inch.tbl"  # T1 for the compensation case


def read(path, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return read_gcode(path, **kw)


def bernstein(ctrl, u):
    ctrl = np.asarray(ctrl, float)
    n = len(ctrl) - 1
    return sum(np.outer(math.comb(n, i) * u ** i * (1 - u) ** (n - i), ctrl[i]) for i in range(n + 1))


def cox_de_boor(ctrl, w, k, u):
    """The NURBS as LinuxCNC's published definition has it (recursive basis, knots
    0 x k, 1 .. n-k+1, n-k+2 x k), written out independently of the implementation."""
    ctrl, w = np.asarray(ctrl, float), np.asarray(w, float)
    n = len(ctrl) - 1
    t = [0] * k + list(range(1, n - k + 2)) + [n - k + 2] * k

    def N(i, kk, x):
        if kk == 1:
            last = x == t[-1] and t[i] < t[i + 1] == t[-1]
            return 1.0 if (t[i] <= x < t[i + 1]) or last else 0.0
        a = 0.0 if t[i + kk - 1] == t[i] else (x - t[i]) / (t[i + kk - 1] - t[i]) * N(i, kk - 1, x)
        b = 0.0 if t[i + kk] == t[i + 1] else (t[i + kk] - x) / (t[i + kk] - t[i + 1]) * N(i + 1, kk - 1, x)
        return a + b

    out = []
    for x in u:
        basis = np.array([N(i, k, x) * w[i] for i in range(n + 1)])
        out.append(basis @ ctrl / basis.sum())
    return np.array(out)


def path_points(segs, per=200):
    pts = []
    for s in segs:
        f = np.linspace(0, 1, per)
        if isinstance(s, Arc):
            a0 = math.atan2(s.start[1] - s.center[1], s.start[0] - s.center[0])
            a = a0 + f * s.sweep
            pts.append(np.column_stack([s.center[0] + s.radius * np.cos(a), s.center[1] + s.radius * np.sin(a)]))
        else:
            pts.append(np.asarray(s.start) + f[:, None] * (np.asarray(s.end) - np.asarray(s.start)))
    return np.concatenate(pts)


def within_tol(segs, curve_mm):
    """The cut path and the curve are within the stated tolerance of each other
    (both ways): the curve's points from the path exactly; the path's points
    from the densely sampled curve, less half the sampling's spacing."""
    c = np.asarray(curve_mm) * MM
    to_path = np.min([np.abs(sg.distance(c)) for sg in segs], axis=0) / MM
    from scipy.spatial import cKDTree

    spacing = np.max(np.hypot(*np.diff(curve_mm, axis=0).T))
    to_curve = cKDTree(curve_mm).query(path_points(segs) / MM)[0] - 0.5 * spacing
    return to_path.max() <= SPLINE_TOL_MM * (1 + 1e-9) and to_curve.max() <= SPLINE_TOL_MM * (1 + 1e-9)


def tangent_continuous(segs):
    def tan(s, end):
        if isinstance(s, Arc):
            p = np.asarray(s.end if end else s.start) - np.asarray(s.center)
            t = np.array([-p[1], p[0]]) * (1 if s.ccw else -1)
        else:
            t = np.subtract(s.end, s.start)
        return t / np.hypot(*t)

    return all(np.dot(tan(a, True), tan(b, False)) > 1 - 1e-6 for a, b in zip(segs[:-1], segs[1:]))


def test_g5_g51_are_the_bezier_curves(tmp_path):
    p = tmp_path / "b.ngc"
    p.write_text("G21 G90 G17\nG0 X0 Y0\nG5 X10 Y0 I2 J5 P-2 Q5 F600\nG5 X20 Y0 P-2 Q-5\n"
                 "G5.1 X30 Y5 I5 J5\nM2\n")
    r = read(p)
    assert [n for _, _, n in r.splines] == [4, 4, 3]
    u = np.linspace(0, 1, 40001)
    curves = [bernstein([(0, 0), (2, 5), (8, 5), (10, 0)], u),
              bernstein([(10, 0), (12, -5), (18, -5), (20, 0)], u),  # I J follow the previous P Q: (2, -5)
              bernstein([(20, 0), (25, 5), (30, 5)], u)]
    for (a, b, _), c in zip(r.splines, curves):
        segs = r.program.segments[a:b]
        assert within_tol(segs, c) and tangent_continuous(segs)
        assert segs[-1].end == pytest.approx(tuple(c[-1] * MM), abs=1e-12)
    # the series is smooth at the joints too (the second G5 leaves along the first's end)
    assert tangent_continuous(r.program.segments[r.splines[0][0]:r.splines[1][1]])


@pytest.mark.slow
def test_g52_nurbs_is_linuxcncs_nurbs(tmp_path):
    p = tmp_path / "n.ngc"
    p.write_text("G21 G90 G17\nG0 X40 Y0\nF600\nG5.2 P1 L4\nX45 Y10 P2\nX50 Y0 P1\nX55 Y8 P0.5\nX60 Y5 P1\n"
                 "G5.3\nG1 X0 Y0\nM2\n")
    r = read(p)
    (a, b, n), = r.splines
    ctrl = [(40, 0), (45, 10), (50, 0), (55, 8), (60, 5)]
    c = cox_de_boor(ctrl, [1, 2, 1, 0.5, 1], 4, np.linspace(0, 2, 20001))
    assert n == 5 and within_tol(r.program.segments[a:b], c) and tangent_continuous(r.program.segments[a:b])


def test_inch_program_keeps_the_tolerance_in_mm(tmp_path):
    p = tmp_path / "i.ngc"
    p.write_text("G20 G90 G17\nG0 X0 Y0\nG5.1 X1 Y0 I0.5 J0.8 F20\nM2\n")
    r = read(p)
    a, b, _ = r.splines[0]
    c = bernstein([(0, 0), (0.5, 0.8), (1, 0)], np.linspace(0, 1, 40001)) * 25.4
    assert within_tol(r.program.segments[a:b], c)


@pytest.mark.oracle
@pytest.mark.skipif(RS274 is None, reason="rs274 not installed")
def test_against_rs274(tmp_path):
    p = tmp_path / "s.ngc"
    p.write_text("G21 G90 G17\nG0 X0 Y0 Z1\nG1 Z0 F600\nG5 X10 Y0 I2 J5 P-2 Q5\nG0 Z1\nG0 X5 Y5\nG1 Z0\n"
                 "G5.1 X30 Y5 I5 J5\nG5.2 X40 Y0 P1 L3\nX45 Y10 P2\nX50 Y0 P1\nX60 Y5 P1\nG5.3\nG0 Z2\nG1 X0 Y0\nM2\n")
    run = run_rs274(p)
    assert run.ok
    r = read(p)
    # spline control point counts, the moves between, and the first spline's end (a Z move follows it)
    assert compare_moves(our_moves(r.program, r.splines), run.moves, 1.5e-4) == ""
    assert [m for m in run.moves if m[0] == "S"] == [("S", 4), ("S", 3), ("S", 5)]


BAD = {
    "nurbs_short": ("G21 G17 G0 X0 Y0 F100\nG5.2 X1 Y1 P1 L4\nX2 Y0 P1\nG5.3\nM2\n", 4, "order L = 4"),
    "g53_alone": ("G21 G17 G0 X0 Y0\nF100\nG5.3\nM2\n", 3, "G5.3 without G5.2"),
    "g5_one_of_ij": ("G21 G17 G0 X0 Y0\nG5 X10 Y0 I1 P-2 Q5 F600\nM2\n", 2, "I and J"),
    "g5_no_pq": ("G21 G17 G0 X0 Y0\nG5 X10 Y0 I1 J1 F600\nM2\n", 2, "P and Q"),
    "g51_no_ij": ("G21 G17 G0 X0 Y0\nG5.1 X10 Y0 I2 F600\nM2\n", 2, "I and J"),
    "nurbs_weight": ("G21 G17 G0 X0 Y0 F100\nG5.2 X1 Y1 P1\nX2 Y0 P0\nX3 Y1 P1\nG5.3\nM2\n", 3, "weight"),
    "g1_inside": ("G21 G17 G0 X0 Y0 F100\nG5.2 X1 Y1 P1\nG1 X2 Y0\nG5.3\nM2\n", 3, "G5.2"),
    "comp": ("G21 G17 G0 X0 Y-5\nG41 D1 G1 X0 Y0 F100\nG5.1 X10 Y0 I5 J5\nM2\n", 3, "compensation"),
}


@pytest.mark.parametrize("name", list(BAD))
def test_bad_spline_is_refused_in_one_line_as_rs274(name, tmp_path):
    text, line, needle = BAD[name]
    p = tmp_path / f"{name}.ngc"
    p.write_text(text)
    with pytest.raises(GCodeError) as ei:
        read(p, tool_table={1: 0.01})
    msg = str(ei.value)
    assert msg.startswith(f"{p}:{line}:") and needle in msg and "\n" not in msg
    if RS274 is not None:
        assert not run_rs274(p, tool_table=TOOLS).ok  # LinuxCNC refuses it too


def test_g5_without_ij_first_takes_zero_as_rs274(tmp_path):
    """LinuxCNC's documentation requires I and J on the first G5 of a series,
    its interpreter takes (0, 0): so does this reader, with rs274's path."""
    p = tmp_path / "z.ngc"
    p.write_text("G21 G90 G17\nG0 X0 Y0\nG5 X10 Y0 P-2 Q5 F600\nM2\n")
    r = read(p)
    (a, b, _), = r.splines
    c = bernstein([(0, 0), (0, 0), (8, 5), (10, 0)], np.linspace(0, 1, 40001))
    assert within_tol(r.program.segments[a:b], c)
    if RS274 is not None:
        assert run_rs274(p).ok


def test_unclosed_nurbs_names_its_line(tmp_path):
    p = tmp_path / "open.ngc"
    p.write_text("G21 G17 G0 X0 Y0\nF100\nG5.2 X1 Y1 P1\nX2 Y0 P1\nX3 Y1 P1\nM2\n")
    with pytest.raises(GCodeError) as ei:
        read(p)
    assert str(ei.value).startswith(f"{p}:3:") and "G5.3" in str(ei.value)


def test_dxf_and_gcode_share_one_fitter():
    import inspect

    from cnc_interp.drawing import dxf
    from cnc_interp.rs274 import splines

    assert "curve_edges" in inspect.getsource(dxf) and "curve_edges" in inspect.getsource(splines)
    assert "fit_biarcs" not in inspect.getsource(dxf)  # no second copy of the fitting


def test_exact_stop_stops_at_the_spline_ends_not_inside(tmp_path):
    """A spline is one programmed move (LinuxCNC's NURBS_FEED): exact stop
    (G61 / --planner exact-stop) stops before and after it, not between its
    biarcs; the limits hold (finite differences)."""
    from cnc_interp.interpolation.interpolators import Interpolator
    from cnc_interp.planner import MachineLimits, PlannerConfig
    from plannerutil import assert_within_limits

    p = tmp_path / "e.ngc"
    p.write_text("G21 G90 G17 G61\nG0 X0 Y0\nG5 X10 Y0 I2 J5 P-2 Q5 F3000\nG1 X10 Y-5\nM2\n")
    r = read(p)
    (a, b, _), = r.splines
    assert b - a > 2
    lim = MachineLimits((0.1, 0.1), (1.0, 1.0))
    it = Interpolator(r.program, 500_000, planner=PlannerConfig("exact-stop", lim), settle_s=0.0)
    assert_within_limits(it, lim)
    pl = it.plan
    seg = pl.pieces.seg
    inner = [k for k in range(1, len(seg)) if a <= seg[k - 1] < b and a < seg[k] < b and seg[k] != seg[k - 1]]
    assert inner and all(pl.v_junction[k] > 0 for k in inner)
    ends = [k for k in range(1, len(seg)) if (seg[k - 1] < a <= seg[k]) or (seg[k - 1] < b <= seg[k])]
    assert ends and all(pl.v_junction[k] == 0 for k in ends)


def test_lookahead_counts_a_spline_as_one_block(tmp_path):
    """--lookahead 1: at every junction inside the spline the machine can stop
    by the spline's end (its biarcs are one programmed block), and it cannot
    count on the line after it."""
    import numpy as np

    from cnc_interp.planner import MachineLimits, PlannerConfig, plan

    p = tmp_path / "w.ngc"
    p.write_text("G21 G90 G17\nG0 X0 Y0\nG5 X30 Y0 I5 J10 P-5 Q10 F9000\nG1 X30 Y-40\nM2\n")
    r = read(p)
    (a, b, _), = r.splines
    lim = MachineLimits((0.2, 0.2), (2.0, 2.0))
    pl = plan(r.program, PlannerConfig("blend", lim, lookahead_blocks=1))
    pc = pl.pieces
    inside = np.flatnonzero((pc.seg >= a) & (pc.seg < b))
    assert inside.size > 2
    # the energy to stop: the pieces from each junction to the spline's end
    rest = np.cumsum((2.0 * pl.acc[inside] * pc.length[inside])[::-1])[::-1]
    assert np.all(pl.v_junction[inside] <= np.sqrt(rest) * (1 + 1e-12))
    whole = plan(r.program, PlannerConfig("blend", lim))
    assert pl.motion_time_s >= whole.motion_time_s
    # the biarcs are one group of the window, the line after the spline another
    from cnc_interp.planner.blend import build_pieces
    from cnc_interp.planner.plan import _programmed_moves

    pre = build_pieces(r.program, "blend", lim.path_tol_m, 0.0)
    g = _programmed_moves(r.program, pre)
    spline = (pre.seg >= a) & (pre.seg < b) & ~pre.blend
    assert np.unique(g[spline]).size == 1 and np.unique(pre.seg[spline]).size == b - a
    assert g[pre.seg == b].min() > g[spline].max()
