"""Cross-coupled contour control against the mathematics.

The steady state of the coupled loop on a circle is derived here by harmonic
balance. Write points as complex numbers p = x + j y. An axis pair with
responses Gx, Gy maps a command component U e^{j v t} to
``Ga(v) U e^{j v t} + Gd(v) conj(U) e^{-j v t}`` with Ga = (Gx + Gy)/2,
Gd = (Gx - Gy)/2 (v signed, G(-v) = conj G(v)). The correction is
``d = -kcc dr n``, dr = |p| - R the radial error and n = p/|p| ~ h e^{jwt}
(h = P1/|P1|, the phase of the actual circle), linearised as
``dr = Re(p e^{-jwt} conj h) - R``. With p = sum_m P_m e^{j m w t} (odd m):

    D_n = (conj(h) P_{n+1} + h conj(P_{1-n})) / 2 - R [n = 0]   (dr's harmonics)
    U_m = R [m = 1] - kcc z^-d(m w) h D_{m-1}                       (command)
    P_m = Ga(m w) U_m + Gd(m w) conj(U_{-m})                        (axes)

a linear system in P for fixed h (iterated on h). The ellipse is 2 |D_2|;
with kcc = 0 it is R |Gd(w)|, the uncoupled closed form. To first order
the coupled ellipse is the uncoupled one over (1 + kcc).
"""

import math

import numpy as np
import pytest

from cnc_analysis.metrics.contour import run_contour_error
from cnc_analysis.metrics.iso230 import circle_metrics
from cnc_analysis.metrics.predict import closed_loop_response
from cnc_analysis.metrics.stability import UnstableSettingError
from cnc_analysis.model.machine import Machine, load_machine
from cnc_analysis.simulation.batch import simulate
from cnc_analysis.simulation.coupled import simulate_coupled
from cnc_axis_drive.cross_coupling import cross_coupling_correction, path_row
from cnc_axis_drive.params import CrossCouplingParams
from cnc_interp.interpolation.interpolators import Interpolator
from cnc_interp.program.geometry import MM_PER_MIN, Line, Program, circle_program

TS_NS = 1_000_000


def coupled_ellipse(px, py, ts_ns, R, w, kcc, delay, M=9):
    """Harmonic-balance ellipse amplitude [m] of the coupled loop (module doc)."""
    ms = list(range(-M, M + 1, 2))
    idx = {m: i for i, m in enumerate(ms)}
    ts = ts_ns * 1e-9

    def G(p, v):
        g = closed_loop_response(p, ts_ns, abs(v))
        return g if v >= 0 else np.conj(g)

    Ga = {m: 0.5 * (G(px, m * w) + G(py, m * w)) for m in ms}
    Gd = {m: 0.5 * (G(px, m * w) - G(py, m * w)) for m in ms}
    h = 1.0 + 0.0j
    for _ in range(6):
        # unknowns: real and imaginary parts of P_m (conj makes it real-linear)
        n = len(ms)

        def residual(v):
            P = v[:n] + 1j * v[n:]
            D = lambda k: (np.conj(h) * P[idx[k + 1]] if (k + 1) in idx else 0) / 2 + (
                h * np.conj(P[idx[1 - k]]) if (1 - k) in idx else 0) / 2 - (R if k == 0 else 0)
            U = {m: (R if m == 1 else 0) - kcc * np.exp(-1j * m * w * ts * delay) * h * D(m - 1) for m in ms}
            res = np.array([P[idx[m]] - Ga[m] * U[m] - Gd[m] * np.conj(U[-m]) for m in ms])
            return np.concatenate([res.real, res.imag])

        r0 = residual(np.zeros(2 * n))
        J = np.column_stack([residual(e) - r0 for e in np.eye(2 * n)])
        v = np.linalg.solve(J, -r0)
        P = v[:n] + 1j * v[n:]
        h = P[idx[1]] / abs(P[idx[1]])
    D2 = (np.conj(h) * P[idx[3]] + h * np.conj(P[idx[-1]])) / 2
    return 2 * abs(D2)


def steady(res, skip_s=0.15):
    sel = (res.t_s >= skip_s) & (res.k < res.n_program_samples - 1)
    return res.actual_xy[sel]


def circle_w(res):
    n_steps = np.count_nonzero(res.segment[: res.n_program_samples] == 0) - 1
    return 2 * math.pi / (n_steps * res.ts_ns * 1e-9)


@pytest.fixture(scope="module")
def ideal_mismatched():
    m = load_machine("mismatched")
    lin = dict(dac_bits=0, quantize_encoder=False, ferror_limit_m=0.0)
    return Machine(m.x.replace(**lin), m.y.replace(**lin), name="ideal mismatched")


def test_parameters_are_validated():
    with pytest.raises(ValueError, match="kcc"):
        CrossCouplingParams(kcc=-1.0)
    with pytest.raises(ValueError, match="delay_samples"):
        CrossCouplingParams(delay_samples=2)
    with pytest.raises(ValueError, match="max_correction_m"):
        CrossCouplingParams(max_correction_m=0.0)
    with pytest.raises(ValueError, match="kcc"):
        CrossCouplingParams(kcc=float("nan"))
    with pytest.raises(ValueError, match="unknown"):
        CrossCouplingParams.from_mapping({"gain": 1.0})


def test_line_and_circle_estimates():
    phi = math.radians(30.0)
    line = Line((0.0, 0.0), (math.cos(phi) * 0.1, math.sin(phi) * 0.1), 0.03)
    p = (0.02, 0.02 * math.tan(phi) - 100e-6)  # encoder point 100 um below q = (0.02, 0.02 tan phi) on the line
    ex, ey = 0.0, 100e-6  # e = q - p
    eps = -ex * math.sin(phi) + ey * math.cos(phi)
    cc = CrossCouplingParams(kcc=2.0)
    dx, dy = cross_coupling_correction(p[0], p[1], line, cc)
    assert dx == pytest.approx(-2.0 * eps * math.sin(phi), rel=1e-12)
    assert dy == pytest.approx(2.0 * eps * math.cos(phi), rel=1e-12)
    arc = circle_program(44, 2000).segments[0]
    dx, dy = cross_coupling_correction(0.0219, 0.0, arc, cc)  # 100 um inside on +X
    assert dx == pytest.approx(2.0 * 100e-6, rel=1e-9) and dy == 0.0
    dx, dy = cross_coupling_correction(0.0, 0.0221, arc, CrossCouplingParams(kcc=50.0, max_correction_m=1e-3))
    assert dy == pytest.approx(-1e-3) and dx == 0.0  # clamped, pointing inwards
    assert cross_coupling_correction(0.0219, 0.0, path_row(arc), CrossCouplingParams(kcc=0.0)) == (0.0, 0.0)


def test_zero_gain_is_the_uncoupled_run_bit_for_bit():
    m = load_machine("mismatched")
    prog = circle_program()
    a = simulate(prog, m)
    b = simulate(prog, m, cross_coupling=CrossCouplingParams(kcc=0.0))
    for ax in ("x", "y"):
        for f in ("enc_m", "load_m", "vel_m_s", "current_a", "dac_v", "dac_word", "ferr_m", "flags"):
            assert np.array_equal(getattr(a.axis(ax), f), getattr(b.axis(ax), f)), (ax, f)


@pytest.mark.parametrize("delay", [0, 1])
def test_kernel_applies_the_pure_function(delay):
    """What a graph node would compute from the feedback equals what the kernel added."""
    m = load_machine("mismatched")
    prog = circle_program()
    cc = CrossCouplingParams(kcc=2.0, delay_samples=delay)
    interp = Interpolator(prog, 376_991, blu_m=m.blu_m)
    res, corr = simulate_coupled(interp, m, cc, return_correction=True)
    row = path_row(prog.segments[0])
    for k in (1, 2, 500, 4321, interp.n_program_samples - 2):
        j = k - delay
        enc = (res.x.enc_m[j], res.y.enc_m[j])
        assert cross_coupling_correction(enc[0], enc[1], row, cc) == (corr[k, 0], corr[k, 1])
    if delay:
        assert corr[0, 0] == 0.0 and corr[0, 1] == 0.0
    # the drive saw cmd + correction: its DAC word is Kp (cmd + d - enc), rounded
    assert np.array_equal(res.x.dac_word, np.rint(m.x.kp_bit_per_m * ((res.x.cmd_m + corr[:, 0]) - res.x.enc_m)))
    # the following error is reported against the interpolator's setpoint, as the graph does
    assert np.array_equal(res.x.ferr_m, res.x.cmd_m - res.x.enc_m)


@pytest.mark.parametrize("kcc,delay", [(1.0, 1), (3.0, 1), (3.0, 0)])
def test_ellipse_matches_the_harmonic_balance(ideal_mismatched, kcc, delay):
    m = ideal_mismatched
    prog = circle_program(44, 2000)
    r0 = simulate(prog, m, ts_rule="fixed", ts_s=TS_NS * 1e-9, quantize_setpoints=False)
    r1 = simulate(prog, m, ts_rule="fixed", ts_s=TS_NS * 1e-9, quantize_setpoints=False,
                  cross_coupling=CrossCouplingParams(kcc=kcc, delay_samples=delay))
    w = circle_w(r0)
    e0 = circle_metrics(steady(r0), 0.022).ellipse_amplitude_m
    e1 = circle_metrics(steady(r1), 0.022).ellipse_amplitude_m
    p0 = coupled_ellipse(m.x, m.y, TS_NS, 0.022, w, 0.0, delay)
    p1 = coupled_ellipse(m.x, m.y, TS_NS, 0.022, w, kcc, delay)
    print(f"kcc {kcc} delay {delay}: ellipse {e0 * 1e6:.3f} -> {e1 * 1e6:.3f} um simulated, "
          f"{p0 * 1e6:.3f} -> {p1 * 1e6:.3f} um harmonic balance, first order {p0 / (1 + kcc) * 1e6:.3f} um")
    # without coupling the balance is the known closed form R |Gd|
    gd = 0.5 * abs(closed_loop_response(m.x, TS_NS, w) - closed_loop_response(m.y, TS_NS, w))
    assert p0 == pytest.approx(0.022 * gd, rel=1e-3)
    assert e0 == pytest.approx(p0, rel=0.02)
    assert e1 == pytest.approx(p1, rel=0.03)
    assert p1 == pytest.approx(p0 / (1 + kcc), rel=0.02)


def test_reduces_the_mismatch_ellipse_on_the_mismatched_machine():
    """The acceptance figure: quantised machine, paper Ts, no gain change."""
    m = load_machine("mismatched")
    prog = circle_program(44, 2000)
    kcc = 2.0
    r0 = simulate(prog, m)
    r1 = simulate(prog, m, cross_coupling=CrossCouplingParams(kcc=kcc))
    w = circle_w(r0)
    e0 = circle_metrics(steady(r0), 0.022).ellipse_amplitude_m
    e1 = circle_metrics(steady(r1), 0.022).ellipse_amplitude_m
    bound = coupled_ellipse(m.x, m.y, r0.ts_ns, 0.022, w, kcc, 1) / coupled_ellipse(m.x, m.y, r0.ts_ns, 0.022, w, 0.0, 1)
    print(f"cross-coupling kcc = {kcc}: ellipse {e0 * 1e6:.2f} -> {e1 * 1e6:.2f} um "
          f"(x{e1 / e0:.4f}; closed form x{bound:.4f}, first order 1/(1+kcc) = {1 / (1 + kcc):.4f})")
    assert m.x.ks_per_s / m.y.ks_per_s == pytest.approx(1.5, rel=2e-3)  # gains untouched
    # quantisation (4 um BLU) leaves a small 2nd harmonic of its own: allow 1 um
    assert e1 <= bound * e0 + 1e-6
    assert e1 >= bound * e0 - 1e-6
    assert 1 - e1 / e0 >= 0.6


def test_line_contour_error_reduced():
    m = load_machine("mismatched")
    phi = math.radians(30.0)
    L = 0.05
    prog = Program((Line((0.0, 0.0), (L * math.cos(phi), L * math.sin(phi)), 2000 * MM_PER_MIN),))
    res = [simulate(prog, m, ts_rule="fixed", ts_s=1e-3, cross_coupling=CrossCouplingParams(kcc=k)) for k in (0.0, 3.0)]
    # steady part of the line: the axes' different lags (F cos/K_sx vs F sin/K_sy) give a constant offset
    e = [np.abs(run_contour_error(r)[200:1300]).mean() for r in res]
    feed = 2000 * MM_PER_MIN
    offset = abs(feed * math.sin(phi) * math.cos(phi) * (1 / m.x.ks_per_s - 1 / m.y.ks_per_s))
    print(f"line at 30 deg: mean |contour error| {e[0] * 1e6:.2f} -> {e[1] * 1e6:.2f} um (closed form {offset * 1e6:.2f} um, "
          f"kcc = 3: /(1 + 3))")
    assert e[0] == pytest.approx(offset, rel=0.05, abs=1e-6)
    assert e[1] == pytest.approx(offset / 4, abs=1.5e-6)


def test_unstable_gain_refused():
    with pytest.raises(UnstableSettingError, match=r"kcc = 20.*\|z\| = 1\.0"):
        simulate(circle_program(), load_machine("mismatched"), cross_coupling=CrossCouplingParams(kcc=20.0))


def test_summary_predicts_the_coupled_ellipse():
    """The summary's closed-form column follows the coupling (first order,
    1 / (1 + kcc)), and keeps the uncoupled figure beside it."""
    from cnc_analysis.metrics.summary import summarize

    m = load_machine("mismatched")
    res = simulate(circle_program(44, 2000), m, ts_rule="fixed", ts_s=1e-3,
                   cross_coupling=CrossCouplingParams(kcc=2.0, delay_samples=1))
    c = summarize(res).circle
    assert c.predicted.mismatch_ellipse_uncoupled_m == pytest.approx(3 * c.predicted.mismatch_ellipse_m)
    assert c.metrics.ellipse_amplitude_m == pytest.approx(c.predicted.mismatch_ellipse_m, rel=0.05)
