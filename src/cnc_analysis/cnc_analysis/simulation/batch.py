"""Batch simulation: a program and a machine to a typed :class:`SimResult`.

It calls the very kernels the nodes call (:class:`cnc_interp.Interpolator`
for the setpoints, :meth:`DcServoDrive.run` for each axis), so a graph run
and a batch run of the same configuration give the same samples.
"""

from __future__ import annotations

import numpy as np

from cnc_axis_drive.drive import DcServoDrive
from cnc_interp.geometry import Program
from cnc_interp.interpolators import Interpolator
from cnc_interp.runspec import interpolator_for

from cnc_analysis.metrics.stability import check_machine
from cnc_analysis.simulation.coupled import check_cross_coupling, simulate_coupled
from cnc_analysis.simulation.machine import AXES, Machine
from cnc_analysis.simulation.result import AxisResult, SimResult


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
) -> Interpolator:
    """The interpolator a run of ``program`` on ``machine`` uses: the
    graph's (:func:`cnc_interp.spec.interpolator_for`) for the machine's BLU."""
    return interpolator_for(
        program, blu_m=machine.blu_m, ts_rule=ts_rule, ts_s=ts_s, chord_tol_m=chord_tol_m, scheme=scheme,
        quantize_setpoints=quantize_setpoints, accel_m_s2=accel_m_s2, settle_s=settle_s,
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
        check_machine(machine, interp.ts_ns)
    if cross_coupling is not None:
        if check_stability:
            check_cross_coupling(machine, interp.ts_ns, cross_coupling)
        return simulate_coupled(interp, machine, cross_coupling, cfg)
    return simulate_interpolated(interp, machine, cfg)
