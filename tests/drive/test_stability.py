"""The stability check against the mathematics of the sampled loop.

With L = 0 and no delay or derivative, the loop is K_s ZOH[1 / (s (tau s + 1))]
in unity feedback. With a = exp(-Ts/tau) its characteristic polynomial is

    z^2 + (K b1 - 1 - a) z + (a + K b0),   b1 = Ts - tau (1 - a),  b0 = tau (1 - a) - a Ts

and Jury's conditions give the stability limit
K* = min(2 (1 + a) / (b1 - b0), (1 - a) / b0).
"""

import math

import control
import numpy as np
import pytest

from cnc_analysis.metrics.predict import closed_loop_response
from cnc_analysis.metrics.stability import (
    BadlyDampedWarning,
    UnstableSettingError,
    axis_loop,
    axis_stability,
    check_machine,
    damping_ratio,
    stability_limit_ks,
)
from cnc_analysis.model.machine import Machine, load_machine
from cnc_analysis.simulation.batch import simulate
from cnc_axis_drive.params import DriveParams
from cnc_interp.program.geometry import circle_program


def jury_limit(p: DriveParams, ts):
    tau = p.tau_s
    a = math.exp(-ts / tau)
    b1 = ts - tau * (1 - a)
    b0 = tau * (1 - a) - a * ts
    return min(2 * (1 + a) / (b1 - b0), (1 - a) / b0)


@pytest.mark.parametrize("ts_ns", [376_991, 1_000_000, 5_000_000, 20_000_000])
def test_limit_matches_jury(ts_ns):
    p = DriveParams()
    assert stability_limit_ks(p, ts_ns) == pytest.approx(jury_limit(p, ts_ns * 1e-9), rel=1e-6)


def test_poles_match_python_control():
    p = DriveParams()
    ts = 1e-3
    plant = control.tf([p.k_omega * p.kg_m_per_rad], [p.tau_s, 1.0, 0.0])
    loop = control.feedback(p.kp_bit_per_m * p.kc_v_per_bit * control.c2d(plant, ts, "zoh"), 1)
    ref = np.sort_complex(np.asarray(control.poles(loop), dtype=complex))
    got = np.sort_complex(np.asarray(axis_stability(p, 1_000_000).poles))
    assert np.allclose(got, ref, rtol=0, atol=1e-9)


@pytest.mark.parametrize("changes", [{}, {"kd_bit_s_per_m": 2e4}, {"delay_samples": 1},
                                     {"delay_samples": 1, "kd_bit_s_per_m": 3e4}, {"l_h": 2e-4}])
def test_loop_is_the_drive_loop(changes):
    """H (zI - Phi)^-1 Gamma equals the core's closed-loop response (kff = 0)."""
    p = DriveParams().replace(**changes)
    Phi, Gam, H = axis_loop(p, 1_000_000)
    for w in (1.5, 60.0, 700.0):
        z = np.exp(1j * w * 1e-3)
        g = H @ np.linalg.solve(z * np.eye(len(Gam)) - Phi, Gam)
        assert g == pytest.approx(closed_loop_response(p, 1_000_000, w), rel=1e-9)


def test_damping_ratio_of_a_pole():
    ts = 1e-3
    zeta, wn = 0.4, 200.0
    s = complex(-zeta * wn, wn * math.sqrt(1 - zeta**2))
    assert damping_ratio(np.exp(s * ts), ts) == pytest.approx(zeta, rel=1e-12)
    assert damping_ratio(0.5, ts) == pytest.approx(1.0)
    assert damping_ratio(-0.5, ts) == pytest.approx(math.log(2) / math.hypot(math.log(2), math.pi))


def test_unstable_setting_refused_naming_axis_and_figure():
    m = load_machine("paper")
    ts_ns = 1_000_000
    ks_lim = jury_limit(m.y, 1e-3)
    bad = m.replace_axis("y", ks_per_s=1.05 * ks_lim)
    with pytest.raises(UnstableSettingError) as exc:
        simulate(circle_program(), bad, ts_rule="fixed", ts_s=1e-3)
    msg = str(exc.value)
    assert isinstance(exc.value, ValueError)
    assert msg.startswith("Y axis unstable at Ts = 1.000 ms")
    assert f"K_s*Ts = {1.05 * ks_lim * 1e-3:.3g}" in msg
    radius = axis_stability(bad.y, ts_ns).spectral_radius
    assert radius > 1.0 and f"|z| = {radius:.4g}" in msg
    # just below the limit it runs
    check_machine(m.replace_axis("y", ks_per_s=0.9 * ks_lim), ts_ns, min_damping=0.0)


def test_badly_damped_setting_warned_with_its_figure():
    m = load_machine("paper")
    with pytest.warns(BadlyDampedWarning, match=r"axis badly damped at Ts = 20\.000 ms: damping ratio 0\.2\d\d"):
        rep = check_machine(m, 20_000_000)
    assert rep.stable and rep.axes["x"].min_damping < 0.3
    assert rep.warnings[0].startswith(f"X axis badly damped at Ts = 20.000 ms: damping ratio {rep.axes['x'].min_damping:.3f}")
    # the paper's settings are well damped (continuous zeta = 1 / (2 sqrt(tau K_s)) = 0.89)
    rep = check_machine(m, 376_991)
    assert not rep.warnings
    p = m.x
    assert rep.axes["x"].min_damping == pytest.approx(1 / (2 * math.sqrt(p.tau_s * p.ks_per_s)), abs=0.03)


def test_check_can_be_skipped(ideal_params):
    bad = ideal_params.with_ks(3000.0)
    m = Machine(bad, bad)
    with pytest.raises(UnstableSettingError, match="X axis"):
        simulate(circle_program(), m, ts_rule="fixed", ts_s=1e-3)
    res = simulate(circle_program(), m, ts_rule="fixed", ts_s=1e-3, check_stability=False)
    # it oscillates until the DAC clamps it (a limit cycle)
    late = res.x.ferr_m[-200:]
    assert res.x.saturated.any() and np.max(np.abs(late)) > 100e-6  # a stable loop settles within a BLU


@pytest.mark.parametrize("ts_ns", [376_991, 1_000_000, 5_000_000])
def test_discrete_axis_characteristic_polynomial_is_the_closed_form(ts_ns):
    """DiscreteAxis (one per drive and Ts) gives the module docstring's
    z^2 + (K b1 - 1 - a) z + (a + K b0) with K = K_s, the loop gain of
    K_s / (s (tau s + 1))."""
    from cnc_axis_drive.drive import DcServoDrive
    from cnc_axis_drive.linear_model import DiscreteAxis

    p = DriveParams()
    ts = ts_ns * 1e-9
    tau = p.tau_s
    a = math.exp(-ts / tau)
    b1 = ts - tau * (1 - a)
    b0 = tau * (1 - a) - a * ts
    k = p.ks_per_s
    want = [1.0, k * b1 - 1 - a, a + k * b0]
    da = DiscreteAxis.of(p, ts_ns)
    assert np.allclose(da.characteristic_polynomial, want, rtol=1e-9, atol=1e-12)
    # the drive's kernel steps with the very same Ad, Bd, and they are python-control's ZOH
    drive = DcServoDrive(p, ts_ns)
    assert drive.axis.Ad.tobytes() == da.Ad.tobytes() and drive.Bd.tobytes() == da.Bd.tobytes()
    ref = control.c2d(control.ss(da.A, da.B, np.eye(da.A.shape[0]), 0), ts, "zoh")
    assert np.allclose(da.Ad, ref.A, rtol=1e-12, atol=1e-12) and np.allclose(da.Bd, ref.B, rtol=1e-9, atol=1e-15)
    with pytest.raises(ValueError, match="ts_ns"):
        DiscreteAxis.of(p, 0)
