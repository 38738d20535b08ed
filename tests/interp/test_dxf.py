"""DXF drawings (built here with ezdxf) against their hand-written G-code,
ezdxf's own evaluation of ellipses and splines, shapely's offset, and the
bad-input messages."""

import json
import math
import warnings

import ezdxf
import numpy as np
import pytest

from cnc_interp.drawing.contours import CutOptions
from cnc_interp.drawing.to_gcode import DxfOptions, DxfWarning, dxf_to_gcode
from cnc_interp.program.geometry import MM, Arc, Line, Program
from cnc_interp.rs274.reader import parse_program
from cnc_interp.runspec import read_dxf_program

F = 2000.0


def new_doc(units=ezdxf.units.MM):
    doc = ezdxf.new("R2010")
    doc.units = units
    return doc, doc.modelspace()


def save(doc, tmp_path, name="part.dxf", fmt="asc"):
    p = tmp_path / name
    doc.saveas(p, fmt=fmt)
    return p


def program(path, **cut):
    layers = cut.pop("layers", ())
    tol = cut.pop("tol_mm", 0.001)
    units = cut.pop("units", None)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DxfWarning)
        return read_dxf_program(path, DxfOptions(tuple(layers), units, tol, CutOptions(**cut)), F)


def hand(text):
    return parse_program("G21 G90 G17\nF2000\n" + text + "M2\n", name="hand.ngc")


def assert_same_segments(a, b, tol_m=1e-9):
    assert len(a.segments) == len(b.segments), (a.segments, b.segments)
    for s, t in zip(a.segments, b.segments):
        assert type(s) is type(t), (s, t)
        assert np.allclose(s.start, t.start, atol=tol_m, rtol=0) and np.allclose(s.end, t.end, atol=tol_m, rtol=0), (s, t)
        assert s.feed_m_s == pytest.approx(t.feed_m_s, rel=1e-12)
        if isinstance(s, Arc):
            assert np.allclose(s.center, t.center, atol=tol_m, rtol=0) and s.ccw == t.ccw, (s, t)
            assert s.sweep == pytest.approx(t.sweep, abs=1e-9)
        else:
            assert s.rapid == t.rapid


def assert_same_samples(a, b, machine):
    """The two programs through the batch simulation (setpoints not
    quantised, so segments equal within 1e-9 m cannot flip a BLU word)."""
    from cnc_analysis.simulation.batch import simulate

    # Ts not a divisor of the lengths: a segment of exactly n steps would be one sample
    # more or less for a length 1e-13 m longer or shorter
    ra, rb = (simulate(p, machine, ts_rule="fixed", ts_s=1.9e-3, quantize_setpoints=False) for p in (a, b))
    assert ra.k.size == rb.k.size
    for ax in "xy":
        assert np.max(np.abs(ra.axis(ax).load_m - rb.axis(ax).load_m)) <= 1e-9


def n(v):
    return f"{v:.12f}"


# ----------------------------------------------------------------- the six drawings


def plate(tmp_path):
    """60 x 40 plate (LWPOLYLINE) with two holes (CIRCLE), on layer CUT."""
    doc, msp = new_doc()
    msp.add_lwpolyline([(0, 0), (60, 0), (60, 40), (0, 40)], close=True, dxfattribs={"layer": "CUT"})
    msp.add_circle((15, 20), 5, dxfattribs={"layer": "CUT"})
    msp.add_circle((36, 23), 5, dxfattribs={"layer": "CUT"})
    msp.add_line((0, -10), (60, -10), dxfattribs={"layer": "DIM"})
    return save(doc, tmp_path, "plate.dxf")


# holes first (nearest to the head, which starts at X0 Y0), each CW from its
# point nearest to the head; then the outer contour CCW from the midpoint of
# its edge nearest to the head (the top edge, seen from (31.2, 21.6))
PLATE_NGC = """G0 X12 Y16
G2 X12 Y16 I3 J4
G0 X31.2 Y21.6
G2 X31.2 Y21.6 I4.8 J1.4
G0 X30 Y40
G1 X0 Y40
G1 X0 Y0
G1 X60 Y0
G1 X60 Y40
G1 X30 Y40
"""


def test_plate_with_holes_equals_its_gcode(tmp_path):
    prog = program(plate(tmp_path), layers=["CUT"])
    assert_same_segments(prog, hand(PLATE_NGC))
    assert prog.name == "plate.dxf"


def test_slot_of_two_arcs_and_two_lines(tmp_path, ideal_machine):
    doc, msp = new_doc()
    msp.add_line((30, 10), (10, 10))  # drawn in any direction and order
    msp.add_arc((30, 5), 5, -90, 90)
    msp.add_line((10, 0), (30, 0))
    msp.add_arc((10, 5), 5, 90, 270)
    want = hand("G0 X5 Y5\nG3 X10 Y0 I5 J0\nG1 X30 Y0\nG3 X30 Y10 I0 J5\nG1 X10 Y10\nG3 X5 Y5 I0 J-5\n")
    prog = program(save(doc, tmp_path))
    assert_same_segments(prog, want)
    assert_same_samples(prog, want, ideal_machine)


def test_polyline_with_bulges(tmp_path, ideal_machine):
    # bulge 1: a CCW half circle; bulge -tan(22.5 deg): a 90 deg CW arc
    doc, msp = new_doc()
    msp.add_lwpolyline([(0, 0, 0), (20, 0, 1), (20, 10, 0), (0, 10, -math.tan(math.pi / 8))], format="xyb", close=True)
    want = hand("G1 X20 Y0\nG3 X20 Y10 I0 J5\nG1 X0 Y10\nG2 X0 Y0 I-5 J-5\n")
    prog = program(save(doc, tmp_path), start_at="vertex")
    assert_same_segments(prog, want)
    assert_same_samples(prog, want, ideal_machine)


def _arcs_on_circle(prog, c_mm, r_mm, total_sweep):
    arcs = [s for s in prog.segments if isinstance(s, Arc)]
    for a in arcs:
        assert np.allclose(a.center, np.multiply(c_mm, MM), atol=1e-9, rtol=0)
        assert a.radius == pytest.approx(r_mm * MM, abs=1e-9)
    assert sum(a.sweep for a in arcs) == pytest.approx(total_sweep, abs=1e-9)
    return arcs


def test_spline_that_is_an_arc_gives_that_arc(tmp_path):
    """ezdxf's exact rational spline of a half circle, closed by its
    diameter: G3 over the half circle (in as many arcs as the fit takes,
    all on the circle) and G1 back."""
    from ezdxf.math import rational_bspline_from_arc

    doc, msp = new_doc()
    sp = msp.add_spline()
    sp.apply_construction_tool(rational_bspline_from_arc(center=(10, 0), radius=10, start_angle=0, end_angle=180))
    msp.add_line((0, 0), (20, 0))
    prog = program(save(doc, tmp_path), start_at="vertex")
    cuts = [s for s in prog.segments if not getattr(s, "rapid", False)]
    assert isinstance(cuts[-1], Line) or isinstance(cuts[0], Line)
    _arcs_on_circle(prog, (10, 0), 10, math.pi)
    lines = [s for s in cuts if isinstance(s, Line)]
    assert len(lines) == 1 and lines[0].length == pytest.approx(20 * MM, abs=1e-12)


def test_ellipse_of_ratio_one_gives_its_circle(tmp_path):
    doc, msp = new_doc()
    msp.add_ellipse((5, 5), major_axis=(8, 0), ratio=1.0)
    prog = program(save(doc, tmp_path))
    _arcs_on_circle(prog, (5, 5), 8, 2 * math.pi)  # an outer contour: CCW


def _arc_points(prog, step_m=2e-5):
    """Points [mm] along the program's arcs (the biarcs of a curve)."""
    pts = [s.point_at(np.linspace(0.0, s.length, max(2, int(s.length / step_m))))
           for s in prog.segments if isinstance(s, Arc)]
    return np.concatenate(pts) / MM


def _dist_to_path(prog, pts_mm):
    segs = [s for s in prog.segments if not getattr(s, "rapid", False)]
    p = np.asarray(pts_mm) * MM
    return np.min(np.abs(np.stack([s.distance(p) for s in segs])), axis=0) / MM


@pytest.mark.slow
@pytest.mark.parametrize("tol_mm", [0.01, 0.001])
def test_ellipse_and_spline_within_the_tolerance_of_ezdxf(tmp_path, tol_mm):
    """Both ways: ezdxf's points of the curve lie within tol of the program,
    and the program's points within tol of ezdxf's flattening (whose own
    sagitta is 1e-6 mm)."""
    import shapely
    from shapely.geometry import LineString

    doc, msp = new_doc()
    ell = msp.add_ellipse((0, 0), major_axis=(12, 5), ratio=0.4)
    spl = msp.add_spline([(40, 0), (50, 12), (62, 4), (75, 8), (80, 0)])
    msp.add_line((80, 0), (40, 0))
    prog = program(save(doc, tmp_path), tol_mm=tol_mm)
    own = _arc_points(prog)
    curves = []
    for ent in (ell, spl):
        ref = np.array([tuple(v)[:2] for v in ent.flattening(1e-6)])
        d_curve = _dist_to_path(prog, ref)
        assert d_curve.max() <= tol_mm * (1 + 1e-6) + 1e-6, d_curve.max()
        assert d_curve.max() > 0.05 * tol_mm  # approximated, not exact: the test measures something
        curves.append(LineString(ref))
    d_prog = np.minimum(*(shapely.distance(c, shapely.points(own)) for c in curves))
    assert d_prog.max() <= tol_mm * (1 + 1e-6) + 1e-6, d_prog.max()
    # tangent-continuous: consecutive arcs of a curve share their tangent
    cut = [s for s in prog.segments if isinstance(s, Arc)]
    for a, b in zip(cut[:-1], cut[1:]):
        if np.allclose(a.end, b.start, atol=1e-12):
            ta, tb = a.tangent_at(a.length), b.tangent_at(0.0)
            assert float(np.dot(ta, tb)) > 1 - 1e-9 or float(np.dot(ta, tb)) < 0.9  # joint of the curve, or the corner at the line


def _transform(x, y, at, rot_deg, scale):
    c, s = math.cos(math.radians(rot_deg)), math.sin(math.radians(rot_deg))
    return (at[0] + scale * (c * x - s * y), at[1] + scale * (s * x + c * y))


def test_insert_with_rotation_and_scale(tmp_path, ideal_machine):
    doc, msp = new_doc()
    blk = doc.blocks.new("TAB")
    blk.add_lwpolyline([(0, 0), (10, 0), (10, 10), (0, 10)], close=True)
    blk.add_circle((5, 5), 2)
    at, rot, k = (100.0, 50.0), 30.0, 2.0
    msp.add_blockref("TAB", at, dxfattribs={"rotation": rot, "xscale": k, "yscale": k, "layer": "PARTS"})
    T = lambda x, y: _transform(x, y, at, rot, k)  # noqa: E731
    c = T(5, 5)
    d = math.hypot(*c)
    s0 = (c[0] - 4 * c[0] / d, c[1] - 4 * c[1] / d)  # hole (r = 4) from its point nearest X0 Y0
    corners = [T(0, 0), T(10, 0), T(10, 10), T(0, 10)]
    mids = [((corners[i][0] + corners[(i + 1) % 4][0]) / 2, (corners[i][1] + corners[(i + 1) % 4][1]) / 2) for i in range(4)]
    i = min(range(4), key=lambda j: math.hypot(mids[j][0] - s0[0], mids[j][1] - s0[1]))
    text = f"G0 X{n(s0[0])} Y{n(s0[1])}\nG2 X{n(s0[0])} Y{n(s0[1])} I{n(c[0] - s0[0])} J{n(c[1] - s0[1])}\n"
    text += f"G0 X{n(mids[i][0])} Y{n(mids[i][1])}\n"
    for j in range(1, 5):
        p = corners[(i + j) % 4]
        text += f"G1 X{n(p[0])} Y{n(p[1])}\n"
    text += f"G1 X{n(mids[i][0])} Y{n(mids[i][1])}\n"
    prog = program(save(doc, tmp_path), layers=["PARTS"])
    assert_same_segments(prog, hand(text))
    assert_same_samples(prog, hand(text), ideal_machine)


def test_mirrored_insert_keeps_holes_cw(tmp_path):
    """A negative x scale mirrors the block (extrusion -Z for its arcs): the
    direction rule still makes the outer contour CCW and the hole CW."""
    doc, msp = new_doc()
    blk = doc.blocks.new("B")
    blk.add_arc((0, 0), 10, 0, 180)
    blk.add_line((-10, 0), (10, 0))
    blk.add_circle((0, 4), 2)
    msp.add_blockref("B", (50, 0), dxfattribs={"xscale": -1})
    prog = program(save(doc, tmp_path))
    arcs = [s for s in prog.segments if isinstance(s, Arc)]
    hole = [a for a in arcs if a.full_circle][0]
    outer = [a for a in arcs if not a.full_circle][0]
    assert np.allclose(hole.center, (0.05, 0.004)) and not hole.ccw
    assert np.allclose(outer.center, (0.05, 0.0)) and outer.ccw and outer.sweep == pytest.approx(math.pi)


# ----------------------------------------------------------------- samples through cnc-batch


def _batch(tmp_path, name, *args):
    from cnc_analysis.cli.batch import batch_main

    out = tmp_path / name
    rc = batch_main(["--ts-rule", "fixed", "--ts", "1", "--out", str(out), "--no-plots", *args])
    assert rc == 0
    return json.loads((out / "summary.json").read_text())


def _drop_names(s):
    """The summary without what names the file (its program and run spec)."""
    s = dict(s)
    for k in ("program", "program_name", "source", "run_spec"):
        s.pop(k, None)
    return s


def test_dxf_and_its_gcode_and_the_hand_gcode_give_the_same_samples(tmp_path, ideal_machine):
    from cnc_analysis.simulation.batch import simulate
    from cnc_interp.drawing.options import gcode_main

    dxf = plate(tmp_path)
    a = simulate(program(dxf, layers=["CUT"]), ideal_machine, ts_rule="fixed", ts_s=1e-3)
    b = simulate(hand(PLATE_NGC), ideal_machine, ts_rule="fixed", ts_s=1e-3)
    assert a.x.cmd_m.shape == b.x.cmd_m.shape
    assert np.array_equal(a.x.load_m, b.x.load_m) and np.array_equal(a.y.load_m, b.y.load_m)
    # cnc-gcode's file through cnc-batch: the same summary as the drawing
    ngc = tmp_path / "plate.ngc"
    assert gcode_main([str(dxf), "--layers", "CUT", "--out", str(ngc)]) == 0
    s_dxf = _batch(tmp_path, "dxf", "--program", str(dxf), "--layers", "CUT")
    s_ngc = _batch(tmp_path, "ngc", "--program", str(ngc))
    assert _drop_names(s_dxf) == _drop_names(s_ngc)
    assert s_dxf["run_spec"]["program"]["text"] == s_ngc["run_spec"]["program"]["text"] == ngc.read_text()


def test_graph_rebuilds_the_identical_program_from_run_info(tmp_path):
    from cnc_interp.runspec import InterpOptions, ProgramSource, RunSpec

    dxf = plate(tmp_path)
    opts = DxfOptions(("CUT",), None, 0.001, CutOptions(lead_in_mm=2.0, lead="arc", kerf_mm=0.2))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DxfWarning)
        spec = RunSpec(ProgramSource.dxf(dxf, 1500.0, opts), InterpOptions(ts_rule="fixed", ts_s=1e-3), (4e-6, 4e-6))
    text = spec.to_json()
    dxf.unlink()  # the nodes never read the drawing: it travels as its G-code
    again = RunSpec.from_json(text)
    assert again == spec and again.program == spec.program
    assert np.array_equal(again.interpolator.pos, spec.interpolator.pos)
    d = json.loads(text)["program"]
    assert d["kind"] == "dxf" and d["dxf_options"]["kerf_mm"] == 0.2 and d["feed_mm_min"] == 1500.0


def test_node_parameters_follow_the_flags():
    import argparse

    from cnc_interp.drawing.options import (
        LENGTH_FIELDS,
        OPTIONS,
        add_dxf_arguments,
        dxf_options_from_args,
        dxf_options_from_params,
        node_parameters,
    )

    ap = argparse.ArgumentParser()
    add_dxf_arguments(ap)
    args = ap.parse_args(["--layers", "CUT,HOLES", "--kerf", "0.3", "--lead-in", "2", "--lead", "arc", "--direction", "cw",
                          "--dxf-units", "inch", "--start-at", "vertex", "--join-tol", "0.07"])
    # node parameters are in SI units (REP 103): the lengths in metres, as a user types them
    typed_m = {"kerf_m": 0.0003, "lead_in_m": 0.002, "dxf_join_tol_m": 7e-5, "dxf_tol_m": 1e-6, "lead_out_m": 0.0}
    params = {p: typed_m.get(p, getattr(args, flag[2:].replace("-", "_"))) for flag, p, *_ in OPTIONS.values()}
    for f in LENGTH_FIELDS:
        assert OPTIONS[f][1].endswith("_m") and "[m]" in node_parameters()[OPTIONS[f][1]][1]
    assert dxf_options_from_params(params.__getitem__) == dxf_options_from_args(args)
    defaults = {p: d for p, (d, _) in node_parameters().items()}
    assert dxf_options_from_params(defaults.__getitem__) == dxf_options_from_args(ap.parse_args([]))
    o = dxf_options_from_args(args)
    assert o.layers == ("CUT", "HOLES") and o.units == "inch" and not o.cut.outer_ccw and o.cut.kerf_mm == 0.3


# ----------------------------------------------------------------- nesting, direction, units, leads, kerf


def _contours(prog):
    """Cutting moves split at the rapids: [(segments, signed area m^2)]."""
    out, cur = [], []
    for s in prog.segments:
        if getattr(s, "rapid", False):
            if cur:
                out.append(cur)
            cur = []
        else:
            cur.append(s)
    out.append(cur)
    res = []
    for c in out:
        p = np.concatenate([s.point_at(np.linspace(0, s.length, 64)) for s in c])
        area = 0.5 * np.sum(p[:-1, 0] * p[1:, 1] - p[1:, 0] * p[:-1, 1])
        res.append((c, area))
    return res


def test_nested_parts_inner_first_and_alternating_direction(tmp_path):
    doc, msp = new_doc()
    for half, _layer in ((50, "A"), (30, "B"), (10, "C")):
        msp.add_lwpolyline([(-half, -half), (half, -half), (half, half), (-half, half)], close=True)
    msp.add_circle((0, 0), 4)
    msp.add_circle((40, 40), 3)  # a hole of the outer part, outside the big hole
    cs = _contours(program(save(doc, tmp_path)))
    sizes = [max(np.max(np.abs(s.point_at(np.linspace(0, s.length, 65))[:, 0])) for s in c) / MM for c, _ in cs]
    areas = [a for _, a in cs]
    # the part in the hole (with its own hole) before the hole around it, the outer plate last
    order = [round(s) for s in sizes]
    assert order.index(4) < order.index(10) < order.index(30) < order.index(50)
    assert order.index(43) < order.index(50)
    for s, a in zip(order, areas):
        hole = s in (4, 30, 43)
        assert (a < 0) == hole, (s, a)


def test_direction_option_reverses_everything(tmp_path):
    p = plate(tmp_path)
    for c, a in _contours(program(p, layers=["CUT"], outer_ccw=False)):
        is_outer = any(isinstance(s, Line) for s in c)
        assert (a < 0) == is_outer


def test_units_from_insunits_and_the_override(tmp_path):
    doc, msp = new_doc(ezdxf.units.IN)
    msp.add_circle((1, 1), 0.5)
    p = save(doc, tmp_path)
    arc = [s for s in program(p).segments if isinstance(s, Arc)][0]
    assert arc.radius == pytest.approx(0.5 * 25.4 * MM, rel=1e-12)
    assert np.allclose(arc.center, (25.4 * MM, 25.4 * MM), atol=1e-12)
    arc = [s for s in program(p, units="mm").segments if isinstance(s, Arc)][0]
    assert arc.radius == pytest.approx(0.5 * MM, rel=1e-12)


def test_leads_from_the_scrap_side(tmp_path):
    p = plate(tmp_path)
    prog = program(p, layers=["CUT"], lead_in_mm=2.0, lead_out_mm=1.0, lead="arc")
    want = hand(
        # hole 1 from (12, 16), tangent (-0.8, 0.6) on a CW circle: the scrap (the hole) on the right
        "G0 X14.8 Y16.4\nG2 X12 Y16 I-1.6 J1.2\nG2 X12 Y16 I3 J4\nG2 X11.8 Y17.4 I0.6 J0.8\n"
        # hole 2 from (31.2, 21.6), tangent (-0.28, 0.96)
        "G0 X33.68 Y20.24\nG2 X31.2 Y21.6 I-0.56 J1.92\nG2 X31.2 Y21.6 I4.8 J1.4\nG2 X31.88 Y22.84 I0.96 J0.28\n"
        # outer contour from (30, 40) going -X: the scrap (outside) on the right, +Y
        "G0 X32 Y42\nG2 X30 Y40 I-2 J0\n" + PLATE_NGC.split("\n", 5)[5] + "G2 X29 Y41 I0 J1\n")
    assert_same_segments(prog, want)
    line = program(p, layers=["CUT"], lead_in_mm=2.0, lead="line")
    first = line.segments[1]
    assert isinstance(first, Line) and np.allclose(first.start, (13.2 * MM, 17.6 * MM)) and np.allclose(first.end, (12 * MM, 16 * MM))


def test_lead_too_long_for_a_hole_is_shortened_with_a_warning(tmp_path):
    doc, msp = new_doc()
    msp.add_lwpolyline([(0, 0), (40, 0), (40, 40), (0, 40)], close=True)
    msp.add_circle((20, 20), 1.0, dxfattribs={"layer": "HOLES"})
    p = save(doc, tmp_path)
    text, warn = dxf_to_gcode(p, DxfOptions(cut=CutOptions(lead_in_mm=3.0)))
    assert any("CIRCLE" in w and "layer HOLES" in w and "lead-in shortened" in w for w in warn), warn
    prog = parse_program(text)
    lead = prog.segments[1]
    assert lead.length == pytest.approx(1.5 * MM) and math.hypot(lead.start[0] - 0.02, lead.start[1] - 0.02) < 1.0 * MM


def test_kerf_offset_exact_and_as_shapely_buffers_it(tmp_path):
    from shapely.geometry import LineString, Polygon

    p = plate(tmp_path)
    k = 0.4
    prog = program(p, layers=["CUT"], kerf_mm=k)
    cs = _contours(prog)
    holes = [c for c, a in cs if a < 0]
    outer = [c for c, a in cs if a > 0][0]
    for h, r in zip(holes, (5, 5)):
        assert len(h) == 1 and h[0].radius == pytest.approx((r - k / 2) * MM, abs=1e-12)
    # outer: shifted edges and rounds of radius k/2 about the corners
    rounds = [s for s in outer if isinstance(s, Arc)]
    assert len(rounds) == 4 and all(r.radius == pytest.approx(k / 2 * MM, abs=1e-12) for r in rounds)
    ref = Polygon([(0, 0), (60, 0), (60, 40), (0, 40)]).buffer(k / 2, quad_segs=256).exterior
    pts = np.concatenate([s.point_at(np.linspace(0, s.length, 50)) for s in outer]) / MM
    d = np.array([ref.distance(LineString([q, q + 1e-12])) for q in pts])
    assert d.max() < 1e-4
    assert np.max(_dist_to_path(prog, np.asarray(ref.coords))) < 1e-4


def test_kerf_at_a_concave_corner_trims_and_a_narrow_slot_is_refused(tmp_path):
    from shapely.geometry import Polygon

    L = [(0, 0), (30, 0), (30, 10), (10, 10), (10, 30), (0, 30)]
    doc, msp = new_doc()
    msp.add_lwpolyline(L, close=True)
    prog = program(save(doc, tmp_path), kerf_mm=1.0)
    (c, _), = _contours(prog)
    ref = Polygon(L).buffer(0.5, quad_segs=256)
    pts = np.concatenate([s.point_at(np.linspace(0, s.length, 40)) for s in c]) / MM
    from shapely.geometry import Point

    assert max(ref.exterior.distance(Point(q)) for q in pts) < 1e-4
    assert any(np.allclose(np.array(s.end) / MM, (10.5, 10.5)) for s in c)  # the concave corner, trimmed
    doc, msp = new_doc()
    msp.add_lwpolyline([(0, 0), (20, 0), (20, 20), (0, 20)], close=True)
    msp.add_lwpolyline([(5, 5), (15, 5), (15, 5.3), (5, 5.3)], close=True, dxfattribs={"layer": "SLOTS"})
    with pytest.raises(ValueError, match=r"LWPOLYLINE #\w+ \(layer SLOTS\).*(narrower|crosses)"):
        program(save(doc, tmp_path, "slot.dxf"), kerf_mm=0.5)


def plate_with_holes_and_slot(tmp_path):
    """80 x 50 plate with a notch (two concave corners), two round holes and
    a slot of two arcs and two lines."""
    doc, msp = new_doc()
    msp.add_lwpolyline([(0, 0), (80, 0), (80, 50), (50, 50), (50, 35), (30, 35), (30, 50), (0, 50)], close=True)
    msp.add_circle((15, 20), 5)
    msp.add_circle((65, 20), 6)
    msp.add_line((30, 20), (50, 20))
    msp.add_arc((50, 15), 5, -90, 90)
    msp.add_line((50, 10), (30, 10))
    msp.add_arc((30, 15), 5, 90, 270)
    return save(doc, tmp_path, "slot_plate.dxf")


def _cut_contours(prog):
    """Per cut (the moves between two rapids), its contour: the cutting
    moves without the lead-in and the lead-out."""
    cuts, cur = [], []
    for s in prog.segments:
        if getattr(s, "rapid", False):
            cuts.append(cur)
            cur = []
        else:
            cur.append(s)
    cuts.append(cur)
    return [c[1:-1] for c in cuts if c]


@pytest.mark.parametrize("direction", ["ccw", "cw"])
def test_kerf_by_the_drawing_equals_kerf_by_g41_g42(tmp_path, direction):
    """The same contours offset two ways: by the drawing's exact offset
    (offset.py, checked against shapely's buffer) and by the G-code's own
    G41.1/G42.1 D<kerf> (the reader's cutter compensation, LinuxCNC's
    algorithm): every compensated move the same within 1e-9 m (the G-code's
    1e-9 mm digits and the offset arithmetic), and both on shapely's
    buffer of the drawn plate."""
    import shapely
    from shapely.geometry import Polygon

    p = plate_with_holes_and_slot(tmp_path)
    k = 0.4
    cut = dict(kerf_mm=k, lead="arc", lead_in_mm=2.0, lead_out_mm=1.0, outer_ccw=direction == "ccw")
    text, _ = dxf_to_gcode(p, DxfOptions(cut=CutOptions(kerf_by="g41", **cut)))
    assert text.count("G42.1 D0.4 " if direction == "ccw" else "G41.1 D0.4 ") == 4 and text.count("G40") == 4
    drawn = program(p, **cut)
    by_g41 = program(p, kerf_by="g41", **cut)
    a, b = _cut_contours(drawn), _cut_contours(by_g41)
    assert len(a) == len(b) == 4
    for ca, cb in zip(a, b):
        assert_same_segments(Program(tuple(ca)), Program(tuple(cb)))
    # 4 convex corners of the plate rounded with r = k/2, and its 2 concave corners trimmed
    assert sum(isinstance(s, Arc) and s.radius == pytest.approx(k / 2 * MM, abs=1e-12) for c in b for s in c) == 6
    # and both on shapely's offset of the drawn outline (outer k/2 out, holes k/2 in)
    outline = Polygon([(0, 0), (80, 0), (80, 50), (50, 50), (50, 35), (30, 35), (30, 50), (0, 50)])
    ref = shapely.union_all([outline.buffer(k / 2, quad_segs=256).exterior,
                             shapely.Point(15, 20).buffer(5 - k / 2, quad_segs=256).exterior,
                             shapely.Point(65, 20).buffer(6 - k / 2, quad_segs=256).exterior,
                             shapely.LineString([(30, 15), (50, 15)]).buffer(5 - k / 2, quad_segs=256).exterior])
    for prog in (drawn, by_g41):
        pts = np.concatenate([s.point_at(np.linspace(0, s.length, 40)) for c in _cut_contours(prog) for s in c]) / MM
        assert np.max(shapely.distance(ref, shapely.points(pts))) < 1e-4


def test_kerf_by_g41_needs_an_arc_lead_in_longer_than_the_radius(tmp_path, capsys):
    p = plate(tmp_path)
    for extra in ([], ["--lead", "line", "--lead-in", "2"], ["--lead", "arc", "--lead-in", "0.1"]):
        msg = _cli_error(tmp_path, capsys, p, "--kerf", "0.4", "--kerf-by", "g41", *extra)
        assert "--kerf-by g41 needs an arc lead-in" in msg
    assert "--kerf-by" in _cli_error(tmp_path, capsys, p, "--kerf-by", "cam")


def test_gaps_within_the_join_tolerance_close_beyond_it_do_not(tmp_path):
    doc, msp = new_doc()
    msp.add_line((0, 0), (10, 0))
    msp.add_line((10.004, 0), (10, 10))
    msp.add_line((10, 10), (0, 0))
    p = save(doc, tmp_path)
    prog = program(p, start_at="vertex")
    assert len([s for s in prog.segments if not getattr(s, "rapid", False)]) == 3
    with pytest.raises(ValueError, match=r"no closed contour.*LINE #\w+ \(layer 0\).*--join-tol"):
        program(p, join_tol_mm=0.001)


# ----------------------------------------------------------------- bad input: one line, handle and layer


def _cli_error(tmp_path, capsys, path, *args):
    from cnc_analysis.cli.batch import batch_main

    rc = batch_main(["--program", str(path), "--ts-rule", "fixed", "--ts", "1", *args])
    err = capsys.readouterr().err.strip()
    assert rc == 2
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    return err


def test_empty_drawing(tmp_path, capsys):
    doc, _ = new_doc()
    err = _cli_error(tmp_path, capsys, save(doc, tmp_path))
    assert "nothing to cut" in err and "part.dxf" in err


def test_only_open_contours(tmp_path, capsys):
    doc, msp = new_doc()
    line = msp.add_line((0, 0), (10, 0), dxfattribs={"layer": "CUT"})
    msp.add_arc((10, 5), 5, -90, 45, dxfattribs={"layer": "CUT"})
    err = _cli_error(tmp_path, capsys, save(doc, tmp_path))
    assert f"LINE #{line.dxf.handle} (layer CUT)" in err and "open contour" in err


def test_self_intersecting_contour(tmp_path, capsys):
    doc, msp = new_doc()
    bow = msp.add_lwpolyline([(0, 0), (10, 10), (10, 0), (0, 10)], close=True, dxfattribs={"layer": "CUT"})
    err = _cli_error(tmp_path, capsys, save(doc, tmp_path))
    assert f"LWPOLYLINE #{bow.dxf.handle} (layer CUT)" in err and "crosses itself at (5, 5) mm" in err


def test_crossing_contours(tmp_path, capsys):
    doc, msp = new_doc()
    a = msp.add_circle((0, 0), 5)
    b = msp.add_circle((6, 0), 5, dxfattribs={"layer": "OTHER"})
    err = _cli_error(tmp_path, capsys, save(doc, tmp_path))
    assert f"CIRCLE #{a.dxf.handle} (layer 0)" in err and f"CIRCLE #{b.dxf.handle} (layer OTHER)" in err and "cross" in err


def test_zero_length_entity(tmp_path, capsys):
    doc, msp = new_doc()
    msp.add_circle((0, 0), 5)
    z = msp.add_line((3, 3), (3, 3), dxfattribs={"layer": "JUNK"})
    err = _cli_error(tmp_path, capsys, save(doc, tmp_path))
    assert f"LINE #{z.dxf.handle} (layer JUNK) at (3, 3) mm: zero length" in err


def test_unsupported_entities_listed_and_skipped(tmp_path, capsys):
    from cnc_analysis.cli.batch import batch_main

    doc, msp = new_doc()
    msp.add_circle((0, 0), 5)
    t = msp.add_text("PART 7", dxfattribs={"layer": "NOTES"})
    pt = msp.add_point((1, 1))
    rc = batch_main(["--program", str(save(doc, tmp_path)), "--ts-rule", "fixed", "--ts", "1"])
    err = capsys.readouterr().err
    assert rc == 0
    line, = [ln for ln in err.splitlines() if "unsupported" in ln]
    assert line.startswith("cnc-batch: warning: ") and "skipped 2 unsupported entities" in line
    assert f"TEXT #{t.dxf.handle} (layer NOTES)" in line and f"POINT #{pt.dxf.handle} (layer 0)" in line


@pytest.mark.parametrize("content", [b"0\nSECTION\n2\nENTITIES\n0\nLINE\n8\n0\n10\nnot-a-number\n",
                                     bytes(range(256)) * 4, b"AutoCAD Binary DXF\r\n\x1a\x00" + b"\xff" * 64])
def test_corrupt_or_binary_garbage(tmp_path, capsys, content):
    p = tmp_path / "bad.dxf"
    p.write_bytes(content)
    err = _cli_error(tmp_path, capsys, p)
    assert "bad.dxf" in err


def test_binary_dxf_reads_as_the_ascii_one(tmp_path):
    doc, msp = new_doc()
    msp.add_lwpolyline([(0, 0), (60, 0), (60, 40), (0, 40)], close=True)
    msp.add_circle((15, 20), 5)
    a = program(save(doc, tmp_path, "a.dxf"))
    b = program(save(doc, tmp_path, "b.dxf", fmt="bin"))
    assert a.segments == b.segments


def test_bad_options(tmp_path, capsys):
    p = plate(tmp_path)
    assert "--kerf" in _cli_error(tmp_path, capsys, p, "--kerf", "-1")
    assert "no layer 'NOPE'" in _cli_error(tmp_path, capsys, p, "--layers", "NOPE")
    assert "--dxf-units" in _cli_error(tmp_path, capsys, p, "--dxf-units", "furlong")
    assert "--direction" in _cli_error(tmp_path, capsys, p, "--direction", "up")
    assert "--dxf-tol" in _cli_error(tmp_path, capsys, p, "--dxf-tol", "0")


@pytest.mark.slow
def test_cnc_study_on_a_drawing_measures_its_circle_as_on_its_gcode(tmp_path, capsys):
    from cnc_analysis.cli.study import main as study_main
    from cnc_interp.drawing.options import gcode_main

    doc, msp = new_doc()
    msp.add_lwpolyline([(-15, -15), (15, -15), (15, 15), (-15, 15)], close=True)
    msp.add_circle((0, 0), 10)
    dxf = save(doc, tmp_path)
    ngc = tmp_path / "part.ngc"
    assert gcode_main([str(dxf), "--lead-in", "2", "--out", str(ngc)]) == 0
    common = ["--machine", "mismatched", "--sweep", "kpy_ratio=1.0,1.5", "--ts", "1"]
    assert study_main([*common, "--program", str(dxf), "--lead-in", "2", "--out", str(tmp_path / "a")]) == 0
    assert study_main([*common, "--program", str(ngc), "--out", str(tmp_path / "b")]) == 0
    a, b = ((tmp_path / d / "study.csv").read_text() for d in "ab")
    assert a == b
    # the mismatched machine's 45-degree ellipse (F/2)|1/K_sx - 1/K_sy| on the part's D20 hole, gone at Kpy = 1.5 Kpx
    rows = [ln.split(",") for ln in a.splitlines()]
    col = rows[0].index("ellipse_amplitude_um")
    from cnc_analysis.model.machine import load_machine

    m = load_machine("mismatched")
    want = 0.5 * (2000 / 60) * abs(1 / m.x.ks_per_s - 1 / m.y.ks_per_s) * 1e3  # um
    assert float(rows[1][col]) == pytest.approx(want, rel=0.05)
    assert float(rows[2][col]) < 0.1 * want


def test_the_shipped_laser_plate(tmp_path):
    """The sample drawing: 9 contours on layer CUT (8 holes, then the outline),
    every lead whole except in the two D3.2 pilot holes, where a 2 mm arc
    lead cannot fit; the NOTES layer is reported when not left out."""
    from pathlib import Path

    sample = Path(__file__).resolve().parents[2] / "src" / "cnc_bringup" / "cnc_bringup" / "programs" / "laser_plate.dxf"
    opts = DxfOptions(("CUT",), None, 0.001, CutOptions(kerf_mm=0.2, lead_in_mm=2.0, lead="arc", lead_out_mm=1.0))
    text, warn = dxf_to_gcode(sample, opts)
    cuts = [ln for ln in text.splitlines() if ln.startswith("(cut ")]
    assert len(cuts) == 9 and all("hole" in c for c in cuts[:8]) and "outer contour, LWPOLYLINE" in cuts[8]
    assert len(warn) == 2 and all("CIRCLE in block MOUNT" in w and "lead-in shortened" in w for w in warn), warn
    _, warn = dxf_to_gcode(sample, DxfOptions())
    assert any("TEXT" in w and "layer NOTES" in w for w in warn) and any("open contour" in w and "layer NOTES" in w for w in warn)
