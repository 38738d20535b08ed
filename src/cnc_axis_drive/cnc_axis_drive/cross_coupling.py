"""Cross-coupled contour control (Koren 1980), the controller part: the
contour-error estimate from both axes' encoders and the path, and the
correction added to each axis' position command. See
:mod:`cnc_analysis.simulation.coupled` for the coupled batch simulation, its
stability check and the full description; the axis_drive nodes apply the
very same :func:`cross_coupling_correction` in the graph.

In the graph (``delay_samples = 1``) each drive holds setpoint k until it has
the other axis' feedback of sample k-1; both drives then compute the same
``eps`` from the two encoder readings of sample k-1 and the path of setpoint
k, and each adds its own component of ``kcc eps n`` to its command.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from cnc_axis_drive.kernel import encoder_reading
from cnc_axis_drive.layout import S_TH
from cnc_axis_drive.params import CrossCouplingParams
from cnc_interp.program.geometry import Arc, Program

# path row layout: [type, a, b, c, d]
PATH_NONE, PATH_LINE, PATH_ARC = 0.0, 1.0, 2.0  # line: q_x, q_y, t_x, t_y; arc: c_x, c_y, R, 0
N_PATH = 5


def path_row(segment) -> np.ndarray:
    """The kernel's description of one segment (rapids get no correction)."""
    r = np.zeros(N_PATH)
    if getattr(segment, "rapid", False):
        r[0] = PATH_NONE
    elif isinstance(segment, Arc):
        r[:4] = (PATH_ARC, segment.center[0], segment.center[1], segment.radius)
    else:
        L = segment.length
        if L <= 0.0:
            return r
        r[:5] = (
            PATH_LINE,
            segment.start[0],
            segment.start[1],
            (segment.end[0] - segment.start[0]) / L,
            (segment.end[1] - segment.start[1]) / L,
        )
    return r


def path_table(program: Program) -> np.ndarray:
    """(n_segments, 5) rows of :func:`path_row`, indexed by the interpolator's ``segment``."""
    return np.ascontiguousarray(np.array([path_row(s) for s in program.segments]).reshape(-1, N_PATH))


@njit(cache=True)
def cc_correction(row, px, py, kcc, maxc, out2):
    """``out2 = kcc eps n`` for the encoder point ``(px, py)`` (module doc)."""
    out2[0] = 0.0
    out2[1] = 0.0
    typ = row[0]
    if typ == PATH_LINE:
        nx = -row[4]
        ny = row[3]
        eps = nx * (row[1] - px) + ny * (row[2] - py)
    elif typ == PATH_ARC:
        dx = px - row[1]
        dy = py - row[2]
        r = math.sqrt(dx * dx + dy * dy)
        if r <= 0.0:
            return
        nx = dx / r
        ny = dy / r
        eps = row[3] - r
    else:
        return
    d = kcc * eps
    if d > maxc:
        d = maxc
    elif d < -maxc:
        d = -maxc
    out2[0] = d * nx
    out2[1] = d * ny


@njit(cache=True)
def encoder_at_start(p, st):
    """The encoder reading ``control_step`` takes at the start of its sample."""
    return encoder_reading(p, st[S_TH])


def cross_coupling_correction(enc_x_m: float, enc_y_m: float, path, params: CrossCouplingParams) -> tuple[float, float]:
    """The correction ``(dx, dy)`` [m] to add to the setpoint of both axes.

    ``enc_x_m``, ``enc_y_m``: the encoder positions the correction is built
    from (sample k-1's feedback with ``delay_samples = 1``); ``path``: a
    segment (``Line``/``Arc``) or its row from :func:`path_table` (the segment
    of the setpoint being corrected). The very function the batch kernel runs.
    """
    row = path if isinstance(path, np.ndarray) else path_row(path)
    out = np.zeros(2)
    if params.kcc > 0.0:
        cc_correction(
            np.ascontiguousarray(row, dtype=float),
            float(enc_x_m),
            float(enc_y_m),
            params.kcc,
            params.max_correction_m,
            out,
        )
    return float(out[0]), float(out[1])
