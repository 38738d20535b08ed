"""Batch simulation: a program and a machine to a typed :class:`SimResult`.

It calls the very kernels the nodes call (:class:`cnc_interp.Interpolator`
for the setpoints, :meth:`DcServoDrive.run` for each axis), so a graph run
and a batch run of the same configuration give the same samples.
"""

from __future__ import annotations

import numpy as np

from cnc_analysis.metrics.stability import check_cross_coupling, check_machine
from cnc_analysis.model.machine import AXES, Machine
from cnc_analysis.model.result import AxisResult, SimResult
from cnc_analysis.simulation.coupled import simulate_coupled
from cnc_axis_drive.drive import DcServoDrive
from cnc_interp.interpolation.interpolators import Interpolator
from cnc_interp.program.geometry import Program
from cnc_interp.runspec import InterpOptions, RunSpec


def make_interpolator(program: Program, machine: Machine, **options) -> Interpolator:
    """The interpolator a run of ``program`` on ``machine`` uses.

    Parameters
    ----------
    program : Program
        The path.
    machine : Machine
        Its BLU (x, y) [m]: the setpoints are quantised to them (unless
        ``quantize_setpoints`` is False) and the paper's Ts rule takes the
        finer of the two.
    **options
        The fields of :class:`~cnc_interp.runspec.InterpOptions`: ``ts_rule``,
        ``ts_s``, ``scheme``, ``planner``, ...

    Returns
    -------
    Interpolator
        The setpoints of every sample (``pos`` [m], ``vel`` [m/s]) at the
        sampling period ``ts_ns`` [ns].
    """
    return InterpOptions(**options).interpolator(program, machine.blu_m)


def simulate_interpolated(
    interp: Interpolator, machine: Machine, config: dict | None = None, *, spec: RunSpec | None = None
) -> SimResult:
    """Run both drives on the setpoints of ``interp``; each starts at rest on
    the first setpoint. No stability check (see :func:`simulate`).

    Parameters
    ----------
    interp : Interpolator
        The setpoints (:func:`make_interpolator`).
    machine : Machine
        The two drives.
    config : dict, optional
        Added to the result's config, beside the interpolator's sampling,
        scheme and planner (e.g. ``ts_rule``).
    spec : RunSpec, optional
        The run's description, if it has one; the result carries it.

    Returns
    -------
    SimResult
        Setpoints, encoder and load positions, currents, DAC words per sample.
    """
    axes = {}
    for i, ax in enumerate(AXES):
        drive = DcServoDrive(machine.axis(ax), interp.ts_ns)
        cmd = np.ascontiguousarray(interp.pos[:, i])
        vel = np.ascontiguousarray(interp.vel[:, i])
        _, out = drive.run(drive.initial_state(float(cmd[0])), cmd, vel)
        axes[ax] = AxisResult.from_outputs(cmd, vel, out)
    return SimResult.from_axes(interp, machine, axes["x"], axes["y"], config, spec)


def simulate(
    program: Program, machine: Machine, *, check_stability: bool = True, cross_coupling=None, **options
) -> SimResult:
    """Batch simulation of ``program`` on ``machine``: the interpolator's
    setpoints through both drives, sample by sample, as the graph runs them.

    Parameters
    ----------
    program : Program
        The path (:func:`cnc_interp.rs274.reader.read_program`, a DXF, a circle).
    machine : Machine
        The two drives and the limits (:func:`cnc_analysis.model.machine.load_machine`).
    check_stability : bool
        Refuse an unstable sampled loop before running
        (:func:`cnc_analysis.metrics.stability.check_machine`; warns if badly damped).
    cross_coupling : CrossCouplingParams, optional
        Run both axes with cross-coupled contour control
        (:class:`cnc_axis_drive.params.CrossCouplingParams`).
    **options
        The fields of :class:`~cnc_interp.runspec.InterpOptions`: ``ts_rule``,
        ``ts_s``, ``scheme``, ``planner``, ...

    Returns
    -------
    SimResult
        Setpoints, encoder and load positions, currents, DAC words per sample.

    Raises
    ------
    ValueError
        An unstable loop (naming the option that changes Ts), or an option
        out of range.
    TypeError
        An option that is not a field of
        :class:`~cnc_interp.runspec.InterpOptions`.
    """
    opts = InterpOptions(**options)
    return _simulate(opts.interpolator(program, machine.blu_m), opts, machine, check_stability, cross_coupling, None)


def simulate_spec(spec: RunSpec, machine: Machine, *, check_stability: bool = True, cross_coupling=None) -> SimResult:
    """Batch simulation of a run spec on ``machine``, as the graph runs it.

    Parameters
    ----------
    spec : RunSpec
        The run (program and options); its interpolator is built once.
    machine, check_stability, cross_coupling
        As :func:`simulate`.

    Returns
    -------
    SimResult
        The samples, equal bit for bit to a graph run of ``spec``; the
        result carries the spec.

    Raises
    ------
    UnstableSettingError
        With ``check_stability``, a sampled loop (or the cross-coupled loop)
        with a pole on or outside the unit circle (a ``ValueError``).
    """
    return _simulate(spec.interpolator, spec.options, machine, check_stability, cross_coupling, spec)


def _simulate(
    interp: Interpolator,
    opts: InterpOptions,
    machine: Machine,
    check_stability: bool,
    cross_coupling,
    spec: RunSpec | None,
) -> SimResult:
    cfg = {"ts_rule": opts.ts_rule}
    if check_stability:
        check_machine(machine, interp.ts_ns)
    if cross_coupling is not None:
        if check_stability:
            check_cross_coupling(machine, interp.ts_ns, cross_coupling)
        return simulate_coupled(interp, machine, cross_coupling, cfg, spec=spec)
    return simulate_interpolated(interp, machine, cfg, spec=spec)
