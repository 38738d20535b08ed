"""The path the machine really follows: programmed blocks, collinear runs
merged within Q, and corners blended within P by tangent arcs.

Blend arc of a corner between two lines (G64 P), turn angle ``theta``
between the incoming direction ``u1`` and the outgoing ``u2``
(``theta = atan2(|u1 x u2|, u1 . u2)``). An arc of radius ``R`` tangent to both
lines touches them at the distance ``d = R tan(theta/2)`` from the vertex; its
midpoint is ``R (1/cos(theta/2) - 1)`` from the vertex and

    e = R (1 - cos(theta/2))

from the programmed lines (the largest distance of the arc from the path). So
the largest radius within the tolerance ``P`` is::

    R_P = P / (1 - cos(theta/2)),   d = min(R_P tan(theta/2), L1/2, L2/2)

(each line gives at most half its length to one corner, so two blends never
overlap), ``R = d / tan(theta/2)``. For 90 degrees: ``R = P / (1 - 1/sqrt 2)
= 3.414 P``. LinuxCNC measures P from the corner's vertex instead
(``R (1/cos(theta/2) - 1) <= P``, ``R = 2.414 P`` at 90 degrees), which is
stricter than its documentation's "within P of the programmed path".

G64 Q (naive CAM tolerance): a run of lines whose inner vertices lie within
Q of the chord from the run's first to its last vertex is straightened: the
inner vertices move onto the chord (by at most Q), so the junctions between
them become collinear and cost no speed. Each moved line keeps its block
(segment) index, so the analysis still names the programmed block.

A corner with an arc (line/arc, arc/arc) has no closed form: its blend
circle is found numerically by :mod:`.corner`, under the same rules (within
P, at most half of either block).

Each blend arc is stored as two halves, the first belonging to the incoming
block, the second to the outgoing one, so every piece of the planned path
belongs to exactly one programmed block, and a piece's position maps
linearly onto the programmed path's arc length.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cnc_interp.planner.corner import blend_corners
from cnc_interp.planner.modes import PlannerMode, mode_of
from cnc_interp.program.geometry import Arc

SMOOTH_RAD = 1e-6  # junctions turning less than this are tangent (no speed limit)
CONTINUES_RAD = 1e-4  # a junction inside one programmed move's biarcs turning less than this is tangent
Q_RUN_MAX = 64  # longest run of lines straightened at once (keeps the merge linear)


@dataclass(frozen=True)
class Blocks:
    """The programmed segments as arrays (zero-length moves dropped)."""

    index: np.ndarray  # programmed segment index
    is_arc: np.ndarray
    start: np.ndarray  # (n, 2)
    end: np.ndarray
    center: np.ndarray
    radius: np.ndarray
    th0: np.ndarray
    sweep: np.ndarray  # signed [rad]
    length: np.ndarray
    sp0: np.ndarray  # programmed path position at the block's start [m]
    feed: np.ndarray
    rapid: np.ndarray
    path_tol: np.ndarray  # per block G64 P [m], NaN: not given (None or 0: the planner's default)
    naive_tol: np.ndarray
    exact_stop: np.ndarray
    continues: np.ndarray  # the segment continues the previous one's programmed move (no stop between them)

    @classmethod
    def of(cls, program) -> Blocks:

        rows = []
        s0 = 0.0
        for i, sg in enumerate(program.segments):
            L = sg.length
            if L > 1e-12:
                arc = isinstance(sg, Arc)
                pt = getattr(sg, "path_tol_m", None)
                nt = getattr(sg, "naive_tol_m", None)
                rows.append(
                    (
                        i,
                        arc,
                        sg.start,
                        sg.end,
                        sg.center if arc else (0.0, 0.0),
                        sg.radius if arc else 0.0,
                        sg.start_angle if arc else 0.0,
                        sg.sweep if arc else 0.0,
                        L,
                        s0,
                        sg.feed_m_s,
                        bool(getattr(sg, "rapid", False)),
                        np.nan if not pt else float(pt),
                        np.nan if not nt else float(nt),
                        bool(getattr(sg, "exact_stop", False)),
                        bool(getattr(sg, "continues", False)),
                    )
                )
            s0 += L
        if not rows:
            raise ValueError(f"program {program.name!r} has no move of non-zero length")
        cols = list(zip(*rows))
        f = lambda j, dt=float: np.asarray(cols[j], dtype=dt)  # noqa: E731
        return cls(
            f(0, np.int64),
            f(1, bool),
            f(2),
            f(3),
            f(4),
            f(5),
            f(6),
            f(7),
            f(8),
            f(9),
            f(10),
            f(11, bool),
            f(12),
            f(13),
            f(14, bool),
            f(15, bool),
        )

    def __len__(self) -> int:
        return int(self.index.size)

    def tangents(self, start_pts: np.ndarray, end_pts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Unit tangents at the start and at the end of each block."""
        d = end_pts - start_pts
        n = np.hypot(d[:, 0], d[:, 1])
        lt = d / np.where(n > 0, n, 1.0)[:, None]
        sg = np.sign(self.sweep)
        a0, a1 = self.th0, self.th0 + self.sweep
        at0 = sg[:, None] * np.column_stack([-np.sin(a0), np.cos(a0)])
        at1 = sg[:, None] * np.column_stack([-np.sin(a1), np.cos(a1)])
        arc = self.is_arc[:, None]
        return np.where(arc, at0, lt), np.where(arc, at1, lt)


def straighten(b: Blocks, q_default: float) -> tuple[np.ndarray, np.ndarray]:
    """Line start and end points after G64 Q merging (arcs unchanged)."""
    start, end = b.start.copy(), b.end.copy()
    q = np.where(np.isnan(b.naive_tol), q_default, b.naive_tol)
    if not np.any(q > 0):
        return start, end
    n = len(b)
    i = 0
    while i < n:
        if b.is_arc[i] or q[i] <= 0:
            i += 1
            continue
        # extend the run i..j of lines (same kind, no exact stop inside) while every
        # inner vertex stays within Q of the chord start[i] -> end[j]
        best = i
        j = i + 1
        while (
            j < n
            and j - i < Q_RUN_MAX
            and not b.is_arc[j]
            and b.rapid[j] == b.rapid[i]
            and not b.exact_stop[j - 1]
            and q[j] > 0
            and b.feed[j] == b.feed[i]
        ):
            a, e = b.start[i], b.end[j]
            ch = e - a
            lc = math.hypot(ch[0], ch[1])
            if lc <= 0:
                break
            u = ch / lc
            inner = b.end[i:j]
            rel = inner - a
            perp = np.abs(rel[:, 0] * u[1] - rel[:, 1] * u[0])
            along = rel @ u
            seg_dir = (b.end[i : j + 1] - b.start[i : j + 1]) @ u
            if (
                np.all(perp <= np.minimum(q[i:j], q[i + 1 : j + 1]))
                and np.all(np.diff(along) > 0)
                and np.all(seg_dir > 0)
                and along[0] > 0
                and along[-1] < lc
            ):
                best = j
                j += 1
            else:
                break
        if best > i:
            a, e = b.start[i], b.end[best]
            u = (e - a) / math.hypot(*(e - a))
            proj = a + np.outer((b.end[i:best] - a) @ u, u)
            end[i:best] = proj
            start[i + 1 : best + 1] = proj
        i = best + 1 if best > i else i + 1
    return start, end


@dataclass(frozen=True)
class Pieces:
    """The planned path: lines and arcs, tangent where the planner blends.

    Arrays of one entry per piece. ``cap_after`` is the speed cap of the
    junction at the piece's end [m/s]: 0 = exact stop, inf = no limit
    (tangent or inside a blend), else the junction-deviation speed.
    """

    is_arc: np.ndarray
    p0: np.ndarray  # (n, 2) start point
    p1: np.ndarray  # (n, 2) end point (a block's programmed target where it ends one)
    u: np.ndarray  # (n, 2) line direction
    center: np.ndarray
    radius: np.ndarray
    th0: np.ndarray
    sign: np.ndarray  # +1 CCW, -1 CW
    length: np.ndarray
    seg: np.ndarray  # programmed segment index
    sp0: np.ndarray  # programmed path position at the piece's start and end [m]
    sp1: np.ndarray
    feed: np.ndarray
    rapid: np.ndarray
    blend: np.ndarray  # a blend arc (half)
    cap_after: np.ndarray
    corner_tol: np.ndarray  # the P of the blend (NaN elsewhere)

    def __len__(self) -> int:
        return int(self.length.size)

    def point_at(self, p: np.ndarray, s: np.ndarray) -> np.ndarray:
        """Points at arc length ``s`` within pieces ``p``; shape (N, 2)."""
        a = self.th0[p] + self.sign[p] * s / np.where(self.is_arc[p], self.radius[p], 1.0)
        arc = self.center[p] + self.radius[p][:, None] * np.column_stack([np.cos(a), np.sin(a)])
        line = self.p0[p] + s[:, None] * self.u[p]
        return np.where(self.is_arc[p][:, None], arc, line)

    def tangent_at(self, p: np.ndarray, s: np.ndarray) -> np.ndarray:
        a = self.th0[p] + self.sign[p] * s / np.where(self.is_arc[p], self.radius[p], 1.0)
        arc = self.sign[p][:, None] * np.column_stack([-np.sin(a), np.cos(a)])
        return np.where(self.is_arc[p][:, None], arc, self.u[p])

    def curvature_at(self, p: np.ndarray, s: np.ndarray) -> np.ndarray:
        """Second derivative of the position by arc length (curvature vector)."""
        a = self.th0[p] + self.sign[p] * s / np.where(self.is_arc[p], self.radius[p], 1.0)
        k = np.where(self.is_arc[p], 1.0 / np.where(self.is_arc[p], self.radius[p], 1.0), 0.0)
        return -k[:, None] * np.column_stack([np.cos(a), np.sin(a)])

    def path_s_at(self, p: np.ndarray, s: np.ndarray) -> np.ndarray:
        """Programmed path position of the point at ``s`` in piece ``p``."""
        return self.sp0[p] + (self.sp1[p] - self.sp0[p]) * (s / self.length[p])


def junction_angles(t_out: np.ndarray, t_in: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Turn angle [rad] and the sign of the turn (+1 left) between unit
    tangents ``t_out`` (end of one block) and ``t_in`` (start of the next)."""
    cross = t_out[:, 0] * t_in[:, 1] - t_out[:, 1] * t_in[:, 0]
    dot = np.sum(t_out * t_in, axis=1)
    return np.arctan2(np.abs(cross), dot), np.where(cross >= 0, 1.0, -1.0)


def build_pieces(
    program,
    mode: PlannerMode | str,
    p_default: float,
    q_default: float,
    jd_cap=None,
    p_margin_m: float = 0.0,
    refuse_tol=None,
) -> Pieces:
    """The planned path of ``program`` for planner ``mode`` (its ``corners`` and
    ``merges_collinear``, :mod:`.modes`).

    Junctions: a cut/rapid change, a block marked ``exact_stop`` (G61) and
    every junction in ``exact-stop`` mode stop; tangent junctions (turn below
    :data:`SMOOTH_RAD`) are free; in ``blend`` mode corners get a tangent
    arc within P (line/line in closed form, with arcs by :mod:`.corner`) and
    a corner no blend fits stops; in ``junction-deviation``
    mode every corner gets the speed ``jd_cap(theta, t_out, t_in, delta)``.
    ``p_margin_m`` is kept free of every tolerance P (blends within
    ``P - p_margin_m``: the jerk filter's rounding, :mod:`.jerk_filter`);
    where that leaves nothing (a corner that would blend, or an arc, whose P
    is at most the margin) ``refuse_tol(p_m, segment_index, own)`` raises.
    """
    if isinstance(mode, str):
        mode = mode_of(mode)
    b = Blocks.of(program)
    n = len(b)
    start, end = straighten(b, q_default) if mode.merges_collinear else (b.start.copy(), b.end.copy())
    t_in, t_out = b.tangents(start, end)
    llen = np.where(b.is_arc, b.length, np.hypot(*(end - start).T))
    theta, turn = junction_angles(t_out[:-1], t_in[1:])
    stop = (b.rapid[:-1] != b.rapid[1:]) | b.exact_stop[:-1]
    if mode.corners == "stop":
        stop[:] = True
    # inside one programmed move cut into biarcs (a spline, a spiral) the junctions are tangent: never a stop
    inner = b.continues[1:] & (b.rapid[:-1] == b.rapid[1:]) & (theta <= CONTINUES_RAD)
    stop &= ~inner
    smooth = ((theta <= SMOOTH_RAD) | inner) & ~stop
    ptol = np.where(np.isnan(b.path_tol[:-1]), p_default, b.path_tol[:-1])
    ptol = np.fmin(ptol, np.where(np.isnan(b.path_tol[1:]), p_default, b.path_tol[1:]))
    if p_margin_m > 0 and mode.corners == "blend":
        own_p = ~np.isnan(b.path_tol)
        p_block = np.where(own_p, b.path_tol, p_default)
        tight = b.is_arc & (p_block <= p_margin_m)  # an arc the filter rounds by more than its P
        corner = ~stop & ~smooth & (ptol > 0) & (ptol <= p_margin_m) & (theta < math.pi - 1e-6)
        k = np.flatnonzero(corner)
        tight[k + (p_block[k + 1] < p_block[k])] = True  # a corner that would blend: its tighter block
        if np.any(tight):
            i = int(np.flatnonzero(tight)[0])
            refuse_tol(float(p_block[i]), int(b.index[i]), bool(own_p[i]))
        ptol = np.maximum(ptol - p_margin_m, 0.0)
    cap = np.where(stop, 0.0, np.inf)
    blend = np.zeros(n - 1, dtype=bool)
    d = np.zeros(n - 1)
    R = np.zeros(n - 1)
    vtx = end[:-1]  # the corner vertex (end of block i)
    # per corner: the blend's radius, centre, tangent points, start angle, sweep, and the lengths of
    # the block before (trim_in) and after (trim_out) it replaces
    C = np.zeros((n - 1, 2))
    A = vtx.copy()
    Bt = vtx.copy()
    a0 = np.zeros(n - 1)
    phi = np.zeros(n - 1)
    trim_in = np.zeros(n - 1)
    trim_out = np.zeros(n - 1)
    if mode.corners == "blend":
        lines = ~b.is_arc[:-1] & ~b.is_arc[1:]
        cand = ~stop & ~smooth & (ptol > 0) & (theta < math.pi - 1e-6)
        h = 0.5 * theta
        with np.errstate(divide="ignore", invalid="ignore"):
            rp = ptol / (1.0 - np.cos(h))
            d = np.minimum(np.minimum(rp * np.tan(h), 0.5 * llen[:-1]), 0.5 * llen[1:])
            R = d / np.tan(h)
        blend = cand & lines & (R > 1e-9)
        d = np.where(blend, d, 0.0)
        R = np.where(blend, R, 0.0)
        # line/line: the closed form (module doc)
        A = vtx - d[:, None] * t_out[:-1]
        Bt = vtx + d[:, None] * t_in[1:]
        nrm = turn[:, None] * np.column_stack([-t_out[:-1, 1], t_out[:-1, 0]])  # towards the centre
        C = A + R[:, None] * nrm
        a0 = np.arctan2(A[:, 1] - C[:, 1], A[:, 0] - C[:, 0])
        phi = np.where(blend, theta, 0.0)
        trim_in, trim_out = d.copy(), d.copy()
        # corners with an arc: found numerically (corner.py)
        g = np.flatnonzero(cand & ~lines)
        if g.size:
            ok, rho, Cg, T1, T2, a0g, phig, tin, tout = blend_corners(b, start, end, g, theta[g], turn[g], ptol[g])
            g = g[ok & (rho > 1e-9)]
            sel = ok & (rho > 1e-9)
            blend[g] = True
            R[g], C[g], A[g], Bt[g], a0[g], phi[g] = rho[sel], Cg[sel], T1[sel], T2[sel], a0g[sel], phig[sel]
            trim_in[g], trim_out[g] = tin[sel], tout[sel]
        cap = np.where(blend | smooth, np.inf, 0.0)
    elif mode.corners == "speed":
        kink = ~stop & ~smooth
        if np.any(kink):
            v = jd_cap(theta[kink], t_out[:-1][kink], t_in[1:][kink], ptol[kink])
            cap[kink] = v
        cap[smooth] = np.inf
    elif mode.corners != "stop":
        raise ValueError(f"no planned path for corners {mode.corners!r} of planner {mode.name!r}")

    # trim the blocks by the blends at their ends (a line along itself, an arc by angle)
    trim0 = np.concatenate([[0.0], trim_out])
    trim1 = np.concatenate([trim_in, [0.0]])
    arc_sign = np.where(b.sweep >= 0, 1.0, -1.0)
    Rb = np.where(b.is_arc, b.radius, 1.0)
    ang0 = b.th0 + arc_sign * trim0 / Rb
    ang1 = b.th0 + b.sweep - arc_sign * trim1 / Rb
    arc_p0 = b.center + b.radius[:, None] * np.column_stack([np.cos(ang0), np.sin(ang0)])
    arc_p1 = b.center + b.radius[:, None] * np.column_stack([np.cos(ang1), np.sin(ang1)])
    arc0 = b.is_arc & (trim0 > 0)
    arc1 = b.is_arc & (trim1 > 0)
    body_p0 = np.where(arc0[:, None], arc_p0, np.where(b.is_arc[:, None], start, start + trim0[:, None] * t_in))
    body_p1 = np.where(arc1[:, None], arc_p1, np.where(b.is_arc[:, None], end, end - trim1[:, None] * t_out))
    body_len = np.where(b.is_arc, b.length, llen) - trim0 - trim1
    # programmed positions: a line's trimmed body maps onto its programmed span; an arc is not moved
    plen = b.length
    scale = np.where(b.is_arc, 1.0, plen / np.where(llen > 0, llen, 1.0))
    body_sp0 = b.sp0 + trim0 * scale
    body_sp1 = b.sp0 + plen - trim1 * scale

    # blend arcs: the two halves
    amid = a0 + turn * 0.5 * phi
    half = R * 0.5 * phi
    M = C + R[:, None] * np.column_stack([np.cos(amid), np.sin(amid)])
    feed_j = np.minimum(b.feed[:-1], b.feed[1:])
    seg_end = b.sp0[:-1] + plen[:-1]

    # three slots per block: [second half of the blend before, body, first half of the blend after]
    N = 3 * n
    is_arc = np.zeros(N, dtype=bool)
    p0 = np.zeros((N, 2))
    p1 = np.zeros((N, 2))
    u = np.zeros((N, 2))
    center = np.zeros((N, 2))
    radius = np.zeros(N)
    th0 = np.zeros(N)
    sign = np.ones(N)
    length = np.zeros(N)
    seg = np.repeat(b.index, 3)
    sp0 = np.zeros(N)
    sp1 = np.zeros(N)
    feed = np.repeat(b.feed, 3)
    rapid = np.repeat(b.rapid, 3)
    isblend = np.zeros(N, dtype=bool)
    cap_after = np.full(N, np.inf)
    ctol = np.full(N, np.nan)

    k = 3 * np.arange(n) + 1  # bodies
    is_arc[k] = b.is_arc
    p0[k] = body_p0
    p1[k] = body_p1
    u[k] = t_in
    center[k] = b.center
    radius[k] = b.radius
    th0[k] = np.where(b.is_arc, ang0, b.th0)
    sign[k] = np.where(b.sweep >= 0, 1.0, -1.0)
    length[k] = body_len
    sp0[k], sp1[k] = body_sp0, body_sp1
    cap_after[k[:-1]] = np.where(blend, np.inf, cap)
    cap_after[k[-1]] = 0.0
    j = np.flatnonzero(blend)
    for slot, p_start, p_end, ang, spa, spb, sg_idx in (
        (3 * j + 2, A[j], M[j], a0[j], seg_end[j] - trim_in[j] * scale[j], seg_end[j], b.index[j]),
        (3 * (j + 1), M[j], Bt[j], amid[j], b.sp0[j + 1], b.sp0[j + 1] + trim_out[j] * scale[j + 1], b.index[j + 1]),
    ):
        is_arc[slot] = True
        p0[slot] = p_start
        p1[slot] = p_end
        center[slot] = C[j]
        radius[slot] = R[j]
        th0[slot] = ang
        sign[slot] = turn[j]
        length[slot] = half[j]
        sp0[slot], sp1[slot] = spa, spb
        feed[slot] = feed_j[j]
        isblend[slot] = True
        ctol[slot] = ptol[j]
        seg[slot] = sg_idx
    keep = length > 1e-15
    return Pieces(
        is_arc[keep],
        p0[keep],
        p1[keep],
        u[keep],
        center[keep],
        radius[keep],
        th0[keep],
        sign[keep],
        length[keep],
        seg[keep],
        sp0[keep],
        sp1[keep],
        feed[keep],
        rapid[keep],
        isblend[keep],
        cap_after[keep],
        ctol[keep],
    )
