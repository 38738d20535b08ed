"""The programmed path as arrays, for a contour error that costs
O(samples + segments) instead of O(samples x segments).

Each segment i of a program occupies ``[s0_i, s1_i]`` of path length (the
cumulative lengths, non-decreasing in i). The contour error of a sample
commanded at path position ``s`` on segment ``h`` looks at the segments
within the servo lag of it, ``s0_i <= s + lag/4`` and ``s1_i >= s - lag``
(:func:`cnc_analysis.metrics.contour.contour_error`), plus ``h`` itself.
Because both bounds are monotone in i, those segments are one index range
``[b, a)`` found by two binary searches (``a`` = first i with ``s0_i > s +
lag/4``, ``b`` = first i with ``s1_i >= s - lag``), and the whole run is a
list of (sample, segment) pairs evaluated in one vectorised pass: the cost
is the number of pairs, N times the few segments within the lag, plus
O(S) once per program for these arrays (kept while the program lives).

The distances are the segments' own formulas (:meth:`Line.distance`,
:meth:`Arc.distance`) written elementwise with the same floating-point
operations in the same order, so every value equals the per-segment
evaluation bit for bit, and of several segments at the same smallest
distance the first in program order wins, as before.
"""

from __future__ import annotations

import math
import weakref
from dataclasses import dataclass

import numpy as np

from cnc_interp.program.geometry import Program

_TABLES: dict[int, tuple] = {}
CHUNK = 1 << 16  # samples per vectorised pass (bounds the pair arrays)
PAIR_CHUNK = 1 << 18  # (sample, segment) pairs per pass: about 30 MB of pair arrays


@dataclass(frozen=True)
class PathTable:
    cut: np.ndarray  # (S,) bool: a cutting segment (not a rapid)
    s0: np.ndarray  # (S,) path length at the segment's start [m]
    s1: np.ndarray  # (S,) ... at its end [m]
    arc: np.ndarray  # (S,) bool: an arc (else a line)
    full: np.ndarray  # (S,) bool: a full circle (radial distance only)
    sx: np.ndarray  # start point [m]
    sy: np.ndarray
    ex: np.ndarray  # end point [m]
    ey: np.ndarray
    dx: np.ndarray  # line: unit direction
    dy: np.ndarray
    length: np.ndarray  # line: length [m]
    cx: np.ndarray  # arc: centre [m], radius [m], start angle [rad], direction sign, |sweep| [rad]
    cy: np.ndarray
    r: np.ndarray
    a0: np.ndarray
    ds: np.ndarray
    sweep: np.ndarray
    factor: np.ndarray  # (S,) sign that turns the segment's distance into "+ outside the part"
    s0_sorted: np.ndarray  # s0 made non-decreasing (it can step back by an ulp after a zero-length segment)


def path_table(program: Program) -> PathTable:
    """The table of ``program`` (built once, kept while the program lives)."""
    key = id(program)
    hit = _TABLES.get(key)
    if hit is not None and hit[0]() is program:
        return hit[1]
    t = _build(program)

    def forget(_ref, k=key) -> None:  # the program is gone: so is its table
        _TABLES.pop(k, None)

    _TABLES[key] = (weakref.ref(program, forget), t)
    return t


def _build(program: Program) -> PathTable:
    """The contour error's view of the program's columns (:attr:`Program.table`):
    the same values the segment objects give (``full``: a full circle, or an
    arc whose sweep is 2 pi within 1e-12, as :meth:`Arc.distance` decides)."""
    g = program.table
    out_sign = program.outside_sign()
    arc = g.arc
    line = ~arc
    nan = np.full(g.size, np.nan)
    full = arc & (g.full | (np.abs(np.abs(g.sweep) - 2 * math.pi) < 1e-12))
    factor = np.where(arc, out_sign * g.sg, out_sign)
    s1 = np.cumsum(g.length)
    s0 = s1 - g.length
    return PathTable(
        cut=~g.rapid,
        s0=s0,
        s1=s1,
        arc=arc,
        full=full,
        sx=g.sx,
        sy=g.sy,
        ex=g.ex,
        ey=g.ey,
        dx=g.dx,
        dy=g.dy,
        length=np.where(line, g.length, nan),
        cx=g.cx,
        cy=g.cy,
        r=g.r,
        a0=g.a0,
        ds=g.sg,
        sweep=np.abs(g.sweep),
        factor=factor,
        s0_sorted=np.maximum.accumulate(s0),
    )


def pair_distances(t: PathTable, pts: np.ndarray, pj: np.ndarray, pi: np.ndarray) -> np.ndarray:
    """Signed distance ("+ outside") of point ``pts[pj]`` to segment ``pi``, per pair."""
    px, py = pts[pj, 0], pts[pj, 1]
    d = np.empty(pj.size)
    li = ~t.arc[pi]
    if li.any():
        i, x, y = pi[li], px[li], py[li]
        rel0, rel1 = x - t.sx[i], y - t.sy[i]
        dx, dy, L = t.dx[i], t.dy[i], t.length[i]
        along = rel0 * dx + rel1 * dy
        perp = rel0 * dy - rel1 * dx
        over = np.where(along < 0, along, np.where(along > L, along - L, 0.0))
        sign = np.where(perp >= 0, 1.0, -1.0)
        d[li] = np.where(over == 0.0, perp, sign * np.hypot(perp, over))
    ai = ~li
    if ai.any():
        i, x, y = pi[ai], px[ai], py[ai]
        radial = np.hypot(x - t.cx[i], y - t.cy[i]) - t.r[i]
        ang = np.arctan2(y - t.cy[i], x - t.cx[i])
        rel = ((ang - t.a0[i]) * t.ds[i]) % (2 * math.pi)
        inside = t.full[i] | (rel <= t.sweep[i])
        d0 = np.hypot(x - t.sx[i], y - t.sy[i])
        d1 = np.hypot(x - t.ex[i], y - t.ey[i])
        sign = np.where(radial >= 0, 1.0, -1.0)
        d[ai] = np.where(inside, radial, sign * np.minimum(d0, d1))
    return d * t.factor[pi]


def nearest(
    t: PathTable, pts: np.ndarray, lo: np.ndarray, hi: np.ndarray, hint: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """``(which, e)``: per sample j, the nearest cutting segment among
    ``[lo_j, hi_j)`` and ``hint_j`` (the first in program order on a tie) and
    the signed distance to it; -1 and NaN where the sample's own segment is a
    rapid or there is no candidate."""
    n = pts.shape[0]
    val = np.full(n, np.nan)
    which = np.full(n, -1, dtype=np.int64)
    S = t.cut.size
    hint = np.asarray(hint, dtype=np.int64)
    a_all = np.clip(lo, 0, S)
    b_all = np.clip(hi, 0, S)
    on_all = t.cut[hint]
    cnt_all = np.where(on_all, np.maximum(b_all - a_all, 0), 0)
    tot_all = cnt_all + (on_all & ((hint < a_all) | (hint >= b_all)))  # the hint outside the range: one more pair
    # passes of at most CHUNK samples and PAIR_CHUNK pairs (a sample alone may have more): the pair arrays
    # stay bounded when many segments fall within the lag window (a fine polyline: 300 per sample)
    done = np.concatenate([[0], np.cumsum(tot_all)])
    bounds = [0]
    while bounds[-1] < n:
        c0 = bounds[-1]
        c1 = int(np.searchsorted(done, done[c0] + PAIR_CHUNK, side="right")) - 1
        bounds.append(min(n, c0 + CHUNK, max(c1, c0 + 1)))
    for c0, c1 in zip(bounds[:-1], bounds[1:]):
        h = hint[c0:c1]
        a = a_all[c0:c1]
        cnt = cnt_all[c0:c1]
        tot = tot_all[c0:c1]
        if not tot.any():
            continue
        pj = np.repeat(np.arange(c0, c1), tot)
        first = np.cumsum(tot) - tot
        off = np.arange(pj.size) - np.repeat(first, tot)
        pi = np.repeat(a, tot) + off
        extra = off == np.repeat(cnt, tot)  # the slot after the range: the hint
        pi[extra] = np.repeat(h, tot)[extra]
        keep = t.cut[pi]
        pj, pi = pj[keep], pi[keep]
        if pj.size == 0:
            continue
        d = pair_distances(t, pts, pj, pi)
        order = np.lexsort((pi, np.abs(d), pj))  # by sample, then |d| (NaN last), then program order
        pj, pi, d = pj[order], pi[order], d[order]
        head = np.ones(pj.size, bool)
        head[1:] = pj[1:] != pj[:-1]
        j, ij, dj = pj[head], pi[head], d[head]
        ok = np.isfinite(dj)
        val[j[ok]] = dj[ok]
        which[j[ok]] = ij[ok]
    return which, val


def progress_range(t: PathTable, path_s: np.ndarray, lag_m: float) -> tuple[np.ndarray, np.ndarray]:
    """``(b, a)``: the segments with ``s0 <= s + lag/4`` and ``s1 >= s - lag`` are ``b <= i < a``."""
    ps = np.asarray(path_s, dtype=float)
    a = np.searchsorted(t.s0_sorted, ps + 0.25 * lag_m, side="right")
    b = np.searchsorted(t.s1, ps - lag_m, side="left")
    return b, a
