"""The fastest legal traversal of a planned path, by toppra (the reference
the planner is measured against in the tests and bench/planner.py).

toppra (time-optimal path parametrisation by reachability analysis) takes
a geometric path ``q(s)`` and bounds on the joint velocities and
accelerations, ``|q_i'(s) sd| <= vmax_i`` and
``|q_i'(s) sdd + q_i''(s) sd^2| <= amax_i``, and returns the minimum-time
``s(t)``. Here ``q`` is the planned (blended) path by arc length, ``q'`` its
unit tangent, ``q''`` its curvature vector; the programmed feed F enters as
the varying joint bound ``min(vmax_i, F |t_i|)`` (which is ``sd <= F``). The
path is split at the plan's stops (corners it does not blend, cut/rapid
changes); each run starts and ends at rest, as in the plan.
"""

from __future__ import annotations

import math

import numpy as np


def _path_class():
    from toppra.interpolator import AbstractGeometricPath  # lazy: toppra loads only when this is used

    class PiecesPath(AbstractGeometricPath):
        """Pieces ``lo..hi`` of a :class:`~.blend.Pieces` as one path by arc length."""

        def __init__(self, pieces, lo: int, hi: int):
            self.pc = pieces
            self.idx = np.arange(lo, hi + 1)
            self.cum = np.concatenate([[0.0], np.cumsum(pieces.length[lo : hi + 1])])

        def locate(self, s):
            s = np.atleast_1d(np.asarray(s, dtype=float))
            k = np.clip(np.searchsorted(self.cum, s, side="right") - 1, 0, self.idx.size - 1)
            return self.idx[k], np.clip(s - self.cum[k], 0.0, self.pc.length[self.idx[k]])

        def __call__(self, ss, order=0):
            scalar = np.ndim(ss) == 0
            p, s = self.locate(ss)
            f = (self.pc.point_at, self.pc.tangent_at, self.pc.curvature_at)[order]
            out = f(p, s)
            return out[0] if scalar else out

        @property
        def dof(self):
            return 2  # x and y

        @property
        def path_interval(self):
            return np.array([0.0, self.cum[-1]])

    return PiecesPath


MIN_GAP_M = 1e-8  # the closest two grid points inside a run (its ends are refined further)
TINY_RUN_M = 1e-6  # a line run shorter than this takes the closed form instead of toppra


def _gridpoints(cum: np.ndarray, step_m: float, min_points: int, ramp_m: float) -> np.ndarray:
    """toppra's grid over a run whose pieces end at ``cum``: ``step_m`` apart
    and at least ``min_points`` per piece, plus points at ``step 2^-k``
    from both ends of the run down to a quarter of ``ramp_m`` (the shortest
    ramp from rest to the run's speed, ``v^2 / (2 a)``; not below 2 nm,
    where toppra's LP solver loses feasibility). toppra takes the
    acceleration constant between grid points, so over a first interval
    ``s1`` longer than the ramp it spends ``s1/F - F/(2 a)`` too long: on a
    slow cut (F12: a ramp of 10 nm) a uniform grid of 0.2 mm would add
    ``step/F`` = 1 s at each stop."""
    L = np.diff(cum)
    m = np.maximum(min_points, np.ceil(L / step_m)).astype(np.int64)
    k = np.repeat(np.arange(L.size), m)
    j = np.arange(m.sum()) - np.repeat(np.cumsum(m) - m, m) + 1
    pts = cum[k] + L[k] * (j / m[k])
    pts[np.cumsum(m) - 1] = cum[1:]  # each piece's end exactly on its boundary
    # pieces far shorter than a nanometre (the blends of nearly tangent kinks) get no points of their own:
    # toppra's LP loses feasibility on such intervals, and their curvature acts over nothing
    pts = pts[np.concatenate([[True], np.diff(pts) >= MIN_GAP_M])]
    total = cum[-1]
    first = min(step_m, 0.5 * L[0], 0.5 * L[-1])
    fine = first * 0.5 ** np.arange(0, 60)
    fine = fine[fine >= min(1e-7, max(2e-9, 0.25 * ramp_m))]
    gp = np.unique(np.concatenate([[0.0], pts, fine, total - fine]))
    gp = gp[(gp >= 0.0) & (gp <= total)]
    keep = np.concatenate([[True], np.diff(gp) > 1e-12 * max(total, 1e-3)])
    gp = gp[keep]
    gp[-1] = total
    return gp


def toppra_time_s(plan, step_m: float = 2e-4, min_points: int = 20) -> float:
    """The time-optimal cycle time [s] of ``plan``'s path under its limits
    (the sum over its runs between stops). Grid: ``step_m`` apart, at least
    ``min_points`` per piece (the time converges from above as it shrinks;
    :func:`_gridpoints`)."""
    import toppra.algorithm as algo  # lazy: toppra loads only when this is used
    import toppra.constraint as constraint  # lazy: toppra loads only when this is used

    PiecesPath = _path_class()
    lim = plan.config.limits
    pc = plan.pieces
    feed = np.where(pc.rapid, lim.rapid_m_s, pc.feed)
    vmax = np.asarray(lim.vmax_m_s)
    acc = constraint.JointAccelerationConstraint(np.asarray(lim.amax_m_s2))
    total = 0.0
    for lo, hi in plan.runs():
        if hi == lo and not pc.is_arc[lo] and pc.length[lo] < TINY_RUN_M:
            # a line between two stops shorter than toppra's LP resolves (LinuxCNC's plasmatest.ngc has
            # one of 1.8 nm): its optimum is the triangle from rest to rest, 2 sqrt(L / a)
            total += 2.0 * math.sqrt(pc.length[lo] / float(lim.a_along(pc.u[lo : lo + 1])[0]))
            continue
        path = PiecesPath(pc, lo, hi)

        def vlim(s, path=path):
            p, loc = path.locate(s)
            t = np.abs(pc.tangent_at(p, loc)[0])
            up = np.maximum(np.minimum(vmax, feed[p[0]] * t), 1e-12)
            return np.column_stack([-up, up])

        vel = constraint.JointVelocityConstraintVarying(vlim)
        v_lo = float(np.min(np.minimum(feed[lo : hi + 1], lim.v_iso_m_s)))
        gp = _gridpoints(path.cum, step_m, min_points, v_lo * v_lo / (2.0 * max(lim.amax_m_s2)))
        inst = algo.TOPPRA([vel, acc], path, gridpoints=gp, parametrizer="ParametrizeConstAccel")
        traj = inst.compute_trajectory(0.0, 0.0)
        if traj is None or not math.isfinite(traj.duration):
            raise RuntimeError(f"toppra found no parametrisation of pieces {lo}..{hi}")
        total += float(traj.duration)
    return total
