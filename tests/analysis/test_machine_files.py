"""Machine files read strictly (cnc_analysis/model/machine_file.py): a
section no reader takes is refused with the nearest known one, a boolean is
not a number, a list is not a name; and the preset's cross_coupling:
section switches cross-coupled control on in cnc-batch as --kcc does."""

import pytest
import yaml

from cnc_analysis.model.machine import load_machine, preset_path


def preset(tmp_path, edit, name="m.yaml"):
    doc = yaml.safe_load(preset_path("paper").read_text())
    edit(doc["/**"]["ros__parameters"])
    p = tmp_path / name
    p.write_text(yaml.safe_dump(doc))
    return p


def test_a_misspelt_section_is_refused_with_the_nearest_one(tmp_path):
    p = preset(tmp_path, lambda d: d.__setitem__("limts", d.pop("limits")))
    with pytest.raises(ValueError, match=r"unknown section 'limts:' \(did you mean 'limits:'\?\)") as e:
        load_machine(p)
    assert str(p) in str(e.value)


def test_a_boolean_is_not_a_gain_and_a_misspelt_key_gets_its_suggestion(tmp_path):
    p = preset(tmp_path, lambda d: d["x"].__setitem__("ka", True))
    with pytest.raises(ValueError, match=r"ka must be a number, got True in .*x axis"):
        load_machine(p)
    q = preset(tmp_path, lambda d: d["y"].__setitem__("kpp_bit_per_m", d["y"].pop("kp_bit_per_m")), "q.yaml")
    with pytest.raises(ValueError, match="did you mean 'kp_bit_per_m'"):
        load_machine(q)


def test_a_list_is_not_a_machine_name(tmp_path):
    p = preset(tmp_path, lambda d: d["machine"].__setitem__("name", ["a", "b"]))
    with pytest.raises(ValueError, match="machine.name must be a text"):
        load_machine(p)


@pytest.mark.parametrize("section, why", [
    ({"kcc": True}, "must be a number"),
    ({"kcc": 1.0, "gain": 2.0}, "unknown key"),
    ({"kcc": -1.0}, "kcc"),
])
def test_a_bad_cross_coupling_section_is_refused(tmp_path, section, why):
    p = preset(tmp_path, lambda d: d.__setitem__("cross_coupling", section))
    with pytest.raises(ValueError, match=why):
        load_machine(p)


def test_the_presets_cross_coupling_section_is_the_runs(tmp_path, capsys):
    """cnc-batch with the section gives the samples --kcc gives; --kcc 0 turns it off."""
    from cnc_analysis.cli.batch import batch_main

    with_cc = preset(tmp_path, lambda d: d.__setitem__("cross_coupling", {"kcc": 0.5, "max_correction_m": 0.001}))
    assert load_machine(with_cc).cross_coupling.kcc == 0.5
    small = ["--diameter", "10", "--ts-rule", "fixed", "--ts", "1", "--settle", "0.02", "--no-quantize"]

    def run(*argv):
        out = tmp_path / f"run{len(list(tmp_path.iterdir()))}"
        assert batch_main([*small, *argv, "--out", str(out), "--no-plots"]) == 0, capsys.readouterr().err
        import json

        return json.loads((out / "summary.json").read_text())

    by_section = run("--machine", str(with_cc))
    by_option = run("--machine", "paper", "--kcc", "0.5")
    off = run("--machine", str(with_cc), "--kcc", "0")
    plain = run("--machine", "paper")
    assert by_section["contour_error"] == by_option["contour_error"]
    assert by_section["cross_coupling"]["kcc"] == 0.5
    assert off["contour_error"] == plain["contour_error"] and "cross_coupling" not in off
    assert by_section["contour_error"]["max_abs_m"] != plain["contour_error"]["max_abs_m"]


@pytest.mark.parametrize(
    ("key", "value", "named"),
    [("ka", 1e308, "ka"), ("ka", 1e200, "ka"), ("j_kg_m2", 1e-300, "j_kg_m2"), ("kp_bit_per_m", 1e300, "kp_bit_per_m")],
)
def test_a_value_that_overflows_the_drive_model_is_refused_by_its_key(tmp_path, key, value, named):
    """``ka: 1e308`` ended in numpy's "Array must not contain infs or NaNs"."""
    from cnc_analysis.simulation.batch import simulate
    from cnc_interp.program.geometry import circle_program

    p = preset(tmp_path, lambda d: d["x"].__setitem__(key, value))
    with pytest.raises(ValueError, match=rf"^{named} = .* makes the drive model overflow.* in .*x axis") as e:
        load_machine(p)
    assert str(p) in str(e.value) and "NaN" not in str(e.value)
    ok = preset(tmp_path, lambda d: d["x"].__setitem__("ka", 1e4), "ok.yaml")  # large, and still a model
    r = simulate(circle_program(10.0, 2000.0), load_machine(ok), ts_rule="fixed", ts_s=1e-3, settle_s=0.02)
    assert r.k.size > 10


def test_a_missing_drive_key_is_named_in_one_warning_line_with_the_value_taken(tmp_path):
    """A machine file without ka on x runs with the paper's Ka, and the
    command says so in one line naming the file, the axis, the key, the value
    and its unit; a complete file (every shipped preset) says nothing."""
    import subprocess
    import sys

    p = preset(tmp_path, lambda d: d["x"].pop("ka"))
    with pytest.warns(UserWarning, match=r"\(x axis\) does not give ka = 8\.557 V/V: the paper's values taken"):
        assert load_machine(p).axis("x").ka == load_machine("paper").axis("x").ka
    small = ["--diameter", "10", "--ts-rule", "fixed", "--ts", "1", "--settle", "0.02", "--no-plots"]
    r = subprocess.run([sys.executable, "-m", "cnc_analysis.cli.batch", *small, "--machine", str(p),
                        "--out", str(tmp_path / "run")], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    lines = [ln for ln in r.stderr.splitlines() if "does not give" in ln]
    assert lines == [f"cnc-batch: warning: machine file {p} (x axis) does not give ka = 8.557 V/V: "
                     "the paper's values taken"], r.stderr
    r = subprocess.run([sys.executable, "-m", "cnc_analysis.cli.batch", *small, "--machine", "paper",
                        "--out", str(tmp_path / "run2")], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and "warning" not in r.stderr, r.stderr
