"""Parameter validation, presets, and the core's independence from rclpy."""

import dataclasses
import math
import subprocess
import sys
import textwrap

import pytest

from cnc_axis_drive.params import PARAM_SPECS, DriveParams

POSITIVE = [n for n, (_, _, lo, incl, _) in PARAM_SPECS.items() if lo == 0 and not incl]
NON_NEGATIVE = [n for n, (u, _, lo, incl, _) in PARAM_SPECS.items() if lo == 0 and incl and u != "bool"]


@pytest.mark.parametrize("name", [f.name for f in dataclasses.fields(DriveParams) if f.name != "quantize_encoder"])
@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf, "fast"])
def test_non_finite_values_name_the_parameter(name, bad):
    with pytest.raises(ValueError, match=name) as ei:
        DriveParams(**{name: bad})
    assert PARAM_SPECS[name][0] in str(ei.value)  # the unit is named too


@pytest.mark.parametrize("name", POSITIVE)
@pytest.mark.parametrize("bad", [0.0, -1.0])
def test_zero_or_negative_refused_where_meaningless(name, bad):
    with pytest.raises(ValueError, match=name):
        DriveParams(**{name: bad})


@pytest.mark.parametrize("name", NON_NEGATIVE)
def test_negative_refused_zero_allowed(name):
    DriveParams(**{name: 0})
    with pytest.raises(ValueError, match=name):
        DriveParams(**{name: -1e-3})


def test_other_constraints():
    with pytest.raises(ValueError, match="quadrature"):
        DriveParams(quadrature=3)
    with pytest.raises(ValueError, match="dac_bits"):
        DriveParams(dac_bits=1)
    with pytest.raises(ValueError, match="delay_samples"):
        DriveParams(delay_samples=0.5)
    with pytest.raises(ValueError, match="not both"):
        DriveParams.from_mapping({"kp_bit_per_m": 1e7, "ks_per_s": 100})
    with pytest.raises(ValueError, match="unknown drive parameter"):
        DriveParams.from_mapping({"kp": 1e7})
    with pytest.raises(ValueError, match="ks_per_s"):
        DriveParams.from_mapping({"ks_per_s": -5})


def test_position_gain_as_kp_or_ks():
    p = DriveParams.from_mapping({"ks_per_s": 100.0})
    assert p.ks_per_s == pytest.approx(100.0, rel=1e-12)
    assert DriveParams(kp_bit_per_m=p.kp_bit_per_m).ks_per_s == pytest.approx(100.0, rel=1e-12)
    # the paper's printed Kp read literally: K_s of 0.02 1/s (docs/errata.md#e2)
    assert DriveParams(kp_bit_per_m=2730.7).ks_per_s == pytest.approx(0.0206, rel=0.01)


def test_presets_load_and_say_what_they_are(tmp_path):
    from cnc_analysis.model.machine import load_machine, preset_path

    paper = load_machine("paper")
    assert paper.x == paper.y
    for k, v in DriveParams().to_dict().items():
        assert getattr(paper.x, k) == pytest.approx(v, rel=1e-15), k
    assert "eq. (27)" in preset_path("paper").read_text()
    assert load_machine(preset_path("mismatched")).y.ka == pytest.approx(5.187)
    bad = tmp_path / "bad.yaml"
    bad.write_text("/**:\n  ros__parameters:\n    x: {r_ohm: -1}\n    y: {}\n")
    with pytest.raises(ValueError, match=r"r_ohm.*bad.yaml"):
        load_machine(bad)
    with pytest.raises(ValueError, match="unknown machine preset"):
        load_machine("nonesuch")


CORE_MODULES = [
    "cnc_interp.program.geometry", "cnc_interp.interpolation.interpolators",
    "cnc_axis_drive.params", "cnc_axis_drive.linear_model", "cnc_axis_drive.kernel", "cnc_axis_drive.drive",
    "cnc_analysis.model.machine", "cnc_analysis.metrics.contour", "cnc_analysis.metrics.iso230", "cnc_analysis.metrics.predict",
    "cnc_analysis.simulation.batch", "cnc_analysis.metrics.summary", "cnc_analysis.cli.run_args",
    "cnc_analysis.cli.batch",
]


@pytest.mark.slow
def test_core_imports_without_rclpy():
    code = textwrap.dedent(f"""
        import sys, importlib
        class Block:
            def find_spec(self, name, path=None, target=None):
                if name.split('.')[0] in ('rclpy', 'rosbags', 'mcap_ros2'):
                    raise ImportError('blocked: ' + name)
        sys.meta_path.insert(0, Block())
        for m in {CORE_MODULES!r}:
            importlib.import_module(m)
        assert 'rclpy' not in sys.modules
        print('ok')
    """)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "ok"


#: processes that only read the drives' outputs or start the graph: they load without numba (about
#: 0.6 s of start-up each, and the first call of a compiled kernel loads its cache, 0.5 s more)
WITHOUT_NUMBA = ["cnc_analysis.nodes.analysis", "cnc_bringup.runner", "cnc_analysis.cli.offline",
                 "cnc_analysis.io.bags", "cnc_analysis.metrics.stability"]


@pytest.mark.slow
def test_the_analysis_and_the_runner_load_without_numba():
    code = textwrap.dedent(f"""
        import sys, importlib
        for m in {WITHOUT_NUMBA!r}:
            importlib.import_module(m)
            assert 'numba' not in sys.modules, m
        print('ok')
    """)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.strip() == "ok"
