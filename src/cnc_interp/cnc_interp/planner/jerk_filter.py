"""Jerk limit after interpolation: a moving average over the sampled setpoints
(``blend`` with ``jmax``), as the "acceleration/deceleration after
interpolation" filters of Fanuc's and Siemens' controllers.

The acceleration-limited plan is sampled as usual (``x[k]``, per axis
``|Δx|/Ts <= vmax_i``, ``|Δ²x|/Ts² <= amax_i``), then every run between two
stops is averaged over ``L`` samples (``L`` odd)::

    y[m] = (1/L) sum_{j=0}^{L-1} x[m - j]       (x = the run's start before it,
                                                 its target after it)

so a run of ``n`` samples becomes ``n + L - 1`` samples, still from rest to
rest on the same target. Differences commute with the average, and a mean is
a convex combination, so per axis

    |Δy| <= vmax_i Ts,   |Δ²y| <= amax_i Ts²                (kept exactly)
    Δ³y[m] = (Δ²x[m] - Δ²x[m - L]) / L   =>   |Δ³y| / Ts³ <= 2 amax_i / (L Ts)

The jerk is within ``jmax_i`` when ``L Ts >= T = max_i 2 amax_i / jmax_i``:
``L`` is the smallest odd number of samples with ``L Ts >= T``.

Path deviation. With ``L`` odd the window is symmetric about its centre
sample ``c = m - (L-1)/2``. The planned motion ``x(t)`` is C1 (its velocity
is continuous; at rest at every stop) with ``|x''| <= A = sqrt(sum_i
amax_i²)`` (each axis within its amax), so ``x(t_c + h) = x(t_c) + x'(t_c) h
+ r(h)``, ``|r(h)| <= A h² / 2``. The linear terms cancel over the
symmetric window, which leaves

    |y[m] - x[c]| <= (A / 2) mean(h²) = A Ts² (L² - 1) / 24 = delta.

``x[c]`` is on the blended path, so the planner blends within
``P_eff = P - delta`` and the filtered setpoints stay within ``P`` (and the
block's ``Q``); on straight lines the average stays on the line. A
tolerance ``P <= delta`` is refused. A filtered sample is reported on its
centre sample's block and path position; its speed is the mean of the
planned speeds (the speed of the average on a line).

A trapezoid from rest (acceleration ``a`` for ``T_a >= L Ts``) becomes the
S-curve with jerk ``a / (L Ts)`` over ``L Ts``: the ramp takes ``T_a + L
Ts``, the move ``T_plan + L Ts`` (tests: against ruckig's time-optimal
S-curve with that jerk).
"""

from __future__ import annotations

import math

import numpy as np


def window_s(limits) -> float | None:
    """``T = max_i 2 amax_i / jmax_i`` [s], or None without a jerk limit."""
    if limits.jmax_m_s3 is None:
        return None
    return max(2.0 * a / j for a, j in zip(limits.amax_m_s2, limits.jmax_m_s3))


def window_samples(limits, ts_s: float) -> int:
    """The filter length ``L``: the smallest odd whole number with ``L Ts >= T`` (1: no filter)."""
    t = window_s(limits)
    if t is None:
        return 1
    n = max(1, int(math.ceil(t / ts_s * (1 - 1e-12))))
    return n if n % 2 else n + 1


def deviation_bound_m(limits, ts_s: float) -> float:
    """``delta = A Ts² (L² - 1) / 24`` [m] (module docstring)."""
    n = window_samples(limits, ts_s)
    return math.hypot(*limits.amax_m_s2) * ts_s * ts_s * (n * n - 1) / 24.0


def moving_average(x: np.ndarray, before, after, n: int) -> np.ndarray:
    """``x`` (k, ...) averaged over ``n`` samples, ``before`` held ahead of it
    and ``after`` behind it: ``k + n - 1`` samples, the last exactly ``after``."""
    x = np.asarray(x, dtype=float)
    if n <= 1:
        return x.copy()
    ref = np.asarray(before, dtype=float)
    pad = np.concatenate(
        [
            np.zeros((n - 1,) + x.shape[1:]),
            x - ref,
            np.broadcast_to(np.asarray(after, dtype=float) - ref, (n - 1,) + x.shape[1:]),
        ]
    )
    w = np.full(n, 1.0 / n)
    if x.ndim == 1:
        y = np.convolve(pad, w, mode="valid")
    else:
        y = np.column_stack([np.convolve(pad[:, i], w, mode="valid") for i in range(x.shape[1])])
    y = y + ref
    y[-1] = after  # on the target exactly
    return y


def centre_index(k: int, n: int) -> np.ndarray:
    """For each of the ``k + n - 1`` filtered samples, its window's centre
    sample in the run (clipped onto the run: the held start and target)."""
    return np.clip(np.arange(k + n - 1) - (n - 1) // 2, 0, k - 1)


def tolerance_error(limits, ts_s: float, p_m: float, where: str) -> str:
    """The one line refusing a tolerance ``p_m`` the filter's rounding does not fit."""
    t = window_s(limits)
    assert t is not None, "the jerk filter exists only with a jerk limit"
    delta = deviation_bound_m(limits, ts_s)
    a_vec = math.hypot(*limits.amax_m_s2)
    # the window that rounds by at most about half of P: T = sqrt(12 P / A)
    j_min = max(2.0 * a for a in limits.amax_m_s2) / math.sqrt(12.0 * max(p_m, 1e-12) / a_vec)
    return (
        f"--jmax {min(limits.jmax_m_s3) * 1e3:.6g} mm/s^3: the jerk filter (2 amax/jmax = {t * 1e3:.4g} ms) "
        f"rounds the path by up to {delta * 1e3:.4g} mm, not less than P = {p_m * 1e3:.4g} mm ({where}); "
        f"raise --jmax (to about {j_min * 1e3:.3g} mm/s^3) or P"
    )
