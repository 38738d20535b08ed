"""The contour error costs O(samples + segments). The
vectorised search over the commanded path position gives every value the
per-segment evaluation (the geometry's own ``distance``) gives, bit for bit,
and the work it does grows with samples + segments, not their product."""

import math

import numpy as np
import pytest

from cnc_interp.program.geometry import Arc, circle_program
from cnc_interp.rs274.reader import parse_program


def reference_contour_error(program, pts, hint, path_s=None, lag_m=None, window=2):
    """The per-segment loop (each segment's own distance), O(samples x segments)."""
    segs = program.segments
    out_sign = program.outside_sign()
    cut = np.array([not getattr(s, "rapid", False) for s in segs])
    n = pts.shape[0]
    best, val = np.full(n, np.inf), np.full(n, np.nan)
    ends = np.cumsum([s.length for s in segs])
    starts = ends - np.array([s.length for s in segs])
    for i, s in enumerate(segs):
        if not cut[i]:
            continue
        if path_s is not None:
            near = (starts[i] <= path_s + 0.25 * lag_m) & (ends[i] >= path_s - lag_m)
            idx = np.nonzero(((hint == i) | near) & cut[hint])[0]
        else:
            idx = np.nonzero((np.abs(hint - i) <= window) & cut[hint])[0]
        if idx.size == 0:
            continue
        d = s.distance(pts[idx]) * (out_sign if not isinstance(s, Arc) else out_sign * s.direction_sign)
        better = np.abs(d) < best[idx]
        best[idx[better]] = np.abs(d[better])
        val[idx[better]] = d[better]
    return val


def polygon_gcode(n_seg: int, radius_mm: float = 20.0, feed: float = 3000.0, arcs_every: int = 7) -> str:
    """A closed contour of ``n_seg`` short moves (lines and small arcs), after a rapid."""
    lines = [f"G21 G90 G0 X{radius_mm:.6f} Y0", f"G1 F{feed:g}"]
    for i in range(1, n_seg + 1):
        a = 2 * math.pi * i / n_seg
        x, y = radius_mm * math.cos(a), radius_mm * math.sin(a)
        if i % arcs_every == 0:
            lines.append(f"G3 X{x:.6f} Y{y:.6f} R{radius_mm * 1.5:.6f}")
        else:
            lines.append(f"G1 X{x:.6f} Y{y:.6f}")
    return "\n".join(lines) + "\nM2\n"


def simulated(program, ts_s=5e-4):
    from cnc_analysis.model.machine import load_machine
    from cnc_analysis.simulation.batch import simulate

    return simulate(program, load_machine("mismatched"), ts_rule="fixed", ts_s=ts_s, settle_s=0.02)


@pytest.mark.parametrize("which", ["circle", "laser_part", "polygon"])
def test_vectorised_contour_error_equals_the_per_segment_one_bit_for_bit(which):
    from importlib import resources

    from cnc_analysis.metrics.contour import contour_error, lag_window_m

    if which == "circle":
        prog = circle_program(44.0, 2000.0)
    elif which == "laser_part":
        from cnc_interp.rs274.reader import read_program

        prog = read_program(str(resources.files("cnc_bringup") / "programs" / "laser_part.ngc"))
    else:
        prog = parse_program(polygon_gcode(300), name="polygon")
    r = simulated(prog, ts_s=1e-3)
    lag = lag_window_m(r.machine, prog)
    pts = r.actual_xy
    rng = np.random.default_rng(3)
    noisy = pts + rng.normal(0, 2e-4, pts.shape)  # far from the path too: other segments get chosen
    for p in (pts, noisy):
        want = reference_contour_error(prog, p, r.segment, r.path_s, lag)
        got = contour_error(prog, p, r.segment, path_s=r.path_s, lag_m=lag)
        np.testing.assert_array_equal(got, want)
        want_w = reference_contour_error(prog, p, r.segment)
        np.testing.assert_array_equal(contour_error(prog, p, r.segment), want_w)
    rapid = np.array([getattr(s, "rapid", False) for s in prog.segments])[r.segment]
    assert np.isnan(got[rapid]).all() and np.isfinite(got[~rapid]).all()


@pytest.mark.slow
def test_work_grows_with_samples_plus_segments(monkeypatch):
    """Counted, not timed: the distance evaluations per sample stay bounded
    when the program gets 10x more segments (the same contour, finer)."""
    from cnc_analysis.metrics import path_table
    from cnc_analysis.metrics.contour import contour_error, lag_window_m

    pairs = []
    real = path_table.pair_distances
    monkeypatch.setattr(path_table, "pair_distances", lambda t, pts, pj, pi: pairs.append(pj.size) or real(t, pts, pj, pi))
    per_sample = {}
    for n_seg in (200, 2000, 20000):
        prog = parse_program(polygon_gcode(n_seg, radius_mm=200.0, feed=600.0), name=f"poly{n_seg}")
        r = simulated(prog, ts_s=2e-3)
        pairs.clear()
        ce = contour_error(prog, r.actual_xy, r.segment, path_s=r.path_s, lag_m=lag_window_m(r.machine, prog))
        assert np.isfinite(ce[r.segment > 0]).all()
        per_sample[n_seg] = sum(pairs) / r.k.size
    # segment length 6.3 mm .. 0.063 mm against a lag window of about 1.25 * 4 F / K_s = 0.5 mm:
    # at most the segments within the window plus the hint (S x N would be 20000 per sample)
    lag = 4 * 0.01 / (104.8 / 1.5) * 1.25
    for n_seg, v in per_sample.items():
        seg_len = 2 * math.pi * 0.2 / n_seg
        assert v <= lag / seg_len + 3, (n_seg, v)
    assert per_sample[20000] < 20


def test_passes_of_bounded_pairs_give_the_same_values(monkeypatch):
    """The pairs are evaluated in passes of at most PAIR_CHUNK (a fine contour
    has hundreds of segments within each sample's window: 850 MB of pair
    arrays at 20,000 edges of 6 um before); any pass size gives the same
    values, and no pass holds more pairs than its bound (or one sample's)."""
    from cnc_analysis.metrics import path_table
    from cnc_analysis.metrics.contour import contour_error, lag_window_m

    prog = parse_program(polygon_gcode(3000, radius_mm=5.0, feed=3000.0), name="fine")
    r = simulated(prog, ts_s=1e-3)
    lag = lag_window_m(r.machine, prog)
    whole = contour_error(prog, r.actual_xy, r.segment, path_s=r.path_s, lag_m=lag)
    sizes = []
    real = path_table.pair_distances
    monkeypatch.setattr(path_table, "pair_distances", lambda t, pts, pj, pi: sizes.append(pj.size) or real(t, pts, pj, pi))
    for bound in (1, 97, 5000):
        sizes.clear()
        monkeypatch.setattr(path_table, "PAIR_CHUNK", bound)
        got = contour_error(prog, r.actual_xy, r.segment, path_s=r.path_s, lag_m=lag)
        np.testing.assert_array_equal(got, whole)
        per_sample_max = lag / (2 * math.pi * 0.005 / 3000) * 1.3 + 3
        assert len(sizes) > 1 and max(sizes) <= max(bound, per_sample_max)
