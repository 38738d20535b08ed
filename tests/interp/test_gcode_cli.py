"""G-code through the command line (cnc-batch): --define, the feed clamp,
one-line refusals; and the reader under random bytes and token soup."""

from __future__ import annotations

import random
import warnings

import pytest

from cnc_analysis.cli.batch import batch_main
from cnc_interp.program.geometry import MM_PER_MIN
from cnc_interp.rs274.reader import GCodeError, GCodeWarning, parse_defines, parse_gcode

PLASMA_LIKE = """G21
G64 P0.01
F#<_hal[plasmac.cut-feed-rate]> ; feed rate from cut parameters
G0 X10 Y10
M3 $0 S1
G1 X30
M5 $0
M2
"""


def run(capsys, *argv):
    rc = batch_main(list(argv))
    out = capsys.readouterr()
    return rc, out.out, out.err


def test_define_gives_a_hal_parameter(tmp_path, capsys):
    p = tmp_path / "plasma.ngc"
    p.write_text(PLASMA_LIKE)
    rc, out, err = run(capsys, "--program", str(p), "--define", "_HAL[plasmac.cut-feed-rate] = 2000", "--settle", "0.01")
    assert rc == 0, err
    assert "F 2000 mm/min" in out


def test_missing_hal_parameter_names_file_line_and_the_option(tmp_path, capsys):
    p = tmp_path / "plasma.ngc"
    p.write_text(PLASMA_LIKE)
    rc, out, err = run(capsys, "--program", str(p))
    assert rc == 2
    line = err.strip()
    assert "\n" not in line and f"{p}:3:" in line and "--define '_hal[plasmac.cut-feed-rate]=VALUE'" in line


@pytest.mark.parametrize("bad", ["novalue", "=3", "x=abc", "x=inf"])
def test_bad_define_is_one_line(tmp_path, capsys, bad):
    p = tmp_path / "p.ngc"
    p.write_text("F100 G1 X1\nM2\n")
    rc, out, err = run(capsys, "--program", str(p), "--define", bad)
    assert rc == 2 and err.count("\n") == 1 and "--define" in err


def test_parse_defines_normalises_names():
    assert parse_defines(["#<My Depth>=1.5", "_hal[a.b]=2"]) == {"mydepth": 1.5, "_hal[a.b]": 2.0}


def test_feed_above_the_machine_maximum_is_clamped(tmp_path, capsys):
    p = tmp_path / "fast.ngc"
    p.write_text("G21 F1000000000\nG1 X2\nM2\n")
    rc, out, err = run(capsys, "--program", str(p), "--settle", "0.01")
    assert rc == 0, err
    assert "clamped" in err and "10000 mm/min" in err
    assert "F 10000 mm/min" in out


@pytest.mark.parametrize("text,fragment", [
    ("G0 X10\nG0 Y10\nM2\n", "only rapid G0 moves"),
    ("G1 X10\nM2\n", "zero feed rate"),
    ("F0.0000001\nG1 X1\nM2\n", "below the smallest feed"),
    ("F100\nG1 X[10**400]\nM2\n", "too large"),
    ("F100\nG1 X1\x00\nM2\n", "not G-code"),
    ("F100\nG1 Y\u00e9\nM2\n", "not G-code"),
])
def test_bad_programs_are_refused_in_one_line(tmp_path, capsys, text, fragment):
    p = tmp_path / "bad.ngc"
    p.write_bytes(text.encode("utf-8"))
    rc, out, err = run(capsys, "--program", str(p))
    assert rc == 2
    assert err.count("\n") == 1 and fragment in err and str(p) in err
    assert err.strip().isprintable()


def test_cutting_move_before_f_refused_but_the_circle_feed_stays(capsys):
    rc, out, err = run(capsys, "--diameter", "10", "--feed", "1500", "--settle", "0.01")
    assert rc == 0 and "F 1500 mm/min" in out


TOKENS = ["G0", "G1", "G2", "G3", "G17", "G18", "G20", "G21", "G40", "G41", "G42 D1", "G64 P0.1", "G90", "G91",
          "G90.1", "G92 X0", "G53", "G10 L2 P1 X1", "X1", "Y-2", "Z3", "I1", "J-1", "R2", "F100", "F0", "S10", "M3",
          "M5", "M2", "T1 M6", "#1=2", "#<a>=[#1*3]", "X#<a>", "X[1/0]", "o1 if [#1]", "o1 endif", "o2 while [#1 LT 3]",
          "#1=[#1+1]", "o2 endwhile", "o<s> call [1]", "(c)", ";c", "(", ")", "[", "]", "@1", "^30", "%", "/", "\x00",
          "\xe9", "\xff", "*", "E5", "A1", "G4 P1", "G28", "N10", "1e5"]


def test_random_token_soup_gives_a_program_or_one_line(tmp_path):
    rng = random.Random(20261216)
    for case in range(600):
        lines = [" ".join(rng.choice(TOKENS) for _ in range(rng.randint(1, 5))) for _ in range(rng.randint(1, 12))]
        text = "\n".join(lines) + "\n"
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", GCodeWarning)
            try:
                r = parse_gcode(text, "soup.ngc", max_blocks=5000)
            except GCodeError as e:
                msg = str(e)
                assert msg.startswith("soup.ngc") and "\n" not in msg and msg.isprintable(), (case, text, msg)
            else:
                assert r.program.segments


def test_random_bytes_give_a_program_or_one_line():
    rng = random.Random(7)
    for case in range(400):
        data = bytes(rng.randrange(256) for _ in range(rng.randint(1, 200)))
        text = data.decode("latin-1")
        try:
            parse_gcode(text, "bytes.ngc", max_blocks=5000)
        except GCodeError as e:
            assert "\n" not in str(e) and str(e).isprintable(), (case, data)


def test_feed_of_segments_and_the_clamp_option():
    r = parse_gcode("F20000\nG1 X1\nM2\n", "f.ngc", max_feed_mm_min=8000)
    assert r.program.segments[0].feed_m_s == pytest.approx(8000 * MM_PER_MIN)
