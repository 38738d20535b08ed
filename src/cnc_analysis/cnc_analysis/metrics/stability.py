"""Stability of the sampled position loop of each axis, checked before a run.

The sampled position loop of one axis, ``xi[k+1] = Phi xi[k] + Gamma r[k]``,
is built once per drive and sampling period by
:class:`cnc_axis_drive.linear_model.DiscreteAxis` (its docstring has the
equations); its closed-loop poles are ``eig(Phi)``.

For each pole ``z`` the equivalent continuous pole is ``s = ln(z) / Ts`` and
its damping ratio ``zeta = -Re(s) / |s|`` (1 for a pole on the positive real
axis, including z = 0). The loop is stable when the spectral radius
``max |z| < 1``. For the paper's drive (tau = 3.0 ms, no delay) the limit is
``K_s Ts`` = 2.04 at Ts = 0.377 ms (K_s about 5400 1/s), 2.12 at 1 ms and 2.72
at 5 ms; for ``Ts >> tau`` it tends to ``2 Ts / (Ts - 2 tau)`` (the sampled
integrator with the velocity loop's lag); a one-sample delay lowers it.

:func:`check_machine` refuses unstable settings with
:class:`UnstableSettingError` (a ``ValueError``) and warns
(:class:`BadlyDampedWarning`) when the least damped pole has
``zeta < min_damping`` (default 0.3).
"""

from __future__ import annotations

import cmath
import math
import warnings
from dataclasses import dataclass, field

import numpy as np

from cnc_analysis.model.machine import AXES, Machine
from cnc_axis_drive.linear_model import DiscreteAxis
from cnc_axis_drive.params import CrossCouplingParams, DriveParams

MIN_DAMPING = 0.3


class UnstableSettingError(ValueError):
    """A setting whose sampled position loop has a pole on or outside |z| = 1."""


class BadlyDampedWarning(UserWarning):
    """A stable setting whose least damped closed-loop pole has a small damping ratio."""


def axis_loop(params: DriveParams, ts_ns: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(Phi, Gamma, H)`` of one axis' closed position loop
    (:attr:`cnc_axis_drive.linear_model.DiscreteAxis.loop`)."""
    return DiscreteAxis.of(params, ts_ns).loop


def damping_ratio(z: complex, ts_s: float) -> float:
    """Damping ratio of the continuous pole ``ln(z)/Ts`` equivalent to ``z``."""
    if abs(z) == 0.0:
        return 1.0
    s = cmath.log(z) / ts_s
    if abs(s) == 0.0:
        return 0.0  # z = 1: a pure integrator, undamped
    return float(-s.real / abs(s))


@dataclass(frozen=True)
class AxisStability:
    """Closed-loop figures of one axis' sampled loop."""

    axis: str
    ts_ns: int
    ks_per_s: float
    ks_ts: float  # K_s * Ts [1]
    poles: tuple  # complex closed-loop poles
    spectral_radius: float  # max |z|
    min_damping: float  # least damping ratio over the poles
    least_damped_pole: complex

    @property
    def stable(self) -> bool:
        return self.spectral_radius < 1.0

    def describe(self) -> str:
        z = self.least_damped_pole
        return (
            f"{self.axis.upper()} axis at Ts = {self.ts_ns * 1e-6:.3f} ms: K_s*Ts = {self.ks_ts:.3g}, "
            f"largest closed-loop pole |z| = {self.spectral_radius:.4g}, least damping ratio "
            f"{self.min_damping:.3f} (pole {z.real:.4g}{z.imag:+.4g}j)"
        )


@dataclass(frozen=True)
class StabilityReport:
    ts_ns: int
    axes: dict
    min_damping_required: float
    warnings: tuple = field(default_factory=tuple)

    @property
    def stable(self) -> bool:
        return all(a.stable for a in self.axes.values())

    def to_dict(self) -> dict:
        return {
            "ts_ns": self.ts_ns,
            "min_damping_required": self.min_damping_required,
            "warnings": list(self.warnings),
            **{
                ax: {
                    "ks_ts": a.ks_ts,
                    "spectral_radius": a.spectral_radius,
                    "min_damping": a.min_damping,
                    "stable": a.stable,
                }
                for ax, a in self.axes.items()
            },
        }


def axis_stability(params: DriveParams | DiscreteAxis, ts_ns: int | None = None, axis: str = "x") -> AxisStability:
    """Poles and damping of one axis' sampled loop (a :class:`DiscreteAxis`,
    or drive parameters and Ts [ns])."""
    if isinstance(params, DiscreteAxis):
        da = params
    elif ts_ns is None:
        raise ValueError("axis_stability: drive parameters need ts_ns [ns]")
    else:
        da = DiscreteAxis.of(params, ts_ns)
    params, ts_ns = da.params, da.ts_ns
    ts = da.ts_s
    poles = da.poles
    damp = [damping_ratio(complex(z), ts) for z in poles]
    i = int(np.argmin(damp))
    return AxisStability(
        axis=axis,
        ts_ns=int(ts_ns),
        ks_per_s=params.ks_per_s,
        ks_ts=params.ks_per_s * ts,
        poles=tuple(complex(z) for z in poles),
        spectral_radius=float(np.max(np.abs(poles))),
        min_damping=float(damp[i]),
        least_damped_pole=complex(poles[i]),
    )


def check_machine(
    machine: Machine, ts_ns: int, *, min_damping: float = MIN_DAMPING, warn: bool = True
) -> StabilityReport:
    """Poles of both axes' loops at ``ts_ns``; raise :class:`UnstableSettingError`
    naming the axis and the figures if any loop is unstable, warn
    (:class:`BadlyDampedWarning`) if its damping ratio is below ``min_damping``."""
    if not (0.0 <= min_damping < 1.0):
        raise ValueError(f"min_damping [1] must be >= 0 and < 1, got {min_damping!r}")
    axes = {ax: axis_stability(machine.axis(ax), ts_ns, ax) for ax in AXES}
    for ax, a in axes.items():
        if not a.stable:
            raise UnstableSettingError(
                f"{ax.upper()} axis unstable at Ts = {ts_ns * 1e-6:.3f} ms: K_s*Ts = {a.ks_ts:.3g}, "
                f"largest closed-loop pole |z| = {a.spectral_radius:.4g} (must be < 1); "
                f"lower Kp{ax} (K_s = {a.ks_per_s:.4g} 1/s) or the sampling period (--ts MS, e.g. --ts 1; "
                f"or the preset's machine.servo_period_s)"
            )
    msgs = []
    for ax, a in axes.items():
        if a.min_damping < min_damping:
            msgs.append(
                f"{ax.upper()} axis badly damped at Ts = {ts_ns * 1e-6:.3f} ms: damping ratio "
                f"{a.min_damping:.3f} < {min_damping:g} (K_s*Ts = {a.ks_ts:.3g}, |z| = {a.spectral_radius:.4g}); "
                f"expect overshoot and ringing at corners"
            )
    if warn:
        for msg in msgs:
            warnings.warn(msg, BadlyDampedWarning, stacklevel=2)
    return StabilityReport(int(ts_ns), axes, float(min_damping), tuple(msgs))


def settling_time_s(params: DriveParams, ts_ns: int, fraction: float = 1e-3) -> float:
    """Time [s] for the slowest closed-loop mode of one axis to decay to
    ``fraction`` of its start: ``|z_max|^k = fraction``, i.e.
    ``t = ln(1/fraction) tau_slow`` with ``tau_slow = -Ts / ln|z_max|``. For the
    continuous loop ``tau s^2 + s + K_s`` this is ``ln(1/fraction) 2 tau`` when
    underdamped (``4 tau K_s > 1``: the real part of the poles is ``-1/(2 tau)``),
    not the ``1/K_s`` of a first-order loop. inf for an unstable loop."""
    rho = axis_stability(params, ts_ns).spectral_radius
    if rho >= 1.0:
        return math.inf
    if rho <= 0.0:
        return ts_ns * 1e-9
    return math.log(1.0 / fraction) * (-ts_ns * 1e-9 / math.log(rho))


def stability_limit_ks(params: DriveParams, ts_ns: int, hi: float = 1e5) -> float:
    """The servo gain K_s [1/s] at which this axis' loop reaches |z| = 1 at
    ``ts_ns`` (bisection on Kp, everything else as in ``params``)."""

    def radius(ks):
        return axis_stability(params.with_ks(ks), ts_ns).spectral_radius

    lo = 1e-6
    if radius(hi) < 1.0:
        return math.inf
    for _ in range(80):
        mid = math.sqrt(lo * hi)
        if radius(mid) < 1.0:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


# ---------------------------------------------------------------- cross-coupled loop


def _sampled_axes(machine: Machine, ts_ns: int) -> tuple[DiscreteAxis, DiscreteAxis]:
    """Both axes' sampled loops (X, Y) at the period ``ts_ns`` [ns]."""
    x, y = (DiscreteAxis.of(machine.axis(ax), ts_ns) for ax in AXES)
    return x, y


def coupled_loop_matrix(
    machine: Machine,
    ts_ns: int,
    cc: CrossCouplingParams,
    normal_angle_rad: float,
    axes: tuple[DiscreteAxis, DiscreteAxis] | None = None,
) -> np.ndarray:
    """The closed-loop matrix of both axes with the correction along a frozen
    normal ``n = (cos a, sin a)`` (exact for a line, the frozen-angle
    linearisation for an arc): ``r = -kcc n n^T y`` (y the encoders, of
    sample k-1 with ``delay_samples = 1``). ``axes``: both axes' sampled
    loops, if already built."""
    if axes is None:
        axes = _sampled_axes(machine, ts_ns)
    (Px, Gx, Hx), (Py, Gy, Hy) = (a.loop for a in axes)
    mx, my = Px.shape[0], Py.shape[0]
    n = np.array([math.cos(normal_angle_rad), math.sin(normal_angle_rad)])
    K = -cc.kcc * np.outer(n, n)  # r = K y
    Gam = np.zeros((mx + my, 2))
    Gam[:mx, 0] = Gx
    Gam[mx:, 1] = Gy
    Hm = np.zeros((2, mx + my))
    Hm[0, :mx] = Hx
    Hm[1, mx:] = Hy
    Phi = np.zeros((mx + my, mx + my))
    Phi[:mx, :mx] = Px
    Phi[mx:, mx:] = Py
    if cc.delay_samples == 0:
        return Phi + Gam @ K @ Hm
    # extra states: y of the previous sample
    m = mx + my
    M = np.zeros((m + 2, m + 2))
    M[:m, :m] = Phi
    M[:m, m:] = Gam @ K
    M[m:, :m] = Hm
    return M


def check_cross_coupling(machine: Machine, ts_ns: int, cc: CrossCouplingParams, n_angles: int = 36) -> float:
    """Largest |z| of the coupled loop over normal directions 0..180 degrees;
    raises :class:`UnstableSettingError` if >= 1."""
    worst, worst_a = 0.0, 0.0
    axes = _sampled_axes(machine, ts_ns)  # sampled once for every direction
    for a in np.linspace(0.0, math.pi, n_angles, endpoint=False):
        r = float(np.max(np.abs(np.linalg.eigvals(coupled_loop_matrix(machine, ts_ns, cc, a, axes)))))
        if r > worst:
            worst, worst_a = r, a
    if worst >= 1.0:
        raise UnstableSettingError(
            f"cross-coupled loop (X and Y) unstable at Ts = {ts_ns * 1e-6:.3f} ms: kcc = {cc.kcc:g}, "
            f"largest closed-loop pole |z| = {worst:.4g} with the path normal at {math.degrees(worst_a):.0f} deg; "
            f"lower kcc (--kcc) or the sampling period (--ts MS)"
        )
    return worst
