"""The drive model against the paper's closed forms (independent of the core)."""

import math

import numpy as np
import pytest

from cnc_analysis.metrics.contour import run_contour_error
from cnc_axis_drive.drive import DcServoDrive
from cnc_axis_drive.params import DriveParams

# paper values, section 3
R, J, B, KT, KV, KA, KTH = 0.18, 0.26e-2, 0.75e-4, 0.6, 0.2, 8.557, 0.007
KC, KE, KG = 0.000144, 2500 / (2 * math.pi), 0.01 / (2 * math.pi)
B_EQ = B + KT * (KV + KA * KTH) / R
TAU = J / B_EQ
K_OMEGA = KT * KA / (R * B_EQ)


def test_derived_figures_match_paper_formulas():
    p = DriveParams()
    assert p.blu_m == pytest.approx(4e-6, rel=1e-12)
    assert p.replace(quadrature=4).blu_m == pytest.approx(1e-6, rel=1e-12)
    assert p.tau_s == pytest.approx(TAU, rel=1e-12)
    assert TAU == pytest.approx(3.0e-3, rel=1e-3)
    assert p.k_omega == pytest.approx(32.92, rel=1e-3)
    assert p.ks_per_s == pytest.approx(2 / KC * 1e3 * KC * K_OMEGA * KG, rel=1e-12)
    assert p.ks_per_s == pytest.approx(104.8, rel=1e-3)
    feed = 2000e-3 / 60
    assert p.following_error_m(feed) == pytest.approx(feed / p.ks_per_s, rel=1e-12)
    assert p.following_error_m(feed) == pytest.approx(0.318e-3, rel=2e-3)


@pytest.mark.parametrize("ts_s", [1e-4, 1e-3, 376.991e-6])
@pytest.mark.parametrize("u_v", [0.5, 2.0])
def test_velocity_step_gives_tau_and_k_omega(ts_s, u_v):
    drive = DcServoDrive(DriveParams(), int(round(ts_s * 1e9)))
    n = int(math.ceil(40 * TAU / drive.ts_s))
    w = drive.open_loop_speed(np.full(n, u_v))
    t = np.arange(n) * drive.ts_s
    k_omega = w[-1] / u_v
    assert k_omega == pytest.approx(K_OMEGA, rel=5e-3)
    # first-order step: ln(1 - w / w_inf) = -t / tau, fitted over 0.2..3 tau
    sel = (t > 0.2 * TAU) & (t < 3 * TAU)
    slope = np.polyfit(t[sel], np.log(1 - w[sel] / (K_OMEGA * u_v)), 1)[0]
    assert -1 / slope == pytest.approx(TAU, rel=5e-3)


def test_inductance_adds_a_fast_pole_only():
    # a small L leaves the slow velocity-loop pole (tau) nearly where it was
    drive = DcServoDrive(DriveParams(l_h=1e-5), 50_000)
    n = int(40 * TAU / drive.ts_s)
    w = drive.open_loop_speed(np.full(n, 1.0))
    assert w[-1] == pytest.approx(K_OMEGA, rel=5e-3)
    t = np.arange(n) * drive.ts_s
    i63 = np.argmax(w >= (1 - math.exp(-1)) * K_OMEGA)
    assert t[i63] == pytest.approx(TAU, rel=0.03)


def test_straight_line_zero_contour_error_and_tracking_share(ideal_machine):
    from cnc_analysis.simulation.batch import simulate
    from cnc_interp.program.geometry import MM_PER_MIN, Line, Program

    phi = math.radians(30)
    feed = 3000 * MM_PER_MIN
    L = 0.1
    prog = Program((Line((0.0, 0.0), (L * math.cos(phi), L * math.sin(phi)), feed),), name="line")
    res = simulate(prog, ideal_machine, ts_rule="fixed", ts_s=1e-3, quantize_setpoints=False, settle_s=0.0)
    ks = ideal_machine.x.ks_per_s
    steady = (res.t_s > 0.3) & (res.k < res.n_program_samples - 2)
    ce = run_contour_error(res)[steady]
    assert np.max(np.abs(ce)) < 1e-9
    assert np.allclose(res.x.ferr_m[steady], feed * math.cos(phi) / ks, rtol=1e-6, atol=0)
    assert np.allclose(res.y.ferr_m[steady], feed * math.sin(phi) / ks, rtol=1e-6, atol=0)
    # and the following error is not a contour error: it is about 0.3 mm here
    assert res.x.ferr_m[steady].min() > 1e-4
