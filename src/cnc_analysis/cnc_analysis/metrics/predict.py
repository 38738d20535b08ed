"""Closed-form predictions a user sets beside the simulation.

Per axis the sampled loop (linear part, quantisation and saturation left out)
is, with ``z = exp(j w Ts)``::

    P(z) = Kg [0 .. 1] (z I - Ad)^-1 Bd[:, u]        plant, DAC volts -> table metres
    C(z) = Kc (Kp + Kd (1 - z^-1) / Ts)               controller, metres -> volts
    F(z) = Kc (Kffv (z - 1)/Ts + Kffa (z - 1)(1 - z^-1)/Ts^2)   feed-forward of
           the reference velocity v_k = (p_{k+1} - p_k) / Ts and its difference
    D(z) = z^-delay                                   computation delay

    G(z) = P D (C + F) / (1 + P D C)                  command -> position

A circle of radius R at feed F is a pair of sinusoids at ``w = F / R``; at
steady state each axis scales its command by ``|G|`` and delays it by
``-arg G``. With identical axes the circle shrinks to ``R |G(e^{jwTs})|``:
radius loss ``R (1 - |G|)``. With different axes the radial deviation gains a
second harmonic, the 45-degree mismatch ellipse, of amplitude about
``(F/2) |1/K_sx - 1/K_sy|`` (the lag of each axis is ``w / K_s``).
"""

from __future__ import annotations

import math

import numpy as np

from cnc_axis_drive.linear_model import DiscreteAxis
from cnc_axis_drive.params import DriveParams


def closed_loop_response(params: DriveParams, ts_ns: int, w_rad_s) -> np.ndarray:
    """``G(e^{j w Ts})`` of the sampled position loop (see module doc)."""
    da = DiscreteAxis.of(params, ts_ns)
    ts = da.ts_s
    w = np.atleast_1d(np.asarray(w_rad_s, dtype=float))
    z = np.exp(1j * w * ts)
    P = da.plant_response(z)
    kc = params.kc_v_per_bit
    C = kc * (params.kp_bit_per_m + params.kd_bit_s_per_m * (1 - 1 / z) / ts)
    bps = params.bits_per_m_s
    F = kc * (params.kff * bps * (z - 1) / ts + params.kaff * params.tau_s * bps * (z - 1) * (1 - 1 / z) / ts**2)
    D = z ** (-params.delay_samples)
    G = P * D * (C + F) / (1 + P * D * C)
    return G if np.ndim(w_rad_s) else G[0]


def continuous_response(params: DriveParams, w_rad_s) -> np.ndarray:
    """``K_s / (tau s^2 + s + K_s)`` at ``s = j w``: the continuous loop."""
    s = 1j * np.asarray(w_rad_s, dtype=float)
    ks, tau = params.ks_per_s, params.tau_s
    return ks / (tau * s * s + s + ks)


def radius_loss_m(params: DriveParams, ts_ns: int, radius_m: float, feed_m_s: float) -> float:
    """Steady radius loss ``R (1 - |G(e^{j w Ts})|)`` [m], w = F / R (> 0: smaller)."""
    g = closed_loop_response(params, ts_ns, feed_m_s / radius_m)
    return float(radius_m * (1.0 - abs(g)))


def radius_loss_continuous_m(params: DriveParams, radius_m: float, feed_m_s: float) -> float:
    return float(radius_m * (1.0 - abs(continuous_response(params, feed_m_s / radius_m))))


def mismatch_ellipse_m(feed_m_s: float, ks_x: float, ks_y: float) -> float:
    """Amplitude [m] of the 45-degree ellipse: ``(F/2) |1/K_sx - 1/K_sy|``."""
    return 0.5 * feed_m_s * abs(1.0 / ks_x - 1.0 / ks_y)


def steady_circle(
    px: DriveParams, py: DriveParams, ts_ns: int, radius_m: float, feed_m_s: float, ccw: bool = True, n: int = 3600
):
    """The steady-state actual circle (n, 2) from each axis' ``G``: the exact
    linear prediction, including mismatch of gains and of dynamics."""
    w = feed_m_s / radius_m
    gx = closed_loop_response(px, ts_ns, w)
    gy = closed_loop_response(py, ts_ns, w)
    # command x = R cos(w t), y = sg R sin(w t); each axis answers Re(G R e^{j w t} ...)
    ph = np.exp(1j * np.linspace(0, 2 * math.pi, n, endpoint=False))
    sg = 1.0 if ccw else -1.0
    x = radius_m * np.real(gx * ph)
    y = sg * radius_m * np.real(-1j * gy * ph)
    return np.column_stack([x, y])
