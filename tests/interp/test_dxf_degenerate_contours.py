"""Drawings whose contours are degenerate are run or refused for what they
are, in one line naming the entity, never with a third-party message: a
closed polyline with no area (shapely's "A linearring requires at least 4
coordinates" before), one whose segments all fall within the join
tolerance, and an edge drawn twice (two identical circles were two "open
contours" before)."""

import subprocess
import sys
import warnings

import ezdxf
import pytest

from cnc_interp.drawing.contours import CutOptions
from cnc_interp.drawing.to_gcode import DxfOptions, DxfWarning
from cnc_interp.runspec import read_dxf_program


def drawing(tmp_path, add, name="part.dxf"):
    doc = ezdxf.new("R2010")
    doc.units = ezdxf.units.MM
    add(doc.modelspace())
    p = tmp_path / name
    doc.saveas(p)
    return p


def program(path, **cut):
    with warnings.catch_warnings(record=True) as got:
        warnings.simplefilter("always", DxfWarning)
        prog = read_dxf_program(path, DxfOptions((), None, 0.001, CutOptions(**cut)), 2000.0)
    return prog, [str(w.message) for w in got if issubclass(w.category, DxfWarning)]


def cut_moves(prog):
    return [s for s in prog.segments if not getattr(s, "rapid", False)]


@pytest.mark.parametrize(
    "points", [[(0, 0), (10, 0)], [(0, 0), (10, 0), (0, 0)], [(0, 0), (10, 0), (20, 0)]], ids=["2", "3", "collinear"]
)
def test_a_closed_polyline_without_area_is_refused_as_such(tmp_path, points):
    p = drawing(tmp_path, lambda m: m.add_lwpolyline(points, close=True))
    with pytest.raises(ValueError, match=r"LWPOLYLINE #\w+ \(layer 0\) encloses no area") as e:
        program(p)
    assert str(p) in str(e.value) and "linearring" not in str(e.value).lower()


def test_a_polyline_within_the_join_tolerance_is_named_not_called_open(tmp_path):
    square = [(0, 0), (0.001, 0), (0.001, 0.001), (0, 0.001)]
    p = drawing(tmp_path, lambda m: m.add_lwpolyline(square, close=True))
    with pytest.raises(ValueError, match=r"LWPOLYLINE #\w+ \(layer 0\) joins into one point.*--join-tol 0.01 mm") as e:
        program(p)
    assert "open contour" not in str(e.value)
    prog, _ = program(p, join_tol_mm=0.0001)  # below its edges: it is a contour again
    assert len(cut_moves(prog)) >= 4
    # beside a real part it is skipped with its name, the part is cut
    p2 = drawing(tmp_path, lambda m: (m.add_lwpolyline(square, close=True), m.add_circle((20, 0), 5)), "two.dxf")
    prog, warn = program(p2)
    assert any("joins into one point" in w and "skipped" in w for w in warn)
    assert sum(s.length for s in cut_moves(prog)) > 0.03  # the circle of R 5 mm


def test_two_identical_circles_cut_one_and_name_the_other(tmp_path):
    def add(m):
        m.add_circle((0, 0), 10)
        m.add_circle((0, 0), 10)

    p = drawing(tmp_path, add)
    prog, warn = program(p)
    once, _ = program(drawing(tmp_path, lambda m: m.add_circle((0, 0), 10), "one.dxf"))
    assert [w for w in warn if "dropped CIRCLE" in w and "repeats CIRCLE" in w]
    assert len(cut_moves(prog)) == len(cut_moves(once))
    assert sum(s.length for s in cut_moves(prog)) == pytest.approx(sum(s.length for s in cut_moves(once)))


def test_a_line_drawn_twice_closes_its_contour(tmp_path):
    def add(m):
        m.add_line((0, 0), (10, 0))
        m.add_line((10, 0), (0, 0))  # the same line again, the other way round
        m.add_line((10, 0), (10, 10))
        m.add_line((10, 10), (0, 0))

    prog, warn = program(drawing(tmp_path, add), start_at="vertex")
    assert len(cut_moves(prog)) == 3 and any("dropped LINE" in w for w in warn)


def test_cnc_gcode_says_it_in_one_line(tmp_path):
    p = drawing(tmp_path, lambda m: m.add_lwpolyline([(0, 0), (10, 0)], close=True))
    r = subprocess.run(
        [sys.executable, "-m", "cnc_interp.drawing.options", str(p)], capture_output=True, text=True, timeout=60
    )
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and "encloses no area" in r.stderr
