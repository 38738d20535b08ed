"""Rational B-splines (NURBS) in the plane, as LinuxCNC's G5, G5.1 and
G5.2/G5.3 define them.

A curve of order ``k`` (degree ``k - 1``) with control points
``P_0 .. P_n`` and weights ``w_i`` is

    C(u) = sum_i N_i,k(u) w_i P_i / sum_i N_i,k(u) w_i,   u in [0, n - k + 2]

on LinuxCNC's knot vector (``nurbs_G5_knot_vector_creator``): ``n + k + 1``
knots, the first ``k`` equal to 0, then ``1, 2, ..`` up to ``n - k + 1``,
the last ``k`` equal to ``n - k + 2`` (clamped and uniform: the curve starts
at ``P_0`` and ends at ``P_n``). G5 is the cubic Bezier ``(P_0, P_0 + IJ,
P_1 + PQ, P_1)`` (order 4, four points), G5.1 the quadratic one ``(P_0,
P_0 + IJ, P_1)`` (order 3): the same curve with one knot span.

Evaluated by de Boor's algorithm on the homogeneous points ``(w x, w y, w)``
(vectorised over ``u``); the derivative from the derivative curve's
control points ``(k - 1) (Q_{i+1} - Q_i) / (t_{i+k} - t_{i+1})``.
"""

from __future__ import annotations

import numpy as np


def linuxcnc_knots(n_points: int, order: int) -> np.ndarray:
    """LinuxCNC's knot vector for ``n_points`` control points of ``order``."""
    n, k = n_points - 1, order
    return np.array([0.0 if i < k else float(i - k + 1) if i <= n else float(n - k + 2) for i in range(n + k + 1)])


def _de_boor(knots: np.ndarray, ctrl: np.ndarray, order: int, u: np.ndarray) -> np.ndarray:
    """Points of the (non-rational) B-spline with ``ctrl`` (m, d) at ``u``."""
    p = order - 1
    m = ctrl.shape[0]
    u = np.asarray(u, dtype=float)
    # the span: knots[s] <= u < knots[s+1], s in [p, m-1]; u at the end belongs to the last span
    s = np.clip(np.searchsorted(knots, u, side="right") - 1, p, m - 1)
    idx = s[:, None] - p + np.arange(p + 1)[None, :]  # (N, p+1) control points of each span
    d = ctrl[idx]  # (N, p+1, dim)
    for r in range(1, p + 1):
        for j in range(p, r - 1, -1):
            i = s - p + j
            lo, hi = knots[i], knots[i + p - r + 1]
            den = hi - lo
            a = np.where(den > 0, (u - lo) / np.where(den > 0, den, 1.0), 0.0)
            d[:, j] = (1.0 - a)[:, None] * d[:, j - 1] + a[:, None] * d[:, j]
    return d[:, p]


class Nurbs:
    """A planar NURBS (module docstring): ``points`` (m, 2), ``weights`` (m,),
    ``order`` k with 2 <= k <= m; ``knots`` LinuxCNC's unless given."""

    def __init__(self, points, weights=None, order: int = 3, knots=None):
        self.points = np.asarray(points, dtype=float).reshape(-1, 2)
        m = self.points.shape[0]
        self.weights = np.ones(m) if weights is None else np.asarray(weights, dtype=float).reshape(m)
        if not 2 <= order <= m:
            raise ValueError(f"a NURBS of order {order} needs at least {order} control points, got {m}")
        if np.any(self.weights <= 0):
            raise ValueError("NURBS weights must be > 0")
        self.order = int(order)
        self.knots = linuxcnc_knots(m, order) if knots is None else np.asarray(knots, dtype=float)
        self.hom = np.column_stack([self.points * self.weights[:, None], self.weights])
        p = self.order - 1
        if p >= 1:
            t = self.knots
            dk = (t[p + 1 : m + p] - t[1:m])[:, None]
            self.dhom = p * (self.hom[1:] - self.hom[:-1]) / np.where(dk > 0, dk, 1.0)
            self.dknots = t[1:-1]

    @property
    def u_range(self) -> tuple[float, float]:
        p = self.order - 1
        return float(self.knots[p]), float(self.knots[-p - 1])

    @property
    def breaks(self) -> list[float]:
        """The distinct knots over the range: the curve is smooth between them."""
        lo, hi = self.u_range
        return sorted({float(v) for v in self.knots if lo <= v <= hi})

    def point(self, u) -> np.ndarray:
        u = np.atleast_1d(np.asarray(u, dtype=float))
        h = _de_boor(self.knots, self.hom, self.order, u)
        return h[:, :2] / h[:, 2:3]

    def derivative(self, u: float) -> tuple[float, float]:
        """dC/du at ``u``: ``(A' - w' C) / w`` of the homogeneous curve."""
        lo, hi = self.u_range
        u = min(max(float(u), lo), hi)
        h = _de_boor(self.knots, self.hom, self.order, np.array([u]))[0]
        dh = _de_boor(self.dknots, self.dhom, self.order - 1, np.array([u]))[0]
        c = h[:2] / h[2]
        d = (dh[:2] - dh[2] * c) / h[2]
        return float(d[0]), float(d[1])


def bezier(points) -> Nurbs:
    """The Bezier curve of ``points`` (G5: four, G5.1: three)."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    return Nurbs(pts, None, order=pts.shape[0])
