"""Linear model of one feed drive: the continuous plant and its exact sampling.

The linear continuous part (paper Fig. 4) with the DAC voltage ``u`` and a
load torque ``tau_l`` as inputs, states ``x = [i, omega, theta]`` (the motor
current only when the armature inductance L > 0)::

    L di/dt     = Ka (u - Kth omega) - R i - Kv omega
    J domega/dt = Kt i - B omega - tau_l
    dtheta/dt   = omega

Zero-order-hold discretisation over one sample Ts::

    x[k+1] = Ad x[k] + Bd [u[k], tau_l[k]]      Ad, Bd = expm([[A, B], [0, 0]] Ts)

:class:`DiscreteAxis` does it once per drive and sampling period and also
closes the sampled position loop (quantisation, saturation, friction and the
following-error alarm left out), with the encoder ``y[k] = Kg theta[k]`` and
the controller of :mod:`cnc_axis_drive.kernel` (eq. 25, LinuxCNC structure)::

    e[k]  = r[k] - y[k]
    u[k]  = Kc (Kp e[k] + Kd (e[k] - e[k-1]) / Ts)
    u_applied[k] = u[k]            (delay_samples = 0)
                 = u[k-1]          (delay_samples = 1)

Feed-forward acts on the reference only and does not move the poles. With
the augmented state ``xi = [x, e_prev (if Kd), u_prev (if delay)]`` the loop
is ``xi[k+1] = Phi xi[k] + Gamma r[k]``, ``y[k] = H xi[k]``; its
characteristic polynomial is ``det(z I - Phi)`` and its poles ``eig(Phi)``.
The drive's kernel, the stability check, the closed-form predictions and the
cross-coupling check all take Ad, Bd and Phi from here.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from scipy.linalg import expm

from cnc_axis_drive.params import DriveParams


def continuous_model(params: DriveParams) -> tuple[np.ndarray, np.ndarray]:
    """Continuous ``(A, B)`` of the linear part; inputs ``[u, tau_l]``."""
    R, J, B = params.r_ohm, params.j_kg_m2, params.b_nm_s_per_rad
    Kt, Kv, Ka, Kth, L = params.kt_nm_per_a, params.kv_v_s_per_rad, params.ka, params.kth_v_s_per_rad, params.l_h
    if L > 0.0:
        A = np.array(
            [
                [-R / L, -(Kv + Ka * Kth) / L, 0.0],
                [Kt / J, -B / J, 0.0],
                [0.0, 1.0, 0.0],
            ]
        )
        Bm = np.array([[Ka / L, 0.0], [0.0, -1.0 / J], [0.0, 0.0]])
    else:
        beq = params.b_eq_nm_s_per_rad
        A = np.array([[-beq / J, 0.0], [1.0, 0.0]])
        Bm = np.array([[Kt * Ka / (R * J), -1.0 / J], [0.0, 0.0]])
    return A, Bm


def zoh(A: np.ndarray, B: np.ndarray, ts_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact zero-order-hold discretisation via one matrix exponential."""
    n, m = B.shape
    M = np.zeros((n + m, n + m))
    M[:n, :n] = A
    M[:n, n:] = B
    E = expm(M * ts_s)
    return np.ascontiguousarray(E[:n, :n]), np.ascontiguousarray(E[:n, n:])


@dataclass(frozen=True, eq=False)
class DiscreteAxis:
    """One axis sampled at ``ts_ns`` [ns]: the plant ``(A, B)``, its exact ZOH
    ``(Ad, Bd)`` and the closed position loop ``(Phi, Gamma, H)`` (module doc).
    Build it with :meth:`of`, which checks Ts and computes Ad, Bd once."""

    params: DriveParams
    ts_ns: int
    A: np.ndarray
    B: np.ndarray
    Ad: np.ndarray
    Bd: np.ndarray

    @classmethod
    def of(cls, params: DriveParams, ts_ns: int) -> DiscreteAxis:
        if not isinstance(params, DriveParams):
            raise TypeError("params must be a DriveParams")
        if int(ts_ns) != ts_ns or ts_ns <= 0:
            raise ValueError(f"ts_ns (sampling period) must be a positive integer [ns], got {ts_ns!r}")
        A, B = continuous_model(params)
        Ad, Bd = zoh(A, B, int(ts_ns) * 1e-9)
        for m in (A, B, Ad, Bd):
            m.setflags(write=False)
        return cls(params, int(ts_ns), A, B, Ad, Bd)

    @property
    def ts_s(self) -> float:
        return self.ts_ns * 1e-9

    @cached_property
    def loop(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(Phi, Gamma, H)``: ``xi[k+1] = Phi xi[k] + Gamma r[k]``, encoder ``y[k] = H xi[k]``."""
        params, ts, Ad, Bd = self.params, self.ts_s, self.Ad, self.Bd
        n = Ad.shape[0]
        bu = Bd[:, 0]
        c = np.zeros(n)
        c[n - 1] = params.kg_m_per_rad
        kc = params.kc_v_per_bit
        kd_ts = params.kd_bit_s_per_m / ts
        has_d = params.kd_bit_s_per_m > 0.0
        has_delay = params.delay_samples > 0
        i_e = n if has_d else None
        i_u = n + (1 if has_d else 0) if has_delay else None
        m = n + int(has_d) + int(has_delay)
        # u[k] = gu . xi + hu r  (controller output, volts)
        gu = np.zeros(m)
        gu[:n] = -kc * (params.kp_bit_per_m + kd_ts) * c
        if has_d:
            gu[i_e] = -kc * kd_ts
        hu = kc * (params.kp_bit_per_m + kd_ts)
        Phi = np.zeros((m, m))
        Gam = np.zeros(m)
        Phi[:n, :n] = Ad
        if has_delay:
            Phi[:n, i_u] = bu
            Phi[i_u, :] = gu
            Gam[i_u] = hu
        else:
            Phi[:n, :] += np.outer(bu, gu)
            Gam[:n] = bu * hu
        if has_d:
            Phi[i_e, :n] = -c  # e_prev[k+1] = e[k] = r[k] - c x[k]
            Gam[i_e] = 1.0
        H = np.zeros(m)
        H[:n] = c
        return Phi, Gam, H

    @cached_property
    def poles(self) -> np.ndarray:
        """Closed-loop poles ``eig(Phi)``."""
        return np.linalg.eigvals(self.loop[0])

    @cached_property
    def characteristic_polynomial(self) -> np.ndarray:
        """Coefficients of ``det(z I - Phi)``, highest power first."""
        return np.real_if_close(np.poly(self.loop[0]))

    def plant_response(self, z: np.ndarray) -> np.ndarray:
        """The sampled plant from DAC volts to encoder metres, ``Kg theta / u``,
        at the points ``z``: ``c (z I - Ad)^-1 Bd[:, u]``."""
        n = self.Ad.shape[0]
        c = np.zeros(n)
        c[n - 1] = self.params.kg_m_per_rad  # theta -> table position
        return np.array([c @ np.linalg.solve(zi * np.eye(n) - self.Ad, self.Bd[:, 0]) for zi in np.atleast_1d(z)])
