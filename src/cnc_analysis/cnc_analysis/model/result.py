"""The result of a run: plain data, one entry per sample k (``t_k = k Ts``).

:class:`AxisResult` holds one axis' signals, :class:`SimResult` a whole run.
The batch, coupled and sweep kernels and the graph's bag all build it through
:meth:`SimResult.from_axes`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from cnc_analysis.model.machine import Machine
from cnc_axis_drive.layout import (
    FLAG_FAULT,
    FLAG_FAULT_TRIPPED,
    FLAG_SATURATED,
    O_CUR,
    O_DAC,
    O_ENC,
    O_FLAGS,
    O_LOAD,
    O_VEL,
    O_WORD,
)
from cnc_interp.interpolation.interpolators import Interpolator
from cnc_interp.program.geometry import Program
from cnc_interp.runspec import RunSpec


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
    def from_outputs(cls, cmd, vel, out: np.ndarray) -> AxisResult:
        """From the kernel's outputs for the setpoints ``cmd``. The following
        error is ``cmd - enc`` against the interpolator's setpoint (equal to
        the kernel's own without cross-coupling, which adds a correction to
        the command the drive sees), as the graph's analysis computes it."""
        cmd = np.asarray(cmd)
        return cls(
            cmd,
            np.asarray(vel),
            out[:, O_ENC].copy(),
            out[:, O_LOAD].copy(),
            out[:, O_VEL].copy(),
            out[:, O_CUR].copy(),
            out[:, O_DAC].copy(),
            out[:, O_WORD].copy(),
            cmd - out[:, O_ENC],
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
    spec: RunSpec | None = None  # the run's description, when the run was made from one

    @classmethod
    def from_axes(
        cls,
        interp: Interpolator,
        machine: Machine,
        x: AxisResult,
        y: AxisResult,
        config: dict | None = None,
        spec: RunSpec | None = None,
        *,
        n_samples: int | None = None,
        replace_config: bool = False,
    ) -> SimResult:
        """A run of both axes on the setpoints of ``interp`` (its sampling,
        scheme and path go into the result and its config; ``config``
        replaces them with ``replace_config``), over its first ``n_samples``
        samples (all by default; a graph run may end early). The one
        constructor of a result: the batch, coupled and sweep kernels and the
        bag reader all call it."""
        n = interp.n_samples if n_samples is None else int(n_samples)
        if replace_config:
            cfg = dict(config or {})
        else:
            cfg = {
                "ts_ns": interp.ts_ns,
                "scheme": interp.scheme,
                "blu_m": interp.blu_m,
                "accel_m_s2": interp.accel_m_s2,
                "settle_s": interp.settle_s,
                "planner": None if interp.planner is None else interp.planner.to_dict(),
            }
            cfg.update(config or {})
        return cls(
            k=np.arange(n),
            ts_ns=interp.ts_ns,
            x=x,
            y=y,
            segment=interp.segment[:n],
            n_program_samples=min(interp.n_program_samples, n),
            program=interp.program,
            machine=machine,
            config=cfg,
            path_s=interp.path_s[:n],
            spec=spec,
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
