"""Cross-coupled contour control (Koren 1980): the contour error, estimated
from both axes' encoders and the path, fed back to both axes.

Contour-error estimate at the encoder point ``p = (enc_x, enc_y)`` (what the
controller measures) against the segment the setpoint lies on; ``n`` is the
unit normal along which the correction acts and ``eps`` the signed distance
from ``p`` to the path along ``n`` (the vector ``eps n`` leads from ``p`` back
onto the path)::

    line  (point q, unit tangent t = (cos phi, sin phi)):
          n = (-sin phi, cos phi),   eps = n . (q - p) = -e_x sin phi + e_y cos phi
          (e = q - p: for the setpoint q on the line, e is the following error)
    arc   (centre c, radius R):
          n = (p - c) / |p - c|,     eps = R - |p - c|     (exact radial error,
          positive inside; no linearisation needed for a circle)

The correction, proportional with gain ``kcc`` and clamped to
``max_correction_m`` in length::

    (dx, dy) = kcc eps n          Cx = kcc n_x,  Cy = kcc n_y
                                  (lines: Cx = -kcc sin phi, Cy = kcc cos phi)

is ADDED TO EACH AXIS' POSITION COMMAND before that axis' controller runs:
the drive sees ``cmd + d``, so in DAC bits the correction is
``Kp kcc eps n`` (plus its Kd difference); the velocity feed-forward still
acts on the interpolator's velocity only. The drives' ``ferr`` output is then
``cmd + d - enc``. ``kcc`` is dimensionless (metres of command per metre of
contour error); the radial loop gain becomes about ``1 + kcc`` times the
axis loop's, so the steady mismatch ellipse shrinks by about ``1 / (1 + kcc)``
(see tests/drive/test_crosscoupling.py for the harmonic-balance closed form).

Timing (``delay_samples``):

- ``1`` (default): the correction for sample k uses the encoders of sample
  k-1, i.e. the feedback both drives already published, and the path of
  setpoint k. No correction at k = 0. This is what the ROS graph does: each
  axis_drive node holds setpoint k until it has the other axis' feedback of
  sample k-1, computes :func:`cross_coupling_correction` from the two encoder
  readings and the path row of setpoint k (:func:`path_table`), and adds its
  own component to its command (the lockstep window is unchanged).
- ``0``: both encoders sampled at t_k, then the correction, then both
  controllers, as one controller does it. The graph cannot reproduce it with
  one drive node per axis (each drive samples its encoder inside its step).

The kernel :func:`run_coupled` steps both axes per sample with the drive's
own ``control_step``; with ``kcc = 0`` it adds nothing and gives the uncoupled run
bit for bit.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from cnc_analysis.model.machine import AXES, Machine
from cnc_analysis.model.result import AxisResult, SimResult
from cnc_axis_drive.cross_coupling import cc_correction, encoder_at_start, path_table
from cnc_axis_drive.drive import DcServoDrive
from cnc_axis_drive.kernel import control_step
from cnc_axis_drive.layout import N_O, O_ENC
from cnc_axis_drive.params import CrossCouplingParams


@njit(cache=True)
def run_coupled(px, adx, bdx, stx, py, ady, bdy, sty, cmd, vel, seg, paths, cc, outx, outy, corr):
    """Both axes, sample by sample, with the drive's ``control_step``; ``cmd``, ``vel``
    (N, 2), ``seg`` (N,) segment index into ``paths`` (S, 5), ``cc`` =
    [kcc, delay, max_correction_m]; fills ``outx``, ``outy`` (N, N_O) and the
    correction ``corr`` (N, 2) added to the commands."""
    kcc = cc[0]
    delayed = cc[1] > 0.5
    maxc = cc[2]
    d2 = np.zeros(2)
    for k in range(cmd.shape[0]):
        if kcc > 0.0:
            if delayed:
                if k > 0:
                    cc_correction(paths[seg[k]], outx[k - 1, O_ENC], outy[k - 1, O_ENC], kcc, maxc, d2)
            else:
                cc_correction(paths[seg[k]], encoder_at_start(px, stx), encoder_at_start(py, sty), kcc, maxc, d2)
            corr[k, 0] = d2[0]
            corr[k, 1] = d2[1]
            control_step(px, adx, bdx, stx, cmd[k, 0] + d2[0], vel[k, 0], outx[k])
            control_step(py, ady, bdy, sty, cmd[k, 1] + d2[1], vel[k, 1], outy[k])
        else:
            corr[k, 0] = 0.0
            corr[k, 1] = 0.0
            control_step(px, adx, bdx, stx, cmd[k, 0], vel[k, 0], outx[k])
            control_step(py, ady, bdy, sty, cmd[k, 1], vel[k, 1], outy[k])


def simulate_coupled(
    interp,
    machine: Machine,
    cc: CrossCouplingParams,
    config: dict | None = None,
    *,
    return_correction: bool = False,
    spec=None,
):
    """Both drives on the setpoints of ``interp`` with cross-coupled control;
    a :class:`~cnc_analysis.model.result.SimResult` whose ``cmd_m`` is the
    interpolator's setpoint (the drive saw ``cmd_m + correction``)."""
    if not isinstance(cc, CrossCouplingParams):
        raise TypeError("cross_coupling must be a CrossCouplingParams")
    drives = [DcServoDrive(machine.axis(ax), interp.ts_ns) for ax in AXES]
    cmd = np.ascontiguousarray(interp.pos, dtype=float)
    vel = np.ascontiguousarray(interp.vel, dtype=float)
    n = cmd.shape[0]
    stx = drives[0].initial_state(float(cmd[0, 0]))
    sty = drives[1].initial_state(float(cmd[0, 1]))
    outx = np.empty((n, N_O))
    outy = np.empty((n, N_O))
    corr = np.empty((n, 2))
    run_coupled(
        drives[0].pvec,
        drives[0].Ad,
        drives[0].Bd,
        stx,
        drives[1].pvec,
        drives[1].Ad,
        drives[1].Bd,
        sty,
        cmd,
        vel,
        np.ascontiguousarray(interp.segment, dtype=np.int64),
        path_table(interp.program),
        cc.vector(),
        outx,
        outy,
        corr,
    )
    res = SimResult.from_axes(
        interp,
        machine,
        AxisResult.from_outputs(cmd[:, 0].copy(), vel[:, 0].copy(), outx),
        AxisResult.from_outputs(cmd[:, 1].copy(), vel[:, 1].copy(), outy),
        {**(config or {}), "cross_coupling": cc.to_dict()},
        spec,
    )
    return (res, corr) if return_correction else res
