"""Junction speeds: grbl's junction-deviation rule and the forward/backward
pass over the junctions (look-ahead over the whole program or a window).

grbl's rule (``planner.c``): with ``cos(phi) = -u1 . u2`` (``phi`` the angle
between the reversed incoming direction and the outgoing one, ``pi`` for a
straight junction) the junction is taken as if on a circle tangent to both
moves whose closest point is the junction deviation ``delta`` from the
vertex, at the centripetal acceleration ``a`` the axes allow along the
junction's unit vector ``(u2 - u1)/|u2 - u1|``::

    sin(phi/2) = sqrt((1 - cos phi) / 2)
    v_j^2 = a delta sin(phi/2) / (1 - sin(phi/2))

The motion itself does not follow that circle: the velocity turns within one
sample, as a stepper machine's does.

Passes (junction ``p`` is the start of piece ``p``; ``v_0 = v_n = 0``)::

    backward: v_p = min(cap_p, sqrt(v_{p+1}^2 + 2 a_p L_p))
    forward:  v_{p+1} = min(v_{p+1}, sqrt(v_p^2 + 2 a_p L_p))

With a look-ahead of ``N`` pieces the planner must be able to stop at the end
of the last piece it sees, which adds the cap
``sqrt(2 sum_{k=p}^{p+N-1} a_k L_k)`` (exact: any cap inside the window is in
the full backward pass already). Both passes are linear in the pieces.
"""

from __future__ import annotations

import math

import numpy as np


def junction_deviation_speed(theta, t_out, t_in, delta_m, limits) -> np.ndarray:
    """grbl's junction speed [m/s] for turn angles ``theta`` [rad] between
    unit directions ``t_out`` -> ``t_in`` (N, 2), junction deviation
    ``delta_m`` [m] (see the module docstring)."""
    cos_phi = -np.sum(t_out * t_in, axis=1)
    sin_h = np.sqrt(np.clip(0.5 * (1.0 - cos_phi), 0.0, 1.0))
    ju = t_in - t_out
    nj = np.hypot(ju[:, 0], ju[:, 1])
    ju = ju / np.where(nj > 0, nj, 1.0)[:, None]
    a = limits.a_along(ju)
    with np.errstate(divide="ignore", invalid="ignore"):
        v2 = a * np.asarray(delta_m) * sin_h / (1.0 - sin_h)
    v2 = np.where(sin_h >= 1.0, np.inf, v2)
    return np.sqrt(np.maximum(v2, 0.0))


def window_caps(acc: np.ndarray, length: np.ndarray, n_ahead: int, group: np.ndarray | None = None) -> np.ndarray:
    """``sqrt(2 sum_{k=p}^{p+N-1} a_k L_k)`` for every junction ``p`` (start of
    piece p), ``n + 1`` entries; all inf for ``n_ahead`` 0 (whole program).
    With ``group`` (nondecreasing, per piece: the piece it was split from,
    :func:`.arcs.split_arcs`) the window runs to the end of the ``N``-th
    group from the one junction ``p`` is in."""
    n = length.size
    if n_ahead <= 0:
        return np.full(n + 1, np.inf)
    e = np.concatenate([[0.0], np.cumsum(2.0 * acc * length)])
    if group is None:
        hi = np.minimum(np.arange(n + 1) + n_ahead, n)
    else:
        g = np.concatenate([group, [group[-1] + 1]])
        hi = np.minimum(np.searchsorted(group, g + n_ahead, side="left"), n)
    return np.sqrt(np.maximum(e[hi] - e[: n + 1], 0.0))


def plan_junction_speeds(cap: np.ndarray, acc: np.ndarray, length: np.ndarray) -> np.ndarray:
    """Junction speeds ``v`` (n + 1 entries) under the caps ``cap`` (n + 1,
    ``cap[0] = cap[n] = 0`` for a start and an end at rest), the pieces'
    tangential accelerations and lengths: the backward and forward passes."""
    n = length.size
    v = [float(c) for c in cap]
    two_al = (2.0 * acc * length).tolist()
    nxt = v[n]
    for p in range(n - 1, -1, -1):
        r = math.sqrt(nxt * nxt + two_al[p])
        if r < v[p]:
            v[p] = r
        nxt = v[p]
    prev = v[0]
    for p in range(n):
        r = math.sqrt(prev * prev + two_al[p])
        if r < v[p + 1]:
            v[p + 1] = r
        prev = v[p + 1]
    return np.asarray(v)
