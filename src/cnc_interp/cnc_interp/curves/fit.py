"""One curve fitter for every smooth curve: biarcs within ``tol`` of the
curve's own points (:func:`cnc_interp.curves.biarcs.fit_biarcs`), tangents from
the curve's first derivative (one-sided at kinks and cusps)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from cnc_interp.curves.biarcs import fit_biarcs, tangent_from_derivative
from cnc_interp.curves.edges import Edge


def curve_edges(
    point: Callable[[np.ndarray], np.ndarray],
    deriv: Callable[[float], tuple[float, float]],
    breaks,
    span: float,
    tol: float,
    ref: str = "",
) -> list[Edge]:
    """Lines and arcs (:class:`~cnc_interp.curves.edges.Edge`) within ``tol`` of the
    curve ``point(t)`` for ``t`` over ``breaks`` (ascending; smooth between
    consecutive breaks); ``deriv(t)`` its first derivative; ``span`` the
    parameter range (for the one-sided tangent steps). Units: those of
    ``point`` and ``tol``."""
    pts = lambda ts: np.asarray(point(np.asarray(ts, dtype=float)), dtype=float)  # noqa: E731
    return fit_biarcs(pts, tangent_from_derivative(deriv, span), list(breaks), tol, ref)
