"""Reference-word interpolation: one setpoint per sampling period.

Circular interpolation rotates the radius vector of the previous point by the
angular step ``alpha`` (paper eq. 5-8, with the eq. 8 typo fixed)::

    x(i+1) = A x(i) - B y(i)
    y(i+1) = A y(i) + B x(i)          (paper prints "+ B y(i)": erratum 1)

with ``A``, ``B`` from one of the schemes below (for a clockwise arc ``B`` is
negated). One rotation multiplies the radius by ``g = sqrt(A^2 + B^2)``, so an
approximate scheme drifts by ``R (g^n - 1)`` over ``n = 2 pi / alpha`` steps
(one revolution):

=========== ============================== ==============================
scheme      A, B                           radial drift per revolution
=========== ============================== ==============================
exact       closed form R(cos, sin)(theta) none (evaluated, not recurred)
recurrence  cos a, sin a (eq. 5-8)         rounding only
direct      eq. 7/16: R[A cos th_i - B sin th_i]   rounding only
euler       1, a                           ~ pi R a = pi F Ts (outward)
taylor2     1 - a^2/2, a                   ~ pi R a^3 / 4 (outward)
taylor3     1 - a^2/2, a - a^3/6           ~ -pi R a^3 / 12 (inward)
tustin      (1-a^2/4)/(1+a^2/4), a/(1+a^2/4)  none (g = 1 exactly)
grbl        taylor3, exact point every N   bounded by N steps of taylor3
=========== ============================== ==============================

``grbl`` is grbl's ``mc_arc``: small-angle rotation of the chord segments with
the exact position recomputed every ``n_arc_correction`` (12) segments.

The last point of every segment is the programmed end point (as a controller
ends a block on its target); the scheme's own end point is kept for the error
report (:func:`arc_error`).

Time is an integer sample index ``k``; ``t_k = k * ts_ns`` nanoseconds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from itertools import accumulate

import numpy as np

from cnc_interp.interpolation.budget import check_samples
from cnc_interp.planner import plan
from cnc_interp.planner.jerk_filter import centre_index, moving_average
from cnc_interp.program.geometry import Arc, Line, Program
from cnc_interp.program.table import points_at

SCHEMES = ("exact", "recurrence", "direct", "euler", "taylor2", "taylor3", "tustin", "grbl")
TS_RULES = ("paper", "chord", "fixed")


def rotation_coefficients(scheme: str, alpha: float) -> tuple[float, float]:
    """``(A, B)`` of one rotation step of ``alpha`` [rad] for ``scheme``."""
    a = float(alpha)
    if scheme in ("exact", "recurrence", "direct"):
        return math.cos(a), math.sin(a)
    if scheme == "euler":
        return 1.0, a
    if scheme == "taylor2":
        return 1.0 - 0.5 * a * a, a
    if scheme in ("taylor3", "grbl"):
        return 1.0 - 0.5 * a * a, a - a * a * a / 6.0
    if scheme == "tustin":
        q = 0.25 * a * a
        return (1.0 - q) / (1.0 + q), a / (1.0 + q)
    raise ValueError(f"unknown interpolation scheme {scheme!r}; choose one of {', '.join(SCHEMES)}")


def drift_per_revolution(scheme: str, radius_m: float, alpha: float) -> float:
    """Closed-form radial drift [m] after one revolution (n = 2 pi / alpha
    steps) of the pure rotation recurrence ``R (g^n - 1)``; 0 for the exact,
    direct and Tustin schemes and for grbl's corrected chords."""
    if scheme in ("exact", "direct", "recurrence", "tustin", "grbl"):
        return 0.0
    A, B = rotation_coefficients(scheme, alpha)
    n = 2 * math.pi / alpha
    return radius_m * ((A * A + B * B) ** (0.5 * n) - 1.0)


# ----------------------------------------------------------------------------
# sampling period rules


def sampling_period_ns(
    rule: str,
    program: Program,
    *,
    blu_m: float | None = None,
    chord_tol_m: float = 1e-6,
    ts_s: float | None = None,
    max_ts_s: float = 0.01,
    paper_max_ts_s: float | None = None,
) -> int:
    """The sampling period [ns] for ``program`` by ``rule``.

    - ``paper``: eq. (24), ``Ts = BLU pi / F`` at the highest cutting feed:
      fixes the path step at ``pi * BLU`` (see docs/errata.md#e3).
    - ``chord``: the largest Ts whose chord (sagitta) error ``(F Ts)^2 / (8 R)``
      stays within ``chord_tol_m`` on every arc; ``max_ts_s`` without arcs.
    - ``fixed``: ``ts_s`` as given.

    ``paper_max_ts_s``: the paper rule's Ts at most this (a program whose
    fastest feed is slow would otherwise get a Ts of tens of ms).
    """
    if rule == "fixed":
        if ts_s is None or not math.isfinite(ts_s) or ts_s <= 0:
            raise ValueError(f"ts_s must be > 0 [s] for the fixed rule, got {ts_s!r}")
        ts = ts_s
    elif rule == "paper":
        if blu_m is None or not math.isfinite(blu_m) or blu_m <= 0:
            raise ValueError(f"blu_m must be > 0 [m] for the paper rule, got {blu_m!r}")
        fmax = max(s.feed_m_s for s in program.segments if not getattr(s, "rapid", False))
        ts = blu_m * math.pi / fmax
        if paper_max_ts_s is not None:
            ts = min(ts, float(paper_max_ts_s))
    elif rule == "chord":
        if not math.isfinite(chord_tol_m) or chord_tol_m <= 0:
            raise ValueError(f"chord_tol_m must be > 0 [m], got {chord_tol_m!r}")
        ts = max_ts_s
        for s in program.segments:
            if isinstance(s, Arc):
                ts = min(ts, math.sqrt(8.0 * s.radius * chord_tol_m) / s.feed_m_s)
    else:
        raise ValueError(f"unknown sampling-period rule {rule!r}; choose one of {', '.join(TS_RULES)}")
    if not ts * 1e9 < 2.0**62:  # the stamps k Ts are int64 nanoseconds
        raise ValueError(
            f"sampling period Ts = {ts * 1e3:.6g} ms is longer than any run can be (stamps are "
            "64-bit nanoseconds); use a Ts of milliseconds"
        )
    ns = int(round(ts * 1e9))
    if ns < 1:
        raise ValueError(f"sampling period Ts = {ts * 1e3:.3g} ms rounds to 0 ns (Ts is a whole number of ns, >= 1 ns)")
    return ns


# ----------------------------------------------------------------------------
# step profiles


def _step_count(length: float, feed: float, ts: float, accel: float | None) -> int:
    if accel is None or length <= 0.0:
        t = length / feed  # a zero-length move: one sample, no ramp
    else:
        v = min(feed, math.sqrt(accel * length))
        t = length / v + v / accel
    steps = t / ts
    if not math.isfinite(steps) or steps > 1e15:
        raise ValueError(
            f"a move of {length * 1e3:.6g} mm at F {feed * 6e4:.6g} mm/min needs {steps:.3g} samples "
            f"of Ts = {ts * 1e3:.6g} ms: far more than any memory holds"
        )
    return max(1, int(math.ceil(steps - 1e-9)))


def path_steps(length: float, feed: float, ts: float, accel: float | None = None) -> np.ndarray:
    """Arc-length positions ``s_j`` [m], j = 1..n, of the samples of one move.

    Without ramps the move takes ``n = ceil(L / (F Ts))`` equal steps (the feed
    is lowered by less than one step so the end falls on a sample). With
    ``accel`` [m/s^2] the feed follows a trapezoid (or triangle) that starts
    and ends at rest, time-scaled to end exactly on sample n.
    """
    n = _step_count(length, feed, ts, accel)
    if accel is None or length <= 0.0:
        return length * np.arange(1, n + 1) / n
    v = min(feed, math.sqrt(accel * length))
    ta = v / accel
    T = length / v + ta
    scale = T / (n * ts)  # time compression factor <= 1
    t = np.arange(1, n + 1) * ts * scale
    s = np.where(
        t < ta,
        0.5 * accel * t * t,
        np.where(t <= T - ta, v * (t - 0.5 * ta), length - 0.5 * accel * (T - t) ** 2),
    )
    s[-1] = length
    return s


# ----------------------------------------------------------------------------
# arc interpolation


def arc_points(arc: Arc, s: np.ndarray, scheme: str, n_arc_correction: int = 12) -> np.ndarray:
    """The scheme's points (without the final snap) at path positions ``s``
    (j = 1..n) of ``arc``; shape (n, 2)."""
    if scheme not in SCHEMES:
        raise ValueError(f"unknown interpolation scheme {scheme!r}; choose one of {', '.join(SCHEMES)}")
    s = np.asarray(s, dtype=float)
    cx, cy = arc.center
    R = arc.radius
    sg = arc.direction_sign
    theta = arc.start_angle + sg * s / R
    if scheme == "exact":
        return np.stack([cx + R * np.cos(theta), cy + R * np.sin(theta)], axis=-1)
    out = np.empty((s.size, 2))
    if scheme == "direct":
        # eq. (16): p(i+1) = R [A cos th(i) - B sin th(i), A sin th(i) + B cos th(i)]
        th_prev = np.concatenate([[arc.start_angle], theta[:-1]])
        alpha = sg * np.diff(np.concatenate([[0.0], s])) / R
        Av, Bv = np.cos(alpha), np.sin(alpha)
        out[:, 0] = cx + R * (Av * np.cos(th_prev) - Bv * np.sin(th_prev))
        out[:, 1] = cy + R * (Av * np.sin(th_prev) + Bv * np.cos(th_prev))
        return out
    x, y = arc.start[0] - cx, arc.start[1] - cy
    s_prev = 0.0
    for j in range(s.size):
        a = (s[j] - s_prev) / R
        s_prev = s[j]
        if scheme == "grbl" and n_arc_correction > 0 and (j + 1) % n_arc_correction == 0:
            x, y = R * math.cos(theta[j]), R * math.sin(theta[j])
        else:
            A, B = rotation_coefficients(scheme, a)
            B *= sg
            x, y = A * x - B * y, A * y + B * x
        out[j, 0] = cx + x
        out[j, 1] = cy + y
    return out


@dataclass(frozen=True)
class ArcError:
    """An interpolator's own error on one arc (no servo involved) [m]."""

    max_radial_drift_m: float  # max |r - R| over the scheme's points
    end_radial_drift_m: float  # r - R of the scheme's last point (before the snap)
    chord_error_m: float  # max distance between a chord and the true arc
    steps: int


def arc_error(arc: Arc, ts_s: float, scheme: str, accel: float | None = None, n_arc_correction: int = 12) -> ArcError:
    """Radial drift and chord error of ``scheme`` on ``arc`` at ``ts_s``."""
    s = path_steps(arc.length, arc.feed_m_s, ts_s, accel)
    p = arc_points(arc, s, scheme, n_arc_correction)
    c = np.asarray(arc.center)
    r = np.hypot(p[:, 0] - c[0], p[:, 1] - c[1])
    allp = np.vstack([np.asarray(arc.start)[None, :], p])
    mid = 0.5 * (allp[1:] + allp[:-1])
    chord = arc.radius - np.hypot(mid[:, 0] - c[0], mid[:, 1] - c[1])
    return ArcError(
        max_radial_drift_m=float(np.max(np.abs(r - arc.radius))),
        end_radial_drift_m=float(r[-1] - arc.radius),
        chord_error_m=float(np.max(chord)),
        steps=int(s.size),
    )


# ----------------------------------------------------------------------------
# the interpolator


class Interpolator:
    """Setpoints of a whole program, sample by sample.

    Parameters
    ----------
    program : Program
    ts_ns : int
        Sampling period [ns] (see :func:`sampling_period_ns`).
    scheme : str
        Circular interpolation scheme, one of :data:`SCHEMES`.
    blu_m : float, (float, float) or None
        If given, setpoints are quantised to BLU words: ``round(p / BLU) BLU``
        (one BLU for both axes, or one per axis).
    accel_m_s2 : float or None
        Trapezoidal ramps at start and end of each move; ``None`` (default, as
        in the paper) starts each move at full feed.
    settle_s : float
        Hold the end point this long [s] after the program so the drives
        settle; also the dwell after each rapid (G0) that precedes a cut
        (exact stop, like a laser cutter's pierce dwell).
    planner : cnc_interp.planner.PlannerConfig or None
        ``None`` or mode ``none``: the paper's constant feed (``path_steps``
        per block, with the optional ``accel_m_s2`` ramps). Otherwise the
        samples follow the planned profile ``v(s)`` along the planned
        (blended) path (:mod:`cnc_interp.planner`); ``accel_m_s2`` must then
        be None (the machine limits set the acceleration).

    Sample ``k`` (``k = 0 .. n_samples - 1``) is at ``t_k = k ts``: ``pos[k]``
    [m] (quantised if ``blu_m``), ``vel[k] = (p[k+1] - p[k]) / Ts`` [m/s] (the
    average velocity over the coming sample, eq. 10, from unquantised points;
    0 on the last sample), ``segment[k]`` the index of the segment the sample
    lies on, ``path_s[k]`` its position along the programmed path [m] (arc
    length from the program start). ``pos[0]`` is the program's start point. The same arrays serve the
    node (:meth:`sample`) and the batch simulation.
    """

    def __init__(
        self,
        program: Program,
        ts_ns: int,
        scheme: str = "exact",
        *,
        blu_m: float | tuple[float, float] | None = None,
        accel_m_s2: float | None = None,
        settle_s: float = 0.1,
        n_arc_correction: int = 12,
        planner=None,
    ):
        if int(ts_ns) != ts_ns or ts_ns <= 0:
            raise ValueError(f"ts_ns must be a positive integer [ns], got {ts_ns!r}")
        if scheme not in SCHEMES:
            raise ValueError(f"unknown interpolation scheme {scheme!r}; choose one of {', '.join(SCHEMES)}")
        if blu_m is not None:
            b = np.broadcast_to(np.asarray(blu_m, dtype=float), (2,))
            if not np.all(np.isfinite(b)) or np.any(b <= 0):
                raise ValueError(f"blu_m must be > 0 [m] (one value or one per axis) or None, got {blu_m!r}")
            blu_m = float(b[0]) if b[0] == b[1] else (float(b[0]), float(b[1]))
        if accel_m_s2 is not None and (not math.isfinite(accel_m_s2) or accel_m_s2 <= 0):
            raise ValueError(f"accel_m_s2 must be > 0 [m/s^2] or None, got {accel_m_s2!r}")
        if not math.isfinite(settle_s) or settle_s < 0:
            raise ValueError(f"settle_s must be >= 0 [s], got {settle_s!r}")
        self.program = program
        self.ts_ns = int(ts_ns)
        self.ts_s = self.ts_ns * 1e-9
        self.scheme = scheme
        self.blu_m = blu_m
        self.accel_m_s2 = accel_m_s2
        self.settle_s = float(settle_s)
        self.n_arc_correction = int(n_arc_correction)
        self.planner = planner if planner is not None and planner.active else None
        self.plan = None
        self.planned_speed_m_s = None
        if self.planner is not None and accel_m_s2 is not None:
            raise ValueError("--accel ramps belong to planner none; the other planners take the machine limits")
        self._build()

    def _build(self):

        settle_steps = self.settle_s / self.ts_s
        if not math.isfinite(settle_steps) or settle_steps > 1e15:
            raise ValueError(
                f"a settle (hold) time of {self.settle_s:g} s at Ts = {self.ts_s * 1e3:.6g} ms needs "
                f"{settle_steps:.3g} samples: far more than any memory holds"
            )
        n_settle = int(math.ceil(settle_steps - 1e-9)) if self.settle_s > 0 else 0
        segs = self.program.segments
        rapid = [getattr(sg, "rapid", False) for sg in segs]
        settle_after = [
            bool(n_settle) and rapid[i] and i + 1 < len(segs) and not rapid[i + 1] for i in range(len(segs))
        ]
        n_steps = [_step_count(sg.length, sg.feed_m_s, self.ts_s, self.accel_m_s2) for sg in segs]
        n_total = 1 + sum(n_steps) + n_settle * (1 + sum(settle_after))
        check_samples(n_total, self.ts_s, n_segments=len(segs))  # before anything is allocated
        if self.planner is None:
            exact, segment, path_s = self._constant_feed(n_steps, settle_after, n_settle)
        else:
            pts = [np.asarray(self.program.start, dtype=float)[None, :]]
            seg = [np.zeros(1, dtype=np.int64)]
            along = [np.zeros(1)]  # commanded path position: arc length from the program start
            self._build_planned(pts, seg, along, n_settle)
            if n_settle:
                pts.append(np.repeat(np.asarray(segs[-1].end, dtype=float)[None, :], n_settle, 0))
                seg.append(np.full(n_settle, len(segs) - 1, dtype=np.int64))
                along.append(np.full(n_settle, self.program.length))
            exact, segment, path_s = np.concatenate(pts), np.concatenate(seg), np.concatenate(along)
        vel = np.zeros_like(exact)
        vel[:-1] = np.diff(exact, axis=0) / self.ts_s
        self.pos_unquantised = exact
        if self.blu_m is not None:
            blu = np.asarray(self.blu_m, dtype=float)
            self.pos = np.round(exact / blu) * blu
        else:
            self.pos = exact
        self.vel = vel
        self.segment = segment
        self.path_s = path_s
        self.n_program_samples = exact.shape[0] - n_settle
        for a in (self.pos, self.vel, self.segment, self.pos_unquantised, self.path_s):
            a.setflags(write=False)

    def _constant_feed(self, n_steps: list, settle_after: list, n_settle: int):
        """``(pos, segment, path_s)`` of the paper's constant feed (planner
        none): the samples of every block at once, as numpy columns.

        Block i of length L_i takes n_i steps (:func:`path_steps`):
        ``s_j = L_i j / n_i`` (or the trapezoid of ``accel_m_s2``), its points
        are ``point_at(s_j)`` (:func:`cnc_interp.program.table.points_at`; arcs
        by :func:`arc_points` for the schemes other than ``exact``), its last
        point is its programmed end, and its path position is ``S_i + s_j``
        with ``S_i`` the lengths before it summed in order. After a rapid
        followed by a cut, and after the program, ``n_settle`` samples hold
        the end point. Every value is the one :func:`path_steps` and the
        segment's ``point_at`` give for that block alone (same operations,
        elementwise)."""

        prog = self.program
        t = prog.table
        S = t.size
        n = np.asarray(n_steps, dtype=np.int64)
        m = int(n.sum())
        first = np.cumsum(n) - n  # each block's first move sample among the move samples
        segi = np.repeat(np.arange(S, dtype=np.int64), n)
        j = (np.arange(m, dtype=np.int64) - first[segi] + 1).astype(float)  # 1 .. n_i within block i
        L = t.length[segi]
        if self.accel_m_s2 is None:
            s = L * j / n.astype(float)[segi]
        else:
            acc, ts = self.accel_m_s2, self.ts_s
            # per block as path_steps; a zero-length block (one sample at its start, no ramp) gives s = 0 here too
            v = [
                min(f, math.sqrt(acc * ln)) if ln > 0.0 else 1.0
                for f, ln in zip(t.feed_m_s.tolist(), t.length.tolist())
            ]
            ta = [vi / acc if ln > 0.0 else 0.0 for vi, ln in zip(v, t.length.tolist())]
            T = [ln / vi + tai for ln, vi, tai in zip(t.length.tolist(), v, ta)]
            scale = [Ti / (ni * ts) for Ti, ni in zip(T, n_steps)]
            v, ta, T, scale = (np.asarray(c, dtype=float)[segi] for c in (v, ta, T, scale))
            tt = j * ts * scale
            s = np.where(
                tt < ta, 0.5 * acc * tt * tt, np.where(tt <= T - ta, v * (tt - 0.5 * ta), L - 0.5 * acc * (T - tt) ** 2)
            )
        last = first + n - 1
        if self.accel_m_s2 is not None:
            s[last] = t.length
        p = points_at(t, segi, s)
        if self.scheme != "exact":
            segs = prog.segments
            for i in np.flatnonzero(t.arc).tolist():
                lo, hi = int(first[i]), int(first[i] + n[i])
                p[lo:hi] = arc_points(segs[i], s[lo:hi], self.scheme, self.n_arc_correction)
        p[last, 0] = t.ex
        p[last, 1] = t.ey
        s0 = np.fromiter(accumulate(t.length.tolist()[:-1], initial=0.0), float, S)  # S_i, summed in order
        held = np.asarray(settle_after, dtype=bool)
        extra = np.where(held, n_settle, 0)
        start = 1 + np.cumsum(n + extra) - (n + extra)  # each block's first sample in the run
        total = 1 + m + int(extra.sum()) + n_settle
        pos = np.empty((total, 2))
        segment = np.empty(total, dtype=np.int64)
        path_s = np.empty(total)
        pos[0] = prog.start
        segment[0] = 0
        path_s[0] = 0.0
        at = start[segi] + j.astype(np.int64) - 1
        pos[at] = p
        segment[at] = segi
        path_s[at] = s0[segi] + s
        if n_settle:
            # exact stop after a rapid (the pierce dwell of a laser cutter): the axes catch up
            # before the cut starts, so the rapid's lag is not carried into the contour;
            # and the hold at the end of the program
            hold = np.append(np.flatnonzero(held), S - 1)
            h0 = np.append(start[held] + n[held], total - n_settle)
            at = (h0[:, None] + np.arange(n_settle)[None, :]).ravel()
            who = np.repeat(hold, n_settle)
            pos[at, 0] = t.ex[who]
            pos[at, 1] = t.ey[who]
            segment[at] = who
            after = np.append(s0[1:], s0[-1] + float(t.length[-1]))  # the path position after block i
            path_s[at] = after[who]
        return pos, segment, path_s

    def _build_planned(self, pts, seg, along, n_settle):
        """The planned profile at the samples, runs between stops each ending
        on a sample; the pierce dwell after a rapid that precedes a cut."""

        self.plan = plan(self.program, self.planner, self.ts_s)
        n_filter = self.plan.filter_samples
        # counted before the samples are made (--amax 1e-20 asked numpy for 3 PiB before)
        m, n_runs = self.plan.sample_count(self.ts_s)
        total = m + n_runs * (n_filter - 1 + n_settle)
        if not total <= 1e15:
            raise ValueError(
                f"the planned motion ({self.plan.motion_time_s:.3g} s at the planner's limits) needs "
                f"{total:.3g} samples at Ts = {self.ts_s * 1e3:.6g} ms: far more than any memory holds; "
                "raise --amax / --jmax (or the preset's limits)"
            )
        check_samples(int(total), self.ts_s, n_segments=len(self.program.segments))  # before anything is allocated
        ps = self.plan.sample(self.ts_s)
        pos = ps.pos
        if self.scheme != "exact":
            pos = pos.copy()
            pc = self.plan.pieces
            segs = self.program.segments
            seg_s0 = np.concatenate([[0.0], np.cumsum([sg.length for sg in segs])])  # programmed path position
            for p in np.flatnonzero(pc.is_arc & ~pc.blend):
                idx = np.flatnonzero(ps.piece == p)
                if idx.size:
                    arc = segs[int(pc.seg[p])]
                    s_local = ps.path_s[idx] - seg_s0[int(pc.seg[p])]  # from the arc's programmed start
                    pos[idx] = arc_points(arc, s_local, self.scheme, self.n_arc_correction)
        rapid = self.plan.pieces.rapid
        speed = [np.zeros(1)]
        lo = 0
        prev = np.asarray(self.program.start, dtype=float)
        for r, e in enumerate(ps.run_end.tolist()):
            if n_filter > 1:  # the jerk filter (planner/jerk_filter.py), run by run
                c = lo + centre_index(e + 1 - lo, n_filter)
                pts.append(moving_average(pos[lo : e + 1], prev, pos[e], n_filter))
                seg.append(ps.segment[c])
                along.append(ps.path_s[c])
                speed.append(moving_average(ps.speed[lo : e + 1], 0.0, 0.0, n_filter))
            else:
                pts.append(pos[lo : e + 1])
                seg.append(ps.segment[lo : e + 1])
                along.append(ps.path_s[lo : e + 1])
                speed.append(ps.speed[lo : e + 1])
            prev = pos[e]
            lo = e + 1
            nxt = r + 1 < ps.run_end.size and not rapid[int(ps.run_first_piece[r + 1])]
            if n_settle and nxt and rapid[int(ps.run_last_piece[r])]:
                pts.append(np.repeat(pos[e][None, :], n_settle, 0))
                seg.append(np.full(n_settle, ps.segment[e], dtype=np.int64))
                along.append(np.full(n_settle, ps.path_s[e]))
                speed.append(np.zeros(n_settle))
        if n_settle:
            speed.append(np.zeros(n_settle))
        self.planned_speed_m_s = np.concatenate(speed)  # planned path speed at each sample [m/s]
        self.planned_speed_m_s.setflags(write=False)

    @property
    def n_samples(self) -> int:
        return int(self.pos.shape[0])

    @property
    def t_s(self) -> np.ndarray:
        """Sample times [s], from the integer index (never accumulated)."""
        return np.arange(self.n_samples) * self.ts_ns * 1e-9

    def stamp_ns(self, k: int) -> int:
        return int(k) * self.ts_ns

    def sample(self, k: int) -> tuple[np.ndarray, np.ndarray]:
        """``(pos [m], vel [m/s])`` of sample ``k``, each shape (2,)."""
        return self.pos[k], self.vel[k]

    def arc_errors(self) -> list[tuple[int, ArcError]]:
        """``(segment index, ArcError)`` for every arc of the program."""
        return [
            (i, arc_error(s, self.ts_s, self.scheme, self.accel_m_s2, self.n_arc_correction))
            for i, s in enumerate(self.program.segments)
            if isinstance(s, Arc)
        ]


__all__ = [
    "SCHEMES",
    "TS_RULES",
    "Interpolator",
    "ArcError",
    "arc_error",
    "arc_points",
    "drift_per_revolution",
    "path_steps",
    "rotation_coefficients",
    "sampling_period_ns",
    "Line",
    "Arc",
    "Program",
]
