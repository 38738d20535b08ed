"""A DAC word that clips before +-Umax is reported
as saturation (batch, and the graph's bag path alike); the circle metrics skip
the start transient until the slowest closed-loop pole has decayed to 1e-3,
which for an underdamped loop is ``ln(1000) 2 tau``, not ``6 / K_s``."""

import math

import numpy as np
import pytest

from cnc_interp.program.geometry import circle_program


def _sixteen_bit_machine():
    from cnc_analysis.model.machine import load_machine

    m = load_machine("paper")
    kc = 10.0 / (2 ** 15 - 1)  # full scale of the 16-bit word = Umax = 10 V: the usual wiring
    for ax in ("x", "y"):
        p = m.axis(ax)
        m = m.replace_axis(ax, dac_bits=16, kc_v_per_bit=kc, kp_bit_per_m=p.kp_bit_per_m * p.kc_v_per_bit / kc,
                           ferror_limit_m=0.0)
    return m


def test_dac_word_clipping_sets_the_saturated_flag():
    from cnc_analysis.simulation.batch import simulate

    m = _sixteen_bit_machine()
    assert m.x.dac_limit_v == pytest.approx(10.0) and m.x.dac_word_max == 32767
    # 40,000 mm/min is beyond the top speed Umax K_omega Kg = 10 V x 32.9 rad/s/V x 1.59 mm = 31,400 mm/min:
    # the word Kp e asks for more than the 16-bit full scale, which is Umax here
    r = simulate(circle_program(44.0, 40000.0), m, ts_rule="fixed", ts_s=1e-3, settle_s=0.05, check_stability=False)
    for ax in ("x", "y"):
        a = r.axis(ax)
        clipped = np.abs(a.dac_word) >= m.axis(ax).dac_word_max  # the word at full scale, read off the trace
        assert clipped.sum() > 100
        np.testing.assert_array_equal(a.saturated, clipped)


def test_the_graph_bag_path_counts_the_same_saturated_samples(tmp_path):
    """The analysis rebuilds flags from the recorded DAC output: against the
    DAC's limit (word full scale here), so graph == batch still holds."""
    from cnc_analysis.io.bag_writer import write_result_bag
    from cnc_analysis.io.bags import result_from_bag
    from cnc_analysis.simulation.batch import simulate
    from cnc_interp.runspec import InterpOptions, ProgramSource, RunSpec

    m = _sixteen_bit_machine()
    info = RunSpec(ProgramSource.circle(44.0, 40000.0), InterpOptions(ts_rule="fixed", ts_s=1e-3, settle_s=0.05), m.blu_m)
    r = simulate(circle_program(44.0, 40000.0), m, ts_rule="fixed", ts_s=1e-3, settle_s=0.05, check_stability=False)
    assert r.x.saturated.sum() > 100
    g, _ = result_from_bag(write_result_bag(r, info, tmp_path / "bag"))
    for ax in ("x", "y"):
        np.testing.assert_array_equal(g.axis(ax).saturated, r.axis(ax).saturated)


def test_drive_node_message_names_the_dac_limit():
    from cnc_axis_drive.params import DriveParams

    p = DriveParams(dac_bits=12, kc_v_per_bit=0.001, umax_v=10.0)
    assert p.dac_limit_v == pytest.approx(2.047)  # the 12-bit word clips at 2.047 V, before Umax
    assert DriveParams(dac_bits=0).dac_limit_v == 10.0


def test_transient_skip_follows_the_slowest_pole_of_an_underdamped_loop():
    from cnc_analysis.metrics.stability import settling_time_s
    from cnc_analysis.metrics.summary import transient_skip_s
    from cnc_analysis.model.machine import load_machine

    m = load_machine("paper")
    p = m.x
    tau = p.tau_s
    ks = 0.9 / tau  # tau K_s = 0.9: underdamped, poles at -1/(2 tau) +- j...
    q = p.with_ks(ks).replace(dac_bits=0, quantize_encoder=False, ferror_limit_m=0.0)
    ts_ns = 50_000  # 0.05 ms << tau: the sampled loop is the continuous one
    t = settling_time_s(q, ts_ns)
    assert t == pytest.approx(math.log(1000.0) * 2 * tau, rel=0.03)  # closed form
    mm = m.replace_axis("x", **q.to_dict()).replace_axis("y", **q.to_dict())
    assert transient_skip_s(mm, ts_ns) == pytest.approx(t)
    assert t > 6.0 / ks * 1.5  # the old skip was far too short here
    # the paper's loop (tau K_s = 0.31) keeps its 6 / K_s: its figures do not move
    assert transient_skip_s(m, 377_000) == pytest.approx(6.0 / m.x.ks_per_s)


def test_the_longer_skip_removes_the_transient_from_the_circle_figures():
    """On the underdamped loop, the radius loss read after the new skip agrees
    with the closed form R (1 - |G|) far better than after 6 / K_s."""
    from cnc_analysis.metrics import predict
    from cnc_analysis.metrics.iso230 import circle_metrics
    from cnc_analysis.metrics.summary import circle_samples, transient_skip_s
    from cnc_analysis.model.machine import load_machine
    from cnc_analysis.simulation.batch import simulate

    m = load_machine("paper")
    q = m.x.with_ks(0.9 / m.x.tau_s).replace(dac_bits=0, quantize_encoder=False, ferror_limit_m=0.0)
    m = m.replace_axis("x", **q.to_dict()).replace_axis("y", **q.to_dict())
    prog = circle_program(44.0, 2000.0)
    r = simulate(prog, m, ts_rule="fixed", ts_s=2e-4, quantize_setpoints=False, settle_s=0.0)
    arc = prog.circle()
    want = predict.radius_loss_m(m.x, r.ts_ns, arc.radius, arc.feed_m_s)

    def loss(skip):
        pts, a, _ = circle_samples(r, skip_s=skip)
        return a.radius - circle_metrics(pts, a.radius, a.center).mean_radius_about_nominal_center_m

    new = abs(loss(transient_skip_s(m, r.ts_ns)) - want)
    old = abs(loss(6.0 / q.ks_per_s) - want)
    assert new < 0.2 * old
