"""Blend arcs at corners where a line meets an arc or an arc meets an arc
(G64 P), found numerically (the line/line corner has its closed form in
:mod:`.blend`).

A corner at the vertex ``V`` between block ``j`` (in) and block ``j+1``
(out) that turns by ``theta`` to the side ``sigma`` (+1 left): the blend is
a circle of radius ``rho`` on the inner side of both blocks, tangent to
both. Its centre ``C`` is where the two blocks' curves offset by ``rho``
towards that side cross: a line moves parallel by ``rho``; an arc of
centre ``O`` and radius ``R`` becomes the circle of radius ``R - rho`` when
the inner side is towards ``O`` (the arc turns the same way as the corner)
and ``R + rho`` otherwise. Of the (at most two) crossings the one nearer to
``V`` is taken. The tangent points are the feet of ``C`` on the blocks:
``T = C - rho sigma n(u)`` on a line (``n`` the left normal), ``T = O + R
(C - O)/|C - O|`` on an arc.

The blend is accepted for a ``rho`` when both tangent points lie on their
blocks no farther than half the block from ``V`` (two blends never
overlap), the blend arc leaves each block along the block's own direction,
and each half of the blend (the first belonging to block ``j``, the second
to ``j+1``) stays within ``P`` of its own block, measured at
:data:`HALF_SAMPLES` points along the half. The largest accepted ``rho`` is
found by a scan of ``rho_hi 2^-k`` (k = 0..30) for the largest accepted
one, then bisection (on ``log rho``, :data:`BISECTIONS` steps) between it
and the next larger, with ``rho_hi = 4 min(rho_0, max(rho_L, R))``: ``rho_0 = P /
(1 - cos(theta/2))`` is the line/line radius of the same turn, ``rho_L``
the radius whose line/line blend takes half the shorter block, ``R`` the
larger arc radius (a nearly tangent kink between two arcs blends with about
their radius). A blend larger than an arc on the arc's centre side encloses
the arc's circle (``|C - O| = rho - R``, the foot beyond ``O``). Then
``rho`` is shrunk by :data:`P_MARGIN`
so that the deviation between the samples stays within ``P`` (if that
leaves the accepted range, the largest radius of the scan accepted when
shrunk). The scan
matters for nearly tangent kinks: at the smallest radii their tangent
points come within rounding of the vertex, so the accepted radii need not
reach down to ``rho_hi 2^-30``. A corner with no accepted ``rho`` is not
blended (an exact stop, as before).

Everything is vectorised over the corners.
"""

from __future__ import annotations

import math

import numpy as np

HALF_SAMPLES = 17
BISECTIONS = 40
GRID_OCTAVES = 30  # the scan before the bisection: rho_hi 2^-k, k = 0..30
P_MARGIN = 0.999  # rho scaled by this after the search (the deviation grows about linearly with rho)
TWO_PI = 2.0 * math.pi


def _left(u):
    return np.column_stack([-u[:, 1], u[:, 0]])


class _Curves:
    """Blocks ``idx`` of :class:`~.blend.Blocks` (with the straightened line ends)."""

    def __init__(self, b, start, end, idx):
        self.arc = b.is_arc[idx]
        self.p0 = start[idx]
        self.p1 = end[idx]
        d = self.p1 - self.p0
        n = np.hypot(d[:, 0], d[:, 1])
        self.u = d / np.where(n > 0, n, 1.0)[:, None]
        self.L = np.where(self.arc, b.length[idx], n)
        self.O = b.center[idx]
        self.R = np.where(self.arc, b.radius[idx], 1.0)
        self.th0 = b.th0[idx]
        self.sweep = b.sweep[idx]
        self.sa = np.where(self.sweep >= 0, 1.0, -1.0)

    def offset_radius(self, sigma, rho, mask):
        """Radius of the arcs ``mask`` offset by ``rho`` to the side ``sigma``."""
        return np.where(sigma == self.sa[mask], self.R[mask] - rho, self.R[mask] + rho)

    def foot(self, C, sigma, rho):
        """Foot of the centre ``C`` on the curve (the tangent point)."""
        line = C - (rho * sigma)[:, None] * _left(self.u)
        w = C - self.O
        r = np.hypot(w[:, 0], w[:, 1])
        # a blend larger than the arc on its centre's side (rho > R) encloses its circle: the foot is beyond O
        side = np.where((sigma == self.sa) & (rho > self.R), -1.0, 1.0)
        arc = self.O + (side * self.R / np.where(r > 0, r, 1.0))[:, None] * w
        return np.where(self.arc[:, None], arc, line)

    def position(self, T):
        """Arc length from the block's start to its point ``T``."""
        line = np.sum((T - self.p0) * self.u, axis=1)
        ang = np.arctan2(T[:, 1] - self.O[:, 1], T[:, 0] - self.O[:, 0])
        rel = ((ang - self.th0) * self.sa) % TWO_PI
        # a point just before the start wraps to 2 pi: keep it negative
        rel = np.where(rel > 0.5 * (abs(self.sweep) + TWO_PI), rel - TWO_PI, rel)
        return np.where(self.arc, rel * self.R, line)

    def tangent(self, s):
        a = self.th0 + self.sa * s / self.R
        at = self.sa[:, None] * np.column_stack([-np.sin(a), np.cos(a)])
        return np.where(self.arc[:, None], at, self.u)

    def distance(self, pts):
        """Distance of points (n, m, 2) to each curve (finite: the block)."""
        p0, u, L = self.p0[:, None, :], self.u[:, None, :], self.L[:, None]
        rel = pts - p0
        along = np.clip(np.sum(rel * u, axis=2), 0.0, L)
        d_line = np.hypot(*(rel - along[..., None] * u).transpose(2, 0, 1))
        O = self.O[:, None, :]
        w = pts - O
        rad = np.abs(np.hypot(w[..., 0], w[..., 1]) - self.R[:, None])
        ang = np.arctan2(w[..., 1], w[..., 0])
        rel_a = ((ang - self.th0[:, None]) * self.sa[:, None]) % TWO_PI
        inside = rel_a <= np.abs(self.sweep)[:, None]
        e0 = np.hypot(*(pts - self.p0[:, None, :]).transpose(2, 0, 1))
        e1 = np.hypot(*(pts - self.p1[:, None, :]).transpose(2, 0, 1))
        d_arc = np.where(inside, rad, np.minimum(e0, e1))
        return np.where(self.arc[:, None], d_arc, d_line)


def _centre(c1: _Curves, c2: _Curves, V, sigma, rho):
    """The blend centre for ``rho`` (NaN where the offset curves do not cross)."""
    n = V.shape[0]
    C = np.full((n, 2), np.nan)
    # line (curve a) against circle (curve b): q + s u on |x - O| = R'
    for a, b, mask in ((c1, c2, ~c1.arc & c2.arc), (c2, c1, c1.arc & ~c2.arc)):
        if not np.any(mask):
            continue
        q = a.p0[mask] + (rho[mask] * sigma[mask])[:, None] * _left(a.u[mask])
        u = a.u[mask]
        O = b.O[mask]
        Rp = b.offset_radius(sigma[mask], rho[mask], mask)
        f = q - O
        bb = np.sum(f * u, axis=1)
        disc = bb * bb - (np.sum(f * f, axis=1) - Rp * Rp)
        sq = np.sqrt(np.where(disc >= 0, disc, np.nan))
        x1 = q + (-bb - sq)[:, None] * u
        x2 = q + (-bb + sq)[:, None] * u
        C[mask] = _nearer(x1, x2, V[mask])
    mask = c1.arc & c2.arc
    if np.any(mask):
        O1, O2 = c1.O[mask], c2.O[mask]
        r1 = c1.offset_radius(sigma[mask], rho[mask], mask)
        r2 = c2.offset_radius(sigma[mask], rho[mask], mask)
        d = O2 - O1
        D = np.hypot(d[:, 0], d[:, 1])
        Ds = np.where(D > 0, D, np.nan)
        x = (Ds * Ds + r1 * r1 - r2 * r2) / (2 * Ds)
        h2 = r1 * r1 - x * x
        h = np.sqrt(np.where(h2 >= 0, h2, np.nan))
        e = d / Ds[:, None]
        m = O1 + x[:, None] * e
        x1 = m + h[:, None] * _left(e)
        x2 = m - h[:, None] * _left(e)
        C[mask] = _nearer(x1, x2, V[mask])
    return C


def _nearer(x1, x2, V):
    d1 = np.hypot(*(x1 - V).T)
    d2 = np.hypot(*(x2 - V).T)
    return np.where((d1 <= d2)[:, None], x1, x2)


def _try(c1, c2, V, sigma, rho, ptol):
    """For each corner and its ``rho``: accepted?, and the blend's figures."""
    C = _centre(c1, c2, V, sigma, rho)
    T1 = c1.foot(C, sigma, rho)
    T2 = c2.foot(C, sigma, rho)
    s1 = c1.position(T1)  # arc length on block j from its start
    s2 = c2.position(T2)
    trim_in = c1.L - s1  # block j's length given to the blend
    trim_out = s2
    with np.errstate(invalid="ignore"):
        ok = (
            np.isfinite(C).all(axis=1)
            & (trim_in > 0)
            & (trim_in <= 0.5 * c1.L)
            & (trim_out > 0)
            & (trim_out <= 0.5 * c2.L)
        )
    # the blend leaves and joins each block along its direction
    a0 = np.arctan2(T1[:, 1] - C[:, 1], T1[:, 0] - C[:, 0])
    a1 = np.arctan2(T2[:, 1] - C[:, 1], T2[:, 0] - C[:, 0])
    tb0 = sigma[:, None] * np.column_stack([-np.sin(a0), np.cos(a0)])
    tb1 = sigma[:, None] * np.column_stack([-np.sin(a1), np.cos(a1)])
    s1c = np.clip(np.nan_to_num(s1), 0.0, c1.L)
    s2c = np.clip(np.nan_to_num(s2), 0.0, c2.L)
    with np.errstate(invalid="ignore"):
        ok &= (np.sum(tb0 * c1.tangent(s1c), axis=1) > 1 - 1e-9) & (np.sum(tb1 * c2.tangent(s2c), axis=1) > 1 - 1e-9)
    phi = ((a1 - a0) * sigma) % TWO_PI
    ok &= np.nan_to_num(phi) < math.pi
    # each half within P of its own block
    k = np.linspace(0.0, 0.5, HALF_SAMPLES)
    safe = np.where(ok, 1.0, 0.0)
    Cs = np.nan_to_num(C)
    for half, curve in ((k, c1), (k + 0.5, c2)):
        ang = np.nan_to_num(a0)[:, None] + (sigma * np.nan_to_num(phi))[:, None] * half[None, :]
        pts = Cs[:, None, :] + rho[:, None, None] * np.stack([np.cos(ang), np.sin(ang)], axis=2)
        dev = np.max(curve.distance(pts), axis=1)
        ok &= (dev <= ptol) & (safe > 0)
    return ok, C, T1, T2, a0, phi, trim_in, trim_out


def blend_corners(b, start, end, j, theta, sigma, ptol):
    """Blends of the corners after blocks ``j`` (each a line/arc or arc/arc
    corner): ``(ok, rho, C, T1, T2, a0, phi, trim_in, trim_out)``, arrays
    over ``j`` (module doc); ``trim_in``/``trim_out`` are the lengths of
    block ``j`` / ``j+1`` the blend replaces."""
    c1 = _Curves(b, start, end, j)
    c2 = _Curves(b, start, end, j + 1)
    V = end[j]
    h = 0.5 * theta
    rho0 = ptol / (1.0 - np.cos(h))
    # a line/line blend of this turn fits in half the shorter block up to this radius (a nearly tangent
    # kink's P-radius is far beyond its blocks)
    rho_len = 0.5 * np.minimum(c1.L, c2.L) / np.tan(h)
    top = 4.0 * np.minimum(rho0, np.maximum(rho_len, np.maximum(c1.R * c1.arc, c2.R * c2.arc)))
    # a coarse scan first: rho_k = top 2^-k; at the smallest radii the tangent points come within
    # rounding of the vertex (a kink of 1e-5 rad: d = rho 5e-6), so feasibility need not reach down
    grid = top[None, :] * 2.0 ** -np.arange(GRID_OCTAVES + 1)[:, None]
    feas = np.array([_try(c1, c2, V, sigma, g, ptol)[0] for g in grid])
    any_ok = feas.any(axis=0)
    k = np.argmax(feas, axis=0)  # the largest feasible radius of the scan
    cols = np.arange(top.size)
    lo = grid[k, cols]
    hi = np.where(k > 0, grid[np.maximum(k - 1, 0), cols], lo)
    for _ in range(BISECTIONS):
        mid = np.sqrt(lo * hi)
        good = _try(c1, c2, V, sigma, mid, ptol)[0]
        lo = np.where(good, mid, lo)
        hi = np.where(good, hi, mid)
    rho = lo * P_MARGIN
    res = _try(c1, c2, V, sigma, rho, ptol)
    # where the shrunk radius falls off a feasible edge (the accepted radii need not be one interval
    # at the extremes): the largest radius of the scan that is accepted shrunk, or none
    ok = res[0] & any_ok
    for kk in range(GRID_OCTAVES + 1):
        back = np.flatnonzero(any_ok & ~ok & (k <= kk))
        if back.size == 0:
            break
        cand = rho.copy()
        cand[back] = grid[kk, back] * P_MARGIN
        r2 = _try(c1, c2, V, sigma, cand, ptol)
        take = np.zeros(top.size, dtype=bool)
        take[back] = r2[0][back]
        rho = np.where(take, cand, rho)
        res = tuple(np.where(take.reshape((-1,) + (1,) * (np.ndim(a) - 1)), a2, a) for a, a2 in zip(res, r2))
        ok |= take
    return (ok, rho) + res[1:]
