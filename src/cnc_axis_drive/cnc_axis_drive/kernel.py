"""DC servo feed drive: position controller, DAC, amplifier, motor, screw, encoder.

The linear continuous part (paper Fig. 4) with the DAC voltage ``u`` and a
load torque ``tau_l`` as inputs, states ``x = [i, omega, theta]`` (motor
current [A] only when the armature inductance L > 0; motor speed [rad/s];
motor angle [rad])::

    L di/dt   = Ka (u - Kth omega) - R i - Kv omega
    J domega/dt = Kt i - B omega - tau_l
    dtheta/dt = omega

With L = 0 the current is algebraic, ``i = (Ka (u - Kth omega) - Kv omega) / R``,
and the velocity loop is first order: ``omega = K_omega u / (tau s + 1)``.
It is discretised once per drive with an exact zero-order hold::

    x[k+1] = Ad x[k] + Bd [u[k], tau_l[k]]      Ad, Bd = expm([[A, B], [0, 0]] Ts)

What happens within one sample k (at ``t_k = k Ts``):

1. the setpoint ``p_k`` (and its velocity ``v_k``) is read;
2. the encoder is sampled: ``enc_k = BLU round(Kg theta(t_k) / BLU)``;
3. the controller (LinuxCNC pid structure, output in DAC bits)::

       e_k    = p_k - enc_k                       following error [m]
       word_k = Kp e_k + Kd (e_k - e_{k-1}) / Ts  (eq. 25)
                + kff  v_k / (Kc K_omega Kg)      velocity feed-forward
                + kaff tau a_k / (Kc K_omega Kg)  acceleration feed-forward,
                                                  a_k = (v_k - v_{k-1}) / Ts
       word_k rounded to an integer and clamped to the DAC word (dac_bits)
       u_k    = Kc word_k, clamped to +-Umax      (saturated flag: either clamp)

   If ``|e_k|`` exceeds ``ferror_limit_m`` the drive faults: the output is
   disabled (u = 0) from this sample on and the fault flag stays set.
4. the DAC holds ``u_k`` over [t_k, t_k+1) (zero-order hold); with
   ``delay_samples = 1`` it holds ``u_{k-1}`` instead (one-sample computation
   delay).
5. The plant advances exactly to t_{k+1}. Coulomb friction is a torque held
   over the sample, ``Fc sign(omega_k)``; at rest it holds the motor while the
   motor torque is below Fc (stiction), and a speed that friction would carry
   through zero is stopped at zero. Backlash is a dead band between the motor
   (where the encoder sits) and the table, applied at the sample boundary.

The outputs of sample k describe the drive at t_k: encoder and table position,
speed, motor current with ``u_k`` applied, DAC output. The same compiled
kernel serves one step (:meth:`DcServoDrive.step`, the node) and whole runs
(:meth:`DcServoDrive.run`, the batch simulation). Set ``NUMBA_DISABLE_JIT=1``
to run the kernels as plain Python.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from cnc_axis_drive.layout import (
    FLAG_FAULT,
    FLAG_FAULT_TRIPPED,
    FLAG_SATURATED,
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
    S_EPREV,
    S_FAULT,
    S_I,
    S_K,
    S_TH,
    S_UPREV,
    S_VPREV,
    S_W,
    S_XL,
)


@njit(cache=True)
def encoder_reading(p, th):
    """The encoder at motor angle ``th`` [rad], in metres of table travel:
    ``BLU round(Kg th / BLU)`` (or ``Kg th`` with quantisation off)."""
    kg = p[P_KG]
    if p[P_QENC] > 0.5:
        blu = p[P_BLU]
        return blu * np.rint(kg * th / blu)
    return kg * th


@njit(cache=True)
def control_step(p, Ad, Bd, st, cmd, vcmd, out):
    """One control period, in place on ``st`` and ``out`` (see module doc)."""
    ts = p[P_TS]
    kg = p[P_KG]
    th = st[S_TH]
    w = st[S_W]
    enc = encoder_reading(p, th)
    e = cmd - enc
    first = st[S_K] < 0.5
    flags = 0.0
    if st[S_FAULT] < 0.5 and p[P_FERR] > 0.0 and abs(e) > p[P_FERR]:
        st[S_FAULT] = 1.0
        flags += FLAG_FAULT_TRIPPED
    if st[S_FAULT] > 0.5:
        word = 0.0
        u = 0.0
        flags += FLAG_FAULT
    else:
        de = 0.0 if first else (e - st[S_EPREV]) / ts
        acc = vcmd / ts if first else (vcmd - st[S_VPREV]) / ts
        word = p[P_KP] * e + p[P_KD] * de + p[P_FFV] * vcmd + p[P_FFA] * acc
        wmax = p[P_WORDMAX]
        sat = False
        if wmax > 0.0:
            word = np.rint(word)
            if word > wmax:  # the DAC word clips: the output saturates as surely as at Umax
                word = wmax
                sat = True
            elif word < -wmax:
                word = -wmax
                sat = True
        u = p[P_KC] * word
        umax = p[P_UMAX]
        if u > umax:
            u = umax
            sat = True
        elif u < -umax:
            u = -umax
            sat = True
        if sat:
            flags += FLAG_SATURATED
    u_applied = u
    if p[P_DELAY] > 0.5:
        u_applied = st[S_UPREV]
    # motor current at t_k with the held voltage applied
    if p[P_HASL] > 0.5:
        cur = st[S_I]
    else:
        cur = (p[P_KA] * (u_applied - p[P_KTH] * w) - p[P_KV] * w) / p[P_R]
    out[O_ENC] = enc
    out[O_LOAD] = st[S_XL]
    out[O_VEL] = kg * w
    out[O_CUR] = cur
    out[O_DAC] = u_applied  # what the DAC holds over this sample (u_{k-1} with a one-sample delay)
    out[O_WORD] = word
    out[O_FERR] = e
    out[O_FLAGS] = flags
    # friction torque held over the sample
    fc = p[P_FC]
    tl = 0.0
    stick = False
    if fc > 0.0:
        if abs(w) > 1e-9:
            tl = fc if w > 0.0 else -fc
        else:
            tm = p[P_KT] * cur
            if abs(tm) <= fc:
                tl = tm
                stick = True
            else:
                tl = fc if tm > 0.0 else -fc
    # exact ZOH step of the linear part
    n = Ad.shape[0]
    off = 3 - n  # state index of the first discretised state (0 with L, 1 without)
    x0 = st[off]
    x1 = st[off + 1]
    x2 = st[off + 2] if n == 3 else 0.0
    nx = np.empty(3)
    for r in range(n):
        acc_r = Bd[r, 0] * u_applied + Bd[r, 1] * tl
        acc_r += Ad[r, 0] * x0 + Ad[r, 1] * x1
        if n == 3:
            acc_r += Ad[r, 2] * x2
        nx[r] = acc_r
    for r in range(n):
        st[off + r] = nx[r]
    if stick:
        st[S_W] = 0.0
        st[S_TH] = th
    elif fc > 0.0 and w != 0.0 and st[S_W] * w < 0.0:
        st[S_W] = 0.0  # friction does not reverse the motion
    # backlash: table follows the motor through a dead band
    xm = kg * st[S_TH]
    half = 0.5 * p[P_BACKLASH]
    if xm - st[S_XL] > half:
        st[S_XL] = xm - half
    elif xm - st[S_XL] < -half:
        st[S_XL] = xm + half
    st[S_EPREV] = e
    st[S_VPREV] = vcmd
    st[S_UPREV] = u
    st[S_K] += 1.0


@njit(cache=True)
def run_samples(p, Ad, Bd, st, cmd, vcmd, out):
    """``control_step`` for every sample of ``cmd``; ``out`` is (N, N_O)."""
    for k in range(cmd.shape[0]):
        control_step(p, Ad, Bd, st, cmd[k], vcmd[k], out[k])


@njit(cache=True)
def open_loop(Ad, Bd, x, u, out):
    """Plant only: apply DAC voltages ``u[k]`` (ZOH), record speed omega_k."""
    n = Ad.shape[0]
    nx = np.empty(n)
    for k in range(u.shape[0]):
        out[k] = x[n - 2]
        for r in range(n):
            s = Bd[r, 0] * u[k]
            for c in range(n):
                s += Ad[r, c] * x[c]
            nx[r] = s
        for r in range(n):
            x[r] = nx[r]
