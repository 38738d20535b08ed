"""Checks of planned setpoints against the machine limits, shared by the
planner tests (shipped programs and LinuxCNC's samples)."""

from __future__ import annotations

import warnings

import numpy as np

from cnc_interp.interpolation.interpolators import Interpolator
from cnc_interp.planner import PlannerConfig
from cnc_interp.rs274.reader import parse_program, read_program

TS_NS = 500_000  # the planner tests' sample period: 0.5 ms


def program(path):
    """A G-code file as a Program, its warnings (feed defaults, ...) silenced."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return read_program(path)


def gcode(text):
    """G-code text as a Program, its warnings silenced."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return parse_program(text)


def interp(prog, mode, limits, ts_ns=TS_NS, **kw):
    """The interpolator on `prog` with the planner in `mode` under `limits`, no dwells."""
    return Interpolator(prog, ts_ns, planner=PlannerConfig(mode, limits, **kw), settle_s=0.0)


def fd(pos, ts, order):
    return np.diff(pos, order, axis=0) / ts ** order


def assert_within_limits(it, lim, jerk=False):
    """|v_i|, |a_i| (and |j_i|) by finite differences of the unquantised
    setpoints. The planned motion is C1 (C2 with jerk) between stops, so a
    k-th difference over Ts^k is a weighted mean of the k-th derivative and
    never exceeds its largest value: the bound holds to rounding."""
    p, ts = it.pos_unquantised, it.ts_s
    tol = 1 + 1e-6
    assert np.all(np.abs(fd(p, ts, 1)) <= np.asarray(lim.vmax_m_s) * tol + 1e-12)
    assert np.all(np.abs(fd(p, ts, 2)) <= np.asarray(lim.amax_m_s2) * tol + 1e-6)
    if jerk:
        assert np.all(np.abs(fd(p, ts, 3)) <= np.asarray(lim.jmax_m_s3) * tol + 1e-3)


def distance_to_program(prog, pts):
    """Distance of each point to the nearest programmed segment."""
    d = np.full(len(pts), np.inf)
    for sg in prog.segments:
        d = np.minimum(d, np.abs(sg.distance(pts)))
    return d


def distance_to_own_block(prog, it):
    """Distance of each sample to the programmed segment it belongs to
    (``it.segment``): at least the distance to the programmed path, and
    linear in the samples (each blend half belongs to the block it rounds)."""
    d = np.empty(it.n_samples)
    seg = it.segment
    order = np.argsort(seg, kind="stable")
    bounds = np.flatnonzero(np.diff(seg[order])) + 1
    for grp in np.split(order, bounds):
        d[grp] = np.abs(prog.segments[int(seg[grp[0]])].distance(it.pos_unquantised[grp]))
    return d


def assert_exact_stops(prog, it):
    """Every programmed move ends on its target at rest; the biarcs of one
    spline or spiral (``continues`` after the first) are one move, with no
    stop between them."""
    segs = prog.segments
    cont = np.array([bool(getattr(s, "continues", False)) for s in segs])
    move = np.cumsum(~cont) - 1  # the programmed move of each segment
    last = {m: i for i, m in enumerate(move.tolist())}  # its last segment
    nonzero = {int(move[i]) for i, s in enumerate(segs) if s.length > 1e-12}
    mid = move[it.segment]
    ends = np.flatnonzero(np.diff(mid) != 0)  # last sample of each move
    assert ends.size == len(nonzero) - 1
    for k in ends:
        assert tuple(it.pos_unquantised[k]) == segs[last[int(mid[k])]].end
        assert it.planned_speed_m_s[k] == 0.0
    assert tuple(it.pos_unquantised[-1]) == segs[-1].end


def block_tolerance(prog, it, p_default, q_default=0.0):
    """Per sample, how far its block's planned path may leave it: the
    block's own G64 P (``path_tol_m``; 0 or None: ``p_default``) plus its
    G64 Q (``naive_tol_m``, the straightening moves vertices by at most Q)."""
    def tol(sg, name, default):
        v = getattr(sg, name, None)
        return float(v) if v else default

    per_block = np.array([tol(sg, "path_tol_m", p_default) + tol(sg, "naive_tol_m", q_default) for sg in prog.segments])
    return per_block[it.segment]
