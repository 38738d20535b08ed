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
(see tests/test_crosscoupling.py for the harmonic-balance closed form).

Timing (``delay_samples``):

- ``1`` (default): the correction for sample k uses the encoders of sample
  k-1, i.e. the feedback both drives already published, and the path of
  setpoint k. No correction at k = 0. This is what a ROS graph can reproduce
  exactly: a node (the interpolator, or a coupler between interpolator and
  drives) holds setpoint k until it has ``/cnc/x/feedback`` and
  ``/cnc/y/feedback`` of sample k-1, calls :func:`cross_coupling_correction`
  with their encoder positions and the path row of setpoint k
  (:func:`path_table`), and publishes ``pos + (dx, dy)`` as setpoint k
  (velocity unchanged). The window of unacknowledged samples is then 1.
- ``0``: both encoders sampled at t_k, then the correction, then both
  controllers, as one controller does it. The graph cannot reproduce it with
  one drive node per axis (each drive samples its encoder inside its step).

The kernel :func:`_run_coupled` steps both axes per sample with the drive's
own ``_step``; with ``kcc = 0`` it adds nothing and gives the uncoupled run
bit for bit.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
from numba import njit

from cnc_axis_drive.dc_servo import O_ENC, N_O, P_BLU, P_KG, P_QENC, S_TH, DcServoDrive, _step
from cnc_interp.geometry import Arc, Program

from .machine import AXES, Machine

# path row layout: [type, a, b, c, d]
PATH_NONE, PATH_LINE, PATH_ARC = 0.0, 1.0, 2.0  # line: q_x, q_y, t_x, t_y; arc: c_x, c_y, R, 0
N_PATH = 5

_CC_SPECS = {
    # name: (unit, description, min, min_inclusive, max)
    "kcc": ("1", "cross-coupling gain: metres of command per metre of contour error", 0.0, True, 100.0),
    "delay_samples": ("sample", "0 = encoders of sample k (one controller), 1 = of sample k-1 (the graph)", 0.0, True, 1.0),
    "max_correction_m": ("m", "largest correction vector length", 0.0, False, math.inf),
}


@dataclass(frozen=True)
class CrossCouplingParams:
    """Cross-coupled contour control, validated like the drive parameters."""

    kcc: float = 1.0
    delay_samples: int = 1
    max_correction_m: float = 0.001

    def __post_init__(self):
        for name, (unit, desc, lo, lo_incl, hi) in _CC_SPECS.items():
            v = getattr(self, name)
            try:
                x = float(v)
            except (TypeError, ValueError):
                raise ValueError(f"{name} [{unit}] ({desc}) must be a number, got {v!r}") from None
            if not math.isfinite(x):
                raise ValueError(f"{name} [{unit}] ({desc}) must be finite, got {v!r}")
            if x < lo or (x == lo and not lo_incl) or x > hi:
                lo_txt = f">= {lo:g}" if lo_incl else f"> {lo:g}"
                rng = lo_txt if hi == math.inf else f"{lo_txt} and <= {hi:g}"
                raise ValueError(f"{name} [{unit}] ({desc}) must be {rng}, got {v!r}")
            if name == "delay_samples":
                if x != int(x):
                    raise ValueError(f"{name} [{unit}] must be 0 or 1, got {v!r}")
                x = int(x)
            object.__setattr__(self, name, x)

    def vector(self) -> np.ndarray:
        """``[kcc, delay, max_correction_m]`` as the kernel takes it."""
        return np.array([self.kcc, float(self.delay_samples), self.max_correction_m])

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_mapping(cls, m: dict, where: str = "") -> "CrossCouplingParams":
        unknown = set(m) - set(_CC_SPECS)
        if unknown:
            raise ValueError(f"unknown cross-coupling parameter(s) {sorted(unknown)}{' in ' + where if where else ''}; "
                             f"known: {sorted(_CC_SPECS)}")
        return cls(**m)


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
        r[:5] = (PATH_LINE, segment.start[0], segment.start[1],
                 (segment.end[0] - segment.start[0]) / L, (segment.end[1] - segment.start[1]) / L)
    return r


def path_table(program: Program) -> np.ndarray:
    """(n_segments, 5) rows of :func:`path_row`, indexed by the interpolator's ``segment``."""
    return np.ascontiguousarray(np.array([path_row(s) for s in program.segments]).reshape(-1, N_PATH))


@njit(cache=True)
def _correction(row, px, py, kcc, maxc, out2):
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
def _encoder(p, st):
    """The encoder reading ``_step`` takes at the start of its sample."""
    kg = p[P_KG]
    th = st[S_TH]
    if p[P_QENC] > 0.5:
        blu = p[P_BLU]
        return blu * np.rint(kg * th / blu)
    return kg * th


@njit(cache=True)
def _run_coupled(px, adx, bdx, stx, py, ady, bdy, sty, cmd, vel, seg, paths, cc, outx, outy, corr):
    """Both axes, sample by sample, with the drive's ``_step``; ``cmd``, ``vel``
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
                    _correction(paths[seg[k]], outx[k - 1, O_ENC], outy[k - 1, O_ENC], kcc, maxc, d2)
            else:
                _correction(paths[seg[k]], _encoder(px, stx), _encoder(py, sty), kcc, maxc, d2)
            corr[k, 0] = d2[0]
            corr[k, 1] = d2[1]
            _step(px, adx, bdx, stx, cmd[k, 0] + d2[0], vel[k, 0], outx[k])
            _step(py, ady, bdy, sty, cmd[k, 1] + d2[1], vel[k, 1], outy[k])
        else:
            corr[k, 0] = 0.0
            corr[k, 1] = 0.0
            _step(px, adx, bdx, stx, cmd[k, 0], vel[k, 0], outx[k])
            _step(py, ady, bdy, sty, cmd[k, 1], vel[k, 1], outy[k])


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
        _correction(np.ascontiguousarray(row, dtype=float), float(enc_x_m), float(enc_y_m),
                    params.kcc, params.max_correction_m, out)
    return float(out[0]), float(out[1])


def simulate_coupled(interp, machine: Machine, cc: CrossCouplingParams, config: dict | None = None, *, return_correction: bool = False):
    """Both drives on the setpoints of ``interp`` with cross-coupled control;
    a :class:`~cnc_analysis.batch.SimResult` whose ``cmd_m`` is the
    interpolator's setpoint (the drive saw ``cmd_m + correction``)."""
    from .batch import AxisResult, SimResult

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
    _run_coupled(drives[0].pvec, drives[0].Ad, drives[0].Bd, stx, drives[1].pvec, drives[1].Ad, drives[1].Bd, sty,
                 cmd, vel, np.ascontiguousarray(interp.segment, dtype=np.int64), path_table(interp.program),
                 cc.vector(), outx, outy, corr)
    cfg = {"ts_ns": interp.ts_ns, "scheme": interp.scheme, "blu_m": interp.blu_m,
           "accel_m_s2": interp.accel_m_s2, "settle_s": interp.settle_s}
    cfg.update(config or {})
    cfg["cross_coupling"] = cc.to_dict()
    res = SimResult(
        k=np.arange(n), ts_ns=interp.ts_ns,
        x=AxisResult.from_outputs(cmd[:, 0].copy(), vel[:, 0].copy(), outx),
        y=AxisResult.from_outputs(cmd[:, 1].copy(), vel[:, 1].copy(), outy),
        segment=interp.segment, n_program_samples=interp.n_program_samples, program=interp.program,
        machine=machine, config=cfg,
    )
    return (res, corr) if return_correction else res


# ---------------------------------------------------------------- stability


def coupled_loop_matrix(machine: Machine, ts_ns: int, cc: CrossCouplingParams, normal_angle_rad: float) -> np.ndarray:
    """The closed-loop matrix of both axes with the correction along a frozen
    normal ``n = (cos a, sin a)`` (exact for a line, the frozen-angle
    linearisation for an arc): ``r = -kcc n n^T y`` (y the encoders, of
    sample k-1 with ``delay_samples = 1``)."""
    from .stability import axis_loop

    (Px, Gx, Hx), (Py, Gy, Hy) = (axis_loop(machine.axis(ax), ts_ns) for ax in AXES)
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
    raises :class:`~cnc_analysis.stability.UnstableSettingError` if >= 1."""
    from .stability import UnstableSettingError

    worst, worst_a = 0.0, 0.0
    for a in np.linspace(0.0, math.pi, n_angles, endpoint=False):
        r = float(np.max(np.abs(np.linalg.eigvals(coupled_loop_matrix(machine, ts_ns, cc, a)))))
        if r > worst:
            worst, worst_a = r, a
    if worst >= 1.0:
        raise UnstableSettingError(
            f"cross-coupled loop (X and Y) unstable at Ts = {ts_ns * 1e-6:.3f} ms: kcc = {cc.kcc:g}, "
            f"largest closed-loop pole |z| = {worst:.4g} with the path normal at {math.degrees(worst_a):.0f} deg; "
            f"lower kcc"
        )
    return worst
