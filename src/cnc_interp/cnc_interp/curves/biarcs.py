"""Biarc approximation of smooth curves (ellipses, splines) within a tolerance.

A biarc is two circular arcs joined tangentially: it leaves ``P0`` along the
unit tangent ``T0`` and arrives at ``P1`` along ``T1``, so consecutive biarcs
join with a continuous tangent, as the curve does. With equal tangent legs
``d`` (the joint ``J`` is the midpoint of ``P0 + d T0`` and ``P1 - d T1``),
``|P1 - d T1 - P0 - d T0| = 2 d`` gives, with ``v = P1 - P0`` and
``t = T0 + T1``,

    2 (T0 . T1 - 1) d^2 - 2 (v . t) d + v . v = 0
    d = v . v / (v . t + sqrt((v . t)^2 - 2 (T0 . T1 - 1) v . v))

(the positive root, written without cancellation; for ``T0 = T1`` it is
``v . v / (2 v . t)``). Each arc then follows from its start point, start
tangent and end point (:func:`cnc_interp.curves.edges.arc_from_tangent`).

The fit is adaptive: a parameter interval is accepted when the curve's own
points (``n_check`` of them inside the interval) lie within ``tol`` of the
biarc, otherwise it is halved. The error is measured from the curve to the
biarc; since both share end points and end tangents and each arc turns by
at most ``max_turn_rad``, the biarc cannot stray from the curve between the
checked points by more than the next bisection level would find.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from cnc_interp.curves.edges import Edge, arc_from_tangent

#: deepest bisection of one curve piece (2^-24 of its parameter range)
MAX_DEPTH = 24


def _unit(v) -> tuple[float, float] | None:
    n = math.hypot(v[0], v[1])
    return None if n == 0.0 else (v[0] / n, v[1] / n)


def biarc(p0, t0, p1, t1, ref: str = "") -> list[Edge] | None:
    """The equal-leg biarc from ``(p0, t0)`` to ``(p1, t1)`` (module doc), or
    None when it does not exist (the tangents point away from each other)."""
    v = (p1[0] - p0[0], p1[1] - p0[1])
    vv = v[0] * v[0] + v[1] * v[1]
    if vv == 0.0:
        return None
    t = (t0[0] + t1[0], t0[1] + t1[1])
    vt = v[0] * t[0] + v[1] * t[1]
    a = 2.0 * (t0[0] * t1[0] + t0[1] * t1[1] - 1.0)
    den = vt + math.sqrt(max(vt * vt - a * vv, 0.0))
    if den <= 1e-12 * math.sqrt(vv):
        return None
    d = vv / den
    j = (0.5 * (p0[0] + d * t0[0] + p1[0] - d * t1[0]), 0.5 * (p0[1] + d * t0[1] + p1[1] - d * t1[1]))
    if math.hypot(j[0] - p0[0], j[1] - p0[1]) == 0.0 or math.hypot(p1[0] - j[0], p1[1] - j[1]) == 0.0:
        return [arc_from_tangent(p0, t0, p1, ref)]
    e1 = arc_from_tangent(p0, t0, j, ref)
    e2 = arc_from_tangent(j, e1.tangent(1.0), p1, ref)
    return [e1, e2]


def fit_biarcs(
    point: Callable[[np.ndarray], np.ndarray],
    tangent: Callable[[float], tuple[float, float]],
    breaks: list[float],
    tol: float,
    ref: str = "",
    n_check: int = 16,
    max_turn_rad: float = 0.5 * math.pi,
) -> list[Edge]:
    """Biarcs through ``point(t)`` for ``t`` over ``breaks`` (ascending; the
    curve is smooth between consecutive breaks), each piece within ``tol``
    [the curve's length unit] of the curve's own points.

    ``point(ts)`` gives an (N, 2) array; ``tangent(t, side)`` the unit
    tangent (direction of increasing t) just after (``side = +1``) or just
    before (``-1``) ``t``, so that a kink at a break is respected.
    """
    out: list[Edge] = []
    for ta, tb in zip(breaks[:-1], breaks[1:]):
        if tb > ta:
            _fit(point, tangent, ta, tb, tol, ref, n_check, max_turn_rad, 0, out, tb - ta)
    return out


def _fit(point, tangent, ta, tb, tol, ref, n_check, max_turn, depth, out, span):
    pa, pb = point(np.array([ta, tb]))
    ta_dir = tangent(ta, +1)
    tb_dir = tangent(tb, -1)
    arcs = None
    if ta_dir is not None and tb_dir is not None:
        arcs = biarc(tuple(pa), ta_dir, tuple(pb), tb_dir, ref)
    ok = False
    if arcs is not None and all(abs(e.sweep_rad) <= max_turn for e in arcs):
        ts = np.linspace(ta, tb, n_check + 2)[1:-1]
        q = point(ts)
        err = np.min(np.stack([e.distance(q) for e in arcs]), axis=0)
        ok = float(np.max(err)) <= tol
    if ok or depth >= MAX_DEPTH:
        if not ok:
            # pathological piece (cusp): a chord, whose error the caller's check reports
            arcs = [Edge(tuple(pa), tuple(pb), None, 0.0, ref)]
        for e in arcs:
            if e.length > 0.0:
                out.append(e)
        return
    tm = 0.5 * (ta + tb)
    _fit(point, tangent, ta, tm, tol, ref, n_check, max_turn, depth + 1, out, span)
    _fit(point, tangent, tm, tb, tol, ref, n_check, max_turn, depth + 1, out, span)


def tangent_from_derivative(deriv: Callable[[float], tuple[float, float]], span: float):
    """A ``tangent(t, side)`` for :func:`fit_biarcs` from the first
    derivative: the derivative at ``t`` itself where the curve is smooth;
    at a kink (the derivative just on ``side`` (+1 after, -1 before) points
    elsewhere) the one-sided direction; where the derivative vanishes (a
    cusp or a repeated control point) the direction just on ``side``."""

    def tangent(t: float, side: int):
        here = _unit(deriv(t))
        for h in (1e-9, 1e-7, 1e-5, 1e-3):
            near = _unit(deriv(t + side * h * span))
            if near is not None:
                break
        if here is None:
            return near
        if near is None or here[0] * near[0] + here[1] * near[1] > 1.0 - 1e-6:
            return here
        return near

    return tangent
