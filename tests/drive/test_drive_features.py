"""DAC, encoder, saturation, following-error alarm, friction, backlash, delay."""

import numpy as np
import pytest

from cnc_axis_drive.drive import DcServoDrive
from cnc_axis_drive.params import DriveParams

TS = 1_000_000


def ramp(v, n, ts=1e-3):
    cmd = v * ts * np.arange(n)
    return cmd, np.full(n, v)


def test_dac_words_and_encoder_counts_are_whole():
    d = DcServoDrive(DriveParams(), TS)
    cmd, vel = ramp(0.03, 500)
    _, out = d.run(d.initial_state(0.0), cmd, vel)
    words = out[:, 5]
    assert np.all(words == np.round(words))
    assert np.allclose(out[:, 4], words * 0.000144)
    counts = out[:, 0] / 4e-6
    assert np.allclose(counts, np.round(counts), atol=1e-9)


def test_saturation_clamps_and_flags():
    d = DcServoDrive(DriveParams(umax_v=0.5, ferror_limit_m=0), TS)
    cmd, vel = ramp(0.05, 400)  # needs 0.05 / (K_omega Kg) = 0.95 V
    _, out = d.run(d.initial_state(0.0), cmd, vel)
    assert np.max(np.abs(out[:, 4])) == pytest.approx(0.5)
    assert np.all((out[:, 7].astype(int) & 1)[100:] == 1)
    # the following error grows without bound while saturated
    assert out[-1, 6] > out[200, 6] > 0


def test_following_error_alarm_disables_the_output():
    d = DcServoDrive(DriveParams(umax_v=0.5, ferror_limit_m=1e-3), TS)
    cmd, vel = ramp(0.05, 400)
    _, out = d.run(d.initial_state(0.0), cmd, vel)
    flags = out[:, 7].astype(int)
    trip = np.nonzero(flags & 4)[0]
    assert trip.size == 1
    k = trip[0]
    assert abs(out[k, 6]) > 1e-3 and abs(out[k - 1, 6]) <= 1e-3
    assert np.all(out[k:, 4] == 0.0) and np.all(flags[k:] & 2)


def test_coulomb_friction_holds_below_breakaway():
    p = DriveParams(coulomb_nm=0.5, ferror_limit_m=0)
    d = DcServoDrive(p, TS)
    # error of 1 BLU: 55 bits = 8 mV -> motor torque ~ 0.16 N m < 0.5 N m: the motor must not move
    cmd = np.full(200, 4e-6)
    _, out = d.run(d.initial_state(0.0), cmd, np.zeros(200))
    assert np.all(out[:, 1] == 0.0)
    # a real move breaks away and tracks
    cmd, vel = ramp(0.03, 600)
    _, out = d.run(d.initial_state(0.0), cmd, vel)
    assert out[-1, 1] > 0.015


def test_backlash_shows_on_the_table_not_the_encoder():
    b = 20e-6
    d = DcServoDrive(DriveParams(backlash_m=b, quantize_encoder=False, dac_bits=0, ferror_limit_m=0), TS)
    n = 600
    cmd = np.concatenate([np.linspace(0, 1e-3, n), np.linspace(1e-3, 0, n), np.zeros(300)])
    _, out = d.run(d.initial_state(0.0), cmd, np.zeros(cmd.size))
    assert np.max(np.abs(out[:, 1] - out[:, 0])) == pytest.approx(b / 2, rel=1e-6)
    assert out[-1, 0] == pytest.approx(0.0, abs=1e-9)  # the motor gets home
    # the table stays half the backlash behind (less the small overshoot of the return)
    assert out[-1, 1] == pytest.approx(b / 2, abs=0.3e-6)


def test_one_sample_delay_shifts_the_output():
    p0 = DriveParams(quantize_encoder=False, dac_bits=0, ferror_limit_m=0)
    d0, d1 = DcServoDrive(p0, TS), DcServoDrive(p0.replace(delay_samples=1), TS)
    cmd, vel = ramp(0.03, 50)
    _, o0 = d0.run(d0.initial_state(0.0), cmd, vel)
    _, o1 = d1.run(d1.initial_state(0.0), cmd, vel)
    assert o0[1, 1] == 0.0 and o0[2, 1] > 0  # cmd[0] = 0: the first move is at sample 1
    assert o1[2, 1] == 0.0 and o1[3, 1] > 0


def test_step_equals_run():
    d = DcServoDrive(DriveParams(coulomb_nm=0.1, backlash_m=5e-6, kff=0.5), TS)
    cmd, vel = ramp(0.04, 300)
    st_run, out_run = d.run(d.initial_state(0.0), cmd, vel)
    st = d.initial_state(0.0)
    for k in range(cmd.size):
        st, o = d.step(st, cmd[k], vel[k])
        assert o.enc_m == out_run[k, 0] and o.load_m == out_run[k, 1] and o.dac_v == out_run[k, 4]
    assert np.array_equal(st, st_run)


def test_full_velocity_feed_forward_removes_following_error():
    p = DriveParams(quantize_encoder=False, dac_bits=0, ferror_limit_m=0)
    cmd, vel = ramp(0.03, 1000)
    errs = []
    for kff in (0.0, 1.0):
        d = DcServoDrive(p.replace(kff=kff), TS)
        _, out = d.run(d.initial_state(0.0), cmd, vel)
        errs.append(abs(out[-1, 6]))
    assert errs[0] == pytest.approx(0.03 / p.ks_per_s, rel=1e-4)
    assert errs[1] < 0.1 * errs[0]
