"""Spiral arcs (rs274/spiral.py): a G2/G3 whose end radius differs from its
start radius within LinuxCNC's tolerance moves with the radius linear in
the angle. Checked against the spiral's own formula (points and the length
integral, computed here), through the planner and the interpolator (finite
differences of the setpoints, and their distance from the spiral), and the
contour error of an ideal follower."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from scipy.integrate import quad

from cnc_interp.interpolation.interpolators import Interpolator
from cnc_interp.planner import MachineLimits, PlannerConfig
from cnc_interp.program.geometry import Arc
from cnc_interp.rs274.reader import parse_gcode
from cnc_interp.rs274.spiral import SPIRAL_TOL_M
from plannerutil import assert_within_limits

MM = 1e-3


def parsed(text):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return parse_gcode(text)


# G3 from (10, 0) about the origin, ending at radius 10.012 at 135 degrees, then one more full turn (P2)
R0, R1, ANG = 10.0, 10.012, 0.75 * math.pi
END = (R1 * math.cos(ANG), R1 * math.sin(ANG))
CASES = {
    "partial": (f"G21 G90 G17 F600\nG1 X10 Y0\nG3 X{END[0]:.6f} Y{END[1]:.6f} I-10 J0\nM2\n", ANG),
    "p2": (f"G21 G90 G17 F600\nG1 X10 Y0\nG3 X{END[0]:.6f} Y{END[1]:.6f} I-10 J0 P2\nM2\n", ANG + 2 * math.pi),
}


def spiral_points(r0, r1, total, n):
    phi = np.linspace(0.0, total, n)
    r = r0 + (r1 - r0) * phi / total
    return np.column_stack([r * np.cos(phi), r * np.sin(phi)])


@pytest.mark.parametrize("case", list(CASES))
def test_spiral_is_radius_linear_in_angle(case):
    text, total = CASES[case]
    r = parsed(text)
    (first, end, c, ccw, turns), = r.spirals
    segs = r.program.segments[first:end]
    assert ccw and turns == (2 if case == "p2" else 1) and c == pytest.approx((0.0, 0.0), abs=1e-12)
    r1 = math.hypot(*END)
    pts = spiral_points(R0, r1, total, 20001) * MM
    # every point of the spiral is within the tolerance of the cut path, and the path of the spiral
    d = np.min([np.abs(sg.distance(pts)) for sg in segs], axis=0)
    assert d.max() <= SPIRAL_TOL_M * (1 + 1e-9)
    # and the path's own points are within it of the spiral (its radius at their angle, along the turns)
    phi_path = []
    for sg in segs:
        assert isinstance(sg, Arc) and sg.ccw
        q = sg.point_at(np.linspace(0, sg.length, 50))
        phi_path.append(q)
    q = np.concatenate(phi_path)
    ang = np.unwrap(np.arctan2(q[:, 1], q[:, 0]))
    ang -= ang[0]
    r_expected = (R0 + (r1 - R0) * ang / total) * MM
    assert np.max(np.abs(np.hypot(q[:, 0], q[:, 1]) - r_expected)) <= SPIRAL_TOL_M * (1 + 1e-6)
    # the length: the spiral's integral sqrt(r^2 + (dr/dphi)^2) dphi, to 1e-6
    dr = (r1 - R0) / total
    L, _ = quad(lambda p: math.hypot(R0 + dr * p, dr), 0.0, total, limit=200)
    assert sum(sg.length for sg in segs) / MM == pytest.approx(L, rel=1e-6)
    # not the former emulation's length (the arc on the start circle plus the radial step)
    assert abs(R0 * total + (r1 - R0) - L) > 10 * 1e-6 * L  # ten times the agreement above


def test_spiral_through_planner_and_interpolator():
    text, total = CASES["p2"]
    prog = parsed(text).program
    lim = MachineLimits((0.1, 0.1), (1.0, 1.0))
    it = Interpolator(prog, 500_000, planner=PlannerConfig("blend", lim), settle_s=0.0)
    assert_within_limits(it, lim)
    pos = it.pos_unquantised
    on = np.hypot(pos[:, 0], pos[:, 1]) > 9.5 * MM  # the samples on the spiral (not the lead-in line)
    q = pos[on]
    r1 = math.hypot(*END)
    # each sample's radius against the spiral's radius at its angle: within the tolerance and the blend at the start
    ref = spiral_points(R0, r1, total, 200001) * MM
    from scipy.spatial import cKDTree

    d = cKDTree(ref).query(q)[0]
    assert np.quantile(d, 0.9) <= SPIRAL_TOL_M + 2e-7
    # cruise: the speed on the R 10 mm spiral is min(F, sqrt(amax R)) = min(10, 100) mm/s
    v = np.hypot(*np.diff(pos, axis=0).T) / it.ts_s
    assert v.max() == pytest.approx(0.01, rel=1e-4)  # (chords of the samples: a little under the path speed)


def test_contour_error_of_an_ideal_follower_is_within_the_tolerance():
    from cnc_analysis.metrics.contour import contour_error

    text, total = CASES["partial"]
    prog = parsed(text).program
    r1 = math.hypot(*END)
    pts = spiral_points(R0, r1, total, 5001)[1:-1] * MM  # a follower exactly on the spiral
    e = np.asarray(contour_error(prog, pts))
    assert np.max(np.abs(e)) <= SPIRAL_TOL_M * (1 + 1e-9)
