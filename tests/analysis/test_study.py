"""The sweep: equal to single runs bit for bit, the best Kpy/Kpx where the
axes' servo gains are equal, feed-forward against the closed forms."""

import math

import numpy as np
import pytest

from cnc_analysis.cli.study import format_paper_table, main, paper_study
from cnc_analysis.metrics.iso230 import circle_metrics
from cnc_analysis.metrics.predict import closed_loop_response, steady_circle
from cnc_analysis.model.machine import Machine, load_machine
from cnc_analysis.simulation.batch import make_interpolator, simulate
from cnc_analysis.simulation.sweep import configure, run_study, simulate_many
from cnc_interp.program.geometry import MM_PER_MIN, circle_program

FIELDS = ("enc_m", "load_m", "vel_m_s", "current_a", "dac_v", "dac_word", "ferr_m", "flags")


@pytest.mark.slow
def test_sweep_equals_single_runs_bit_for_bit():
    base = load_machine("mismatched")
    grid = [{"kpy_ratio": 1.2}, {"kpy_ratio": 1.5, "kff": 0.5}, {"ts_ms": 1.0, "kp_scale": 0.8},
            {"feed_mm_min": 4000.0, "kcc": 2.0}, {"ks_per_s": 60.0, "kaff": 1.0}]
    cfgs = [configure(base, g) for g in grid]
    progs = [circle_program(44, c.feed_mm_min) for c in cfgs]
    opts = [dict(ts_rule="fixed", ts_s=c.ts_s) if c.ts_s else dict(ts_rule="paper") for c in cfgs]
    interps = [make_interpolator(p, c.machine, **o) for p, c, o in zip(progs, cfgs, opts)]
    # chunk 2: configurations of different lengths and trajectories share one kernel call
    got = dict(simulate_many(interps, [c.machine for c in cfgs], [c.cross_coupling for c in cfgs], chunk=2))
    for i, (c, p, o) in enumerate(zip(cfgs, progs, opts)):
        ref = simulate(p, c.machine, cross_coupling=c.cross_coupling, **o)
        assert got[i].ts_ns == ref.ts_ns and got[i].k.size == ref.k.size
        for ax in ("x", "y"):
            assert np.array_equal(got[i].axis(ax).cmd_m, ref.axis(ax).cmd_m)
            for f in FIELDS:
                assert np.array_equal(getattr(got[i].axis(ax), f), getattr(ref.axis(ax), f)), (grid[i], ax, f)


@pytest.mark.slow
def test_best_ratio_on_the_mismatched_machine():
    m = load_machine("mismatched")
    equal_ks = m.x.ks_per_s / m.y.ks_per_s  # Kpy/Kpx that makes K_sy = K_sx
    st = run_study(m, {"kpy_ratio": list(np.linspace(1.0, 2.0, 21))})
    best = st.best["kpy_ratio"]
    print(f"best Kpy/Kpx {best:.3f} (G {st.best['circular_deviation_m'] * 1e6:.2f} um); K_s equal at {equal_ks:.4f}")
    assert abs(best / equal_ks - 1) <= 0.05
    # the ellipse follows (F/2)|1/K_sx - 1/K_sy| across the grid
    feed = 2000 * MM_PER_MIN
    for r in st.rows:
        e = 0.5 * feed * abs(1 / r["ks_x_per_s"] - 1 / r["ks_y_per_s"])
        assert r["ellipse_amplitude_m"] == pytest.approx(e, abs=0.03 * e + 1.5e-6)


def test_velocity_feed_forward_against_the_closed_forms():
    m = load_machine("mismatched")
    lin = dict(dac_bits=0, quantize_encoder=False, ferror_limit_m=0.0)
    ideal = Machine(m.x.replace(**lin), m.y.replace(**lin))
    ts_ns = 1_000_000
    R, feed = 0.022, 2000 * MM_PER_MIN
    st = run_study(ideal, {"kff": [0.0, 0.5, 1.0]}, ts_rule="fixed", ts_s=1e-3, quantize_setpoints=False)
    rows = {r["kff"]: r for r in st.rows}
    n_steps = math.ceil(2 * math.pi * R / (feed * 1e-3) - 1e-9)
    w = 2 * math.pi / (n_steps * 1e-3)
    for kff, r in rows.items():
        px, py = (ideal.x.replace(kff=kff), ideal.y.replace(kff=kff))
        for ax, p in (("x", px), ("y", py)):
            # steady following error amplitude: R |1 - G(w)|
            fe = R * abs(1 - closed_loop_response(p, ts_ns, w))
            assert r[f"steady_following_error_{ax}_m"] == pytest.approx(fe, rel=0.02, abs=0.02e-6)
        cm = circle_metrics(steady_circle(px, py, ts_ns, R, w * R), R)
        print(f"kff {kff}: steady FE X {r['steady_following_error_x_m'] * 1e6:.2f} Y {r['steady_following_error_y_m'] * 1e6:.2f} um; "
              f"ellipse {r['ellipse_amplitude_m'] * 1e6:.3f} um (closed form {cm.ellipse_amplitude_m * 1e6:.3f}), "
              f"radius loss {r['radius_loss_m'] * 1e6:.4f} um")
        assert r["ellipse_amplitude_m"] == pytest.approx(cm.ellipse_amplitude_m, rel=0.03, abs=0.05e-6)
    for ax in ("x", "y"):
        red = 1 - rows[1.0][f"steady_following_error_{ax}_m"] / rows[0.0][f"steady_following_error_{ax}_m"]
        print(f"{ax}: kff = 1 reduces the steady following error by {red:.1%} "
              f"(largest incl. the start transient: {rows[0.0][f'max_following_error_{ax}_m'] * 1e6:.1f} -> "
              f"{rows[1.0][f'max_following_error_{ax}_m'] * 1e6:.1f} um)")
        assert red >= 0.90


def test_unstable_grid_points_are_kept_and_refused():
    st = run_study(load_machine("paper"), {"ks_per_s": [100.0, 6000.0]})
    assert st.rows[0]["status"] == "ok" and st.rows[1]["status"] == "unstable"
    assert "X axis unstable" in st.rows[1]["message"] and st.best is st.rows[0]


@pytest.mark.slow
def test_command_writes_table_and_plot(tmp_path, capsys):
    out = tmp_path / "s"
    assert main(["--machine", "mismatched", "--sweep", "kpy_ratio=1.3,1.5,1.7", "--sweep", "feed_mm_min=2000,3000",
                 "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "best setting: kpy_ratio = 1.5" in text
    lines = (out / "study.csv").read_text().splitlines()
    assert len(lines) == 7 and "circular_deviation_um" in lines[0]
    assert (out / "study.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert main(["--sweep", "nonsense=1,2"]) == 2


def test_paper_study():
    rows = paper_study(show_progress=False)
    print("\n" + format_paper_table(rows))
    by = {(r["machine"], r["kpy_ratio"]): r for r in rows}
    # identical axes: raising Kpy adds the ellipse (docs/errata.md#e4); mismatched: 1.5 re-matches
    assert by[("paper", 1.5)]["ellipse_amplitude_m"] > 20 * by[("paper", 1.0)]["ellipse_amplitude_m"]
    assert by[("mismatched", 1.5)]["ellipse_amplitude_m"] < 0.05 * by[("mismatched", 1.0)]["ellipse_amplitude_m"]
    assert by[("mismatched", 1.5)]["best"] and by[("paper", 1.0)]["best"]
