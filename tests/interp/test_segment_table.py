"""The program's segment columns (cnc_interp.program.table) and what is built
on them (the interpolator's constant-feed samples, the outside sign, the
plots' path positions) give, bit for bit, what the segment objects give one
by one: their own length, direction, point_at, and path_steps/arc_points
per block."""

import math

import numpy as np
import pytest

from cnc_interp.interpolation.interpolators import SCHEMES, Interpolator, arc_points, path_steps
from cnc_interp.program.geometry import Arc, Line, Program
from cnc_interp.program.table import linspace_16, outside_sign, points_at


def random_program(seed: int, n: int = 120, zero_lines: bool = True) -> Program:
    rng = np.random.default_rng(seed)
    segs, p = [], (0.0, 0.0)
    for _ in range(n):
        c = int(rng.integers(0, 6))
        if c == 0 and zero_lines:
            segs.append(Line(p, p, 0.03, rapid=bool(rng.integers(0, 2))))
        elif c <= 2:
            q = (p[0] + rng.normal() * 10.0 ** rng.integers(-6, -1), p[1] + rng.normal() * 1e-3)
            segs.append(Line(p, q, float(rng.uniform(0.005, 0.1)), rapid=bool(c == 2 and rng.integers(0, 3) == 0)))
        else:
            r = float(rng.uniform(1e-4, 2e-2))
            ang = float(rng.uniform(0, 2 * math.pi))
            cen = (p[0] - r * math.cos(ang), p[1] - r * math.sin(ang))
            full = c == 5
            a2 = ang + float(rng.uniform(-3, 3))
            q = p if full else (cen[0] + r * math.cos(a2), cen[1] + r * math.sin(a2))
            segs.append(Arc(p, q, cen, bool(rng.integers(0, 2)), float(rng.uniform(0.005, 0.05)), full_circle=full))
        p = segs[-1].end
    return Program(tuple(segs), name=f"random{seed}")


def per_object_outside_sign(program) -> float:
    """The signed area of the cutting moves sampled at 16 points each, object by object."""
    pts = [seg.point_at(np.linspace(0.0, seg.length, 16)) for seg in program.segments if not getattr(seg, "rapid", False)]
    if not pts:
        return 1.0
    p = np.concatenate(pts)
    area = 0.5 * np.sum(p[:-1, 0] * p[1:, 1] - p[1:, 0] * p[:-1, 1]) + 0.5 * (p[-1, 0] * p[0, 1] - p[0, 0] * p[-1, 1])
    return 1.0 if area >= 0 else -1.0


@pytest.mark.parametrize("seed", range(4))
def test_columns_and_points_are_the_objects_own(seed, monkeypatch):
    from cnc_interp.program import table as segment_table

    monkeypatch.setattr(segment_table, "CHUNK", 7)  # the outside sign's points in many chunks
    prog = random_program(seed)
    t = prog.table
    assert prog.table is t  # built once
    for i, s in enumerate(prog.segments):
        assert (t.sx[i], t.sy[i], t.ex[i], t.ey[i]) == (*s.start, *s.end)
        assert t.length[i] == s.length and t.feed_m_s[i] == s.feed_m_s and t.arc[i] == isinstance(s, Arc)
        if isinstance(s, Arc):
            assert (t.cx[i], t.cy[i], t.r[i], t.a0[i], t.sg[i], t.sweep[i]) == \
                (*s.center, s.radius, s.start_angle, s.direction_sign, s.sweep)
        else:
            assert (t.dx[i], t.dy[i]) == tuple(s.direction) and t.rapid[i] == s.rapid
    s_each = linspace_16(t.length)
    for i, s in enumerate(prog.segments):
        assert np.array_equal(s_each[i], np.linspace(0.0, s.length, 16))
    seg = np.repeat(np.arange(t.size), 16)
    got = points_at(t, seg, s_each.ravel())
    want = np.concatenate([s.point_at(np.linspace(0.0, s.length, 16)) for s in prog.segments])
    assert np.array_equal(got, want)
    assert outside_sign(t) == prog.outside_sign() == per_object_outside_sign(prog)


def test_outside_sign_of_both_turning_directions():
    ccw = Program((Arc((1.0, 0.0), (1.0, 0.0), (0.0, 0.0), True, 0.01, full_circle=True),))
    cw = Program((Arc((1.0, 0.0), (1.0, 0.0), (0.0, 0.0), False, 0.01, full_circle=True),))
    assert ccw.outside_sign() == 1.0 and cw.outside_sign() == -1.0


@pytest.mark.parametrize("scheme", SCHEMES)
@pytest.mark.parametrize("accel, settle_s", [(None, 0.0), (None, 0.004), (2.0, 0.003)])
def test_constant_feed_samples_are_path_steps_block_by_block(scheme, accel, settle_s):
    """Every sample as path_steps and point_at/arc_points give it for its
    block alone, the block's end on its last sample, the settle holds after a
    rapid that precedes a cut and at the end."""
    prog = random_program(11, n=30)  # zero-length lines too: one sample each, also with ramps
    ts = 1e-3
    it = Interpolator(prog, 1_000_000, scheme, accel_m_s2=accel, settle_s=settle_s)
    n_settle = int(math.ceil(settle_s / ts - 1e-9)) if settle_s > 0 else 0
    pts, seg, along = [np.asarray(prog.start)[None, :]], [np.zeros(1, np.int64)], [np.zeros(1)]
    s0 = 0.0
    segs = prog.segments
    for i, sg in enumerate(segs):
        s = path_steps(sg.length, sg.feed_m_s, ts, accel)
        p = arc_points(sg, s, scheme) if isinstance(sg, Arc) else sg.point_at(s)
        p[-1] = sg.end
        pts.append(p)
        seg.append(np.full(s.size, i))
        along.append(s0 + s)
        s0 += sg.length
        if n_settle and getattr(sg, "rapid", False) and i + 1 < len(segs) and not getattr(segs[i + 1], "rapid", False):
            pts.append(np.repeat(np.asarray(sg.end)[None, :], n_settle, 0))
            seg.append(np.full(n_settle, i))
            along.append(np.full(n_settle, s0))
    if n_settle:
        pts.append(np.repeat(np.asarray(segs[-1].end)[None, :], n_settle, 0))
        seg.append(np.full(n_settle, len(segs) - 1))
        along.append(np.full(n_settle, s0))
    assert np.array_equal(it.pos, np.concatenate(pts))
    assert np.array_equal(it.segment, np.concatenate(seg))
    assert np.array_equal(it.path_s, np.concatenate(along))
    assert it.n_program_samples == it.n_samples - n_settle


def test_plot_path_positions_are_the_foot_points_segment_by_segment():
    from cnc_analysis.metrics.contour import nearest_segment
    from cnc_analysis.presentation.plots import path_position, program_polyline

    prog = random_program(5, n=80)
    it = Interpolator(prog, 1_000_000)
    rng = np.random.default_rng(1)
    pts = it.pos + rng.normal(scale=2e-5, size=it.pos.shape)
    which, s = path_position(prog, pts, it.segment)
    assert np.array_equal(which, nearest_segment(prog, pts, it.segment, 2)[0])
    start = np.concatenate([[0.0], np.cumsum([g.length for g in prog.segments])])
    for i in np.unique(which[which >= 0]).tolist():
        g, idx = prog.segments[i], np.flatnonzero(which == i)
        q = pts[idx]
        if isinstance(g, Arc):
            ang = np.arctan2(q[:, 1] - g.center[1], q[:, 0] - g.center[0])
            sweep = abs(g.sweep)
            if abs(sweep - 2 * math.pi) < 1e-9:
                rel = g.direction_sign * (np.unwrap(ang) - g.start_angle)
                rel -= 2 * math.pi * np.round(rel[0] / (2 * math.pi))
            else:
                rel = (g.direction_sign * (ang - g.start_angle)) % (2 * math.pi)
                rel = np.where((rel > sweep) & (rel - sweep > 2 * math.pi - rel), 0.0, rel)
            want = np.clip(rel, 0.0, sweep) * g.radius
        else:
            d = g.direction
            want = np.clip((q[:, 0] - g.start[0]) * d[0] + (q[:, 1] - g.start[1]) * d[1], 0.0, g.length)
        assert np.array_equal(s[idx], start[i] + want)
    poly = program_polyline(prog, 1e-4)
    parts = [np.full((1, 2), np.nan) if getattr(g, "rapid", False) else
             g.point_at(np.linspace(0.0, g.length, max(2, int(math.ceil(g.length / 1e-4)) + 1))) for g in prog.segments]
    assert np.array_equal(poly, np.concatenate(parts), equal_nan=True)


def test_corners_are_those_of_a_scan_of_every_sample_per_corner():
    """motion.corners finds each block's samples by one sort; a scan of all
    samples for every corner (the plain definition) gives the same list."""
    from cnc_analysis.metrics.motion import CORNER_MIN_DEG, Corner, corners
    from cnc_analysis.model.machine import load_machine
    from cnc_analysis.simulation.batch import simulate
    from cnc_interp.rs274.reader import parse_program

    text = "G21 G90 G0 X0 Y0\nG1 F3000 X10\nY10\nX0 Y2\nG2 X0 Y8 R3\nG1 X5 Y5\nX5.01 Y5.2\nG0 X20\nG1 X25 Y1\nM2\n"
    prog = parse_program(text)
    r = simulate(prog, load_machine("paper"), check_stability=False, ts_rule="fixed", ts_s=1e-3)
    planned = np.hypot(r.x.vel_cmd_m_s, r.y.vel_cmd_m_s)[:r.n_program_samples]
    n = planned.size
    cmd, act, segment = r.command_xy[:n], r.actual_xy[:n], r.segment[:n]
    want, segs = [], prog.segments
    for i in range(len(segs) - 1):
        a, b = segs[i], segs[i + 1]
        if getattr(a, "rapid", False) or getattr(b, "rapid", False) or a.length <= 0 or b.length <= 0:
            continue
        t1, t2 = a.tangent_at(np.array([a.length]))[0], b.tangent_at(np.array([0.0]))[0]
        turn = math.degrees(math.atan2(abs(t1[0] * t2[1] - t1[1] * t2[0]), float(t1 @ t2)))
        near = (segment == i) | (segment == i + 1)
        if turn < CORNER_MIN_DEG or not near.any():
            continue
        v = np.asarray(a.end)
        dc = np.hypot(*(cmd[near] - v).T)
        k = int(np.argmin(dc))
        want.append(Corner(int(b.line_no), i + 1, (float(v[0]), float(v[1])), turn, float(dc[k]),
                           float(np.min(np.hypot(*(act[near] - v).T))), float(planned[near][k])))
    got = corners(r, planned)
    assert len(want) >= 4 and got == want
