"""The G-code reader against hand-computed geometry, its errors, and the
shipped sample programs through the batch simulation."""

import math
import warnings
from pathlib import Path

import numpy as np
import pytest

from cnc_interp.program.geometry import MM, MM_PER_MIN, Arc, Line
from cnc_interp.rs274.reader import GCodeError, GCodeWarning, parse_gcode, read_program

PROGRAMS = Path(__file__).resolve().parents[2] / "src" / "cnc_bringup" / "cnc_bringup" / "programs"


def quiet(text, **kw):
    """parse_gcode's program (warnings are returned, not issued)."""
    return parse_gcode(text, "t.ngc", **kw).program


def xy(p):
    return (p[0] / MM, p[1] / MM)


# a square with one rounded corner and a half circle, written four ways
ABS_MM = """G21 G90 G17
G0 X10 Y0
G1 X30 Y0 F1200
G3 X40 Y10 I0 J10
G1 X40 Y30
G2 X20 Y30 I-10 J0
"""
INC_MM = """G21 G91
G0 X10 Y0
G1 X20 F1200
G3 X10 Y10 I0 J10
G1 Y20
G2 X-20 Y0 I-10 J0
"""
ABS_INCH = f"""G20 G90
G0 X{10 / 25.4} Y0
G1 X{30 / 25.4} F{1200 / 25.4}
G3 X{40 / 25.4} Y{10 / 25.4} I0 J{10 / 25.4}
G1 Y{30 / 25.4}
G2 X{20 / 25.4} Y{30 / 25.4} I-{10 / 25.4} J0
"""
ABS_CENTRE = """G21 G90 G90.1
G0 X10 Y0
G1 X30 Y0 F1200
G3 X40 Y10 I30 J10
G1 X40 Y30
G2 X20 Y30 I30 J30
"""


@pytest.mark.parametrize("text", [ABS_MM, INC_MM, ABS_INCH, ABS_CENTRE], ids=["abs-mm", "inc-mm", "abs-inch", "G90.1"])
def test_same_part_four_ways(text):
    segs = quiet(text).segments
    assert [type(s) for s in segs] == [Line, Line, Arc, Line, Arc]
    r, l1, a1, l2, a2 = segs
    assert r.rapid and not l1.rapid
    assert r.feed_m_s == pytest.approx(10000 * MM_PER_MIN)  # the rapid feed
    assert l1.feed_m_s == pytest.approx(1200 * MM_PER_MIN, rel=1e-12)
    assert xy(r.start) == pytest.approx((0, 0)) and xy(r.end) == pytest.approx((10, 0))
    assert xy(l1.end) == pytest.approx((30, 0))
    # quarter arc CCW about (30, 10), radius 10, from -90 to 0 deg
    assert a1.ccw and xy(a1.center) == pytest.approx((30, 10)) and a1.radius == pytest.approx(10 * MM)
    assert a1.sweep == pytest.approx(math.pi / 2)
    assert a1.length == pytest.approx(10 * MM * math.pi / 2)
    # half circle CW about (30, 30) from (40, 30) (0 deg) to (20, 30): CW goes
    # through -90 deg, i.e. below the centre
    assert not a2.ccw and xy(a2.center) == pytest.approx((30, 30)) and a2.sweep == pytest.approx(-math.pi)
    assert xy(a2.point_at(a2.length / 2)) == pytest.approx((30, 20))
    assert [s.line_no for s in segs] == [2, 3, 4, 5, 6]


def test_r_arcs_both_signs():
    # from (0,0) to (10,10) with |R| = 10: the two centres are (10,0) and (0,10)
    segs = quiet("G1 F100 X0 Y0\nG2 X10 Y10 R10\nG2 X20 Y20 R-10\nG3 X30 Y30 R10\nG3 X40 Y40 R-10\n").segments
    cw_short, cw_long, ccw_short, ccw_long = segs
    # each chord is (10, 10); centre = chord midpoint +- 5 (1, -1) (right) or
    # 5 (-1, 1) (left). G2 with R > 0: centre right of the chord, -90 deg
    assert xy(cw_short.center) == pytest.approx((10, 0)) and cw_short.sweep == pytest.approx(-math.pi / 2)
    # G2, R < 0: centre on the left, the long way, -270 deg
    assert xy(cw_long.center) == pytest.approx((10, 20)) and cw_long.sweep == pytest.approx(-1.5 * math.pi)
    # G3, R > 0: centre on the left, +90 deg; R < 0: on the right, +270 deg
    assert xy(ccw_short.center) == pytest.approx((20, 30)) and ccw_short.sweep == pytest.approx(math.pi / 2)
    assert xy(ccw_long.center) == pytest.approx((40, 30)) and ccw_long.sweep == pytest.approx(1.5 * math.pi)
    for a in segs:
        assert a.radius == pytest.approx(10 * MM)


def test_r_half_circle_and_inch_radius():
    (a,) = quiet("G20\nF10\nG2 X1 R0.5\n").segments  # half circle, diameter 1 inch
    assert xy(a.center) == pytest.approx((12.7, 0)) and a.radius == pytest.approx(12.7 * MM)
    assert a.sweep == pytest.approx(-math.pi)
    assert a.feed_m_s == pytest.approx(254 * MM_PER_MIN)


def test_full_circles():
    p = quiet("F2000\nG1 X22\nG3 I-22\nG2 X22 Y0 I-22 J0\nG91 G3 X0 Y0 I-22 J0\n")
    _, c1, c2, c3 = p.segments
    for c, ccw in ((c1, True), (c2, False), (c3, True)):
        assert c.full_circle and c.ccw == ccw and c.end == c.start
        assert c.sweep == pytest.approx(2 * math.pi if ccw else -2 * math.pi)
        assert c.length == pytest.approx(44 * MM * math.pi)
        assert xy(c.center) == pytest.approx((0, 0))
    assert p.circle() is c1


def test_syntax_tolerated():
    text = """%
(header comment) ; and more
n10 g1 x 1 0 . 5 y-.5 f 1 0 0
N20 G01 X20(inline comment)Y0
/N30 G1 X30
N40 G1 X30 Z-1
N50 G1 X30 Y0 (zero-length: dropped)
N60 M30
N70 G1 X99
%
"""
    r = parse_gcode(text, "t.ngc")
    segs = r.program.segments
    assert [xy(s.end) for s in segs] == [pytest.approx((10.5, -0.5)), pytest.approx((20, 0)), pytest.approx((30, 0))]
    assert [s.line_no for s in segs] == [3, 4, 5]
    assert r.end_line == 8
    w = "\n".join(r.warnings)
    assert "t.ngc:6: Z motion ignored" in w and "t.ngc:9: 1 line after the program end (line 8) ignored" in w
    # block delete on: the '/' line is skipped
    r2 = parse_gcode(text, "t.ngc", block_delete=True)
    assert [xy(s.end) for s in r2.program.segments] == [pytest.approx((10.5, -0.5)), pytest.approx((20, 0)),
                                                        pytest.approx((30, 0))]
    assert [s.line_no for s in r2.program.segments] == [3, 4, 6]


def test_laser_power_from_m3_m4_m5_and_s():
    p = quiet("F1000 S300\nG1 X5\nM3 G1 X10\nM4 S800 G1 X15\nM5 G1 X20\nM2\n")
    assert [(s.laser_mode, s.power, s.laser_on) for s in p.segments] == [
        ("off", 300.0, False), ("M3", 300.0, True), ("M4", 800.0, True), ("off", 800.0, False)]


def test_tool_change_and_coolant_warn_once_each():
    r = parse_gcode("T1 M6\nM8\nF100 G1 X5\nT2 M6\nM9\nM2\n", "w.ngc")
    assert r.warnings == (
        "w.ngc:1: tool change (T, M6, M61) ignored: a laser has one beam (the tool sets only the G41/G42 kerf) "
        "(also line 4)",
        "w.ngc:2: coolant/air assist (M7/M8/M9) ignored (also line 5)",
    )


def test_arc_end_point_tolerance_and_spiral_as_linuxcnc():
    # LinuxCNC (interp_arc.cc): refused when |r_end - r_start| > 100 * 0.0283 mm,
    # or when it exceeds both 0.0283 mm (2 * 0.01 * sqrt 2) and 0.1 % of the radius
    # within it, a spiral (tests/interp/test_spiral.py): from the start to the programmed end point, radius 10 -> 10.001
    segs = quiet("F100 G1 X10\nG3 X0 Y10.001 I-10 J0\n").segments[1:]
    assert xy(segs[0].start) == pytest.approx((10, 0), abs=1e-12) and xy(segs[-1].end) == pytest.approx((0, 10.001), abs=1e-12)
    assert all(isinstance(sg, Arc) for sg in segs)
    with pytest.raises(GCodeError, match=r"differs from the radius to the start point by 0.03 mm"):
        quiet("F100 G1 X10\nG3 X0 Y10.03 I-10 J0\n")
    # the relative part: 0.1 % of a 100 mm radius is 0.1 mm
    quiet("F100 G1 X100\nG3 X0 Y100.09 I-100 J0\n")
    with pytest.raises(GCodeError):
        quiet("F100 G1 X100\nG3 X0 Y100.11 I-100 J0\n")
    # and never more than 2.83 mm
    quiet("F100 G1 X10000\nG3 X0 Y10002.8 I-10000 J0\n")
    with pytest.raises(GCodeError):
        quiet("F100 G1 X10000\nG3 X0 Y10002.9 I-10000 J0\n")


# (program, line, word, message fragment); word None: not checked
MALFORMED = [
    ("G21\nG1 X10\n", 2, "G1", "cannot do G1 with zero feed rate"),
    ("F0\nG1 X1\n", 2, "G1", "cannot do G1 with zero feed rate"),
    ("F100\nG1 X10\nG2 X20.05 Y0 I5 J0\n", 3, "X20.05", "radius to the end point differs"),
    ("F100\nG18\nG2 X1 I1\n", 3, "G2", "not possible on an XY machine"),
    ("F100\nG19 G3 X1 J1\n", 2, "G3", "not possible on an XY machine"),
    ("F100\nG33 X1 K1\n", 2, "G33", "threading"),
    ("F100\nG1 X1\nG1 X2 X3\n", 3, "X3", "given twice"),
    ("F100\nG0 G1 X1\n", 2, "G1", "two G codes of the motion group"),
    ("F100\n(open comment\n", 2, "(open comment", "unclosed comment"),
    ("F100\nG1 X1 (a (b) c)\n", 2, "(a (", "nested comment"),
    ("F100\nG1 Xabc\n", 2, None, "unknown word or function"),
    ("F100\nX10\n", 2, "X10", "axis words without a G code that uses them"),
    ("F100\nG1 X1\nG1 X5 R3\n", 3, "R3", "R word with G1"),
    ("F100\nG2 X10 Y0 R4\n", 2, "R4", "too small to reach the end point"),
    ("F100\nG2 X10 Y0 I5 J0 R5\n", 2, "R5", "either I/J or R"),
    ("F100\nG2 X10 Y0\n", 2, "G2", "needs I/J"),
    ("F100\nG3 R5\n", 2, "R5", "cannot be a full circle"),
    ("F100\nG2 X10 I5 K1\n", 2, "K1", "K word"),
    ("F100\nG1 A10\n", 2, "A10", "axis A"),
    ("F100\nG1 W10\n", 2, "W10", "axis W"),
    ("F100\nG1 X[1/0]\n", 2, None, "divide by zero"),
    ("F100\nG1 X#<nope>\n", 2, "#<nope>", "not defined"),
    ("F-5\nG1 X1\n", 1, "F-5", "negative feed"),
    ("F0.0000001\nG1 X1\n", 2, "G1", "below the smallest feed"),
    ("F100\nG90.1\nG2 X10 I5\n", 3, "G2", "J word missing"),
    ("F100\nG1 X1 E5\n", 2, "E5", "E word with no M code"),
    ("F100\nG1 X1\nG2 X1 Y0 I0 J0\n", 3, "I0", "zero-radius arc"),
    ("F100\nG12 X1\n", 2, "G12", "unknown G code G12"),
    ("F100\nM10\n", 2, "M10", "unknown M code M10"),
    ("F100\nG1 X1 *57\n", 2, None, "bad character"),
    ("F100\nG1 X1\x00\n", 2, "G1 X1\\x00", "not G-code"),
    ("F100\nG1 X\u00e9\n", 2, None, "not G-code"),
    ("F100\nG1 X1e999\n", 2, None, "E word with no M code"),
    ("F100\nG1 X[10**400]\n", 2, None, "too large"),
    ("F100\nG1 X99999999999999999999999999999999999999999999999999999999999999999999999999999999999999999999999999999"
     "999999999999999999999999999999999999999999999999999999999999999999999999999999999999999999999999999999999999999"
     "9999999999999999999999999999999999999999999999999999999999999999999999999999999999999999999999999999999\n",
     2, None, "too large"),
    ("o100 while [1]\no100 endwhile\n", 1, None, "an endless loop"),
    ("F100\no100 if [1]\nG1 X1\n", 2, "O100 IF", "never closed"),
    ("F100\no100 endwhile\n", 2, "O100 ENDWHILE", "without a matching"),
    ("F100\no<sq> call\n", 2, None, "unknown subroutine o<sq>"),
    ("(only comments)\nM30\n", 0, "", "no motion"),
    ("G0 X10\nG0 Y10\nM2\n", 0, "", "only rapid G0 moves"),
]


@pytest.mark.parametrize("text,line,word,fragment", MALFORMED, ids=[m[3] for m in MALFORMED])
def test_malformed_programs_name_file_line_word(tmp_path, text, line, word, fragment):
    f = tmp_path / "bad.ngc"
    f.write_bytes(text.encode("utf-8"))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", GCodeWarning)
        with pytest.raises(GCodeError) as ei:
            read_program(f, max_blocks=10_000)
    e = ei.value
    assert e.line_no == line, str(e)
    assert e.source == str(f)
    assert fragment in str(e)
    assert str(e).startswith(f"{f}:{e.line_no}: " if e.line_no else f"{f}: ")
    assert str(e).isprintable()
    if word:
        assert e.word == word and str(e).endswith(f"(word '{word}')")
    assert isinstance(e, ValueError)  # cli.py reports ValueError and exits 2


def test_endless_loop_is_refused_not_hung():
    with pytest.raises(GCodeError, match="more than 1,000 blocks executed"):
        parse_gcode("F100\no1 while [1]\nG1 X1\nG1 X2\no1 endwhile\nM2\n", "loop.ngc", max_blocks=1000)


def test_feed_clamped_to_machine_maximum_with_one_warning():
    r = parse_gcode("G1 F1e9 X1\nG1 F1000000000 X2\nG1 F500 X3\nM2\n".replace("F1e9", "F1000000000"), "f.ngc",
                    max_feed_mm_min=6000)
    assert [s.feed_m_s / MM_PER_MIN for s in r.program.segments] == pytest.approx([6000, 6000, 500])
    assert r.warnings == ("f.ngc:1: feed above the machine's maximum 6000 mm/min: clamped to it, as a controller does "
                          "(also line 2)",)


def test_missing_file_is_a_gcode_error(tmp_path):
    with pytest.raises(GCodeError, match="cannot read"):
        read_program(tmp_path / "nope.ngc")


def test_contour_error_sign_is_continuous_at_a_concave_cw_fillet():
    """A CCW contour with a concave (CW) fillet between two lines: a point
    displaced 1 um to the scrap side must read +1 um on the line and on the
    arc alike (before the fix the arc read -1 um: a jump of 2 um)."""
    from cnc_analysis.metrics.contour import contour_error

    # CCW square 0..40 whose top edge has a notch corner: ... -> (30, 40) down to (30,34),
    # CW fillet R4 to (26, 30), then left.
    prog = quiet("F100\nG1 X40\nG1 Y40\nG1 X30\nG1 Y34\nG2 X26 Y30 I-4 J0\nG1 X0\nG1 Y0\n")
    arc = prog.segments[4]
    assert isinstance(arc, Arc) and not arc.ccw
    d = 1e-6
    # on the wall (travel -Y, scrap side is -X... the notch is the scrap: x < 30)
    p_line = (30 * MM - d, 36 * MM)
    # on the fillet at 45 deg: the scrap side is towards the fillet centre (26, 34)
    c = np.asarray(arc.center)
    u = np.array([math.cos(-math.pi / 4), math.sin(-math.pi / 4)])
    p_arc = c + (arc.radius - d) * u
    ce = contour_error(prog, np.array([p_line, p_arc]))
    assert ce == pytest.approx([d, d], abs=1e-12)


# ----------------------------------------------------------------------------
# the shipped programs


@pytest.fixture(scope="module")
def paper():
    from cnc_analysis.model.machine import load_machine

    return load_machine("paper")


def _read_quiet(name):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", GCodeWarning)
        return read_program(PROGRAMS / name)


@pytest.mark.parametrize("name,ccw", [("circle44_ccw.ngc", True), ("circle44_cw.ngc", False)])
def test_circle_programs(paper, name, ccw):
    from cnc_analysis.metrics.summary import summarize
    from cnc_analysis.simulation.batch import simulate

    prog = _read_quiet(name)
    assert prog.source == str(PROGRAMS / name) and prog.name == name
    c = prog.circle()
    assert c is not None and c.ccw == ccw and c.full_circle
    assert c.radius == pytest.approx(22 * MM) and xy(c.center) == pytest.approx((0, 0))
    assert c.feed_m_s == pytest.approx(2000 * MM_PER_MIN)
    lead = prog.segments[prog.segments.index(c) - 1]
    assert np.allclose(lead.tangent_at(lead.length), c.tangent_at(0.0), atol=1e-12)  # tangent lead-in
    res = simulate(prog, paper, ts_rule="fixed", ts_s=1e-3)
    s = summarize(res)
    assert s.program.source == str(PROGRAMS / name)
    assert np.all(np.isfinite(res.actual_xy))


def test_laser_part_parses(paper):
    prog = _read_quiet("laser_part.ngc")
    cuts = [s for s in prog.segments if not getattr(s, "rapid", False)]
    rapids = [s for s in prog.segments if getattr(s, "rapid", False)]
    assert len(rapids) == 6 and len(cuts) >= 25
    assert prog.circle().radius == pytest.approx(22 * MM)
    assert any(isinstance(s, Arc) and not s.ccw and not s.full_circle for s in cuts)  # concave fillets
    assert prog.outside_sign() == 1.0  # outer contour CCW dominates
    xs = np.concatenate([s.point_at(np.linspace(0, s.length, 9))[:, 0] for s in cuts])
    assert xs.min() == pytest.approx(-6 * MM) and xs.max() == pytest.approx(120 * MM)


def test_laser_part_contour_error_continuous_across_joints(paper):
    """Batch simulation of the part (paper machine, Ts = 1 ms): no spurious
    jump of the contour error e where one segment meets the next.

    Two bounds, both derived rather than tuned:

    1. e is the signed distance of the table position p to the path. A
       distance is 1-Lipschitz, and with one sign convention along the whole
       path the signed distance is too, so at every sample
       ``|e[k+1] - e[k]| <= |p[k+1] - p[k]|`` (about F Ts = 33 um). It holds at
       sharp corners as well, where the real corner error grows fast.
    2. At a tangent joint the path is smooth, so e only moves from the steady
       error of one segment (radius loss on an arc, ~0 on a line) to the next
       one, as fast as the position loop responds: at most about
       ``K_s Ts`` of that change per sample for a first-order loop; we allow
       twice that (the drive's own lag makes the response slightly
       second-order), plus the sample-to-sample dither away from joints
       (setpoint and encoder quantisation), its 99th percentile. A sign flip
       or a wrong nearest segment moves e by 2|e| in one sample instead.
    """
    from cnc_analysis.metrics.contour import run_contour_error
    from cnc_analysis.simulation.batch import simulate

    prog = _read_quiet("laser_part.ngc")
    res = simulate(prog, paper, ts_rule="fixed", ts_s=1e-3)
    e = run_contour_error(res)
    seg = res.segment
    p = res.actual_xy
    de = np.abs(np.diff(e))
    dp = np.hypot(*np.diff(p, axis=0).T)
    ok = np.isfinite(de)
    assert ok.sum() > 10000
    # bound 1, everywhere
    assert np.all(de[ok] <= dp[ok] * (1 + 1e-9) + 1e-12)

    ks = min(paper.x.ks_per_s, paper.y.ks_per_s)
    ts = res.ts_ns * 1e-9
    n_lag = math.ceil(1.0 / (ks * ts))  # the table crosses a joint ~1/Ks after the setpoint
    joints = np.nonzero(np.diff(seg))[0] + 1
    near = np.zeros(e.size, bool)
    for k in joints:
        near[max(0, k - 3 * n_lag):k + 6 * n_lag] = True
    away = ok & ~near[1:] & ~near[:-1]
    dither = np.percentile(de[away], 99)
    assert dither < 0.5e-6  # sanity: the steady error is smooth

    tangent_joints = 0
    segs = prog.segments
    for k in joints:
        a, b = segs[seg[k - 1]], segs[seg[k]]
        if getattr(a, "rapid", False) or getattr(b, "rapid", False):
            continue
        if not np.allclose(a.tangent_at(a.length), b.tangent_at(0.0), atol=1e-9):
            continue  # a sharp corner: bound 1 covers it
        tangent_joints += 1
        window = e[k - 2 * n_lag:k + 6 * n_lag]
        change = np.nanmax(window) - np.nanmin(window)
        bound = 2.0 * ks * ts * change + dither
        worst = np.nanmax(de[k - 1:k + 3 * n_lag])
        assert worst <= bound, f"jump of {worst * 1e6:.3f} um at the joint into line {b.line_no} (bound {bound * 1e6:.3f} um)"
    assert tangent_joints >= 15  # corners R5, fillets R4 and slot ends were all checked


def test_path_control_and_dwells_kept_for_the_planner():
    # as rs274 prints them: G64 P alone sets Q = P; G64 alone sets both 0
    p = quiet("F100\nG64 P0.01 Q0.02 G1 X1\nG64 P0.05 G1 X2\nG61 G1 X3\nG61.1 G1 X4\nG64 G1 X5\nG20 G64 P0.001 G1 X1\n"
              "G4 P0.5\nG4 P0.25\nM2\n")
    s = p.segments
    assert [x.path_mode for x in s] == ["G64", "G64", "G61", "G61.1", "G64", "G64"]
    assert [x.exact_stop for x in s] == [False, False, True, True, False, False]
    assert [x.path_tol_m for x in s] == pytest.approx([1e-5, 5e-5, 5e-5, 5e-5, 0.0, 0.0254e-3])
    assert [x.naive_tol_m for x in s] == pytest.approx([2e-5, 5e-5, 5e-5, 5e-5, 0.0, 0.0254e-3])
    assert [(d.after_segment, d.duration_s, d.line_no) for d in p.dwells] == [(5, 0.5, 8), (5, 0.25, 9)]


def test_dwell_before_any_motion_and_negative_dwell():
    p = quiet("G4 P2\nF100 G1 X1\nM2\n")
    assert [(d.after_segment, d.duration_s) for d in p.dwells] == [(-1, 2.0)]
    with pytest.raises(GCodeError, match="negative dwell"):
        quiet("G4 P-1\nF100 G1 X1\nM2\n")


def test_segment_budget_refuses_before_memory_runs_out():
    with pytest.raises(GCodeError, match="more than 100 segments"):
        parse_gcode("F100\no1 repeat [1000]\nG91 G1 X1\no1 endrepeat\nM2\n", "big.ngc", max_segments=100)
