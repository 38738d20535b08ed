"""G5 (cubic), G5.1 (quadratic) and G5.2/G5.3 (NURBS) splines, as
LinuxCNC's interpreter reads them, cut as biarcs within :data:`SPLINE_TOL_MM`
(:mod:`cnc_interp.curves`, the DXF splines' fitter).

- ``G5 X Y I J P Q``: the cubic Bezier from the current point ``P0`` to
  ``P1 = (X, Y)`` with control points ``P0 + (I, J)`` and ``P1 + (P, Q)``.
  P and Q are required; I and J both or neither: without them
  ``(I, J) = -(P, Q)`` of the last G5, so the curve leaves along its end
  direction (LinuxCNC's documentation calls I and J required on the first
  G5 of a series; its interpreter takes (0, 0) there, and so does this one).
- ``G5.1 X Y I J``: the quadratic Bezier with control point ``P0 + (I, J)``
  (both I and J required, as rs274 requires them).
- ``G5.2 [P] [X Y] [L]`` ... ``X Y [P]`` ... ``G5.3``: a NURBS whose first
  control point is the current point (its weight: a ``G5.2 P`` without X Y),
  then each ``X Y P`` line a control point with its weight ``P > 0``; ``L``
  the order (LinuxCNC takes an L only above 3, else order 3); ``G5.3`` ends
  it: at least L control points, and the curve is cut then. LinuxCNC's knot
  vector (:func:`cnc_interp.curves.nurbs.linuxcnc_knots`).

Every spline needs the XY plane (G17), a feed, and cutter compensation off
(LinuxCNC refuses them with compensation); Z is refused (a spline moves X
and Y only). Coordinates are program coordinates in the current units; the
fitted lines and arcs are emitted as the interpreter's own canonical moves.
"""

from __future__ import annotations

import numpy as np

from cnc_interp.curves.fit import curve_edges
from cnc_interp.curves.nurbs import Nurbs, bezier

#: largest distance of the cut biarcs from the spline [mm]
SPLINE_TOL_MM = 1e-3


def _common(it, words, mtext, name):
    if it.plane != 170:
        raise it.err(f"{name} splines are in the XY plane only (G17)", mtext)
    if it.comp.active:
        raise it.err(f"cannot cut a {name} spline with cutter radius compensation on (LinuxCNC refuses it too)", mtext)
    if "z" in words:
        raise it.err(f"{name} with a Z word: splines move X and Y only", words["z"][1])
    for a in "kr":
        if a in words:
            raise it.err(f"{a.upper()} word with {name}", words[a][1])


def _cut(it, curve: Nurbs, end, z, name):
    """Emit ``curve`` as lines and arcs within :data:`SPLINE_TOL_MM`, ending at ``end``."""
    tol = SPLINE_TOL_MM / it.units
    first = len(it.segments)
    lo, hi = curve.u_range
    edges = curve_edges(curve.point, curve.derivative, curve.breaks, hi - lo, tol, name)
    if not edges:  # a spline of no length
        it.emit_line(False, end[0], end[1], z)
    for k, e in enumerate(edges):
        x, y = end if k == len(edges) - 1 else e.end
        st = dict(it._cut_state(), continues=len(it.segments) > first)  # one programmed move: no stop inside
        if e.center is not None:  # an arc (Edge.is_arc)
            it.emit_arc(e.sweep_rad > 0, x, y, z, e.center[0], e.center[1], 1, state=st)
        else:
            it.emit_line(False, x, y, z, state=st)
    it.splines.append((first, len(it.segments), len(curve.points)))


def g5(it, words, tgt, mtext):
    """G5 and G5.1 (module docstring); ``tgt`` the end point (program coordinates)."""
    m = it.motion
    name = "G5" if m == 50 else "G5.1"
    _common(it, words, mtext, name)
    it.check_feed(mtext)
    x0, y0 = it.pos[0], it.pos[1]
    x1, y1 = tgt[0], tgt[1]
    if m == 51:
        for a in "pq":
            if a in words:
                raise it.err(f"{a.upper()} word with G5.1 (only G5 takes P and Q)", words[a][1])
        if "i" not in words or "j" not in words:
            raise it.err("G5.1 needs both I and J (the control point's offset from the start)", mtext)
        i, j = words["i"][0], words["j"][0]
        curve = bezier([(x0, y0), (x0 + i, y0 + j), (x1, y1)])
    else:
        if "p" not in words or "q" not in words:
            raise it.err("G5 needs both P and Q (the second control point's offset from the end)", mtext)
        if ("i" in words) != ("j" in words):
            raise it.err("G5 needs both I and J, or neither", (words.get("i") or words["j"])[1])
        # without I and J: minus the last G5's P and Q (0, 0 before any), as LinuxCNC's interpreter keeps them
        i, j = (words["i"][0], words["j"][0]) if "i" in words else getattr(it, "g5_follow", (0.0, 0.0))
        p, q = words["p"][0], words["q"][0]
        curve = bezier([(x0, y0), (x0 + i, y0 + j), (x1 + p, y1 + q), (x1, y1)])
    _cut(it, curve, (x1, y1), it.pos[2], name)
    if m == 50:
        it.g5_follow = (-words["p"][0], -words["q"][0])


def g52_point(it, words, tgt, mtext, axis: bool):
    """One G5.2 block or control-point line (``axis``: it has X and Y)."""
    _common(it, words, mtext, "G5.2")
    st = getattr(it, "nurbs", None)
    if axis and (("x" in words) != ("y" in words)):
        raise it.err("a NURBS control point needs both X and Y", mtext)
    if st is None:
        it.check_feed(mtext)
        w0 = words["p"][0] if (not axis and "p" in words) else 1.0
        if w0 <= 0:
            raise it.err("NURBS weight P must be > 0", words["p"][1])
        st = it.nurbs = {"pts": [(it.pos[0], it.pos[1])], "w": [w0], "order": 3, "line": it.line_no, "z": it.pos[2]}
        if not axis:
            _order(it, st, words)
            return
    elif not axis:
        if "p" in words:
            raise it.err("a NURBS weight P without X and Y is only for the first control point", words["p"][1])
        _order(it, st, words)
        return
    _order(it, st, words)
    if "p" not in words or words["p"][0] <= 0:
        raise it.err("every NURBS control point needs a weight P > 0", words["p"][1] if "p" in words else mtext)
    st["pts"].append((tgt[0], tgt[1]))
    st["w"].append(words["p"][0])


def _order(it, st, words):
    if "l" in words:
        L = words["l"][0]
        if L != round(L) or L < 1:
            raise it.err("NURBS order L must be a whole number", words["l"][1])
        if L > 3:  # LinuxCNC takes L only above 3 (its default order is 3)
            st["order"] = int(round(L))


def g53_close(it, mtext):
    """G5.3: cut the NURBS opened by G5.2."""
    st = getattr(it, "nurbs", None)
    if st is None:
        raise it.err("G5.3 without G5.2 first", mtext)
    it.nurbs = None
    k = st["order"]
    if len(st["pts"]) < k:
        raise it.err(
            f"a NURBS of order L = {k} needs at least {k} control points (G5.2 ... G5.3 gave "
            f"{len(st['pts'])}, the start point included)",
            mtext,
        )
    end = st["pts"][-1]
    curve = Nurbs(np.array(st["pts"]), np.array(st["w"]), k)
    _cut(it, curve, end, st["z"], "G5.2")


def check_open_at_end(it):
    """The program ended inside G5.2 ... G5.3."""
    st = getattr(it, "nurbs", None)
    if st is not None:
        raise it.err("G5.2 NURBS block without its G5.3 (the program ends inside it)", "G5.2", line_no=st["line"])
