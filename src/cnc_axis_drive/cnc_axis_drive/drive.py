"""One feed drive, discretised once: :class:`DcServoDrive` and its sample output.

The order of events inside one sample and the equations are in
:mod:`cnc_axis_drive.kernel`; the plant and its sampling in
:mod:`cnc_axis_drive.linear_model`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cnc_axis_drive.kernel import control_step, open_loop, run_samples
from cnc_axis_drive.layout import (
    FLAG_FAULT,
    FLAG_FAULT_TRIPPED,
    FLAG_SATURATED,
    N_O,
    N_P,
    N_S,
    O_CUR,
    O_DAC,
    O_ENC,
    O_FERR,
    O_FLAGS,
    O_LOAD,
    O_VEL,
    O_WORD,
    P_BACKLASH,
    P_BLU,
    P_DELAY,
    P_FC,
    P_FERR,
    P_FFA,
    P_FFV,
    P_HASL,
    P_KA,
    P_KC,
    P_KD,
    P_KG,
    P_KP,
    P_KT,
    P_KTH,
    P_KV,
    P_QENC,
    P_R,
    P_TS,
    P_UMAX,
    P_WORDMAX,
    S_TH,
    S_XL,
)
from cnc_axis_drive.linear_model import DiscreteAxis
from cnc_axis_drive.params import DriveParams


@dataclass(frozen=True)
class DriveOutput:
    """One sample of a drive, at t_k (see the module docstring)."""

    enc_m: float
    load_m: float
    vel_m_s: float
    current_a: float
    dac_v: float
    dac_word: float
    ferr_m: float
    saturated: bool
    fault: bool
    fault_tripped: bool

    @classmethod
    def from_array(cls, o: np.ndarray) -> DriveOutput:
        f = int(o[O_FLAGS])
        return cls(
            float(o[O_ENC]),
            float(o[O_LOAD]),
            float(o[O_VEL]),
            float(o[O_CUR]),
            float(o[O_DAC]),
            float(o[O_WORD]),
            float(o[O_FERR]),
            bool(f & FLAG_SATURATED),
            bool(f & FLAG_FAULT),
            bool(f & FLAG_FAULT_TRIPPED),
        )


class DcServoDrive:
    """One axis, discretised at ``ts_ns`` [ns] once at construction.

    ``state = drive.initial_state(pos_m)``; then per sample
    ``state, out = drive.step(state, cmd_m, vel_m_s)`` or for a whole array
    ``state, outs = drive.run(state, cmd, vel)`` (same kernel).
    """

    def __init__(self, params: DriveParams, ts_ns: int):
        self.axis = DiscreteAxis.of(params, ts_ns)  # checks params and Ts; Ad, Bd computed once
        self.params = params
        self.ts_ns = self.axis.ts_ns
        self.ts_s = self.axis.ts_s
        self.A, self.B, self.Ad, self.Bd = self.axis.A, self.axis.B, self.axis.Ad, self.axis.Bd
        bps = params.bits_per_m_s
        p = np.zeros(N_P)
        p[P_TS] = self.ts_s
        p[P_KP] = params.kp_bit_per_m
        p[P_KD] = params.kd_bit_s_per_m
        p[P_FFV] = params.kff * bps
        p[P_FFA] = params.kaff * params.tau_s * bps
        p[P_KC] = params.kc_v_per_bit
        p[P_UMAX] = params.umax_v
        p[P_WORDMAX] = float(params.dac_word_max)
        p[P_BLU] = params.blu_m
        p[P_QENC] = 1.0 if params.quantize_encoder else 0.0
        p[P_KG] = params.kg_m_per_rad
        p[P_FERR] = params.ferror_limit_m
        p[P_FC] = params.coulomb_nm
        p[P_BACKLASH] = params.backlash_m
        p[P_DELAY] = float(params.delay_samples)
        p[P_R] = params.r_ohm
        p[P_KA] = params.ka
        p[P_KTH] = params.kth_v_s_per_rad
        p[P_KV] = params.kv_v_s_per_rad
        p[P_KT] = params.kt_nm_per_a
        p[P_HASL] = 1.0 if params.l_h > 0 else 0.0
        p.setflags(write=False)
        self.pvec = p

    def initial_state(self, pos_m: float) -> np.ndarray:
        """At rest, motor and table at ``pos_m`` [m], no fault."""
        if not math.isfinite(pos_m):
            raise ValueError(f"initial position must be finite [m], got {pos_m!r}")
        st = np.zeros(N_S)
        st[S_TH] = pos_m / self.params.kg_m_per_rad
        st[S_XL] = pos_m
        return st

    def step(self, state: np.ndarray, cmd_m: float, vel_m_s: float = 0.0) -> tuple[np.ndarray, DriveOutput]:
        """One control period (:func:`cnc_axis_drive.kernel.control_step`).

        Parameters
        ----------
        state : ndarray
            The drive's state at the start of the sample (:meth:`initial_state`).
        cmd_m : float
            The position setpoint of this sample [m].
        vel_m_s : float
            The setpoint's velocity [m/s], for the feed-forward.

        Returns
        -------
        state : ndarray
            The state at the start of the next sample (a new array).
        out : DriveOutput
            The encoder reading, load position, velocity, current and DAC word.
        """
        st = np.array(state, dtype=float)
        out = np.empty(N_O)
        control_step(self.pvec, self.Ad, self.Bd, st, float(cmd_m), float(vel_m_s), out)
        return st, DriveOutput.from_array(out)

    def step_array(self, state: np.ndarray, cmd_m: float, vel_m_s: float, out: np.ndarray) -> None:
        """In-place form of :meth:`step` for the node's hot path."""
        control_step(self.pvec, self.Ad, self.Bd, state, cmd_m, vel_m_s, out)

    def run(self, state: np.ndarray, cmd_m: np.ndarray, vel_m_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Every sample of a run, in one compiled loop (the batch simulation's).

        Parameters
        ----------
        state : ndarray
            The state at the start (:meth:`initial_state`).
        cmd_m, vel_m_s : ndarray, shape (N,)
            Setpoints [m] and their velocities [m/s].

        Returns
        -------
        state : ndarray
            The final state.
        out : ndarray, shape (N, N_O)
            Per sample the outputs, columns ``O_*`` of :mod:`cnc_axis_drive.kernel`;
            equal to N calls of :meth:`step`.
        """
        st = np.array(state, dtype=float)
        cmd = np.ascontiguousarray(cmd_m, dtype=float)
        vel = np.ascontiguousarray(vel_m_s, dtype=float)
        if cmd.shape != vel.shape or cmd.ndim != 1:
            raise ValueError("cmd_m and vel_m_s must be 1-D arrays of equal length")
        out = np.empty((cmd.shape[0], N_O))
        run_samples(self.pvec, self.Ad, self.Bd, st, cmd, vel, out)
        return st, out

    def open_loop_speed(self, u_v: np.ndarray) -> np.ndarray:
        """Motor speed [rad/s] at each sample for DAC voltages ``u_v`` held
        over each sample, from rest (the velocity loop alone)."""
        u = np.ascontiguousarray(u_v, dtype=float)
        x = np.zeros(self.Ad.shape[0])
        out = np.empty(u.shape[0])
        open_loop(self.Ad, self.Bd, x, u, out)
        return out
