"""Contour error: the signed perpendicular distance from the actual point to
the programmed path (exact for lines and arcs), positive outside the part.

"Outside" is the right of travel of a contour with the material on its left
(outer contour CCW, holes CW, the usual laser convention), oriented by
:meth:`Program.outside_sign`: for lines and arcs alike, so the sign does not
flip where segments meet. For a single circle it is ``r - R``.

Not to be confused with the tracking (following) error of each axis,
``cmd - pos``, which :mod:`cnc_analysis.simulation.batch` names ``ferr``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from cnc_analysis.metrics.path_table import nearest, path_table, progress_range
from cnc_interp.program.geometry import Arc, Program

if TYPE_CHECKING:  # for the annotation only: the machine module imports nothing from here
    from cnc_analysis.model.machine import Machine


def contour_error(
    program: Program,
    pts: np.ndarray,
    segment_hint: np.ndarray | None = None,
    window: int = 2,
    path_s: np.ndarray | None = None,
    lag_m: float | None = None,
) -> np.ndarray:
    """Signed distance of each point to the nearest cutting segment.

    Parameters
    ----------
    program : Program
        The programmed path.
    pts : ndarray, shape (N, 2)
        Table positions [m].
    segment_hint, window, path_s, lag_m
        As :func:`nearest_segment`, whose docstring gives the rule.

    Returns
    -------
    ndarray, shape (N,)
        The contour error [m]: positive outside the part, NaN where no
        cutting segment applies (samples on a rapid move).
    """
    return nearest_segment(program, pts, segment_hint, window, path_s, lag_m)[1]


def nearest_segment(
    program: Program,
    pts: np.ndarray,
    segment_hint: np.ndarray | None = None,
    window: int = 2,
    path_s: np.ndarray | None = None,
    lag_m: float | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """For each point the cutting segment it is nearest to and its signed
    distance to it: the one rule for the contour error and the plots' path
    position.

    With ``segment_hint`` (the segment each sample was commanded on), only the
    segments within ``window`` of the hint are searched (O(N)); samples
    commanded on a rapid (G0) move are NaN. Without a hint every cutting
    segment is searched.

    With ``path_s`` (each sample's commanded position along the path [m]) and
    ``lag_m`` (how far the table can trail its command, a few F / K_s), a
    segment is a candidate only where the path passes within the lag behind
    the command (and a quarter of it ahead): the table trails its setpoint
    along the path, so a point near the end of a tangent lead-in inside a
    circle is not taken for the circle's end, nor the other way round.

    Parameters
    ----------
    program : Program
        The programmed path.
    pts : ndarray, shape (N, 2)
        Table positions [m].
    segment_hint : ndarray of int, shape (N,), optional
        The segment each point was commanded on; None: every cutting segment
        is searched for every point.
    window : int
        With ``segment_hint`` and without ``path_s``/``lag_m``: the segments
        up to this many before and after the hint are searched (default 2).
    path_s : ndarray, shape (N,), optional
        Each point's commanded position along the path [m] (with
        ``segment_hint`` and ``lag_m``).
    lag_m : float, optional
        How far the table can trail its command along the path [m]
        (:func:`lag_window_m`).

    Returns
    -------
    which : ndarray of int, shape (N,)
        The nearest cutting segment's index, -1 where none applies.
    e : ndarray, shape (N,)
        The signed distance [m] to it, positive outside the part; NaN where
        no segment applies.
    """
    pts = np.asarray(pts, dtype=float)
    if segment_hint is not None:  # O(samples + segments): see path_table
        t = path_table(program)
        hint = np.asarray(segment_hint, dtype=np.int64)
        if path_s is not None and lag_m is not None:
            lo, hi = progress_range(t, path_s, lag_m)
        else:
            lo, hi = hint - window, hint + window + 1
        return nearest(t, pts.reshape(-1, 2), lo, hi, hint)
    segs = program.segments
    out_sign = program.outside_sign()
    cut = np.array([not getattr(s, "rapid", False) for s in segs])
    n = pts.shape[0]
    best = np.full(n, np.inf)
    val = np.full(n, np.nan)
    which = np.full(n, -1, dtype=np.int64)
    if segment_hint is not None:
        hint = np.asarray(segment_hint, dtype=np.int64)
    by_progress = segment_hint is not None and path_s is not None and lag_m is not None
    if by_progress:
        ps = np.asarray(path_s, dtype=float)
        ends = np.cumsum([sg.length for sg in segs])
        starts = ends - np.array([sg.length for sg in segs])
    for i, s in enumerate(segs):
        if not cut[i]:
            continue
        if segment_hint is None:
            idx = np.arange(n)
        elif by_progress:
            near = (starts[i] <= ps + 0.25 * lag_m) & (ends[i] >= ps - lag_m)
            idx = np.nonzero(((hint == i) | near) & cut[hint])[0]
        else:
            idx = np.nonzero((np.abs(hint - i) <= window) & cut[hint])[0]
        if idx.size == 0:
            continue
        d = s.distance(pts[idx])
        # lines: + right of travel; arcs: + outside the circle, which is right
        # of travel only for a CCW arc. Turn arcs to "right of travel" too so
        # that the sign is continuous where a CW arc meets a line (a concave
        # fillet of a CCW contour, a CW hole), then orient by the program.
        d = d * (out_sign if not isinstance(s, Arc) else out_sign * s.direction_sign)
        better = np.abs(d) < best[idx]
        best[idx[better]] = np.abs(d[better])
        val[idx[better]] = d[better]
        which[idx[better]] = i
    return which, val


def lag_window_m(machine: Machine, program: Program) -> float:
    """How far back along the path the table may trail its command while
    cutting: four times the steady following error F / K_s of the slower axis
    at the highest cutting feed, plus ten BLU (for the contour error's choice
    of segment).

    Parameters
    ----------
    machine : Machine
        The servo gains K_s [1/s] of both axes and their BLU [m].
    program : Program
        The path; its highest cutting feed F [m/s] (0 with no cutting move).

    Returns
    -------
    float
        The lag window [m] (``lag_m`` of :func:`nearest_segment`).
    """
    feed = max((s.feed_m_s for s in program.segments if not getattr(s, "rapid", False)), default=0.0)
    ks = min(machine.x.ks_per_s, machine.y.ks_per_s)
    return 4.0 * feed / ks + 10.0 * max(machine.blu_m)


def run_contour_error(result) -> np.ndarray:
    """Signed contour error of a run's table positions against its
    programmed path, the segment chosen by the commanded path position within
    the lag window (:func:`lag_window_m`).

    Parameters
    ----------
    result : SimResult
        The run (:class:`~cnc_analysis.model.result.SimResult`): its program,
        machine, table positions, commanded segments and path positions.

    Returns
    -------
    ndarray, shape (N,)
        The contour error [m] per sample: positive outside the part, NaN on
        rapid moves.
    """
    return contour_error(
        result.program,
        result.actual_xy,
        result.segment,
        path_s=result.path_s,
        lag_m=lag_window_m(result.machine, result.program),
    )
