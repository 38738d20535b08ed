"""cnc-advise and the report's gain advice: the recommended change is the
ratio of the axes' servo gains in closed form, K_s = Kp Kc Kt Ka / (R B_eq) Kg
(B_eq = B + Kt (Kv + Ka Kth) / R), from a batch run, its bag and a point cloud."""

import re

import pytest
import yaml

from cnc_analysis.cli.advise import main as advise_main
from cnc_analysis.cli.batch import batch_main
from cnc_analysis.io.measured import write_csv_points
from cnc_analysis.metrics.summary import circle_samples
from cnc_analysis.model.machine import load_machine, preset_path
from cnc_analysis.simulation.batch import simulate
from cnc_interp.program.geometry import circle_program


def closed_form_ks(p: dict) -> float:
    beq = p["b_nm_s_per_rad"] + p["kt_nm_per_a"] * (p["kv_v_s_per_rad"] + p["ka"] * p["kth_v_s_per_rad"]) / p["r_ohm"]
    return p["kp_bit_per_m"] * p["kc_v_per_bit"] * p["kt_nm_per_a"] * p["ka"] / (p["r_ohm"] * beq) * p["kg_m_per_rad"]


@pytest.fixture(scope="module")
def want_factor():
    """K_sx / K_sy of the mismatched preset, from its YAML by the closed form."""
    prm = yaml.safe_load(preset_path("mismatched").read_text())["/**"]["ros__parameters"]
    px, py = prm["x"], prm["y"]
    return closed_form_ks(px) / closed_form_ks(py)


def factor_of(text: str) -> float:
    m = re.search(r"recommendation: raise Kpy by x([0-9.]+)", text)
    assert m, text
    return float(m.group(1))


@pytest.mark.slow
def test_batch_run_advice_is_the_closed_form_ratio_and_is_re_simulated(capsys, want_factor):
    assert advise_main(["--machine", "mismatched"]) == 0
    out = capsys.readouterr().out
    assert factor_of(out) == pytest.approx(want_factor, rel=0.01)
    ell = re.search(r"re-simulated: ellipse ([0-9.]+) -> ([0-9.]+) um", out)
    assert ell and float(ell.group(2)) < 0.05 * float(ell.group(1))


@pytest.mark.slow
def test_bag_and_report_carry_the_same_advice(tmp_path, capsys, want_factor):
    out = tmp_path / "run"
    assert batch_main(["--machine", "mismatched", "--out", str(out), "--bag"]) == 0
    page = (out / "report.html").read_text()
    assert "Gain advice" in page and factor_of(page) == pytest.approx(want_factor, rel=0.01)
    capsys.readouterr()
    assert advise_main([str(out / "bag"), "--no-verify"]) == 0
    assert factor_of(capsys.readouterr().out) == pytest.approx(want_factor, rel=0.01)


def test_point_cloud_advice_with_the_known_x_gain(tmp_path, capsys, want_factor):
    res = simulate(circle_program(44, 2000), load_machine("mismatched"))
    pts, _, _ = circle_samples(res)
    cloud = tmp_path / "circle.csv"
    write_csv_points(cloud, pts * 1e3)
    assert advise_main(["--points", str(cloud), "--diameter", "44", "--feed", "2000", "--machine", "mismatched"]) == 0
    out = capsys.readouterr().out
    assert "ellipse estimate" in out
    assert factor_of(out) == pytest.approx(want_factor, rel=0.01)
    assert "re-simulated" in out


def test_bad_input_is_one_line(tmp_path, capsys):
    assert advise_main([str(tmp_path), "--points", str(tmp_path / "x.csv")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("cnc-advise: error:")
    assert advise_main([str(tmp_path / "nonesuch")]) == 2
    assert "nonesuch" in capsys.readouterr().err
