"""Bad input answered in one line, in the user's
units, naming the option or file (and line); degenerate point clouds and
machine files refused instead of giving meaningless figures."""

import numpy as np
import pytest
import yaml

from cliutil import assert_one_line, runner


@pytest.fixture
def run(capsys):
    """A command's main in this process: (return code, its stdout, its stderr)."""
    return runner(capsys)


@pytest.fixture
def batch(run):
    from cnc_analysis.cli.batch import batch_main

    return lambda *argv: run(batch_main, *argv)


@pytest.mark.parametrize("argv, needles", [
    (["--feed=-1"], ["--feed", "mm/min", "-1"]),
    (["--accel=-5"], ["--accel", "mm/s^2", "-5"]),
    (["--ts-rule", "fixed", "--ts=-2"], ["--ts", "ms", "-2"]),
    (["--diameter", "nan"], ["--diameter", "mm", "nan"]),
    (["--settle=-0.1"], ["--settle", "[s]"]),
    (["--chord-tol", "0", "--ts-rule", "chord"], ["--chord-tol", "um"]),
    (["--kpy-ratio", "inf"], ["--kpy-ratio"]),
])
def test_options_are_answered_in_the_units_typed(batch, argv, needles):
    assert_one_line(batch(*argv), *needles)


@pytest.mark.parametrize("argv, needles", [
    (["--diameter", "1e308"], ["--diameter", "mm"]),
    (["--settle", "1e308"], ["settle", "s"]),
    (["--ts-rule", "fixed", "--ts", "1e308"], ["Ts", "ms"]),
])
def test_overflowing_values_are_refused(batch, argv, needles):
    assert_one_line(batch(*argv), *needles)


@pytest.mark.parametrize("argv, needles", [
    (["--feed=-1"], ["--feed", "mm/min", "-1"]),
    (["--ts=-1"], ["--ts", "ms", "-1"]),
    (["--ts=0"], ["--ts", "ms"]),  # was the paper rule, silently
    (["--diameter", "1e308"], ["--diameter", "mm"]),
    (["--kcc", "nan"], ["--kcc"]),
])
def test_cnc_study_answers_in_the_units_typed_before_any_run(run, argv, needles):
    from cnc_analysis.cli.study import main

    assert_one_line(run(main, "--sweep", "kpy_ratio=1", *argv), *needles)


def test_ts_with_another_rule_is_refused(batch):
    # --ts alone means the fixed rule (tests/analysis/test_preset_import.py); with another rule it is refused
    assert_one_line(batch("--ts-rule", "paper", "--ts", "5"), "--ts 5 ms", "--ts-rule fixed")


def test_the_same_parameter_swept_twice_is_refused(run):
    from cnc_analysis.cli.study import main

    assert_one_line(run(main, "--sweep", "kpy_ratio=1:2:3", "--sweep", "kpy_ratio=1,2"), "kpy_ratio", "more than once")


def _preset_doc():
    from cnc_analysis.model.machine import preset_path

    return yaml.safe_load(preset_path("paper").read_text())


@pytest.mark.parametrize("change, needles", [
    (lambda d: d["/**"]["ros__parameters"]["machine"].update(fmax_mm_min=-10000.0), ["fmax_mm_min", "> 0", "mm/min"]),
    (lambda d: d["/**"]["ros__parameters"]["machine"].update(fmax_mm_min="fast"), ["fmax_mm_min", "number", "fast"]),
    (lambda d: d["/**"]["ros__parameters"]["machine"].update(colour="red"), ["unknown", "colour", "machine:"]),
])
def test_machine_section_is_checked_like_the_axes(batch, tmp_path, change, needles):
    doc = _preset_doc()
    change(doc)
    p = tmp_path / "m.yaml"
    p.write_text(yaml.safe_dump(doc))
    assert_one_line(batch("--machine", str(p)), str(p), *needles)


def test_duplicate_keys_are_refused_with_both_lines(batch, tmp_path):
    from cnc_analysis.model.machine import preset_path

    text = preset_path("paper").read_text()
    text = text.replace("      umax_v: 10.0\n", "      umax_v: 10.0\n      umax_v: 0.5\n", 1)
    p = tmp_path / "dup.yaml"
    p.write_text(text)
    line = next(i + 1 for i, ln in enumerate(text.splitlines()) if ln.strip() == "umax_v: 0.5")
    assert_one_line(batch("--machine", str(p)), f"{p}:{line}:", "umax_v", "twice", f"line {line - 1}")


def test_binary_yaml_and_a_directory_as_machine(batch, tmp_path):
    b = tmp_path / "bin.yaml"
    b.write_bytes(b"\x89PNG\r\n\x1a\n\x00\x00\xff\xfe")
    assert_one_line(batch("--machine", str(b)), str(b), "not a text file", "0x89")
    d = tmp_path / "dir.yaml"
    d.mkdir()
    assert_one_line(batch("--machine", str(d)), str(d), "is a directory")


def test_invalid_yaml_is_one_line_with_the_line(batch, tmp_path):
    p = tmp_path / "bad.yaml"
    p.write_text("/**:\n  ros__parameters:\n    x: [1, 2\n")
    assert_one_line(batch("--machine", str(p)), f"{p}:", "not valid YAML")


def _cloud(path, pts_mm):
    from cnc_analysis.io.measured import write_csv_points

    write_csv_points(path, np.asarray(pts_mm, dtype=float))
    return str(path)


def test_degenerate_point_clouds_are_refused(run, tmp_path):
    from cnc_analysis.cli.offline import compare_main

    def _compare(*argv):
        return run(compare_main, *argv)

    a = np.linspace(0, 2 * np.pi, 90, endpoint=False)
    good = _cloud(tmp_path / "good.csv", np.column_stack([22 * np.cos(a), 22 * np.sin(a)]))
    same = _cloud(tmp_path / "same.csv", np.tile([[1.0, 2.0]], (1000, 1)))
    t = np.linspace(0, 10, 100)
    line = _cloud(tmp_path / "line.csv", np.column_stack([t, 2 * t]))
    (tmp_path / "big.csv").write_text("\n".join(f"{1e300 * np.cos(x)},{1e300 * np.sin(x)}" for x in a))
    assert_one_line(_compare(good, same), "same.csv", "same point")
    assert_one_line(_compare(good, line), "line.csv", "straight line")
    assert_one_line(_compare(good, str(tmp_path / "big.csv")), "big.csv", "mm")
    assert_one_line(_compare(good, good, "--center", "nan,0"), "--center")
    assert _compare(good, good).returncode == 0


@pytest.mark.slow
def test_cnc_batch_prints_warnings_as_one_line_each(tmp_path):
    """Item 20: cnc-batch's warnings in its own form, never Python's (file,
    line, category, source line): the stability check's badly damped loop
    (Ts = 18 ms on the paper machine: K_s Ts = 1.89, damping 0.27 < 0.3) and
    the G-code reader's feed clamp."""
    import subprocess
    import sys

    p = tmp_path / "fast.ngc"
    p.write_text("G21 F1000000000\nG1 X2\nM2\n")
    r = subprocess.run([sys.executable, "-m", "cnc_analysis.cli.batch", "--program", str(p), "--ts-rule", "fixed",
                        "--ts", "18", "--settle", "0.01"], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    err = r.stderr.strip().splitlines()
    assert len(err) == 3, r.stderr
    assert all(ln.startswith("cnc-batch: warning: ") for ln in err), r.stderr
    assert "Warning" not in r.stderr and ".py:" not in r.stderr, r.stderr
    assert sorted(ln.split(": ")[2][:1] for ln in err if "badly damped" in ln) == ["X", "Y"]
    assert sum("clamped" in ln for ln in err) == 1
