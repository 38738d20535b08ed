"""Core speed: one axis, the same closed position loop simulated by this
core's compiled kernel (quantisation and saturation on) and by
python-control's forced_response (the linear loop), in the same run.

Prints samples/s of both and their ratio; the last line is one JSON object.
"""

from __future__ import annotations

import json
import math
import time

import control
import numpy as np

from cnc_axis_drive.drive import DcServoDrive
from cnc_axis_drive.params import DriveParams

N = 50_000
TS_NS = 376_991
REPEAT = 3


def best_of(fn, repeat=REPEAT):
    best = math.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def main() -> dict:
    p = DriveParams()  # quantised encoder, 18-bit DAC, +-10 V clamp
    ts = TS_NS * 1e-9
    t = np.arange(N) * ts
    w = 2 * math.pi / (N * ts)
    cmd = 0.022 * np.cos(w * t)
    vel = np.zeros(N)
    vel[:-1] = np.diff(cmd) / ts
    drive = DcServoDrive(p, TS_NS)
    st0 = drive.initial_state(cmd[0])
    drive.run(st0, cmd[:10], vel[:10])  # compile (or load the cache) outside the timing
    t_core = best_of(lambda: drive.run(st0, cmd, vel))

    plant = control.ss(drive.A, drive.B[:, :1], [[0.0, p.kg_m_per_rad]], [[0.0]])
    loop = control.feedback(p.kp_bit_per_m * p.kc_v_per_bit * control.c2d(plant, ts, "zoh"), 1)
    t_ctrl = best_of(lambda: control.forced_response(loop, T=t, U=cmd))

    # both compute the same loop: compare positions (quantisation explains the rest)
    _, out = drive.run(st0, cmd, vel)
    ref = control.forced_response(loop, T=t, U=cmd, X0=[0.0, cmd[0] / p.kg_m_per_rad]).outputs
    diff_um = float(np.max(np.abs(out[:, 1] - ref)) * 1e6)

    core_rate = N / t_core
    ctrl_rate = N / t_ctrl
    res = {
        "samples": N,
        "core_samples_per_s": core_rate,
        "control_samples_per_s": ctrl_rate,
        "ratio": core_rate / ctrl_rate,
        "max_position_difference_um": diff_um,
    }
    print(f"samples per run                 {N}")
    print(f"this core (quantised, clamped)  {core_rate:14,.0f} samples/s")
    print(f"python-control forced_response  {ctrl_rate:14,.0f} samples/s")
    print(f"ratio                           {core_rate / ctrl_rate:14.1f} x   (goal >= 10)")
    print(f"max |position difference|       {diff_um:14.3f} um (quantisation)")
    print(json.dumps(res))
    return res


if __name__ == "__main__":
    main()
