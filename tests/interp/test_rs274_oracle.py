"""The G-code reader against LinuxCNC's own interpreter ``rs274``.

For every sample program LinuxCNC ships (/usr/share/linuxcnc/ncfiles) and for
this project's programs in ``tests/gcode_samples`` (each feature of the
dialect, and programs in the style of LightBurn/GRBL, SheetCAM, Inkscape
gcodetools and Mach3 output), rs274's canonical motion (STRAIGHT_TRAVERSE,
STRAIGHT_FEED, ARC_FEED, DWELL, in machine coordinates) is compared with the
reader's :class:`Program`: the same end points and arc centres (to rs274's
printed precision, 4 decimals of the program's unit), the same feeds and the
same dwells. Programs rs274 refuses must be refused here too, with file:line.
Programs rs274 runs but this 2-axis machine cannot (other axes, other planes,
probing, ...) must be refused with file:line and are listed with the reason
in docs/gcode.md.

Skipped, with the reason shown, when ``rs274`` is not installed
(``apt-get install linuxcnc-uspace``; .ci/run does it).
"""

from __future__ import annotations

import re
import warnings
from pathlib import Path

import pytest

from cnc_interp.rs274.reader import GCodeError, GCodeWarning, read_gcode
from rs274util import INCH, NCFILES, PRINT_TOL, RS274, compare_moves, our_moves, run_rs274

pytestmark = [pytest.mark.oracle, pytest.mark.skipif(RS274 is None, reason="LinuxCNC's rs274 is not installed "
                                                      "(apt-get install linuxcnc-uspace); oracle tests skipped")]

SAMPLES = Path(__file__).resolve().parents[1] / "gcode_samples"
TOOLS = SAMPLES / "tools_inch.tbl"  # rs274 standalone keeps tool tables in inch
DOCS = Path(__file__).resolve().parents[2] / "docs" / "gcode.md"
HAL_FEED = 2000.0  # --define _hal[plasmac.cut-feed-rate]=2000 [mm/min; in/min for the imperial samples]

#: LinuxCNC samples rs274 runs (XY only) that the emulator refuses or reads
#: differently, with the reason (each is listed in docs/gcode.md)
NOT_RUN = {
    "skeleton.ngc": "only rapid G0 moves: nothing to cut",
    "hole-circle.ngc": "G81 drilling cycles only: XY positioning by rapids, no cutting move",
    "polar.ngc": "G81 drilling cycles only: XY positioning by rapids, no cutting move",
    "threading.ngc": "G33 threading",
    "gridprobe.ngc": "G38.2 probing",
    "smartprobe.ngc": "G38.x probing",
    "x-trim.ngc": "G38.2 probing (in its subroutine touchoff.ngc)",
    "useful-subroutines.ngc": "cutter compensation entry move exactly as long as the tool radius",
}


def _ours(path: Path, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", GCodeWarning)
        return read_gcode(path, native_units="inch", tool_table=TOOLS, **kw)


def _check_same(path: Path, run, **kw):
    parsed = _ours(path, **kw)
    tol = PRINT_TOL * (INCH if run.inch else 1.0)
    diff = compare_moves(our_moves(parsed.program, parsed.splines, parsed.spirals), run.moves, tol)
    assert diff == "", f"{path}: {diff}"


def _check_refused(path: Path, why: str, **kw):
    with pytest.raises(GCodeError) as ei:
        _ours(path, **kw)
    e = ei.value
    assert e.source and str(e).startswith(e.source), f"{path}: {e} (rs274: {why})"
    assert "\n" not in str(e)
    return e


def _ncfiles():
    if not NCFILES.is_dir():
        return []
    return sorted(p for p in NCFILES.rglob("*.ngc") if "plasmac" not in p.parts)


@pytest.mark.parametrize("path", _ncfiles(), ids=lambda p: str(p.relative_to(NCFILES)))
def test_linuxcnc_sample_program(path):
    run = run_rs274(path, tool_table=TOOLS, cwd=path.parent)
    if not run.ok:
        _check_refused(path, run.message)  # LinuxCNC refuses it: so must we
        return
    if not any(m[0] != "D" for m in run.moves):
        # a subroutine library or a macro without motion: nothing to run
        e = _check_refused(path, "no motion")
        assert e.line_no > 0 or "no motion" in str(e) or "no cutting move" in str(e)
        return
    if not run.xy_only:
        _check_refused(path, "moves other axes or arcs outside XY")
        return
    if path.name in NOT_RUN:
        _check_refused(path, NOT_RUN[path.name])
        return
    _check_same(path, run)


def test_every_sample_not_run_is_documented():
    text = DOCS.read_text()
    for name, why in NOT_RUN.items():
        assert name in text, f"docs/gcode.md does not list {name} ({why})"


def _plasma():
    d = NCFILES / "plasmac"
    return sorted(d.glob("*.ngc")) if d.is_dir() else []


@pytest.mark.parametrize("path", _plasma(), ids=lambda p: p.name)
def test_linuxcnc_plasma_sample_with_its_hal_parameter_defined(path, tmp_path):
    """The plasmac samples read #<_hal[plasmac.cut-feed-rate]> (a HAL pin):
    rs274 gets the value written into a copy, this reader gets --define.
    The material-change samples call plasmac's user M code M190 and the
    air-scribe samples its second spindle ``$1``, which rs274's standalone
    machine does not have; the copy leaves M190 out and uses ``$0``."""
    text = path.read_text()
    copy = tmp_path / path.name
    text = text.replace("#<_hal[plasmac.cut-feed-rate]>", f"[{HAL_FEED:g}]")
    # plasmac's own M190, and its second spindle ($1: the air scribe), are not in rs274's standalone machine
    copy.write_text(re.sub(r"\$\d", "$0", re.sub(r"M190\s*P\d+", "", text)))
    run = run_rs274(copy, tool_table=TOOLS, cwd=tmp_path)
    assert run.ok, f"{path.name}: {run.message} | {run.line_text}"
    _check_same(path, run, defines={"_hal[plasmac.cut-feed-rate]": HAL_FEED})


def _own():
    # sub_*.ngc are subroutine files called by the others
    return sorted(p for p in SAMPLES.iterdir() if p.suffix in (".ngc", ".gcode", ".tap")
                  and p.name != "refused.ngc" and not p.name.startswith("sub_"))


@pytest.mark.parametrize("path", _own(), ids=lambda p: p.name)
def test_own_and_cam_style_programs(path):
    run = run_rs274(path, tool_table=TOOLS, cwd=path.parent)
    assert run.ok, f"{path.name}: rs274 refuses it: {run.message} | {run.line_text}"
    assert run.xy_only
    _check_same(path, run)


REFUSED = {
    "arc end point 0.39 mm off": "F1000\nG1 X10\nG2 X20 Y2 I5 J0\nM2\n",
    "feed before any F": "G21\nG1 X10\nM2\n",
    "G53 without a move (a SheetCAM Mach3 post)": "G21\nG53 G90 G40\nG0 X1\nM2\n",
    "read-only parameter": "#<_feed> = 5\nM2\n",
    "undefined named parameter": "G0 X#<nope>\nM2\n",
    "division by zero": "G0 X[1/0]\nM2\n",
    "unknown M code": "M10\nM2\n",
    "two motion codes": "G0 G1 X1 F10\nM2\n",
    "return outside a sub": "o100 return\nM2\n",
    "compensation entry move shorter than the tool radius": "G20 F10\nT1 M6\nG0 X0\nG41 G1 X0.05\nM2\n",
    "R too small for the chord": "F10\nG2 X10 R4\nM2\n",
    "arc right after G40": "G20 F10\nT1 M6\nG0 X-1\nG41 G1 X0\nG1 X1\nG40 G2 X2 I0.5\nM2\n",
    "canned cycle without R": "G21 F100\nG0 Z5\nG81 X1 Y1 Z-1\nM2\n",
    "canned cycle R below Z": "G21 F100\nG0 Z5\nG81 X1 Y1 R-2 Z-1\nM2\n",
    "G5.2 with fewer control points than its order": "G21 F100\nG5.2 X1 Y1 P1 L4\nX2 Y0 P1\nG5.3\nM2\n",
    "G5.3 without G5.2": "G21 F100\nG1 X1\nG5.3\nM2\n",
    "G5.1 without J": "G21 F100\nG5.1 X10 I2\nM2\n",
}


@pytest.mark.parametrize("name", list(REFUSED), ids=list(REFUSED))
def test_refused_by_linuxcnc_refused_here_with_file_and_line(name, tmp_path):
    p = tmp_path / "bad.ngc"
    p.write_text(REFUSED[name])
    run = run_rs274(p, tool_table=TOOLS, cwd=tmp_path)
    assert not run.ok, f"rs274 accepts {name!r}"
    e = _check_refused(p, run.message)
    # the line LinuxCNC names is the line named here
    lines = REFUSED[name].splitlines()
    assert e.line_no >= 1 and lines[e.line_no - 1].strip().lower() == run.line_text.strip().lower(), \
        f"{e} vs rs274 at {run.line_text!r}"


def test_subroutine_files_on_the_search_path(tmp_path):
    """o<star> lives in tests/gcode_samples/lib/star.ngc: LinuxCNC finds it
    through [RS274NGC]SUBROUTINE_PATH, this reader through --subroutine-path."""
    main = tmp_path / "search_path.ngc"
    main.write_text((SAMPLES / "search_path.ngc.txt").read_text())
    ini = tmp_path / "subs.ini"
    ini.write_text(f"[RS274NGC]\nSUBROUTINE_PATH = {SAMPLES / 'lib'}\n")
    run = run_rs274(main, tool_table=TOOLS, cwd=tmp_path, extra=["-i", str(ini)])
    assert run.ok, run.message
    _check_same(main, run, subroutine_path=[SAMPLES / "lib"])
    with pytest.raises(GCodeError, match="unknown subroutine o<star>"):
        _ours(main)
