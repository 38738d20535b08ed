"""LinuxCNC's spiral arcs: a G2/G3 whose end point is off the start circle
(within LinuxCNC's tolerance, ``arc_data_ijk``) moves with the radius
linear in the angle, from the start radius ``r0`` to the end radius ``r1``
over the whole sweep ``phi_total`` (full turns of P included):

    r(phi) = r0 + (r1 - r0) phi / phi_total,   p = c + r(phi) (cos, sin)(a0 +- phi)

The spiral is cut into biarcs within :data:`SPIRAL_TOL_M` by the curve
fitter the splines and DXF curves use (:mod:`cnc_interp.curves.fit`), so the
planner (speed limits on each arc's own radius), the interpolator and the
contour error follow the spiral itself to that tolerance, not a circle with a
radial step at its end.
"""

from __future__ import annotations

import math

import numpy as np

from cnc_interp.curves.fit import curve_edges
from cnc_interp.program.geometry import Arc, Line

#: largest distance of the cut biarcs from the spiral [m]
SPIRAL_TOL_M = 1e-6


def spiral_sweep(start, end, c, ccw: bool, turns: int) -> float:
    """The spiral's whole angle [rad] (> 0): the partial arc plus turns - 1 full turns."""
    a0 = math.atan2(start[1] - c[1], start[0] - c[0])
    a1 = math.atan2(end[1] - c[1], end[0] - c[0])
    part = (a1 - a0) % (2 * math.pi) if ccw else (a0 - a1) % (2 * math.pi)
    if part <= 1e-12:
        part = 2 * math.pi
    return part + 2 * math.pi * (max(int(turns), 1) - 1)


def emit_spiral(it, start, end, c, ccw: bool, turns: int, line_no: int, feed: float, state: dict):
    """Append the spiral from ``start`` to ``end`` about ``c`` (machine metres)."""

    r0 = math.hypot(start[0] - c[0], start[1] - c[1])
    r1 = math.hypot(end[0] - c[0], end[1] - c[1])
    a0 = math.atan2(start[1] - c[1], start[0] - c[0])
    total = spiral_sweep(start, end, c, ccw, turns)
    sg = 1.0 if ccw else -1.0
    dr = (r1 - r0) / total

    def point(t):
        t = np.asarray(t, dtype=float)
        phi = t * total
        r = r0 + dr * phi
        th = a0 + sg * phi
        return np.stack([c[0] + r * np.cos(th), c[1] + r * np.sin(th)], axis=-1)

    def deriv(t):
        phi = float(t) * total
        r, th = r0 + dr * phi, a0 + sg * phi
        return (
            total * (dr * math.cos(th) - sg * r * math.sin(th)),
            total * (dr * math.sin(th) + sg * r * math.cos(th)),
        )

    quarters = max(1, math.ceil(total / (0.5 * math.pi) - 1e-9))
    breaks = [k / quarters for k in range(quarters + 1)]
    first = len(it.segments)
    edges = curve_edges(point, deriv, breaks, 1.0, SPIRAL_TOL_M, "spiral")
    for k, e in enumerate(edges):
        p1 = end if k == len(edges) - 1 else e.end
        st = dict(state, continues=k > 0)  # one programmed move: no exact stop inside
        if e.center is not None:  # an arc (Edge.is_arc)
            it._append(Arc(e.start, p1, e.center, e.sweep_rad > 0, feed, line_no=line_no, **st))
        else:
            it._append(Line(e.start, p1, feed, line_no=line_no, **st))
    it.spirals.append((first, len(it.segments), tuple(c), bool(ccw), int(turns)))
