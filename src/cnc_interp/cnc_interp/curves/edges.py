"""Drawing edges: the lines and circular arcs a DXF drawing is made of, in mm.

An :class:`Edge` is either a straight line (``center is None``) or a circular
arc about ``center`` with the signed sweep ``sweep_rad`` (positive
counter-clockwise; ``|sweep| = 2 pi`` with ``start == end`` is a full
circle). Every edge remembers the drawing entity it came from (``ref``, e.g.
``"LINE #1F (layer CUT)"``) so that messages can name it.

The arc geometry used throughout (radius ``r``, start angle ``a0``):

    point(u) = c + r (cos(a0 + u sweep), sin(a0 + u sweep)),   u in [0, 1]
    tangent(u) = sign(sweep) (-sin(a0 + u sweep), cos(a0 + u sweep))

and the signed area swept by the chord from the origin (for the contour's
orientation): a line adds ``(x0 y1 - x1 y0) / 2``, an arc adds the same over
its chord plus its circular segment ``r^2 (sweep - sin(sweep)) / 2``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

TWO_PI = 2.0 * math.pi
#: the most points :meth:`Edge.polyline` puts on one arc: 1 um of sag up to a radius of about 50 m;
#: a larger arc gets a larger sag at the same relative accuracy (a circle of R 1e12 mm took 8 GB and 88 s
#: of cnc-gcode, 7e7 points, for its containment polygon)
MAX_POLYLINE_POINTS = 20_000


@dataclass(frozen=True)
class Edge:
    """A line or circular arc from ``start`` to ``end`` [mm] (module doc)."""

    start: tuple[float, float]
    end: tuple[float, float]
    center: tuple[float, float] | None = None
    sweep_rad: float = 0.0
    ref: str = ""

    @property
    def is_arc(self) -> bool:
        return self.center is not None

    @property
    def is_full_circle(self) -> bool:
        return self.is_arc and abs(abs(self.sweep_rad) - TWO_PI) < 1e-12

    @property
    def arc_center(self) -> tuple[float, float]:
        """The centre of an arc [mm] (``center``, known not to be ``None``)."""
        assert self.center is not None, f"{self.ref or 'the edge'} is a line: it has no centre"
        return self.center

    @property
    def radius(self) -> float:
        c = self.arc_center
        return math.hypot(self.start[0] - c[0], self.start[1] - c[1])

    @property
    def start_angle(self) -> float:
        c = self.arc_center
        return math.atan2(self.start[1] - c[1], self.start[0] - c[0])

    @property
    def length(self) -> float:
        if self.is_arc:
            return abs(self.sweep_rad) * self.radius
        return math.hypot(self.end[0] - self.start[0], self.end[1] - self.start[1])

    def reversed(self) -> Edge:
        return Edge(self.end, self.start, self.center, -self.sweep_rad, self.ref)

    def point(self, u) -> np.ndarray:
        """Points at the fractions ``u`` (array) of the edge; shape (..., 2)."""
        u = np.asarray(u, dtype=float)
        if not self.is_arc:
            return np.asarray(self.start) + u[..., None] * np.subtract(self.end, self.start)
        a = self.start_angle + u * self.sweep_rad
        return np.asarray(self.center) + self.radius * np.stack([np.cos(a), np.sin(a)], axis=-1)

    def tangent(self, u: float) -> tuple[float, float]:
        """Unit tangent (direction of travel) at the fraction ``u``."""
        if not self.is_arc:
            d = (self.end[0] - self.start[0], self.end[1] - self.start[1])
            n = math.hypot(*d)
            return (d[0] / n, d[1] / n)
        a = self.start_angle + u * self.sweep_rad
        s = 1.0 if self.sweep_rad > 0 else -1.0
        return (-s * math.sin(a), s * math.cos(a))

    def split(self, u: float) -> tuple[Edge, Edge]:
        """The edge cut at the fraction ``u`` (0 < u < 1) into two."""
        x, y = self.point(u)
        p = (float(x), float(y))
        if not self.is_arc:
            return Edge(self.start, p, None, 0.0, self.ref), Edge(p, self.end, None, 0.0, self.ref)
        return (
            Edge(self.start, p, self.center, u * self.sweep_rad, self.ref),
            Edge(p, self.end, self.center, (1.0 - u) * self.sweep_rad, self.ref),
        )

    def area_term(self) -> float:
        """This edge's part of the signed area of a closed chain (module doc)."""
        (x0, y0), (x1, y1) = self.start, self.end
        a = 0.5 * (x0 * y1 - x1 * y0)
        if self.is_arc:
            r = self.radius
            a += 0.5 * r * r * (self.sweep_rad - math.sin(self.sweep_rad))
        return a

    def polyline(self, sag_mm: float = 1e-3) -> np.ndarray:
        """Points along the edge, start and end included; an arc's chords
        stay within ``sag_mm`` of it (steps ``2 acos(1 - sag / r)``, at most
        5 degrees, and at most :data:`MAX_POLYLINE_POINTS` points), for
        containment tests and pictures."""
        if not self.is_arc:
            return np.array([self.start, self.end], dtype=float)
        r = self.radius
        step = math.radians(5.0) if sag_mm >= r else min(math.radians(5.0), 2.0 * math.acos(1.0 - sag_mm / r))
        step = max(step, abs(self.sweep_rad) / (MAX_POLYLINE_POINTS - 1))
        n = max(2, min(MAX_POLYLINE_POINTS, int(math.ceil(abs(self.sweep_rad) / step)) + 1))
        pts = self.point(np.linspace(0.0, 1.0, n))
        pts[0], pts[-1] = self.start, self.end
        return pts

    def distance(self, pts) -> np.ndarray:
        """Unsigned distance [mm] of points (N, 2) to the edge itself."""
        p = np.atleast_2d(np.asarray(pts, dtype=float))
        if not self.is_arc:
            a, b = np.asarray(self.start), np.asarray(self.end)
            d = b - a
            L2 = float(d @ d)
            t = np.clip(((p - a) @ d) / L2, 0.0, 1.0) if L2 > 0 else np.zeros(len(p))
            return np.hypot(*(p - (a + t[:, None] * d)).T)
        c = np.asarray(self.center)
        radial = np.abs(np.hypot(p[:, 0] - c[0], p[:, 1] - c[1]) - self.radius)
        if self.is_full_circle:
            return radial
        ang = np.arctan2(p[:, 1] - c[1], p[:, 0] - c[0])
        s = 1.0 if self.sweep_rad > 0 else -1.0
        rel = ((ang - self.start_angle) * s) % TWO_PI
        inside = rel <= abs(self.sweep_rad)
        d0 = np.hypot(p[:, 0] - self.start[0], p[:, 1] - self.start[1])
        d1 = np.hypot(p[:, 0] - self.end[0], p[:, 1] - self.end[1])
        return np.where(inside, radial, np.minimum(d0, d1))


def arc_from_tangent(p, t, q, ref: str = "", straight_tol: float = 1e-12) -> Edge:
    """The arc (or line) leaving ``p`` along the unit tangent ``t`` and ending
    at ``q``: curvature ``k = 2 (t x w) / |w|^2`` with the chord ``w = q - p``,
    centre ``p + n / k`` (``n`` the left normal of ``t``), sweep
    ``2 atan2(t x w, t . w)``."""
    w = (q[0] - p[0], q[1] - p[1])
    cross = t[0] * w[1] - t[1] * w[0]
    dot = t[0] * w[0] + t[1] * w[1]
    ww = w[0] * w[0] + w[1] * w[1]
    if abs(cross) <= straight_tol * math.sqrt(ww) and dot > 0:
        return Edge(tuple(p), tuple(q), None, 0.0, ref)
    k = 2.0 * cross / ww
    c = (p[0] - t[1] / k, p[1] + t[0] / k)
    return Edge(tuple(p), tuple(q), c, 2.0 * math.atan2(cross, dot), ref)
