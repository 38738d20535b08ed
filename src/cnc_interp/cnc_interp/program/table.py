"""A program's segments as numpy columns (one Python pass over the segment
objects, then array arithmetic), for the per-segment work that grows with
the program: the interpolator's samples, the outside sign, the contour
error's path table.

Every column is the value the segment object itself gives, computed with the
same floating-point operations in the same order, so whatever is built on
the columns equals the per-object evaluation bit for bit:

- ``length``: :attr:`Line.length` (``math.hypot``) / :attr:`Arc.length`
  (``|sweep| R``), taken from the objects;
- ``dx, dy``: :attr:`Line.direction`, ``(e - s) / hypot(e - s)`` (numpy's
  ``hypot``, as the property), ``(1, 0)`` for a zero-length line;
- arcs: centre, radius ``R``, start angle ``a0``, direction sign ``sg``
  (+1 counter-clockwise) and the signed sweep, as the :class:`Arc` holds them.

:func:`points_at` is :meth:`Line.point_at` / :meth:`Arc.point_at` for many
(segment, arc length) pairs at once: ``p = s0 + s d`` on a line and
``c + R (cos th, sin th)``, ``th = a0 + sg s / R``, on an arc.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

CHUNK = 1 << 15  # segments per pass of outside_sign


@dataclass(frozen=True, eq=False)
class SegmentTable:
    sx: np.ndarray  # (S,) start point [m]
    sy: np.ndarray
    ex: np.ndarray  # (S,) end point [m]
    ey: np.ndarray
    length: np.ndarray  # (S,) path length [m]
    feed_m_s: np.ndarray  # (S,) programmed feed [m/s]
    rapid: np.ndarray  # (S,) bool: a G0 move
    arc: np.ndarray  # (S,) bool: an arc (else a line)
    full: np.ndarray  # (S,) bool: an arc programmed as a full circle (Arc.full_circle)
    dx: np.ndarray  # (S,) line: unit direction (NaN on arcs)
    dy: np.ndarray
    cx: np.ndarray  # (S,) arc: centre [m] (NaN on lines)
    cy: np.ndarray
    r: np.ndarray  # (S,) arc: radius [m]
    a0: np.ndarray  # (S,) arc: start angle [rad]
    sg: np.ndarray  # (S,) arc: direction sign, +1 counter-clockwise
    sweep: np.ndarray  # (S,) arc: signed sweep [rad]

    @property
    def size(self) -> int:
        return int(self.length.size)


def segment_table(segments) -> SegmentTable:
    """The columns of ``segments`` (Line and Arc objects, in order)."""
    n = len(segments)
    pts = np.empty((n, 4))
    length = np.empty(n)
    feed = np.empty(n)
    rapid = np.zeros(n, bool)
    arc = np.zeros(n, bool)
    full = np.zeros(n, bool)
    arc_rows = []
    arc_vals = []
    for i, s in enumerate(segments):
        pts[i] = (*s.start, *s.end)
        length[i] = s.length
        feed[i] = s.feed_m_s
        if getattr(s, "center", None) is not None:  # an Arc (this module is below geometry: no import)
            arc_rows.append(i)
            arc_vals.append((*s.center, s.radius, s.start_angle, s.direction_sign, s.sweep, s.full_circle))
        else:
            rapid[i] = s.rapid
    sx, sy, ex, ey = (np.ascontiguousarray(pts[:, j]) for j in range(4))
    cols = {k: np.full(n, np.nan) for k in ("cx", "cy", "r", "a0", "sg", "sweep")}
    if arc_rows:
        rows = np.asarray(arc_rows, dtype=np.int64)
        v = np.asarray(arc_vals, dtype=float)
        arc[rows] = True
        full[rows] = v[:, 6] != 0.0
        for j, k in enumerate(("cx", "cy", "r", "a0", "sg", "sweep")):
            cols[k][rows] = v[:, j]
    # Line.direction: d = end - start, d / hypot(d) (numpy's hypot, elementwise as on the pair), (1, 0) if 0
    ddx, ddy = ex - sx, ey - sy
    nrm = np.hypot(ddx, ddy)
    pos = nrm > 0
    with np.errstate(invalid="ignore", divide="ignore"):
        dx = np.where(pos, ddx / nrm, 1.0)
        dy = np.where(pos, ddy / nrm, 0.0)
    dx[arc] = np.nan
    dy[arc] = np.nan
    return SegmentTable(
        sx=sx, sy=sy, ex=ex, ey=ey, length=length, feed_m_s=feed, rapid=rapid, arc=arc, full=full, dx=dx, dy=dy, **cols
    )


def points_at(t: SegmentTable, seg: np.ndarray, s: np.ndarray) -> np.ndarray:
    """``(m, 2)``: the point at arc length ``s[j]`` [m] of segment ``seg[j]``
    (:meth:`Line.point_at`, :meth:`Arc.point_at`, elementwise the same)."""
    seg = np.asarray(seg, dtype=np.int64)
    s = np.asarray(s, dtype=float)
    out = np.empty((s.size, 2))
    a = t.arc[seg]
    li = ~a
    if li.any():
        i, sl = seg[li], s[li]
        out[li, 0] = t.sx[i] + sl * t.dx[i]
        out[li, 1] = t.sy[i] + sl * t.dy[i]
    if a.any():
        i, sa = seg[a], s[a]
        th = t.a0[i] + t.sg[i] * sa / t.r[i]
        out[a, 0] = t.cx[i] + t.r[i] * np.cos(th)
        out[a, 1] = t.cy[i] + t.r[i] * np.sin(th)
    return out


def linspace_16(length: np.ndarray) -> np.ndarray:
    """``(S, 16)``: ``np.linspace(0, L, 16)`` for each length ``L``, value for
    value (step ``L / 15``; numpy's own form ``j / 15 L`` where the step
    underflows to 0; the last one ``L``)."""
    L = np.asarray(length, dtype=float)[:, None]
    j = np.arange(16, dtype=float)[None, :]
    step = L / 15
    y = np.where(step == 0, (j / 15) * L, j * step) + 0.0
    y[:, -1] = L[:, 0]
    return y


def outside_sign(t: SegmentTable) -> float:
    """:meth:`cnc_interp.program.geometry.Program.outside_sign` on the columns: the
    signed area of the cutting moves, each sampled at 16 points
    (``linspace(0, L, 16)``); +1 if it is >= 0, else -1."""
    cut = np.flatnonzero(~t.rapid)
    if cut.size == 0:
        return 1.0
    p = np.empty((16 * cut.size, 2))
    for c0 in range(0, cut.size, CHUNK):  # the points in chunks: the temporaries stay small
        c = cut[c0 : c0 + CHUNK]
        p[16 * c0 : 16 * (c0 + c.size)] = points_at(t, np.repeat(c, 16), linspace_16(t.length[c]).ravel())
    area = 0.5 * np.sum(p[:-1, 0] * p[1:, 1] - p[1:, 0] * p[:-1, 1])
    area += 0.5 * (p[-1, 0] * p[0, 1] - p[0, 0] * p[-1, 1])
    return 1.0 if area >= 0 else -1.0
