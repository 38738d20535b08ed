"""Kerf compensation: a closed contour of lines and arcs offset by ``d`` (half
the kerf width) towards the scrap, exactly (arcs stay arcs), as a CNC's
cutter compensation (G41/G42) does. Lengths in mm.

Each edge moves by ``d`` along its normal on the scrap side: a line is
shifted parallel, an arc keeps its centre and its radius becomes ``r + d``
where the scrap side is outside the arc (a CCW arc with the scrap on the
right, a CW arc with the scrap on the left) and ``r - d`` otherwise; an arc
whose radius would reach zero is refused (the kerf is wider than the
feature). Where two edges meet at a vertex ``P`` with tangents ``t1`` (in)
and ``t2`` (out):

- tangent continuous (``t1 x t2 = 0``, ``t1 . t2 > 0``): the offset edges
  meet at ``P + d n``;
- the corner opens on the scrap side (a left turn with the scrap on the
  right, or a right turn with it on the left): a round of radius ``d`` about
  ``P`` joins them, turning by ``atan2(t1 x t2, t1 . t2)``, as the beam goes
  round the corner;
- otherwise the offset edges overlap and are trimmed at their intersection
  nearest to the corner; an edge that the trimming would consume is refused
  (a feature narrower than the kerf).

The offset contour must still be simple and keep its nesting; shapely
checks that, and ``tests/interp/test_dxf.py`` compares the result with shapely's
own buffer of the contour.
"""

from __future__ import annotations

import math

from cnc_interp.curves.edges import TWO_PI, Edge


class OffsetError(ValueError):
    pass


def _normal(t, right: bool):
    return (t[1], -t[0]) if right else (-t[1], t[0])


def offset_edge(e: Edge, d: float, right: bool, src: str) -> Edge:
    """``e`` moved by ``d`` to its scrap side (module doc)."""
    if not e.is_arc:
        t = e.tangent(0.0)
        n = _normal(t, right)
        return Edge(
            (e.start[0] + d * n[0], e.start[1] + d * n[1]), (e.end[0] + d * n[0], e.end[1] + d * n[1]), None, 0.0, e.ref
        )
    outward = (e.sweep_rad > 0) == right
    r = e.radius
    r2 = r + d if outward else r - d
    if r2 <= 1e-6:
        raise OffsetError(f"{src}: {e.ref}: arc of radius {r:.4g} mm is tighter than half the kerf ({d:.4g} mm)")
    c = e.arc_center
    k = r2 / r
    s = (c[0] + k * (e.start[0] - c[0]), c[1] + k * (e.start[1] - c[1]))
    q = (c[0] + k * (e.end[0] - c[0]), c[1] + k * (e.end[1] - c[1]))
    if e.is_full_circle:
        q = s
    return Edge(s, q, c, e.sweep_rad, e.ref)


def _intersections(a: Edge, b: Edge):
    """Points where the full line/circle of ``a`` meets that of ``b``."""
    if not a.is_arc and not b.is_arc:
        p, r = a.start, (a.end[0] - a.start[0], a.end[1] - a.start[1])
        q, s = b.start, (b.end[0] - b.start[0], b.end[1] - b.start[1])
        den = r[0] * s[1] - r[1] * s[0]
        if abs(den) < 1e-15 * (math.hypot(*r) * math.hypot(*s)):
            return []
        u = ((q[0] - p[0]) * s[1] - (q[1] - p[1]) * s[0]) / den
        return [(p[0] + u * r[0], p[1] + u * r[1])]
    if a.is_arc and not b.is_arc:
        return _intersections(b, a)
    if not a.is_arc:  # line a, circle b
        p = a.start
        t = a.tangent(0.0)
        c, R = b.arc_center, b.radius
        f = (p[0] - c[0], p[1] - c[1])
        bb = f[0] * t[0] + f[1] * t[1]
        cc = f[0] * f[0] + f[1] * f[1] - R * R
        disc = bb * bb - cc
        if disc < 0:
            if disc > -1e-9 * R * R:
                disc = 0.0
            else:
                return []
        sq = math.sqrt(disc)
        return [(p[0] + u * t[0], p[1] + u * t[1]) for u in (-bb - sq, -bb + sq)]
    c1, r1, c2, r2 = a.arc_center, a.radius, b.arc_center, b.radius
    dx, dy = c2[0] - c1[0], c2[1] - c1[1]
    D = math.hypot(dx, dy)
    if D == 0.0:
        return []
    x = (D * D + r1 * r1 - r2 * r2) / (2 * D)
    h2 = r1 * r1 - x * x
    if h2 < 0:
        if h2 > -1e-9 * r1 * r1:
            h2 = 0.0
        else:
            return []
    h = math.sqrt(h2)
    mx, my = c1[0] + x * dx / D, c1[1] + x * dy / D
    return [(mx - h * dy / D, my + h * dx / D), (mx + h * dy / D, my - h * dx / D)]


def _retrim(e: Edge, p, q, src: str) -> Edge:
    """``e`` with new end points on its own line/circle; refused if the
    trimming consumed or reversed it."""
    if not e.is_arc:
        t = e.tangent(0.0)
        along = (q[0] - p[0]) * t[0] + (q[1] - p[1]) * t[1]
        if along <= 1e-9:
            raise OffsetError(f"{src}: {e.ref}: a feature here is narrower than the kerf")
        return Edge(tuple(p), tuple(q), None, 0.0, e.ref)
    c = e.arc_center
    a0 = math.atan2(p[1] - c[1], p[0] - c[0])
    a1 = math.atan2(q[1] - c[1], q[0] - c[0])
    sw = (a1 - a0) % TWO_PI if e.sweep_rad > 0 else -((a0 - a1) % TWO_PI)
    if abs(sw) > abs(e.sweep_rad) + 1e-9 or abs(sw) * e.radius <= 1e-9:
        raise OffsetError(f"{src}: {e.ref}: a feature here is narrower than the kerf")
    return Edge(tuple(p), tuple(q), c, sw, e.ref)


def offset_closed(edges: list[Edge], d: float, right: bool, src: str = "drawing") -> list[Edge]:
    """The closed chain ``edges`` offset by ``d`` [mm] to the right (or left)
    of travel (module doc)."""
    if len(edges) == 1 and edges[0].is_full_circle:
        return [offset_edge(edges[0], d, right, src)]
    off = [offset_edge(e, d, right, src) for e in edges]
    n = len(edges)
    starts: list = [None] * n
    ends: list = [None] * n
    rounds: list = [None] * n  # round after edge i
    for i in range(n):
        j = (i + 1) % n
        t1, t2 = edges[i].tangent(1.0), edges[j].tangent(0.0)
        cross = t1[0] * t2[1] - t1[1] * t2[0]
        dot = t1[0] * t2[0] + t1[1] * t2[1]
        a, b = off[i].end, off[j].start
        if abs(cross) < 1e-9 and dot > 0:
            m = (0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1]))
            ends[i], starts[j] = m, m
        elif (cross > 0) == right:
            P = edges[i].end
            ends[i], starts[j] = a, b
            rounds[i] = Edge(a, b, P, math.atan2(cross, dot), edges[i].ref)
        else:
            pts = _intersections(off[i], off[j])
            if not pts:
                raise OffsetError(
                    f"{src}: {edges[i].ref}: the kerf offset of this corner does not close "
                    f"(a feature narrower than the kerf)"
                )
            x = min(pts, key=lambda p: math.hypot(p[0] - a[0], p[1] - a[1]) + math.hypot(p[0] - b[0], p[1] - b[1]))
            ends[i], starts[j] = x, x
    out = []
    for i in range(n):
        out.append(_retrim(off[i], starts[i], ends[i], src))
        if rounds[i] is not None:
            out.append(rounds[i])
    return out
