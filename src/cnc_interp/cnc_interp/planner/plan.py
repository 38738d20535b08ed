"""The planner: a program and a :class:`PlannerConfig` to a speed profile
``v(s)`` along the planned path, sampled at ``Ts`` by the interpolator.

Per piece the speed cap and the tangential acceleration are:

- line of direction ``t``: ``vc = min(F, min_i vmax_i/|t_i|)``,
  ``a = min_i amax_i/|t_i|``; rapids at the rapid rate instead of F;
- arc of radius ``R`` (programmed or blend): with the isotropic bounds
  ``vmax = min_i vmax_i``, ``amax = min_i amax_i`` (the direction turns)::

      vc = min(F, vmax, sqrt(a_n R)),   a_n = (sqrt 3 / 2) amax
      a  = sqrt(amax^2 - (vc^2 / R)^2)          (>= amax / 2)

  so that the tangential and the normal acceleration together,
  ``sqrt(a^2 + (v^2/R)^2)``, never exceed ``amax`` (LinuxCNC keeps the same
  split: half of amax for the tangential part on arcs).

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

from .blend import Pieces, build_pieces
from .config import PlannerConfig
from .junction import junction_deviation_speed, plan_junction_speeds, window_caps
from .profiles import Trapezoids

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

    def sample(self, ts_s: float) -> PlanSamples:
        """The profile at ``t = k Ts`` (see the module docstring)."""
        n = self.n_pieces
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
            s, v, _ = self.profile.at(p, tg - t0[p])
        L = self.pieces.length[p]
        s = np.clip(s, 0.0, L)
        end = first + r_n - 1
        s[end] = L[end]  # every run ends exactly on its target
        v = np.clip(v, 0.0, None) * sigma[run]
        v[end] = 0.0  # a run ends at rest
        pos = self.pieces.point_at(p, s)
        pos[end] = self.pieces.p1[p[end]]  # on the target exactly
        return PlanSamples(pos, p, self.pieces.seg[p], self.pieces.path_s_at(p, s), v, end,
                           runs[:, 1], runs[:, 0])

    def _scurve_at(self, p, t):
        from .scurve import rest_to_rest_samples

        return rest_to_rest_samples(self, p, t)


def piece_limits(pieces: Pieces, config: PlannerConfig) -> tuple[np.ndarray, np.ndarray]:
    """Speed cap and tangential acceleration of every piece (module docstring)."""
    lim = config.limits
    feed = np.where(pieces.rapid, lim.rapid_m_s, pieces.feed)
    vc_line = np.minimum(feed, lim.v_along(pieces.u))
    a_line = lim.a_along(pieces.u)
    R = np.where(pieces.is_arc, pieces.radius, 1.0)
    a_iso = lim.a_iso_m_s2
    vc_arc = np.minimum(np.minimum(feed, lim.v_iso_m_s), np.sqrt(ARC_NORMAL_SHARE * a_iso * R))
    a_arc = np.sqrt(np.maximum(a_iso * a_iso - (vc_arc * vc_arc / R) ** 2, 0.25 * a_iso * a_iso))
    return np.where(pieces.is_arc, vc_arc, vc_line), np.where(pieces.is_arc, a_arc, a_line)


def jerk_filter_margin(config: PlannerConfig, ts_s: float | None) -> tuple[int, float]:
    """``(L, delta)``: the jerk filter's length [samples] and its rounding
    bound [m] for ``blend`` with ``jmax`` (``(1, 0)`` otherwise)."""
    from .jerk_filter import deviation_bound_m, window_samples

    lim = config.limits
    if config.mode != "blend" or lim.jmax_m_s3 is None:
        return 1, 0.0
    if ts_s is None or not ts_s > 0:
        raise ValueError("blend with jmax plans for a sampling period (its jerk filter): pass ts_s")
    delta = deviation_bound_m(lim, ts_s)
    return (1, 0.0) if delta == 0.0 else (window_samples(lim, ts_s), delta)


def plan(program, config: PlannerConfig, ts_s: float | None = None) -> Plan:
    """Plan ``program`` (linear in its blocks); ``ts_s`` [s] is needed by
    ``blend`` with ``jmax`` only (its jerk filter, :func:`jerk_filter_margin`)."""
    if not config.active:
        raise ValueError("planner 'none' has no plan: the interpolator runs the paper's constant feed")
    lim = config.limits
    n_filter, margin = jerk_filter_margin(config, ts_s)

    def refuse_tol(p_m, seg_index, own):
        from .jerk_filter import tolerance_error

        where = (f"G64 P at line {getattr(program.segments[seg_index], 'line_no', 0)}" if own
                 else "--blend-tol, or the preset's path_tol_m")
        raise ValueError(tolerance_error(lim, ts_s, p_m, where))

    pieces = build_pieces(
        program, config.mode, config.p_m, config.q_m,
        jd_cap=lambda th, to, ti, d: junction_deviation_speed(th, to, ti, d, lim), p_margin_m=margin,
        refuse_tol=refuse_tol,
    )
    vc, acc = piece_limits(pieces, config)
    n = len(pieces)
    cap = np.zeros(n + 1)
    cap[1:n] = np.minimum(np.minimum(pieces.cap_after[:-1], vc[:-1]), vc[1:])
    cap = np.minimum(cap, window_caps(acc, pieces.length, config.lookahead_blocks))
    jerk = None
    if config.mode == "exact-stop" and lim.jmax_m_s3 is not None:
        from .scurve import scurve_durations, scurve_limits

        vc, acc, jerk = scurve_limits(pieces, vc, acc, lim)
        vj = np.zeros(n + 1)
        return Plan(config, pieces, vc, acc, jerk, vj, None, scurve_durations(pieces.length, vc, acc, jerk))
    vj = plan_junction_speeds(cap, acc, pieces.length)
    prof = Trapezoids.of(vj[:-1], vj[1:], vc, acc, pieces.length)
    return Plan(config, pieces, vc, acc, None, vj, prof, prof.duration, n_filter,
                ts_s if n_filter > 1 else None)
