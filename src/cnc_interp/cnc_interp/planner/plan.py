"""The planner: a program and a :class:`PlannerConfig` to a speed profile
``v(s)`` along the planned path, sampled at ``Ts`` by the interpolator.

Per piece the speed cap and the tangential acceleration are:

- line of direction ``t``: ``vc = min(F, min_i vmax_i/|t_i|)``,
  ``a = min_i amax_i/|t_i|``; rapids at the rapid rate instead of F;
- arc of radius ``R`` (programmed or blend): with the isotropic bound
  ``amax = min_i amax_i`` (the direction turns) and ``v_dirs`` the speed
  every direction of the arc allows (``min_i vmax_i`` on a whole circle;
  programmed arcs are split into chunks of at most pi/32, each with its
  own, :mod:`.arcs`)::

      vc = min(F, v_dirs, sqrt(a_n R)),   a_n = (sqrt 3 / 2) amax
      a  = sqrt(amax^2 - (vc^2 / R)^2)          (>= amax / 2)

  so that the tangential and the normal acceleration together,
  ``sqrt(a^2 + (v^2/R)^2)``, never exceed ``amax`` (LinuxCNC keeps the same
  split: half of amax for the tangential part on arcs). That split is the
  first candidate only: :func:`choose_arc_limits` also plans each arc run on
  the ladder of :mod:`.arc_ladder` (the normal acceleration takes what the
  tangential one leaves; cruise at ``sqrt(amax R)``) and keeps, per run,
  the faster.

Junction caps (:mod:`.blend`), the passes (:mod:`.junction`) and a trapezoid
per piece (:mod:`.profiles`) follow. The profile is split into runs at every
stop (junction speed 0); each run is stretched by ``sigma = T / (n Ts) <= 1``
(``n = ceil(T / Ts)``) so that it ends exactly on a sample: speeds scale by
``sigma``, accelerations by ``sigma^2``, so the limits still hold.

With ``jmax`` set, ``exact-stop`` runs every block as a jerk-limited
S-curve (ruckig) from rest to rest; ``blend`` stays acceleration-limited
here and the interpolator averages its sampled runs over ``2 amax / jmax``
(:mod:`.jerk_filter`), so it plans for a sampling period: its blends keep
the filter's rounding free of P. ``junction-deviation`` (grbl's velocity
steps at the junctions) has no jerk limit and refuses one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cnc_interp.planner.arcs import arc_speed_caps, split_arcs
from cnc_interp.planner.blend import Pieces, build_pieces
from cnc_interp.planner.config import PlannerConfig
from cnc_interp.planner.jerk_filter import deviation_bound_m, tolerance_error, window_samples
from cnc_interp.planner.junction import junction_deviation_speed, plan_junction_speeds, window_caps
from cnc_interp.planner.profiles import Trapezoids
from cnc_interp.planner.scurve import rest_to_rest_samples, scurve_durations, scurve_limits

ARC_NORMAL_SHARE = math.sqrt(3.0) / 2.0


@dataclass(frozen=True)
class PlanSamples:
    """The plan at the sampling instants (sample 0, the start, excluded)."""

    pos: np.ndarray  # (M, 2) [m]
    piece: np.ndarray
    segment: np.ndarray  # programmed segment index
    path_s: np.ndarray  # programmed path position [m]
    speed: np.ndarray  # planned path speed [m/s] (after the stretch)
    run_end: np.ndarray  # index (into these arrays) of each run's last sample
    run_last_piece: np.ndarray
    run_first_piece: np.ndarray


@dataclass(frozen=True)
class Plan:
    """A planned speed profile along the pieces of a program (:func:`plan`):
    per piece its speed cap, tangential acceleration and duration, the
    junction speeds, and the trapezoids (or, for ``exact-stop`` with
    ``jmax``, the jerks of the S-curves); :meth:`sample` gives the setpoints."""

    config: PlannerConfig
    pieces: Pieces
    vcap: np.ndarray  # per piece [m/s]
    acc: np.ndarray  # per piece tangential acceleration [m/s^2]
    jerk: np.ndarray | None  # per piece tangential jerk [m/s^3] (exact-stop S-curves)
    v_junction: np.ndarray  # n + 1 [m/s]
    profile: Trapezoids | None
    durations: np.ndarray  # per piece [s] (before the stretch)
    filter_samples: int = 1  # the jerk filter's length L [samples] (1: none)
    ts_s: float | None = None  # the sampling period the plan was made for (blend with jmax)

    @property
    def n_pieces(self) -> int:
        return len(self.pieces)

    @property
    def motion_time_s(self) -> float:
        """The planned cycle time [s] before the runs are stretched onto samples."""
        return float(np.sum(self.durations))

    def runs(self) -> list[tuple[int, int]]:
        """``(first, last)`` piece of each run between two stops."""
        n = self.n_pieces
        stops = np.flatnonzero(self.v_junction[1:n] == 0.0) + 1
        firsts = np.concatenate([[0], stops])
        lasts = np.concatenate([stops - 1, [n - 1]])
        return list(zip(firsts.tolist(), lasts.tolist()))

    def sample_count(self, ts_s: float) -> tuple[float, int]:
        """``(samples, runs)`` :meth:`sample` would give at ``ts_s``, counted
        without allocating them (a float: inf, or beyond any memory, for a
        plan whose limits forbid motion, e.g. ``--amax 1e-20``)."""
        runs = np.asarray(self.runs(), dtype=np.int64)
        t0 = np.concatenate([[0.0], np.cumsum(self.durations)])
        r_T = t0[runs[:, 1] + 1] - t0[runs[:, 0]]
        with np.errstate(over="ignore", invalid="ignore"):
            steps = np.ceil(r_T / ts_s - 1e-9)
        if not np.all(np.isfinite(steps)):
            return math.inf, int(runs.shape[0])
        return float(np.maximum(1.0, steps).sum()), int(runs.shape[0])

    def sample(self, ts_s: float) -> PlanSamples:
        """The profile at ``t = k Ts`` (see the module docstring).

        Parameters
        ----------
        ts_s : float
            The sampling period Ts [s].

        Returns
        -------
        PlanSamples
            Position [m], piece, segment, path position [m] and speed [m/s]
            at every sample after the start; each run between two stops is
            stretched to end exactly on a sample, on its target, at rest.
        """
        runs = np.asarray(self.runs(), dtype=np.int64)
        t0 = np.concatenate([[0.0], np.cumsum(self.durations)])
        r_t0 = t0[runs[:, 0]]
        r_T = t0[runs[:, 1] + 1] - r_t0
        r_n = np.maximum(1, np.ceil(r_T / ts_s - 1e-9).astype(np.int64))
        sigma = r_T / (r_n * ts_s)
        M = int(r_n.sum())
        run = np.repeat(np.arange(runs.shape[0]), r_n)
        first = np.concatenate([[0], np.cumsum(r_n)[:-1]])
        j = np.arange(M) - first[run] + 1
        tau = j * ts_s * sigma[run]  # time within the run (unstretched profile)
        tg = r_t0[run] + tau
        p = np.searchsorted(t0, tg, side="right") - 1
        p = np.clip(p, runs[run, 0], runs[run, 1])
        if self.jerk is not None:
            s, v = self._scurve_at(p, tg - t0[p])
        else:
            assert self.profile is not None, "a plan without S-curves has its trapezoids"
            s, v, _ = self.profile.at(p, tg - t0[p])
        L = self.pieces.length[p]
        s = np.clip(s, 0.0, L)
        end = first + r_n - 1
        s[end] = L[end]  # every run ends exactly on its target
        v = np.clip(v, 0.0, None) * sigma[run]
        v[end] = 0.0  # a run ends at rest
        pos = self.pieces.point_at(p, s)
        pos[end] = self.pieces.p1[p[end]]  # on the target exactly
        return PlanSamples(pos, p, self.pieces.seg[p], self.pieces.path_s_at(p, s), v, end, runs[:, 1], runs[:, 0])

    def _scurve_at(self, p, t):

        return rest_to_rest_samples(self, p, t)


def piece_limits(
    pieces: Pieces, config: PlannerConfig, directional: bool = True, normal_share: float = ARC_NORMAL_SHARE
) -> tuple[np.ndarray, np.ndarray]:
    """Speed cap and tangential acceleration of every piece (module
    docstring); ``directional`` False: arcs at ``min_i vmax_i`` all round;
    ``normal_share`` the share ``a_n / amax`` an arc may spend on ``v^2/R``."""
    lim = config.limits
    assert lim is not None, "an active planner has limits (checked at construction)"
    assert lim.rapid_m_s is not None, "MachineLimits sets the rapid rate (min vmax when not given)"
    feed = np.where(pieces.rapid, lim.rapid_m_s, pieces.feed)
    vc_line = np.minimum(feed, lim.v_along(pieces.u))
    a_line = lim.a_along(pieces.u)
    R = np.where(pieces.is_arc, pieces.radius, 1.0)
    a_iso = lim.a_iso_m_s2
    v_dirs = arc_speed_caps(pieces, lim.vmax_m_s) if directional else lim.v_iso_m_s  # (arcs.py)
    vc_arc = np.minimum(np.minimum(feed, v_dirs), np.sqrt(normal_share * a_iso * R))
    a_arc = np.sqrt(np.maximum(a_iso * a_iso - (vc_arc * vc_arc / R) ** 2, 0.25 * a_iso * a_iso))
    return np.where(pieces.is_arc, vc_arc, vc_line), np.where(pieces.is_arc, a_arc, a_line)


#: the shares a_n / amax the planner tries on arcs whose speed v^2/R caps (besides sqrt 3 / 2)
ARC_NORMAL_SHARES_TRIED = (0.6, 0.35)
ADAPT_STEPS = 3  # rounds of the monotone per-arc step of choose_arc_limits


def choose_arc_limits(pieces, config, junction_caps):
    """Each arc's speed cap and tangential acceleration belong together:
    ``a_t = sqrt(amax^2 - (vc^2/R)^2)``, so a higher cap costs acceleration,
    which only pays where the machine cruises. Candidates (each legal on its
    own): the isotropic caps (``min_i vmax_i``, ``a_n = (sqrt 3/2) amax``);
    those with the chunks the first plan crosses at their cap from end to end
    raised to what their directions allow (:mod:`.arcs`); smaller normal
    shares :data:`ARC_NORMAL_SHARES_TRIED` on every arc (a slower top speed
    on a small arc, a faster ramp); and per arc the smallest share whose cap
    still allows the peak speed the first plan reaches on it (that plan stays
    legal with the larger a_t, so the passes only go faster). Each candidate
    is planned; per run between two stops (the runs plan independently) the
    fastest is kept."""
    vc0, acc0 = piece_limits(pieces, config, directional=False)
    if not np.any(pieces.is_arc):
        return vc0, acc0  # lines only: one candidate, no trial plans
    vc1, acc1 = piece_limits(pieces, config, directional=True)

    def plan_of(vc, acc):
        vj = plan_junction_speeds(junction_caps(vc, acc), acc, pieces.length)
        return vj, Trapezoids.of(vj[:-1], vj[1:], vc, acc, pieces.length)

    vj0, prof0 = plan_of(vc0, acc0)
    t0 = prof0.duration
    run = np.concatenate([[0], np.cumsum(vj0[1:-1] == 0.0)])  # run number of each piece
    cands = [(vc0, acc0, t0)]
    full = (vj0[:-1] >= vc0 * (1 - 1e-9)) & (vj0[1:] >= vc0 * (1 - 1e-9))
    up = full & (vc1 > vc0)
    if np.any(up):
        vc, acc = np.where(up, vc1, vc0), np.where(up, acc1, acc0)
        cands.append((vc, acc, plan_of(vc, acc)[1].duration))
    # per arc the smallest share whose cap still allows the speeds the first plan reaches on it: that plan
    # stays legal with the larger a_t, so the passes can only go faster (a monotone step)
    shares = [piece_limits(pieces, config, directional=False, normal_share=k) for k in ARC_NORMAL_SHARES_TRIED]
    for vc, acc in shares:
        if np.any(vc < vc0):
            cands.append((vc, acc, plan_of(vc, acc)[1].duration))
    vc_ad, acc_ad, prof = vc0, acc0, prof0
    for _ in range(ADAPT_STEPS):
        changed = False
        for vc, acc in shares:  # decreasing shares: the last that fits is the smallest
            fits = pieces.is_arc & (vc >= prof.vp * (1 + 1e-12)) & (acc > acc_ad)
            if np.any(fits):
                vc_ad, acc_ad, changed = np.where(fits, vc, vc_ad), np.where(fits, acc, acc_ad), True
        if not changed:
            break
        prof = plan_of(vc_ad, acc_ad)[1]
        cands.append((vc_ad, acc_ad, prof.duration))

    def best_of(cands):
        times = np.array([np.bincount(run, t, minlength=run[-1] + 1) for _, _, t in cands])
        best = np.argmin(times, axis=0)[run]  # per piece: its run's fastest candidate
        return np.choose(best, [c[0] for c in cands]), np.choose(best, [c[1] for c in cands])

    vc, acc = best_of(cands) if len(cands) > 1 else (vc0, acc0)
    # the time optimum on arcs: normal acceleration from what the tangential leaves (arc_ladder.py)
    from cnc_interp.planner.arc_ladder import LADDER_ROUNDS, ladder_limits

    vj, prof = plan_of(vc, acc)
    dur = prof.duration
    nrun = run[-1] + 1
    for _ in range(LADDER_ROUNDS):
        vcl, accl = ladder_limits(pieces, config, vj, vc, acc)
        vjl, profl = plan_of(vcl, accl)
        better = np.bincount(run, profl.duration, minlength=nrun) < np.bincount(run, dur, minlength=nrun)
        if not np.any(better):
            break
        # the runs plan independently (a stop between them): the faster run's plan is that run's plan
        pick = better[run]
        vc, acc = np.where(pick, vcl, vc), np.where(pick, accl, acc)
        vj = np.where(np.append(pick, pick[-1]), vjl, vj)
        dur = np.where(pick, profl.duration, dur)
    return vc, acc


MAX_RAMP_S = 1e6  # the longest acceleration ramp amax / jmax [s] a plan is made for (11 days)


def check_jerk(lim) -> None:
    """Refuse (ValueError, naming --jmax) a jerk limit so low that one
    acceleration ramp, ``amax / jmax``, lasts more than :data:`MAX_RAMP_S`:
    no such motion fits in memory, and ``--jmax 1e-300`` overflowed the jerk
    filter's length (blend) or failed inside ruckig (exact-stop) before."""
    if lim.jmax_m_s3 is None:
        return
    ramp = max(a / j for a, j in zip(lim.amax_m_s2, lim.jmax_m_s3))
    if not (math.isfinite(ramp) and ramp <= MAX_RAMP_S):
        raise ValueError(
            f"the jerk limit {min(lim.jmax_m_s3) * 1e3:.3g} mm/s^3 needs {ramp:.3g} s to reach the acceleration "
            f"limit {max(lim.amax_m_s2) * 1e3:.3g} mm/s^2 (more than {MAX_RAMP_S:.0e} s: no such motion fits in "
            f"memory); raise --jmax (or the preset's jmax_m_s3)"
        )


def jerk_filter_margin(config: PlannerConfig, ts_s: float | None) -> tuple[int, float]:
    """``(L, delta)``: the jerk filter's length [samples] and its rounding
    bound [m] for ``blend`` with ``jmax`` (``(1, 0)`` otherwise)."""

    lim = config.limits
    if config.spec.jerk != "filter":
        return 1, 0.0
    assert lim is not None, "an active planner has limits (checked at construction)"
    if lim.jmax_m_s3 is None:
        return 1, 0.0
    if ts_s is None or not ts_s > 0:
        raise ValueError("blend with jmax plans for a sampling period (its jerk filter): pass ts_s")
    delta = deviation_bound_m(lim, ts_s)
    return (1, 0.0) if delta == 0.0 else (window_samples(lim, ts_s), delta)


def _programmed_moves(program, pieces) -> np.ndarray:
    """Per piece a nondecreasing group number: each piece its own, except the
    first piece of a segment that ``continues`` the previous one's programmed
    move (a spline's or spiral's biarcs, tangent, no blend between them),
    which joins the group before it."""
    cont = np.array([bool(getattr(sg, "continues", False)) for sg in program.segments])
    n = len(pieces)
    seg = pieces.seg
    join = np.zeros(n, dtype=bool)
    if n > 1 and cont.any():
        join[1:] = cont[seg[1:]] & (seg[1:] != seg[:-1]) & ~pieces.blend[1:] & ~pieces.blend[:-1]
    return np.cumsum(~join) - 1


def plan(program, config: PlannerConfig, ts_s: float | None = None) -> Plan:
    """The time-parametrised path of ``program`` under the machine's limits.

    Parameters
    ----------
    program : Program
        The path.
    config : PlannerConfig
        The mode (:mod:`cnc_interp.planner.modes`), the limits and the
        tolerances; ``none`` has no plan.
    ts_s : float, optional
        The sampling period [s]; needed by ``blend`` with ``jmax`` only (its
        jerk filter, :func:`jerk_filter_margin`).

    Returns
    -------
    Plan
        Pieces, their speed and acceleration caps, junction speeds and
        profiles; ``Plan.sample(ts_s)`` gives the setpoints.

    Raises
    ------
    ValueError
        For planner ``none`` (no plan: the constant feed); for ``blend`` with
        ``jmax`` without a positive ``ts_s``, or with a path tolerance P (G64
        P or the preset's) smaller than the jerk filter's rounding; for a
        program with no move of non-zero length; when ruckig cannot plan an
        ``exact-stop`` S-curve.

    Notes
    -----
    Linear in the number of blocks: junction speeds by one forward and one
    backward pass (:mod:`.junction`), trapezoids per piece (:mod:`.profiles`).
    """
    if not config.active:
        raise ValueError("planner 'none' has no plan: the interpolator runs the paper's constant feed")
    lim = config.limits
    assert lim is not None, "an active planner has limits (checked at construction)"
    check_jerk(lim)
    n_filter, margin = jerk_filter_margin(config, ts_s)

    def refuse_tol(p_m, seg_index, own):

        where = (
            f"G64 P at line {getattr(program.segments[seg_index], 'line_no', 0)}"
            if own
            else "--blend-tol, or the preset's path_tol_m"
        )
        raise ValueError(tolerance_error(lim, ts_s, p_m, where))

    pieces = build_pieces(
        program,
        config.spec,
        config.p_m,
        config.q_m,
        jd_cap=lambda th, to, ti, d: junction_deviation_speed(th, to, ti, d, lim),
        p_margin_m=margin,
        refuse_tol=refuse_tol,
    )
    group = None
    jerk_stop = config.spec.jerk == "scurve" and lim.jmax_m_s3 is not None
    if not jerk_stop:  # ruckig: one move per block
        moves = _programmed_moves(program, pieces)
        pieces, group = split_arcs(pieces)
        group = moves[group]  # a look-ahead window counts programmed moves (a spline's biarcs are one)
    n = len(pieces)
    vc, acc = piece_limits(pieces, config, directional=not jerk_stop)

    def junction_caps(vc, acc):
        cap = np.zeros(n + 1)
        cap[1:n] = np.minimum(np.minimum(pieces.cap_after[:-1], vc[:-1]), vc[1:])
        return np.minimum(cap, window_caps(acc, pieces.length, config.lookahead_blocks, group))

    if jerk_stop:
        vc, acc, jerk = scurve_limits(pieces, vc, acc, lim)
        vj = np.zeros(n + 1)
        return Plan(config, pieces, vc, acc, jerk, vj, None, scurve_durations(pieces.length, vc, acc, jerk))
    vc, acc = choose_arc_limits(pieces, config, junction_caps)
    cap = junction_caps(vc, acc)
    vj = plan_junction_speeds(cap, acc, pieces.length)
    prof = Trapezoids.of(vj[:-1], vj[1:], vc, acc, pieces.length)
    return Plan(config, pieces, vc, acc, None, vj, prof, prof.duration, n_filter, ts_s if n_filter > 1 else None)
