"""Arcs under the per-axis speed limits: split into chunks, each with the
speed the axes allow over its own directions.

On an arc the tangent turns, so one speed cap for the whole arc has to hold
for its worst direction: ``min_i vmax_i`` on a circle (the direction along an
axis). The axes allow more on a diagonal: along the unit tangent ``t`` the
path speed may reach ``v_box(t) = min_i vmax_i / |t_i|`` (``sqrt 2 vmax`` at
45 degrees with equal axes). A programmed arc is therefore split into
chunks of at most :data:`CHUNK_RAD`; over a chunk whose position angle runs
over ``[lo, hi]`` the tangent is ``±(-sin a, cos a)``, so

    max |t_x| = max_{[lo,hi]} |sin a|,  max |t_y| = max_{[lo,hi]} |cos a|

(1 where the interval holds a multiple of pi/2 that maximises it, else the
larger of the end values), and the chunk's cap is
``min(vmax_x / max|t_x|, vmax_y / max|t_y|)``, which every point of the chunk
allows. The junctions between chunks are tangent (no speed limit); the
passes change the speed between chunks at the arc's tangential
acceleration. The acceleration stays the isotropic split of
:mod:`.plan` (``v^2/R <= a_n``, ``a_t = sqrt(amax^2 - (vc^2/R)^2)``), so
``|a| <= min_i amax_i`` as before.
"""

from __future__ import annotations

import math
from dataclasses import fields, replace

import numpy as np

CHUNK_RAD = math.pi / 32  # the longest chunk of a split arc [rad]


def split_arcs(pieces, chunk_rad: float = CHUNK_RAD):
    """``(pieces, group)``: every programmed arc (not the blends) split into
    chunks of at most ``chunk_rad``, each keeping its arc's block; ``group``
    is each new piece's index before the split (a look-ahead window counts
    those)."""

    R = np.where(pieces.is_arc, pieces.radius, 1.0)
    sweep = np.where(pieces.is_arc & ~pieces.blend, pieces.length / R, 0.0)
    m = np.maximum(1, np.ceil(sweep / chunk_rad - 1e-9)).astype(np.int64)
    if np.all(m == 1):
        return pieces, np.arange(len(pieces))
    p = np.repeat(np.arange(len(pieces)), m)
    c = np.arange(p.size) - np.repeat(np.cumsum(m) - m, m)  # chunk number within its piece
    mp = m[p].astype(float)
    L = pieces.length[p]
    s0 = L * c / mp
    s1 = L * (c + 1) / mp
    last = c == m[p] - 1
    out = {f.name: getattr(pieces, f.name)[p] for f in fields(pieces)}
    out["length"] = s1 - s0
    out["th0"] = pieces.th0[p] + pieces.sign[p] * s0 / R[p]
    out["p0"] = np.where((c == 0)[:, None], pieces.p0[p], pieces.point_at(p, s0))
    out["p1"] = np.where(last[:, None], pieces.p1[p], pieces.point_at(p, s1))
    out["u"] = np.where(pieces.is_arc[p][:, None], pieces.tangent_at(p, s0), pieces.u[p])
    dsp = pieces.sp1[p] - pieces.sp0[p]
    out["sp0"] = np.where(c == 0, pieces.sp0[p], pieces.sp0[p] + dsp * c / mp)
    out["sp1"] = np.where(last, pieces.sp1[p], pieces.sp0[p] + dsp * (c + 1) / mp)
    out["cap_after"] = np.where(last, pieces.cap_after[p], np.inf)
    return replace(pieces, **out), p


def max_abs_trig(lo: np.ndarray, hi: np.ndarray, phase: float) -> np.ndarray:
    """``max |cos(a - phase)|`` over ``a`` in ``[lo, hi]``."""
    k_lo = np.ceil((lo - phase) / math.pi - 1e-12)
    k_hi = np.floor((hi - phase) / math.pi + 1e-12)
    ends = np.maximum(np.abs(np.cos(lo - phase)), np.abs(np.cos(hi - phase)))
    return np.where(k_hi >= k_lo, 1.0, ends)


def arc_speed_caps(pieces, vmax) -> np.ndarray:
    """Per piece the speed every direction of an arc piece allows (module
    docstring); ``inf`` on lines."""
    R = np.where(pieces.is_arc, pieces.radius, 1.0)
    a0 = pieces.th0
    a1 = pieces.th0 + pieces.sign * pieces.length / R
    lo, hi = np.minimum(a0, a1), np.maximum(a0, a1)
    tx = max_abs_trig(lo, hi, math.pi / 2)  # |sin a|
    ty = max_abs_trig(lo, hi, 0.0)  # |cos a|
    with np.errstate(divide="ignore"):
        v = np.minimum(np.where(tx > 0, vmax[0] / tx, np.inf), np.where(ty > 0, vmax[1] / ty, np.inf))
    return np.where(pieces.is_arc, v, np.inf)
