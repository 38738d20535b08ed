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

import math

import numpy as np
from numba import njit

from cnc_analysis.metrics.stability import UnstableSettingError
from cnc_analysis.model.machine import AXES, Machine
from cnc_analysis.model.result import AxisResult, SimResult
from cnc_axis_drive.cross_coupling import CrossCouplingParams, cc_correction, encoder_at_start, path_table
from cnc_axis_drive.drive import DcServoDrive
from cnc_axis_drive.kernel import N_O, O_ENC, control_step
from cnc_axis_drive.linear_model import DiscreteAxis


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


# ---------------------------------------------------------------- stability


def _sampled_axes(machine: Machine, ts_ns: int) -> tuple[DiscreteAxis, DiscreteAxis]:
    """Both axes' sampled loops (X, Y) at the period ``ts_ns`` [ns]."""
    x, y = (DiscreteAxis.of(machine.axis(ax), ts_ns) for ax in AXES)
    return x, y


def coupled_loop_matrix(
    machine: Machine,
    ts_ns: int,
    cc: CrossCouplingParams,
    normal_angle_rad: float,
    axes: tuple[DiscreteAxis, DiscreteAxis] | None = None,
) -> np.ndarray:
    """The closed-loop matrix of both axes with the correction along a frozen
    normal ``n = (cos a, sin a)`` (exact for a line, the frozen-angle
    linearisation for an arc): ``r = -kcc n n^T y`` (y the encoders, of
    sample k-1 with ``delay_samples = 1``). ``axes``: both axes' sampled
    loops, if already built."""
    if axes is None:
        axes = _sampled_axes(machine, ts_ns)
    (Px, Gx, Hx), (Py, Gy, Hy) = (a.loop for a in axes)
    mx, my = Px.shape[0], Py.shape[0]
    n = np.array([math.cos(normal_angle_rad), math.sin(normal_angle_rad)])
    K = -cc.kcc * np.outer(n, n)  # r = K y
    Gam = np.zeros((mx + my, 2))
    Gam[:mx, 0] = Gx
    Gam[mx:, 1] = Gy
    Hm = np.zeros((2, mx + my))
    Hm[0, :mx] = Hx
    Hm[1, mx:] = Hy
    Phi = np.zeros((mx + my, mx + my))
    Phi[:mx, :mx] = Px
    Phi[mx:, mx:] = Py
    if cc.delay_samples == 0:
        return Phi + Gam @ K @ Hm
    # extra states: y of the previous sample
    m = mx + my
    M = np.zeros((m + 2, m + 2))
    M[:m, :m] = Phi
    M[:m, m:] = Gam @ K
    M[m:, :m] = Hm
    return M


def check_cross_coupling(machine: Machine, ts_ns: int, cc: CrossCouplingParams, n_angles: int = 36) -> float:
    """Largest |z| of the coupled loop over normal directions 0..180 degrees;
    raises :class:`~cnc_analysis.metrics.stability.UnstableSettingError` if >= 1."""
    worst, worst_a = 0.0, 0.0
    axes = _sampled_axes(machine, ts_ns)  # sampled once for every direction
    for a in np.linspace(0.0, math.pi, n_angles, endpoint=False):
        r = float(np.max(np.abs(np.linalg.eigvals(coupled_loop_matrix(machine, ts_ns, cc, a, axes)))))
        if r > worst:
            worst, worst_a = r, a
    if worst >= 1.0:
        raise UnstableSettingError(
            f"cross-coupled loop (X and Y) unstable at Ts = {ts_ns * 1e-6:.3f} ms: kcc = {cc.kcc:g}, "
            f"largest closed-loop pole |z| = {worst:.4g} with the path normal at {math.degrees(worst_a):.0f} deg; "
            f"lower kcc (--kcc) or the sampling period (--ts MS)"
        )
    return worst
