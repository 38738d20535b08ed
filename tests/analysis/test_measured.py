"""Measured point clouds (CSV, IGES type 116) and their circle metrics."""

import math

import numpy as np
import pytest

from cnc_analysis.io.measured import (
    MeasuredDataError,
    compare_radial,
    measured_circle_report,
    parse_csv_points,
    parse_iges,
    read_csv_points,
    read_iges_points,
    read_points,
    write_csv_points,
    write_iges_points,
)

MM = 1e-3


def ellipse_mm(amp_mm=0.005, orient_deg=45.0, r_mm=22.0, center=(3.0, -2.0), n=720, offset_deg=0.3):
    """Points (N, 2) [mm] with r(th) = R + amp cos 2(th - orient): the
    servo-mismatch ellipse, of amplitude amp (half its peak-to-peak)."""
    th = np.radians(offset_deg) + np.linspace(0, 2 * math.pi, n, endpoint=False)
    r = r_mm + amp_mm * np.cos(2 * (th - math.radians(orient_deg)))
    return np.column_stack([center[0] + r * np.cos(th), center[1] + r * np.sin(th)])


def iges_line(text, sec, seq):
    assert len(text) <= 72
    return f"{text:<72}{sec}{seq:>7}"


def test_csv_variants_and_header():
    pts = [(1.5, -2.0), (3.0, 4.25), (-1.0, 0.5)]
    variants = [
        "x,y\n1.5,-2\n3,4.25\n-1,0.5\n",
        "# CMM export\n1.5;-2;0\n3;4,25;0\n\n-1;0,5;0\n",  # semicolons, decimal commas, z ignored
        "1.5 -2\n3\t4.25\n  -1   0.5  \n",
        "id,z,y,x\n1,0,-2,1.5\n2,0,4.25,3\n3,0,0.5,-1\n",  # columns found by name
    ]
    for text in variants:
        assert parse_csv_points(text, "m.csv") == pytest.approx(np.array(pts) * MM, abs=1e-15)


@pytest.mark.parametrize("text,line", [
    ("x,y\n1,2\n3,abc\n4,5\n", 3),
    ("1,2\n3\n4,5\n", 2),
    ("1,2\nx,y\n4,5\n", 2),  # a header only as the first line
    ("1,2\n3,nan\n4,5\n", 2),
])
def test_csv_errors_name_file_and_line(tmp_path, text, line):
    f = tmp_path / "m.csv"
    f.write_text(text)
    with pytest.raises(MeasuredDataError) as ei:
        read_csv_points(f)
    assert ei.value.line_no == line and str(ei.value).startswith(f"{f}:{line}: ")


def test_iges_writer_is_fixed_format(tmp_path):
    f = tmp_path / "c.igs"
    write_iges_points(f, ellipse_mm(n=50))
    lines = f.read_text().splitlines()
    assert all(len(l) == 80 for l in lines)
    secs = [l[72] for l in lines]
    assert secs == sorted(secs, key="SGDPT".index) and secs[-1] == "T"
    d = [l for l in lines if l[72] == "D"]
    assert len(d) == 100 and all(int(l[:8]) == 116 for l in d)
    # T section counts the lines of each section
    t = lines[-1]
    assert t[:32] == f"S{secs.count('S'):>7}G{secs.count('G'):>7}D{secs.count('D'):>7}P{secs.count('P'):>7}"
    # each P line carries its entity's DE pointer in columns 65-72
    p = [l for l in lines if l[72] == "P"]
    assert [int(l[64:72]) for l in p] == list(range(1, 100, 2))


def test_iges_and_csv_of_the_same_points_give_the_same_metrics(tmp_path):
    pts = ellipse_mm()
    write_iges_points(tmp_path / "c.igs", pts)
    write_csv_points(tmp_path / "c.csv", pts)
    a = read_points(tmp_path / "c.igs")
    b = read_points(tmp_path / "c.csv")
    assert a.shape == b.shape == (720, 2)
    assert a == pytest.approx(pts * MM, abs=1e-15)
    ma = measured_circle_report(a, 44.0, (3.0, -2.0)).metrics.to_dict()
    mb = measured_circle_report(b, 44.0, (3.0, -2.0)).metrics.to_dict()
    for k, v in ma.items():
        assert mb[k] == pytest.approx(v, rel=1e-9, abs=1e-12), k


@pytest.mark.parametrize("fmt", ["csv", "igs", "igs-inch"])
@pytest.mark.parametrize("amp_um,orient", [(5.0, 45.0), (12.0, -45.0), (2.0, 30.0)])
def test_synthetic_ellipse_recovered_within_1_percent(tmp_path, fmt, amp_um, orient):
    pts = ellipse_mm(amp_um * 1e-3, orient)
    f = tmp_path / f"e.{fmt[:3]}"
    if fmt == "csv":
        write_csv_points(f, pts)
    else:
        write_iges_points(f, pts, units="inch" if fmt.endswith("inch") else "mm")
    rep = measured_circle_report(read_points(f), 44.0, (3.0, -2.0))
    assert rep.ellipse_amplitude_um == pytest.approx(amp_um, rel=0.01)
    assert rep.ellipse_orientation_deg == pytest.approx(orient, abs=0.5)
    # r = R + a cos 2(...) about the true centre: G = 2a, LSC radius R
    assert rep.circular_deviation_um == pytest.approx(2 * amp_um, rel=0.01)
    assert rep.lsc_diameter_mm == pytest.approx(44.0, abs=1e-6)
    assert rep.metrics.center_offset_m < 1e-9


def _hand_iges():
    """A hand-made IGES file: non-default delimiters ('/' and '$'), inch
    units via the unit name (flag 3), model scale 2 (model = 2 x real),
    D exponents, a record spread over two lines, a point under a
    transformation matrix (124), and a line entity (110) to skip."""
    g = "1H/,1H$,4HTEST,5Ht.igs,3HCMM,1H1,32,38,6,308,15,4HTEST,2.0,3,4HINCH,1,1.0,15H20240101.000000,1.0D-6,10.0,1HA,1HB,11,0$"
    g = g.replace(",", "/")
    g_lines = [g[:72], g[72:]]
    p_recs = [
        ("116/1.0D0/2.0E0/5.0$", 1),
        ("116/", 3), ("3.0D0/-4.0/0.0/0$", 3),  # one record on two lines
        ("116/1.0/0.0/0.0$", 5),
        ("124/0.0/-1.0/0.0/10.0/1.0/0.0/0.0/20.0/0.0/0.0/1.0/0.0$", 7),  # rotate +90 deg, shift (10, 20)
        ("110/0.0/0.0/0.0/1.0/1.0/0.0$", 9),
    ]
    de = [  # (type, pd pointer, transform pointer, line count)
        (116, 1, 0, 1), (116, 2, 0, 2), (116, 4, 7, 1), (124, 5, 0, 1), (110, 6, 0, 1),
    ]
    lines = [iges_line("hand-made test file", "S", 1)]
    lines += [iges_line(t, "G", i + 1) for i, t in enumerate(g_lines)]
    for i, (t, pd, tm, cnt) in enumerate(de):
        lines.append(f"{t:>8}{pd:>8}{0:>8}{0:>8}{0:>8}{0:>8}{tm:>8}{0:>8}{'00000000':>8}D{2 * i + 1:>7}")
        lines.append(f"{t:>8}{0:>8}{0:>8}{cnt:>8}{0:>8}{'':>24}{0:>8}D{2 * i + 2:>7}")
    for j, (t, ptr) in enumerate(p_recs):
        lines.append(f"{t:<64}{ptr:>8}P{j + 1:>7}")
    lines.append(iges_line("S      1G      2D     10P      6", "T", 1))
    return "\n".join(lines) + "\n"


def test_hand_made_iges_delimiters_units_scale_transform():
    txt = _hand_iges()
    assert all(len(l) == 80 for l in txt.splitlines())
    r = parse_iges(txt, "t.igs")
    k = 25.4e-3 / 2.0  # inch, model scale 2
    assert r.unit_m == pytest.approx(k) and r.units_flag == 3
    assert r.skipped == {110: 1}
    # the third point (1, 0, 0) rotated +90 deg -> (0, 1, 0), then + (10, 20, 0)
    assert r.xyz_m == pytest.approx(np.array([[1, 2, 5], [3, -4, 0], [10, 21, 0]]) * k, abs=1e-15)


@pytest.mark.parametrize("mutate,line,fragment", [
    (lambda L: L[:3] + [L[3][:72] + "X" + L[3][73:]] + L[4:], 4, "column 73"),
    # a bad number on the 2nd line of a record: named by the record's first line
    (lambda L: L[:15] + [L[15].replace("3.0D0", "3.0Q0")] + L[16:], 15, "not a number"),
    (lambda L: [L[0], L[3]] + L[1:3] + L[4:], 3, "order"),
    (lambda L: L[:3] + [L[3][:8] + f"{99:>8}" + L[3][16:]] + L[4:], 4, "points to no P line"),
])
def test_iges_errors_name_file_and_line(mutate, line, fragment):
    L = _hand_iges().splitlines()
    with pytest.raises(MeasuredDataError) as ei:
        parse_iges("\n".join(mutate(L)) + "\n", "t.igs")
    assert fragment in str(ei.value) and ei.value.line_no == line
    assert str(ei.value).startswith(f"t.igs:{line}: ")


def test_iges_without_points_is_an_error(tmp_path):
    txt = _hand_iges().replace("     116", "     110")
    with pytest.raises(MeasuredDataError, match="no point entities"):
        parse_iges(txt, "t.igs")
    with pytest.raises(MeasuredDataError, match="cannot read"):
        read_iges_points(tmp_path / "none.igs")


def test_compare_radial_measured_ellipse_against_simulated_circle():
    """A measured cloud (ellipse about an arbitrary CMM origin) against a
    simulated circle test of the paper machine: both radial deviations on one
    angle grid, each about its own LSC centre."""
    from cnc_analysis.metrics.summary import circle_samples
    from cnc_analysis.model.machine import load_machine
    from cnc_analysis.simulation.batch import simulate
    from cnc_interp.program.geometry import circle_program

    res = simulate(circle_program(44.0, 2000.0), load_machine("paper"), ts_rule="fixed", ts_s=1e-3)
    amp, orient = 8e-3, 45.0  # mm
    # 4 points a 1-degree bin, placed symmetrically in it (mean angle = bin centre)
    meas = ellipse_mm(amp, orient, r_mm=22.002, center=(150.0, 80.0), n=1440, offset_deg=0.125) * MM
    cmp_ = compare_radial(meas, res, n_bins=360)
    assert cmp_.nominal_radius_m == pytest.approx(22 * MM)
    assert cmp_.measured_center_m == pytest.approx((150 * MM, 80 * MM), abs=1e-9)
    expect = 2e-6 + amp * MM * np.cos(2 * (cmp_.theta_rad - math.radians(orient)))
    # bin averaging of a cos 2th over 4 points 0.25 deg apart: a relative
    # change of about (2 x 0.375 deg)^2 / 2 < 1e-4
    assert cmp_.measured_dr_m == pytest.approx(expect, abs=0.002 * amp * MM)
    # the simulated profile is the run's own test circle, about its LSC centre
    pts, arc, _ = circle_samples(res)
    from cnc_analysis.metrics.iso230 import fit_circle, radial_profile

    cx, cy, _ = fit_circle(pts)
    _, r = radial_profile(pts, (cx, cy), 360)
    assert cmp_.simulated_dr_m == pytest.approx(r - arc.radius, abs=1e-15)
    assert cmp_.rms_difference_m == pytest.approx(np.sqrt(np.mean((cmp_.measured_dr_m - cmp_.simulated_dr_m) ** 2)))
    with pytest.raises(ValueError, match="nominal_diameter_mm"):
        compare_radial(meas, pts)
    assert compare_radial(pts, pts, 44.0).rms_difference_m == 0.0
