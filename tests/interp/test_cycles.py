"""Canned cycles (rs274/cycles.py) against rs274: the XY positioning, the
dwells and the moves around them as LinuxCNC's interpreter prints them, on
LinuxCNC's own drilling samples (with a cut appended: alone they only
position) and on programs for each modal rule; refusals in one line."""

from __future__ import annotations

import warnings

import pytest

from cnc_interp.rs274.reader import GCodeError, GCodeWarning, read_gcode
from rs274util import INCH, NCFILES, PRINT_TOL, RS274, compare_moves, our_moves, run_rs274

pytestmark = [pytest.mark.oracle, pytest.mark.skipif(RS274 is None, reason="rs274 not installed (apt-get install linuxcnc-uspace)")]


def same_as_rs274(path, **kw):
    run = run_rs274(path)
    assert run.ok, run.message
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        r = read_gcode(path, native_units="inch", **kw)
    tol = PRINT_TOL * (INCH if run.inch else 1.0)
    assert compare_moves(our_moves(r.program, r.splines), run.moves, tol) == ""
    return r, run, [str(w.message) for w in caught if issubclass(w.category, GCodeWarning)]


@pytest.mark.parametrize("name", ["hole-circle.ngc", "polar.ngc"])
def test_linuxcnc_drilling_samples_position_as_rs274(name, tmp_path):
    src = NCFILES / name
    if not src.is_file():
        pytest.skip("LinuxCNC's samples not installed")
    text = src.read_text()
    body = text[: text.rfind("M2")] if "M2" in text else text
    p = tmp_path / name
    p.write_text(body + "G90 G1 X0 Y0 F10\nM2\n")  # one cut, so that the program has something to cut
    r, run, warns = same_as_rs274(p)
    n_holes = sum(1 for m in run.moves if m[0] == "T")
    assert n_holes >= 3
    assert any("Z motion ignored" in w for w in r.warnings)  # the cycles' Z, reported once


PROGRAMS = {
    # G82 pierce dwell at three holes in G91 with L3 (repeats move by X each time), then a cut
    "g82_l3_g91": "G21 G90 G17 G0 X0 Y0 Z5\nG91 G82 X10 Y0 R-4 Z-2 P0.25 L3 F300\nG90 G80 G0 X0 Y20\nG1 X30 F600\nM2\n",
    # G98 returns to the initial level, G99 to R; modal R and Z in the following blocks
    "g98_g99": "G21 G90 G17 G0 X0 Y0 Z10\nG98 G81 X5 Y5 R2 Z-1 F300\nX10\nG99 X15\nY10\nG80\nG1 X0 Y0 F500\nM2\n",
    # peck cycles with their Q, modal
    "g73_g83": "G21 G90 G17 G0 Z5\nG73 X1 Y1 R1 Z-3 Q1 F200\nG83 X4 Y1 R1 Z-3 Q0.7\nX6\nG80\nG1 X0 F500\nM2\n",
    # G80 G0 in one block, as LinuxCNC accepts it; G85 and G89 with its dwell
    "g80_g0": "G21 G90 G17 G0 Z5\nG85 X1 Y1 R1 Z-1 F200\nG89 X3 R1 Z-1 P0.5\nG80 G0 X5 Y5\nG1 X0 Y0 F400\nM2\n",
    # G86 and G88 need the spindle on (M3); G87's back-boring offset moves in XY
    "g86_g87_g88": "G21 G90 G17 M3 S1000 G0 Z5\nG86 X1 Y1 R1 Z-1 P0.2 F200\nG87 X4 Y1 R1 Z-3 I1 J0.5 K-2\n"
                   "G88 X8 Y1 R1 Z-1 P0.1\nG80\nG1 X0 Y0 F300\nM5 M2\n",
    # an inch program in G91 with R below the initial level
    "inch_g91": "G20 G90 G17 G0 X0 Y0 Z1\nG91 G81 X0.5 Y0.25 R-0.8 Z-0.3 L4 F20\nG90 G80 G1 X0 Y0 F30\nM2\n",
}


@pytest.mark.parametrize("name", list(PROGRAMS))
def test_cycle_program_as_rs274(name, tmp_path):
    p = tmp_path / f"{name}.ngc"
    p.write_text(PROGRAMS[name])
    r, run, warns = same_as_rs274(p)
    dwells = [m for m in run.moves if m[0] == "D"]
    assert len(r.program.dwells) == len(dwells)
    if name == "g82_l3_g91":
        xs = [m[1] for m in run.moves if m[0] == "T"]
        assert xs[:3] == pytest.approx([10.0, 20.0, 30.0])  # L3 in G91: three holes 10 mm apart
        assert [d.duration_s for d in r.program.dwells] == pytest.approx([0.25] * 3)


BAD = {
    "no_r": ("G21 G90 G17 G0 Z5\nG81 X1 Y1 Z-1 F100\nM2\n", 2, "R"),
    "no_z": ("G21 G90 G17 G0 Z5\nG81 X1 Y1 R1 F100\nM2\n", 2, "Z"),
    "r_below_z": ("G21 G90 G17 G0 Z5\nG81 X1 Y1 R-2 Z-1 F100\nM2\n", 2, "below"),
    "l0": ("G21 G90 G17 G0 Z5\nG81 X1 Y1 R1 Z-1 L0 F100\nM2\n", 2, "zero repeats"),
    "g82_no_p": ("G21 G90 G17 G0 Z5\nG82 X1 Y1 R1 Z-1 F100\nM2\n", 2, "P"),
    "g83_no_q": ("G21 G90 G17 G0 Z5\nG83 X1 Y1 R1 Z-1 F100\nM2\n", 2, "Q"),
    "g86_spindle_off": ("G21 G90 G17 G0 Z5\nG86 X1 Y1 R1 Z-1 P1 F100\nM2\n", 2, "spindle"),
    "no_feed": ("G21 G90 G17 G0 Z5\nG81 X1 Y1 R1 Z-1\nM2\n", 2, "feed"),
}


@pytest.mark.parametrize("name", list(BAD))
def test_bad_cycle_refused_in_one_line_where_rs274_refuses(name, tmp_path):
    text, line, needle = BAD[name]
    p = tmp_path / f"{name}.ngc"
    p.write_text(text)
    assert not run_rs274(p).ok
    with pytest.raises(GCodeError) as ei:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            read_gcode(p)
    msg = str(ei.value)
    assert msg.startswith(f"{p}:{line}:") and needle in msg and "\n" not in msg


def test_g84_tapping_refused_with_its_reason(tmp_path):
    p = tmp_path / "tap.ngc"
    p.write_text("G21 G90 G17 M3 S100 G0 Z5\nG84 X1 Y1 R1 Z-1 F100\nM2\n")
    with pytest.raises(GCodeError) as ei:
        read_gcode(p)
    assert "spindle-synchronised" in str(ei.value) and str(ei.value).startswith(f"{p}:2:")
