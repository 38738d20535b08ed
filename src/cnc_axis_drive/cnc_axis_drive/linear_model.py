"""Linear model of one feed drive: the continuous plant and its exact sampling.

The linear continuous part (paper Fig. 4) with the DAC voltage ``u`` and a
load torque ``tau_l`` as inputs, states ``x = [i, omega, theta]`` (the motor
current only when the armature inductance L > 0)::

    L di/dt     = Ka (u - Kth omega) - R i - Kv omega
    J domega/dt = Kt i - B omega - tau_l
    dtheta/dt   = omega

Zero-order-hold discretisation over one sample Ts::

    x[k+1] = Ad x[k] + Bd [u[k], tau_l[k]]      Ad, Bd = expm([[A, B], [0, 0]] Ts)
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import expm

from .params import DriveParams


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
