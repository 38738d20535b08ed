"""Batch simulation: a program and a machine to a typed :class:`SimResult`.

It calls the very kernels the nodes call (:class:`cnc_interp.Interpolator`
for the setpoints, :meth:`DcServoDrive.run` for each axis), so a graph run
and a batch run of the same configuration give the same samples.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from cnc_axis_drive.dc_servo import (
    FLAG_FAULT, FLAG_FAULT_TRIPPED, FLAG_SATURATED, O_CUR, O_DAC, O_ENC, O_FLAGS, O_LOAD, O_VEL, O_WORD,
    DcServoDrive,
)
from cnc_interp.geometry import Program
from cnc_interp.interpolators import Interpolator
from cnc_interp.spec import interpolator_for

from .contour import contour_error
from .machine import AXES, Machine


@dataclass(frozen=True)
class AxisResult:
    """Signals of one axis, one entry per sample [SI units]."""

    cmd_m: np.ndarray  # setpoint (as sent to the drive)
    vel_cmd_m_s: np.ndarray  # reference velocity
    enc_m: np.ndarray  # encoder position (quantised)
    load_m: np.ndarray  # table position (what a ballbar sees)
    vel_m_s: np.ndarray  # table speed (motor side)
    current_a: np.ndarray
    dac_v: np.ndarray
    dac_word: np.ndarray
    ferr_m: np.ndarray  # tracking (following) error: setpoint - encoder
    flags: np.ndarray  # bit 1 saturated, 2 fault, 4 fault tripped this sample

    @property
    def saturated(self) -> np.ndarray:
        return (self.flags & FLAG_SATURATED) != 0

    @property
    def fault(self) -> np.ndarray:
        return (self.flags & FLAG_FAULT) != 0

    @property
    def fault_sample(self) -> int | None:
        k = np.nonzero(self.flags & FLAG_FAULT_TRIPPED)[0]
        return int(k[0]) if k.size else None

    @classmethod
    def from_outputs(cls, cmd, vel, out: np.ndarray) -> "AxisResult":
        """From the kernel's outputs for the setpoints ``cmd``. The following
        error is ``cmd - enc`` against the interpolator's setpoint (equal to
        the kernel's own without cross-coupling, which adds a correction to
        the command the drive sees), as the graph's analysis computes it."""
        cmd = np.asarray(cmd)
        return cls(
            cmd, np.asarray(vel), out[:, O_ENC].copy(), out[:, O_LOAD].copy(), out[:, O_VEL].copy(),
            out[:, O_CUR].copy(), out[:, O_DAC].copy(), out[:, O_WORD].copy(), cmd - out[:, O_ENC],
            out[:, O_FLAGS].astype(np.int64),
        )


@dataclass(frozen=True)
class SimResult:
    """A whole run. ``k`` is the sample index, ``t_s = k Ts``."""

    k: np.ndarray
    ts_ns: int
    x: AxisResult
    y: AxisResult
    segment: np.ndarray
    n_program_samples: int
    program: Program
    machine: Machine
    config: dict = field(default_factory=dict)
    path_s: np.ndarray | None = None  # commanded position along the path [m]

    @classmethod
    def from_axes(cls, interp: Interpolator, machine: Machine, x: AxisResult, y: AxisResult,
                  config: dict | None = None) -> "SimResult":
        """A run of both axes on the setpoints of ``interp`` (its sampling,
        scheme and path go into the result and its config)."""
        cfg = {"ts_ns": interp.ts_ns, "scheme": interp.scheme, "blu_m": interp.blu_m,
               "accel_m_s2": interp.accel_m_s2, "settle_s": interp.settle_s,
               "planner": None if interp.planner is None else interp.planner.to_dict()}
        cfg.update(config or {})
        return cls(
            k=np.arange(interp.n_samples), ts_ns=interp.ts_ns, x=x, y=y, segment=interp.segment,
            n_program_samples=interp.n_program_samples, program=interp.program, machine=machine, config=cfg,
            path_s=interp.path_s,
        )

    @property
    def t_s(self) -> np.ndarray:
        return self.k * (self.ts_ns * 1e-9)

    def axis(self, name: str) -> AxisResult:
        return getattr(self, name)

    @property
    def actual_xy(self) -> np.ndarray:
        """Table positions (N, 2) [m]."""
        return np.column_stack([self.x.load_m, self.y.load_m])

    @property
    def command_xy(self) -> np.ndarray:
        return np.column_stack([self.x.cmd_m, self.y.cmd_m])

    def contour_error(self) -> np.ndarray:
        """Signed contour error [m] of the table against the programmed path."""
        return contour_error(self.program, self.actual_xy, self.segment, path_s=self.path_s,
                             lag_m=lag_window_m(self.machine, self.program))


def lag_window_m(machine: Machine, program: Program) -> float:
    """How far back along the path the table may trail its command while
    cutting: four times the steady following error F / K_s of the slower axis
    at the highest cutting feed, plus ten BLU (for the contour error's choice
    of segment)."""
    feed = max((s.feed_m_s for s in program.segments if not getattr(s, "rapid", False)), default=0.0)
    ks = min(machine.x.ks_per_s, machine.y.ks_per_s)
    return 4.0 * feed / ks + 10.0 * max(machine.blu_m)


def make_interpolator(
    program: Program,
    machine: Machine,
    *,
    ts_rule: str = "paper",
    ts_s: float | None = None,
    chord_tol_m: float = 1e-6,
    scheme: str = "exact",
    quantize_setpoints: bool = True,
    accel_m_s2: float | None = None,
    settle_s: float = 0.1,
    planner=None,
) -> Interpolator:
    """The interpolator a run of ``program`` on ``machine`` uses: the
    graph's (:func:`cnc_interp.spec.interpolator_for`) for the machine's BLU."""
    return interpolator_for(
        program, blu_m=machine.blu_m, ts_rule=ts_rule, ts_s=ts_s, chord_tol_m=chord_tol_m, scheme=scheme,
        quantize_setpoints=quantize_setpoints, accel_m_s2=accel_m_s2, settle_s=settle_s, planner=planner,
    )


def simulate_interpolated(interp: Interpolator, machine: Machine, config: dict | None = None) -> SimResult:
    """Run both drives on the setpoints of ``interp``; each starts at rest on
    the first setpoint."""
    axes = {}
    for i, ax in enumerate(AXES):
        drive = DcServoDrive(machine.axis(ax), interp.ts_ns)
        cmd = np.ascontiguousarray(interp.pos[:, i])
        vel = np.ascontiguousarray(interp.vel[:, i])
        _, out = drive.run(drive.initial_state(float(cmd[0])), cmd, vel)
        axes[ax] = AxisResult.from_outputs(cmd, vel, out)
    return SimResult.from_axes(interp, machine, axes["x"], axes["y"], config)


def simulate(program: Program, machine: Machine, *, check_stability: bool = True, cross_coupling=None,
             **interp_options) -> SimResult:
    """Batch simulation of ``program`` on ``machine``; options as
    :func:`make_interpolator` (``ts_rule``, ``ts_s``, ``scheme``, ...).

    ``check_stability``: refuse an unstable loop before running
    (:func:`cnc_analysis.stability.check_machine`; warns if badly damped).
    ``cross_coupling``: a :class:`cnc_analysis.crosscoupling.CrossCouplingParams`
    to run both axes with cross-coupled contour control."""
    interp = make_interpolator(program, machine, **interp_options)
    cfg = {"ts_rule": interp_options.get("ts_rule", "paper")}
    if check_stability:
        from .stability import check_machine

        check_machine(machine, interp.ts_ns)
    if cross_coupling is not None:
        from .crosscoupling import check_cross_coupling, simulate_coupled

        if check_stability:
            check_cross_coupling(machine, interp.ts_ns, cross_coupling)
        return simulate_coupled(interp, machine, cross_coupling, cfg)
    return simulate_interpolated(interp, machine, cfg)
