"""The HTML report, the diagnostics in plain words, the batch CLI's artefacts
and the progress helper."""

import base64
import dataclasses
import io
import re

import pytest

from cnc_analysis.advice.diagnosis import diagnose
from cnc_analysis.metrics.interpolator_error import interpolator_figures
from cnc_analysis.metrics.summary import summarize
from cnc_analysis.model.machine import load_machine
from cnc_analysis.presentation import report
from cnc_analysis.presentation.progress import is_enabled, progress
from cnc_analysis.presentation.report import write_run_artifacts
from cnc_analysis.simulation.batch import simulate
from cnc_base.units import fmt_um
from cnc_interp.program.geometry import circle_program

pytestmark = pytest.mark.slow  # every test here reads a whole run's report

TS = dict(ts_rule="fixed", ts_s=1e-3)


@pytest.fixture(scope="module")
def mism_run():
    return simulate(circle_program(44, 2000), load_machine("mismatched"), **TS)


@pytest.fixture(scope="module")
def paper_run():
    return simulate(circle_program(44, 2000), load_machine("paper"), **TS)


@pytest.fixture(scope="module")
def artefacts(mism_run, tmp_path_factory):
    out = tmp_path_factory.mktemp("run")
    s = summarize(mism_run)
    cw = simulate(circle_program(44, 2000, ccw=False), mism_run.machine, **TS)
    paths = write_run_artifacts(mism_run, s, out, pair=cw, formats=("png",))  # SVG: see test_plots
    return out, s, paths, paths["report"].read_text(encoding="utf-8")


def test_artefacts_written(artefacts):
    out, _, paths, _ = artefacts
    assert paths["report"] == out / "report.html"
    assert {"trajectory", "polar", "contour", "axes", "trajectory_pair"} <= set(paths["plots"])
    for p in paths["plots"].values():
        assert p["png"].parent == out / "plots" and p["png"].is_file()


def test_report_needs_an_existing_directory(paper_run, tmp_path):
    with pytest.raises(ValueError, match="does not exist"):
        write_run_artifacts(paper_run, summarize(paper_run), tmp_path / "missing")


def test_report_holds_the_summary_metrics(artefacts):
    _, s, _, page = artefacts
    ce, c, p = s.contour_error, s.circle.metrics, s.circle.predicted
    for v in (ce.max_abs_m, ce.rms_m, ce.max_outside_m, ce.max_inside_m, c.circular_deviation_m,
              c.radial_deviation_max_m, c.radial_deviation_min_m, c.center_offset_m, s.circle.radius_loss_m,
              c.ellipse_amplitude_m, p.radius_loss_m, p.mismatch_ellipse_m, p.radius_loss_continuous_m):
        assert f">{fmt_um(v)}<" in page, v
    assert f">{c.lsc_radius_m * 1e3:.6f}<" in page
    for a in ("x", "y"):
        ax = s.axis(a)
        assert f">{ax.ks_per_s:.3f}<" in page
        assert f">{ax.tau_s * 1e3:.4f}<" in page
        assert f">{ax.k_omega_rad_s_per_v:.3f}<" in page
        assert f">{ax.steady_following_error_at_feed_m * 1e6:.3f}<" in page
    assert ">4.000<" in page  # BLU [um]
    # the machine parameters of both axes, the difference highlighted
    assert re.search(r'<tr class="diff"><td>ka</td><td>V/V</td><td class="n">8\.557</td><td class="n">5\.187</td>',
                     page)
    # the pair: both directions in the ISO table, and H
    assert "<th>CCW</th><th>CW</th>" in page and "circular hysteresis H" in page
    # provenance
    for word in ("numpy", "scipy", "matplotlib", "cnc_analysis", "ts_rule", "fixed", "circle D44 F2000 CCW",
                 s.machine.source):
        assert word in page


def test_report_is_self_contained(artefacts):
    _, _, paths, page = artefacts
    imgs = re.findall(r'<img[^>]*src="([^"]*)"', page)
    assert len(imgs) == len(paths["plots"])
    pngs = {p["png"].read_bytes() for p in paths["plots"].values()}
    for src in imgs:
        assert src.startswith("data:image/png;base64,")
        assert base64.b64decode(src.split(",", 1)[1]) in pngs
    assert not re.search(r"(src|href)\s*=\s*[\"'](?!data:)", page)
    assert "<link" not in page and "<script" not in page and "url(" not in page


def test_report_escapes_text(paper_run):
    import dataclasses

    from cnc_interp.program.geometry import Program

    nasty = '<script>alert("x")</script> & $x$'
    prog = Program(paper_run.program.segments, name=nasty, source="<b>file.ngc</b>")
    res = dataclasses.replace(paper_run, program=prog)
    s = summarize(res)
    page = report.render_html(res, s, None, diagnostics=["Y lags <X> & more"], command=["cnc-batch", "--x", "<y>"])
    assert "<script>" not in page and "<b>file" not in page and "<X>" not in page and "<y>" not in page
    assert "&lt;script&gt;alert(&quot;x&quot;)&lt;/script&gt; &amp; $x$" in page
    assert "Y lags &lt;X&gt; &amp; more" in page and "&lt;b&gt;file.ngc&lt;/b&gt;" in page


# ----------------------------------------------------------------------------
# diagnostics


def test_diagnose_mismatch_gives_the_gain_change(mism_run):
    s = summarize(mism_run)
    d = diagnose(s)
    kx, ky = s.x.ks_per_s, s.y.ks_per_s
    assert d[0].startswith(f"servo mismatch: Y lags X (K_sy = {ky:.1f} 1/s vs K_sx = {kx:.1f} 1/s); "
                           "raise Kpy by about 50 % or lower Kpx by about 33 %")
    assert f"{s.circle.metrics.ellipse_amplitude_m * 1e6:.1f} \u00b5m" in d[0]
    assert any(x.startswith("radius loss of ") for x in d)
    # once re-matched (Kpy = 1.5 Kpx), no mismatch sentence
    m = mism_run.machine
    res = simulate(mism_run.program, m.replace_axis("y", kp_bit_per_m=1.5 * m.x.kp_bit_per_m), **TS)
    assert not any("servo mismatch" in x for x in diagnose(summarize(res)))


def test_diagnose_matched_axes_radius_loss_and_quantisation(paper_run):
    s = summarize(paper_run)
    d = diagnose(s, interpolator=interpolator_figures(paper_run))
    assert d[0].startswith("axes matched: K_sx = K_sy = 104.8 1/s")
    loss = [x for x in d if x.startswith("radius loss of")]
    assert loss and f"radius loss of {s.circle.radius_loss_m * 1e6:.2f} \u00b5m" in loss[0]
    assert "as the closed form predicts" in loss[0]
    assert f"({s.circle.predicted.radius_loss_m * 1e6:.2f} \u00b5m" in loss[0]
    assert any(x.startswith("setpoint quantisation is as large as the servo error") for x in d)


def test_diagnose_interpolator_dominates():
    res = simulate(circle_program(44, 2000), load_machine("paper"), ts_rule="fixed", ts_s=2e-3, scheme="euler")
    d = diagnose(summarize(res), interpolator=interpolator_figures(res))
    assert any(x.startswith("interpolator error dominates: the euler scheme drifts") for x in d)
    assert any(x.startswith("radius gain of") for x in d)


def test_diagnose_fault_and_saturation(paper_run):
    s = summarize(paper_run)
    s = s.replace(x=dataclasses.replace(s.x, fault_sample=120), y=dataclasses.replace(s.y, saturated_samples=42))
    d = diagnose(s)
    assert d[0].startswith("X following-error fault at sample 120 (t = 0.1200 s)")
    assert any(x.startswith("Y DAC saturated on 42 samples") for x in d)


# ----------------------------------------------------------------------------
# the batch CLI


def test_cnc_batch_writes_plots_and_report(tmp_path, capsys):
    from cnc_analysis.cli.batch import batch_main

    small = ["--diameter", "10", "--ts-rule", "fixed", "--ts", "1"]
    assert batch_main(["--out", str(tmp_path / "a"), *small]) == 0
    assert (tmp_path / "a" / "report.html").is_file() and (tmp_path / "a" / "plots" / "polar.svg").is_file()
    assert batch_main(["--out", str(tmp_path / "b"), *small, "--no-plots"]) == 0
    assert sorted(p.name for p in (tmp_path / "b").iterdir()) == ["summary.json"]
    assert "report.html" in capsys.readouterr().out


# ----------------------------------------------------------------------------
# progress


def test_progress_only_on_a_terminal(monkeypatch):
    class Tty(io.StringIO):
        def isatty(self):
            return True

    monkeypatch.delenv("CNC_PROGRESS", raising=False)
    assert not is_enabled(file=io.StringIO())
    assert is_enabled(file=Tty())
    assert not is_enabled(False, file=Tty())
    monkeypatch.setenv("CNC_PROGRESS", "0")
    assert not is_enabled(file=Tty())
    monkeypatch.setenv("CNC_PROGRESS", "1")
    assert is_enabled(file=io.StringIO())
    monkeypatch.delenv("CNC_PROGRESS")
    buf = io.StringIO()
    assert list(progress(range(5), desc="runs", file=buf)) == list(range(5))
    assert buf.getvalue() == ""
    tty = Tty()
    with progress(total=3, desc="runs", file=tty) as bar:
        bar.update(3)
    assert "runs" in tty.getvalue()
