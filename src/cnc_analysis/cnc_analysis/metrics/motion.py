"""Motion figures of a run: cycle time, programmed / planned / achieved feed,
limit use per axis, corner deviation per corner, laser energy per mm.

Feeds per sample ``k`` (``Ts`` the sampling period):

- programmed: the block's F (the rapid rate on G0);
- planned: ``|v_cmd[k]|``, the setpoints' velocity (the planned profile
  averaged over the sample);
- achieved: ``|p_table[k+1] - p_table[k]| / Ts``.

Limit use: peaks of ``|v_i|``, ``|a_i| = |v_i[k+1] - v_i[k]| / Ts`` and
``|j_i|`` (one more difference) of the commanded velocity of each axis,
against the preset's limits.

Laser power per sample (the S word of the block): ``M3`` constant ``S``;
``M4`` ``S min(1, v_planned / F)`` (grbl's laser mode); off on rapids and
after ``M5``. A program without any M3/M4 is shown as a constant beam
(relative power 1) on every cut. Energy per mm along the path, in bins of
``bin_m`` of programmed path position: ``E / L = sum(P Ts) / sum(|dp_table|)``,
reported against the nominal ``S / F`` (the energy per mm at the programmed
feed): a ratio above 1 is overburn where the head slows with the beam on.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

CORNER_MIN_DEG = 5.0


@dataclass(frozen=True)
class Corner:
    """One corner between two cutting blocks."""

    line_no: int  # G-code line of the block that starts at the corner
    segment: int
    vertex_m: tuple[float, float]
    turn_deg: float
    planned_m: float  # closest approach of the setpoints to the vertex (the planned rounding)
    actual_m: float  # closest approach of the table to the vertex
    planned_speed_m_s: float  # planned speed where the setpoints pass closest to the corner


def _laser_state(program):
    """Per block: laser mode and S. Without any M3/M4 every cut counts as M3;
    without any S > 0 under M3/M4 the power is relative (1)."""
    segs = program.segments
    lasered = any(getattr(s, "laser_mode", "off") in ("M3", "M4") for s in segs)
    mode = np.array(
        [getattr(s, "laser_mode", "off") if lasered else ("off" if getattr(s, "rapid", False) else "M3") for s in segs]
    )
    s_word = np.array([float(getattr(s, "power", 0.0)) for s in segs])
    powered = bool(np.any(s_word[np.isin(mode, ("M3", "M4"))] > 0))
    if not powered:
        s_word = np.ones(len(segs))
    src = (
        "program S words, M3/M4"
        if powered
        else "M3/M4 of the program at relative power 1 (no S word)"
        if lasered
        else "no M3/M4 in the program: constant relative power 1 on cuts"
    )
    return mode, s_word, src


def laser_power(program, segment: np.ndarray, speed_m_s: np.ndarray) -> tuple[np.ndarray, str]:
    """Power per sample (S units, or relative 1) and what it was taken from."""
    segs = program.segments
    mode, s_word, src = _laser_state(program)
    feed = np.array([s.feed_m_s for s in segs])
    m = mode[segment]
    rapid = np.array([bool(getattr(s, "rapid", False)) for s in segs])[segment]
    p = np.where(m == "M3", s_word[segment], 0.0)
    p = np.where(m == "M4", s_word[segment] * np.minimum(1.0, speed_m_s / feed[segment]), p)
    p = np.where(rapid, 0.0, p)
    return p, src


def energy_per_mm(
    path_s: np.ndarray, power: np.ndarray, ts_s: float, step_m: np.ndarray, bin_m: float = 5e-4
) -> tuple[np.ndarray, np.ndarray]:
    """``(bin centres [m], energy per metre [power-units s / m])`` along the
    programmed path; bins with no motion are NaN."""
    if path_s.size == 0:
        return np.zeros(0), np.zeros(0)
    idx = np.floor(path_s / bin_m).astype(np.int64)
    n = int(idx.max()) + 1
    e = np.bincount(idx, weights=power * ts_s, minlength=n)
    d = np.bincount(idx, weights=step_m, minlength=n)
    with np.errstate(divide="ignore", invalid="ignore"):
        epm = np.where((d > 1e-12) & (e > 0), e / d, np.nan)
    return (np.arange(n) + 0.5) * bin_m, epm


def _tangents(t, at_end: bool) -> np.ndarray:
    """(S, 2): each segment's unit tangent at its end (``at_end``) or start,
    elementwise as :meth:`Line.tangent_at` / :meth:`Arc.tangent_at` give it
    (a line's direction; ``sg (-sin a, cos a)`` at ``a = a0 + sg s / R`` on an arc)."""
    s = t.length if at_end else np.zeros(t.size)
    with np.errstate(invalid="ignore"):
        a = t.a0 + t.sg * s / t.r
    return np.column_stack([np.where(t.arc, -t.sg * np.sin(a), t.dx), np.where(t.arc, t.sg * np.cos(a), t.dy)])


def corners(result, planned_speed: np.ndarray) -> list[Corner]:
    """The corners of at least CORNER_MIN_DEG between two cutting blocks of
    non-zero length, with the closest approach of setpoints and table to the
    vertex among the samples commanded on either block. The turn is
    ``atan2(|t1 x t2|, t1 . t2)`` of the tangents at the vertex; the blocks'
    samples are found by one sort of the sample segments (no scan of every
    sample per corner), in sample order as before."""
    prog = result.program
    segs = prog.segments
    n = planned_speed.size
    cmd, act, segment = result.command_xy[:n], result.actual_xy[:n], result.segment[:n]
    t = prog.table
    out: list = []
    if t.size < 2:
        return out
    t1s, t2s = _tangents(t, True)[:-1], _tangents(t, False)[1:]
    cross = np.abs(t1s[:, 0] * t2s[:, 1] - t1s[:, 1] * t2s[:, 0])
    rough = np.degrees(np.arctan2(cross, t1s[:, 0] * t2s[:, 0] + t1s[:, 1] * t2s[:, 1]))
    ok = ~t.rapid[:-1] & ~t.rapid[1:] & (t.length[:-1] > 0) & (t.length[1:] > 0)
    # the exact turn (below) only where the vectorised one is not clearly under the threshold
    cand = np.flatnonzero(ok & ~(rough < CORNER_MIN_DEG - 1e-6))
    if cand.size == 0:
        return out
    order = np.argsort(segment, kind="stable")  # samples by segment, each segment's in sample order
    lo = np.searchsorted(segment[order], np.arange(t.size), side="left")
    hi = np.searchsorted(segment[order], np.arange(t.size), side="right")
    for i in cand.tolist():
        a, b = segs[i], segs[i + 1]
        t1 = a.tangent_at(np.array([a.length]))[0]
        t2 = b.tangent_at(np.array([0.0]))[0]
        turn = math.degrees(math.atan2(abs(t1[0] * t2[1] - t1[1] * t2[0]), float(t1 @ t2)))
        if turn < CORNER_MIN_DEG:
            continue
        near = np.sort(order[lo[i] : hi[i + 1]])  # the samples on block i or i + 1, in sample order
        if near.size == 0:
            continue
        v = np.asarray(a.end)
        dc = np.hypot(*(cmd[near] - v).T)
        k = int(np.argmin(dc))
        out.append(
            Corner(
                int(getattr(b, "line_no", 0)),
                i + 1,
                (float(v[0]), float(v[1])),
                turn,
                float(dc[k]),
                float(np.min(np.hypot(*(act[near] - v).T))),
                float(planned_speed[near][k]),
            )
        )
    return out


def motion_figures(result, bin_m: float = 5e-4) -> dict:
    """The figures of the module docstring as plain data (SI units)."""
    ts = result.ts_ns * 1e-9
    n = result.n_program_samples
    vel = np.column_stack([result.x.vel_cmd_m_s, result.y.vel_cmd_m_s])[:n]
    planned = np.hypot(vel[:, 0], vel[:, 1])
    act = result.actual_xy[:n]
    step = np.zeros(n)
    step[:-1] = np.hypot(*np.diff(act, axis=0).T)
    achieved = step / ts
    segs = result.program.segments
    seg = result.segment[:n]
    programmed = np.array([s.feed_m_s for s in segs])[seg]
    acc = np.abs(np.diff(vel, axis=0)) / ts
    jerk = np.abs(np.diff(vel, 2, axis=0)) / ts**2
    lim = getattr(result.machine, "limits", None)
    use = {}
    for i, ax in enumerate("xy"):
        u: dict = {
            "v_peak_m_s": float(np.max(np.abs(vel[:, i]))),
            "a_peak_m_s2": float(acc[:, i].max(initial=0.0)),
            "j_peak_m_s3": float(jerk[:, i].max(initial=0.0)),
        }
        if lim is not None:
            u["vmax_m_s"] = lim.vmax_m_s[i]
            u["amax_m_s2"] = lim.amax_m_s2[i]
            u["jmax_m_s3"] = None if lim.jmax_m_s3 is None else lim.jmax_m_s3[i]
        use[ax] = u
    power, power_src = laser_power(result.program, seg, planned)
    path_s = result.path_s[:n] if result.path_s is not None else np.zeros(n)
    centres, epm = energy_per_mm(path_s, power, ts, step, bin_m)
    on = power > 0
    nominal = np.where(on, power / np.maximum(programmed, 1e-12), np.nan)
    nominal_epm = float(np.nanmedian(nominal)) if on.any() else float("nan")
    # the nominal S/F of each bin's block, so the ratio is 1 at the programmed feed
    bin_nom = np.full(centres.size, np.nan)
    if on.any():
        idx = np.floor(path_s[on] / bin_m).astype(np.int64)
        _, s_word, _ = _laser_state(result.program)
        s_over_f = (s_word / np.array([s.feed_m_s for s in segs]))[seg[on]]
        bin_nom[idx] = s_over_f
    with np.errstate(invalid="ignore"):
        ratio = epm / bin_nom
    k = int(np.nanargmax(ratio)) if np.isfinite(ratio).any() else None
    worst_line = None
    if k is not None:
        j = np.flatnonzero(np.floor(path_s / bin_m).astype(np.int64) == k)
        worst_line = int(getattr(segs[int(seg[j[0]])], "line_no", 0)) if j.size else None
    return {
        "cycle_s": n * ts,
        "feed": {"programmed_m_s": programmed, "planned_m_s": planned, "achieved_m_s": achieved, "path_s_m": path_s},
        "limit_use": use,
        "corners": corners(result, planned),
        "energy": {
            "bin_centres_m": centres,
            "per_m": epm,
            "ratio_to_nominal": ratio,
            "nominal_per_m": nominal_epm,
            "worst_ratio": None if k is None else float(ratio[k]),
            "worst_line": worst_line,
            "worst_path_s_m": None if k is None else float(centres[k]),
            "source": power_src,
        },
    }
