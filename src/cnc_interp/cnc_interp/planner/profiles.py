"""Speed profiles along one piece: the trapezoid between two junction speeds.

A piece of length ``L`` entered at ``v0`` and left at ``v1`` (both reachable:
``|v1^2 - v0^2| <= 2 a L``) under the speed cap ``vc`` and the tangential
acceleration ``a``: accelerate at ``a`` to the peak ``vp``, cruise, brake at
``a`` to ``v1``::

    vp = min(vc, sqrt(a L + (v0^2 + v1^2) / 2))
    t1 = (vp - v0) / a,   d1 = (vp^2 - v0^2) / (2 a)
    t3 = (vp - v1) / a,   d3 = (vp^2 - v1^2) / (2 a)
    t2 = (L - d1 - d3) / vp

and ``s(t)`` piecewise quadratic, linear, quadratic. From rest to rest over a
long line (``L >= vc^2 / a``) this is the closed-form ``T = L / vc + vc / a``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Trapezoids:
    """One trapezoid per piece (arrays)."""

    v0: np.ndarray
    v1: np.ndarray
    vp: np.ndarray
    a: np.ndarray
    t1: np.ndarray
    t2: np.ndarray
    t3: np.ndarray
    d1: np.ndarray
    d2: np.ndarray

    @property
    def duration(self) -> np.ndarray:
        return self.t1 + self.t2 + self.t3

    @classmethod
    def of(cls, v0, v1, vc, a, length) -> Trapezoids:
        v0 = np.asarray(v0, dtype=float)
        v1 = np.asarray(v1, dtype=float)
        vp = np.minimum(vc, np.sqrt(a * length + 0.5 * (v0 * v0 + v1 * v1)))
        vp = np.maximum(vp, np.maximum(v0, v1))
        d1 = np.clip((vp * vp - v0 * v0) / (2 * a), 0.0, length)
        d3 = np.clip((vp * vp - v1 * v1) / (2 * a), 0.0, length - d1)
        d2 = np.maximum(length - d1 - d3, 0.0)
        with np.errstate(divide="ignore", invalid="ignore"):
            t2 = np.where(vp > 0, d2 / vp, 0.0)
        return cls(v0, v1, vp, a, (vp - v0) / a, t2, (vp - v1) / a, d1, d2)

    def at(self, p: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(s, v, a)`` at time ``t`` [s] after the start of pieces ``p``."""
        a, v0, vp = self.a[p], self.v0[p], self.vp[p]
        t1, t2 = self.t1[p], self.t2[p]
        tc = t - t1
        td = tc - t2
        s = np.where(
            t < t1,
            v0 * t + 0.5 * a * t * t,
            np.where(tc < t2, self.d1[p] + vp * tc, self.d1[p] + self.d2[p] + vp * td - 0.5 * a * td * td),
        )
        v = np.where(t < t1, v0 + a * t, np.where(tc < t2, vp, vp - a * td))
        acc = np.where(t < t1, a, np.where(tc < t2, 0.0, -a))
        return s, v, acc
