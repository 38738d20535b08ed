"""Jerk-limited rest-to-rest moves (G61 with jmax), computed by ruckig.

Each block is a one-dimensional time-optimal move along its own arc length
from rest to rest under ``vc``, ``a`` and ``j`` (ruckig's ``calculate``;
sampled with ``Trajectory.at_time``). A long move (``L`` beyond the distance
needed to reach ``vc``, with ``vc >= a^2 / j``) takes the closed form
``T = L / vc + vc / a + a / j``.

Jerk on a circle of radius ``R`` at speed ``v``, tangential acceleration
``a_t`` and tangential jerk ``j_t`` (T tangent, N normal)::

    J = (j_t - v^3 / R^2) T + (3 v a_t / R) N

so on arcs the planner takes ``j_t = jmax/2`` and keeps
``v^3/R^2 <= jmax/4`` and ``3 v a_t / R <= jmax/4``: ``|J| <= jmax``
(``jmax = min_i jmax_i``). On lines ``j_t = min_i jmax_i / |t_i|``.
"""

from __future__ import annotations

import numpy as np


def scurve_limits(pieces, vc, acc, limits):
    """Speed caps, accelerations and jerks of the pieces under ``jmax``."""
    j_line = limits.j_along(pieces.u)
    j_iso = limits.j_iso_m_s3
    R = np.where(pieces.is_arc, pieces.radius, 1.0)
    vc_arc = np.minimum(vc, np.cbrt(0.25 * j_iso * R * R))
    a_arc = np.minimum(acc, 0.25 * j_iso * R / (3.0 * vc_arc))
    arc = pieces.is_arc
    return (np.where(arc, vc_arc, vc), np.where(arc, a_arc, acc), np.where(arc, 0.5 * j_iso, j_line))


def _trajectory(length, v, a, j):
    from ruckig import InputParameter, Result, Ruckig, Trajectory  # lazy: ruckig loads only when this is used

    inp = InputParameter(1)
    inp.current_position = [0.0]
    inp.current_velocity = [0.0]
    inp.current_acceleration = [0.0]
    inp.target_position = [float(length)]
    inp.target_velocity = [0.0]
    inp.target_acceleration = [0.0]
    inp.max_velocity = [float(v)]
    inp.max_acceleration = [float(a)]
    inp.max_jerk = [float(j)]
    tr = Trajectory(1)
    res = Ruckig(1).calculate(inp, tr)
    if res not in (Result.Working, Result.Finished):
        raise ValueError(f"ruckig could not plan a move of {length * 1e3:.6g} mm ({res})")
    return tr


def scurve_durations(length, vc, acc, jerk) -> np.ndarray:
    return np.asarray([_trajectory(L, v, a, j).duration for L, v, a, j in zip(length, vc, acc, jerk)])


def rest_to_rest_samples(plan, p, t):
    """``(s, v)`` of the S-curve of pieces ``p`` at times ``t`` from their start."""
    s = np.empty(p.size)
    v = np.empty(p.size)
    if p.size == 0:
        return s, v
    bounds = np.flatnonzero(np.diff(p)) + 1
    starts = np.concatenate([[0], bounds])
    stops = np.concatenate([bounds, [p.size]])
    pc = plan.pieces
    for a0, b0 in zip(starts.tolist(), stops.tolist()):
        k = int(p[a0])
        tr = _trajectory(pc.length[k], plan.vcap[k], plan.acc[k], plan.jerk[k])
        for i in range(a0, b0):
            pos, vel, _ = tr.at_time(float(t[i]))
            s[i] = pos[0]
            v[i] = vel[0]
    return s, v
