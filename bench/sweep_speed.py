"""Sweep speed: 1,000 configurations of the paper's circle (44 mm,
2000 mm/min, Ts = 0.377 ms, ~11,300 samples, both axes) on the mismatched
machine, Kpy/Kpx from 1.0 to 2.0, run (a) by the study's parallel kernel
(:func:`cnc_analysis.study.simulate_many`, all cores) and (b) as 1,000 single
:func:`cnc_analysis.batch.simulate` calls, in the same run. Both produce
SimResults; figures (circle metrics) are left out of both timings.

Prints sample-configurations per second of both and their ratio; the last
line is one JSON object.
"""

from __future__ import annotations

import json
import os
import time

import numpy as np

from cnc_analysis.model.machine import load_machine
from cnc_analysis.simulation.batch import make_interpolator, simulate
from cnc_analysis.simulation.sweep import configure, simulate_many
from cnc_interp.program.geometry import circle_program

N_CONFIGS = 1000


def main() -> dict:
    base = load_machine("mismatched")
    prog = circle_program(44, 2000)
    machines = [configure(base, {"kpy_ratio": r}).machine for r in np.linspace(1.0, 2.0, N_CONFIGS)]
    # warm up (compile or load the numba caches) outside the timing
    it = make_interpolator(prog, base)
    list(simulate_many([it] * 4, machines[:4]))
    simulate(prog, base)

    t0 = time.perf_counter()
    it = make_interpolator(prog, base)
    n_samples = it.n_samples
    for _ in simulate_many([it] * N_CONFIGS, machines):
        pass
    t_sweep = time.perf_counter() - t0

    t0 = time.perf_counter()
    for m in machines:
        simulate(prog, m)
    t_single = time.perf_counter() - t0

    sweep_rate = N_CONFIGS * n_samples / t_sweep
    single_rate = N_CONFIGS * n_samples / t_single
    res = {
        "configs": N_CONFIGS,
        "samples_per_config": n_samples,
        "cpus": os.cpu_count(),
        "sweep_s": t_sweep,
        "single_s": t_single,
        "sweep_sample_configs_per_s": sweep_rate,
        "single_sample_configs_per_s": single_rate,
        "ratio": sweep_rate / single_rate,
    }
    print(f"configurations                  {N_CONFIGS} x {n_samples} samples (2 axes), {os.cpu_count()} CPUs")
    print(f"sweep kernel (parallel)         {sweep_rate:14,.0f} sample-configs/s  ({t_sweep:.2f} s)")
    print(f"single simulate() runs          {single_rate:14,.0f} sample-configs/s  ({t_single:.2f} s)")
    print(f"ratio                           {sweep_rate / single_rate:14.2f} x")
    print(json.dumps(res))
    return res


if __name__ == "__main__":
    main()
