"""Arcs at the time optimum: the normal acceleration takes what the
tangential one leaves.

On an arc of radius ``R`` at speed ``v`` the normal acceleration is
``v^2/R``; under the isotropic bound ``amax = min_i amax_i`` the tangential
acceleration may be

    a_t(v) = sqrt(amax^2 - (v^2 / R)^2)

(the whole of amax at rest, nothing at ``v = sqrt(amax R)``). A piece plans
with one cap ``c`` and one tangential acceleration; ``a_t(c)`` is legal at
every speed up to ``c`` (``a_t`` falls with ``v``), so each arc piece may
take the pair ``(c, a_t(c))`` for any ``c <= sqrt(amax R)``. The fixed
split of :mod:`.plan` (``c = sqrt((sqrt 3/2) amax R)``) gives the ramps
``amax / 2``; the time-optimal profile instead accelerates hard at low speed
and creeps up to ``sqrt(amax R)`` (or the per-axis vmax, or F) at cruise.

Per axis, with ``max|t_i|`` and ``max|n_i|`` the largest tangent and
normal components over a piece's directions, the acceleration
``±a_t t_i + (v^2/R) n_i`` stays within ``amax_i`` at every point and speed
up to ``c`` when ``a_t max|t_i| + (c^2/R) max|n_i| <= amax_i``
(:func:`tangential_limit`): the per-axis box, not only its inscribed
circle, so a piece whose directions stay off an axis ramps faster.

A sequence of arc pieces (the chunks of a programmed arc, the halves of a
blend) gets a ladder of caps from its entry speed ``p`` (the junction speed
of the plan so far): the cap of the next piece is the speed its own
``a_t`` reaches over its length,

    c^2 = p^2 + 2 L a_t(c)      (a_t linear in c^2 per axis: closed form)

capped by ``v* = min(F, v_dirs, sqrt(amax R))`` (``amax = min_i amax_i``: on
a whole circle the normal points along each axis once); the same backwards from the
exit speed, and each piece takes the smaller of the two. The passes of
:mod:`.junction` then plan with these pairs as with any others, so every
limit still holds; :func:`ladder_limits` is one candidate of
:func:`.plan.choose_arc_limits`, which keeps it per run where it is faster.
Linear in the pieces (one pass each way).
"""

from __future__ import annotations

import math

import numpy as np

from cnc_interp.planner.arcs import arc_speed_caps, max_abs_trig

#: rounds of ladder and re-plan (each starts from the junction speeds of the last)
LADDER_ROUNDS = 3


def _direction_bounds(pieces, R):
    """Per piece and axis the largest ``|t_i|`` and ``|n_i|`` over the
    piece's directions (tangent ``±(-sin a, cos a)``, normal ``∓(cos a, sin a)``
    at position angle ``a``): ``(T, N)``, each (n, 2)."""

    a0 = pieces.th0
    a1 = pieces.th0 + pieces.sign * pieces.length / R
    lo, hi = np.minimum(a0, a1), np.maximum(a0, a1)
    s_, c_ = max_abs_trig(lo, hi, math.pi / 2), max_abs_trig(lo, hi, 0.0)  # max |sin a|, max |cos a|
    return np.column_stack([s_, c_]), np.column_stack([c_, s_])


def tangential_limit(c2, R, T, N, amax):
    """The tangential acceleration every point of a piece allows at speeds
    up to ``sqrt(c2)``: per axis ``a_t max|t_i| + (c^2/R) max|n_i| <= amax_i``."""
    with np.errstate(divide="ignore", invalid="ignore"):
        per = (np.asarray(amax)[None, :] - (c2 / R)[:, None] * N) / T
    per = np.where(T > 1e-12, per, np.inf)
    return np.maximum(np.min(per, axis=1), 0.0)


def ladder_limits(pieces, config, vj: np.ndarray, vc_now: np.ndarray, acc_now: np.ndarray):
    """``(vc, acc)``: every arc piece on the ladder from the junction speeds
    ``vj`` (module docstring); other pieces keep ``vc_now``, ``acc_now``."""
    lim = config.limits
    arc = np.asarray(pieces.is_arc, dtype=bool)
    if not np.any(arc):
        return vc_now, acc_now
    R = np.where(arc, pieces.radius, 1.0)
    amax = np.asarray(lim.amax_m_s2, dtype=float)
    feed = np.where(pieces.rapid, lim.rapid_m_s, pieces.feed)
    vstar = np.minimum(np.minimum(feed, arc_speed_caps(pieces, lim.vmax_m_s)), np.sqrt(lim.a_iso_m_s2 * R))
    T, N = _direction_bounds(pieces, R)
    L = pieces.length
    # c^2 = p^2 + 2 L a_t(c), a_t linear in c^2 per axis: c_i^2 = (p^2 + 2 L A_i/T_i) / (1 + 2 L N_i / (R T_i))
    with np.errstate(divide="ignore", invalid="ignore"):
        gain = np.where(T > 1e-12, 2.0 * L[:, None] * amax[None, :] / T, np.inf)
        div = np.where(T > 1e-12, 1.0 + 2.0 * L[:, None] * N / (R[:, None] * T), 1.0)
    g0, g1, d0, d1 = gain[:, 0].tolist(), gain[:, 1].tolist(), div[:, 0].tolist(), div[:, 1].tolist()
    v2 = (vstar * vstar).tolist()
    caps = pieces.cap_after.tolist()
    vjl = np.asarray(vj, dtype=float).tolist()
    isarc = arc.tolist()
    n = len(isarc)
    f = v2[:]
    b = v2[:]

    def rung(p2, k):
        if p2 >= v2[k]:
            return v2[k]
        return min(v2[k], (p2 + g0[k]) / d0[k], (p2 + g1[k]) / d1[k])

    prev = None
    for k in range(n):  # forward: from the entry speed of each run of arc pieces
        if not isarc[k]:
            prev = None
            continue
        p = vjl[k] ** 2 if prev is None else min(prev, caps[k - 1] ** 2)
        f[k] = prev = rung(p, k)
    nxt = None
    for k in range(n - 1, -1, -1):  # backward: from the exit speed
        if not isarc[k]:
            nxt = None
            continue
        p = vjl[k + 1] ** 2 if nxt is None else min(nxt, caps[k] ** 2)
        b[k] = nxt = rung(p, k)
    c2 = np.where(arc, np.minimum(np.asarray(f), np.asarray(b)), 1.0)
    at = tangential_limit(c2, R, T, N, amax)
    # a piece at its normal limit has no tangential acceleration left: it keeps a sliver below
    low = at <= 1e-6 * lim.a_iso_m_s2
    c2 = np.where(low, c2 * (1.0 - 1e-5), c2)
    at = tangential_limit(c2, R, T, N, amax)
    c = np.sqrt(np.maximum(c2, 0.0))
    return np.where(arc, c, vc_now), np.where(arc, at, acc_now)
