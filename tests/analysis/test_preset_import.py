"""cnc-preset: a machine preset from a LinuxCNC INI (LinuxCNC's own sample
configurations, Debian linuxcnc-uspace) or a grbl ``$$`` dump; the preset's
servo period as the programs' default Ts; machine units (tool table, #5410)
against rs274.

The expected figures are read from the INI files here with a reader of the
test's own (one regular expression), not taken from the importer."""

from __future__ import annotations

import math
import re
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
import yaml

from cnc_analysis.cli.preset import main as preset_main
from cnc_analysis.cli.run_args import add_run_arguments, run_spec_from_args
from cnc_analysis.model.machine import load_machine
from plannerutil import fd

SAMPLES = Path("/usr/share/doc/linuxcnc/examples/sample-configs")
ETCH = SAMPLES / "by_interface/parport/etch-servo/etch.ini"  # inch, X 4 in/s, Y 3 in/s, FF1 = 1 in the HAL file
GM6 = SAMPLES / "by_interface/general_mechatronics/GM6-PCI/3-axis-servo.ini"  # mm
PART = Path(__file__).resolve().parents[2] / "src/cnc_bringup/cnc_bringup/programs/laser_part.ngc"
needs_samples = pytest.mark.skipif(not ETCH.is_file(), reason="LinuxCNC's sample configs are not installed "
                                                              "(apt-get install linuxcnc-uspace)")


def ini_value(path: Path, section: str, key: str) -> str:
    """The test's own INI reading: ``KEY = VALUE`` in ``[SECTION]``."""
    text = path.read_text(errors="replace")
    sec = re.search(rf"^\[{re.escape(section)}\]\s*$(.*?)(?=^\[|\Z)", text, re.M | re.S).group(1)
    return re.search(rf"^\s*{key}\s*=\s*(\S+)", sec, re.M).group(1)


def run_preset(*argv):
    return preset_main([str(a) for a in argv])


@needs_samples
@pytest.mark.parametrize("ini", [ETCH, GM6], ids=["etch-inch", "gm6-mm"])
def test_from_linuxcnc_sample_config(ini, tmp_path, capsys):
    out = tmp_path / "mine.yaml"
    assert run_preset("from-linuxcnc", ini, "--out", out) == 0
    m = load_machine(out)  # the format --machine reads
    unit = 25.4e-3 if ini_value(ini, "TRAJ", "LINEAR_UNITS") == "inch" else 1e-3
    assert m.linear_units == ("inch" if unit > 1e-3 else "mm")
    for i, ax in enumerate("XY"):
        assert m.limits.vmax_m_s[i] == pytest.approx(float(ini_value(ini, f"AXIS_{ax}", "MAX_VELOCITY")) * unit)
        assert m.limits.amax_m_s2[i] == pytest.approx(float(ini_value(ini, f"AXIS_{ax}", "MAX_ACCELERATION")) * unit)
    assert m.servo_period_s == pytest.approx(float(ini_value(ini, "EMCMOT", "SERVO_PERIOD")) * 1e-9)
    assert Path(m.parameter_file).name == ini_value(ini, "RS274NGC", "PARAMETER_FILE")
    # the drives' servo parameters come from the base preset (linuxcnc), FF1 from the HAL file's setp
    base = load_machine("linuxcnc")
    assert m.x.kp_bit_per_m == base.x.kp_bit_per_m and m.y.j_kg_m2 == base.y.j_kg_m2
    ff1 = float(ini_value(ini, "JOINT_0", "FF1"))
    assert m.x.kff == pytest.approx(ff1)


@needs_samples
def test_tool_table_of_the_ini_in_machine_units(tmp_path):
    out = tmp_path / "etch.yaml"
    assert run_preset("from-linuxcnc", ETCH, "--out", out) == 0
    m = load_machine(out)
    assert Path(m.tool_table).name == ini_value(ETCH, "EMCIO", "TOOL_TABLE")
    # G41 with T1 of etch.tbl (D0.125 in inch, the machine's units): offset 0.0625 in = 1.5875 mm
    prog = tmp_path / "comp.ngc"
    prog.write_text("G21 G90 G17\nT1 M6\nG0 X0 Y-10\nG41 G1 X0 Y0 F600\nG1 X20 Y0\nG40 G1 X20 Y-10\nM2\n")
    spec = _spec(["--machine", str(out), "--program", str(prog)])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        segs = spec.program.segments
    ys = [s.end[1] for s in segs if abs(s.end[0] - 0.020) < 1e-9 and s.end[1] > -0.005]
    assert ys and ys[0] == pytest.approx(0.0625 * 25.4e-3, abs=1e-9)  # left of travel along +X: y = +r


def _spec(argv):
    import argparse

    ap = argparse.ArgumentParser()
    add_run_arguments(ap)
    args = ap.parse_args(argv)
    from cnc_analysis.cli.run_args import machine_from_args

    m = machine_from_args(args)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return run_spec_from_args(args, m.blu_m, m)


@needs_samples
def test_imported_preset_runs_laser_part_at_the_ini_limits_and_servo_period(tmp_path):
    out = tmp_path / "etch.yaml"
    assert run_preset("from-linuxcnc", ETCH, "--out", out) == 0
    spec = _spec(["--machine", str(out), "--program", str(PART), "--planner", "blend", "--settle", "0"])
    it = spec.interpolator
    assert it.ts_ns == int(ini_value(ETCH, "EMCMOT", "SERVO_PERIOD"))  # the default Ts of a program
    vmax = np.array([float(ini_value(ETCH, f"AXIS_{a}", "MAX_VELOCITY")) for a in "XY"]) * 25.4e-3
    amax = np.array([float(ini_value(ETCH, f"AXIS_{a}", "MAX_ACCELERATION")) for a in "XY"]) * 25.4e-3
    v = np.abs(fd(it.pos_unquantised, it.ts_s, 1))
    a = np.abs(fd(it.pos_unquantised, it.ts_s, 2))
    assert np.all(v <= vmax * (1 + 1e-6) + 1e-12) and np.all(a <= amax * (1 + 1e-6) + 1e-6)
    # the limits bind: X reaches its own vmax (4 in/s) on the long edges, Y stays below X's
    assert v[:, 0].max() > 0.95 * vmax[0] and v[:, 1].max() <= vmax[1] * (1 + 1e-6)


def _cli(*args):
    exe = Path(sys.executable).parent / "cnc-preset"
    return subprocess.run([str(exe), *map(str, args)], capture_output=True, text=True)


def test_ini_without_axes_is_refused_in_one_line(tmp_path):
    ini = tmp_path / "lathe.ini"
    ini.write_text("[EMC]\nMACHINE = lathe\n[TRAJ]\nCOORDINATES = X Z\nLINEAR_UNITS = mm\n"
                   "[AXIS_X]\nMAX_VELOCITY = 10\nMAX_ACCELERATION = 100\n")
    p = _cli("from-linuxcnc", ini, "--out", tmp_path / "o.yaml")
    assert p.returncode == 2 and not (tmp_path / "o.yaml").exists()
    err = p.stderr.strip()
    assert "\n" not in err and str(ini) in err and "Y" in err and "Traceback" not in err


def test_ini_bad_number_names_file_and_line(tmp_path):
    ini = tmp_path / "m.ini"
    ini.write_text("[TRAJ]\nLINEAR_UNITS = mm\n[AXIS_X]\nMAX_VELOCITY = fast\n")
    p = _cli("from-linuxcnc", ini, "--out", tmp_path / "o.yaml")
    assert p.returncode == 2 and f"{ini}:4:" in p.stderr and "MAX_VELOCITY" in p.stderr


GRBL_DUMP = """\
$0=10
$1=25
$11=0.010
$12=0.002
$13=0
$30=1000
$32=1
$100=80.000
$101=160.000
$102=400.000
$110=9000.000
$111=6000.000
$112=500.000
$120=800.000
$121=400.000
$122=10.000
$130=300.000
ok
"""


def test_from_grbl_dump(tmp_path):
    dump = tmp_path / "grbl.txt"
    dump.write_text(GRBL_DUMP)
    out = tmp_path / "grbl.yaml"
    assert run_preset("from-grbl", dump, "--out", out) == 0
    m = load_machine(out)
    vals = {int(k): float(v) for k, v in re.findall(r"^\$(\d+)=(\S+)$", GRBL_DUMP, re.M)}
    assert m.limits.vmax_m_s == pytest.approx((vals[110] / 60e3, vals[111] / 60e3))  # mm/min -> m/s
    assert m.limits.amax_m_s2 == pytest.approx((vals[120] * 1e-3, vals[121] * 1e-3))  # mm/s^2 -> m/s^2
    assert m.limits.path_tol_m == pytest.approx(vals[11] * 1e-3)  # grbl's junction deviation
    assert (m.x.blu_m, m.y.blu_m) == pytest.approx((1e-3 / vals[100], 1e-3 / vals[101]))  # one step
    base = load_machine("paper")
    assert m.x.ks_per_s == pytest.approx(base.x.ks_per_s)  # the servo loop of the base preset
    head = out.read_text()
    assert "laser mode on" in head and "$102" in head  # noted, and the ignored settings listed


def test_grbl_line_that_is_not_a_setting(tmp_path):
    dump = tmp_path / "grbl.txt"
    dump.write_text(GRBL_DUMP.replace("$12=0.002\n", "$12=0.002\nG0 X10\n"))
    p = _cli("from-grbl", dump, "--out", tmp_path / "o.yaml")
    assert p.returncode == 2 and f"{dump}:5:" in p.stderr and "G0 X10" in p.stderr
    assert "\n" not in p.stderr.strip() and "Traceback" not in p.stderr


def test_out_exists_refused(tmp_path):
    dump = tmp_path / "grbl.txt"
    dump.write_text(GRBL_DUMP)
    out = tmp_path / "o.yaml"
    out.write_text("x")
    assert run_preset("from-grbl", dump, "--out", out) == 2 and out.read_text() == "x"


# -- default sampling period ---------------------------------------------------------------


def _slow(tmp_path):
    p = tmp_path / "slow.ngc"
    p.write_text("G21 G90 G17\nG1 X5 F10\nG1 Y2\nM2\n")
    return p


def test_slow_program_not_refused_on_the_paper_machine(tmp_path):
    prog = _slow(tmp_path)
    spec = _spec(["--program", str(prog)])
    paper_ts = 4e-6 * math.pi / (10 / 60e3)  # the paper's rule at F10: 75 ms
    assert paper_ts > 0.07 and spec.interpolator.ts_ns == 1_000_000
    from cnc_analysis.metrics.stability import check_machine

    check_machine(load_machine("paper"), spec.interpolator.ts_ns)  # stable: no exception
    # the paper's circle keeps the paper's rule
    assert _spec([]).interpolator.ts_ns == round(4e-6 * math.pi / (2000 / 60e3) * 1e9)


def test_preset_servo_period_is_the_programs_default(tmp_path):
    doc = yaml.safe_load((Path(__file__).resolve().parents[2] / "src/cnc_analysis/cnc_analysis/model/presets/"
                          "paper_machine.yaml").read_text())
    doc["/**"]["ros__parameters"]["machine"]["servo_period_s"] = 0.0025
    mf = tmp_path / "m.yaml"
    mf.write_text(yaml.safe_dump(doc))
    assert _spec(["--machine", str(mf), "--program", str(_slow(tmp_path))]).interpolator.ts_ns == 2_500_000
    assert _spec(["--machine", str(mf), "--program", str(_slow(tmp_path)), "--ts", "0.5"]).interpolator.ts_ns == 500_000


@pytest.mark.slow
def test_instability_message_names_the_option(tmp_path):
    from cnc_analysis.cli.batch import batch_main

    p = subprocess.run([str(Path(sys.executable).parent / "cnc-batch"), "--program", str(_slow(tmp_path)),
                        "--ts-rule", "paper"], capture_output=True, text=True)
    assert p.returncode == 2 and "unstable" in p.stderr and "--ts" in p.stderr
    assert batch_main  # imported: the console script is the same function


# -- machine units against rs274 -------------------------------------------------------------

from rs274util import RS274, compare_moves, our_moves, run_rs274  # noqa: E402


@pytest.mark.oracle
@pytest.mark.skipif(RS274 is None, reason="rs274 not installed")
def test_5410_and_tool_table_in_machine_units_as_rs274(tmp_path):
    """rs274 keeps the tool table in inch (its native units): #5410 is the
    table's D as written, in G21 and G20 alike; G41 offsets by D/2 inch."""
    tbl = tmp_path / "t.tbl"
    tbl.write_text("T1 P1 D0.5 ;a\nT2 P2 D0.25 ;b\n")
    prog = tmp_path / "t.ngc"
    prog.write_text("G21 G90 G17\nT1 M6\nG1 X[#5410*10] Y1 F100\nG20\nT2 M6\nG1 X[#5410*10] Y2\n"
                    "G21 G0 X0 Y-20\nG41 G1 X0 Y0\nG1 X30\nG40 G1 X30 Y-20\nM2\n")
    run = run_rs274(prog, tool_table=tbl)
    assert run.ok
    spec = _spec(["--program", str(prog), "--tool-table", str(tbl), "--machine-units", "inch"])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ours = our_moves(spec.program)
    assert compare_moves(ours, run.moves, 1.5e-4 * 25.4) == ""
    # read in mm instead, X would be 5 mm for D0.5 but the offset 0.25 mm: not what rs274 does
    spec_mm = _spec(["--program", str(prog), "--tool-table", str(tbl)])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert compare_moves(our_moves(spec_mm.program), run.moves, 1.5e-4 * 25.4) != ""


def test_parameter_file_offsets(tmp_path):
    var = tmp_path / "m.var"
    var.write_text("5220 1.000000\n5221 10.000000\n5222 -5.000000\n")
    prog = tmp_path / "p.ngc"
    prog.write_text("G21 G90\nG1 X1 Y1 F100\nM2\n")
    spec = _spec(["--program", str(prog), "--parameter-file", str(var)])
    assert spec.program.segments[-1].end == pytest.approx((0.011, -0.004))  # G54 offset applied from the start


def test_joint_limits_when_the_axis_sections_lack_them(tmp_path):
    """[JOINT_n] by [TRAJ]COORDINATES (the n-th letter is joint n); where
    both [AXIS_L] and its joint give a limit the smaller holds; a gantry's
    two Y joints: the smaller of them; a HAL pid FF2 [s] becomes kaff = FF2/tau."""
    ini = tmp_path / "g.ini"
    hal = tmp_path / "g.hal"
    hal.write_text("loadrt pid names=pid.x,pid.y\nsetp pid.x.FF1 1.0\nsetp pid.x.FF2 0.0015\n"
                   "net xpos joint.0.motor-pos-cmd => pid.x.command\n")
    ini.write_text("[EMCMOT]\nSERVO_PERIOD = 250000\n[TRAJ]\nCOORDINATES = X Y Y Z\nLINEAR_UNITS = mm\n"
                   "[HAL]\nHALFILE = g.hal\n"
                   "[AXIS_X]\nMAX_ACCELERATION = 900\n"
                   "[JOINT_0]\nMAX_VELOCITY = 50\nMAX_ACCELERATION = 800\n"
                   "[JOINT_1]\nMAX_VELOCITY = 40\nMAX_ACCELERATION = 700\n"
                   "[JOINT_2]\nMAX_VELOCITY = 45\nMAX_ACCELERATION = 600\n")
    out = tmp_path / "g.yaml"
    assert run_preset("from-linuxcnc", ini, "--out", out) == 0
    m = load_machine(out)
    assert m.limits.vmax_m_s == pytest.approx((0.050, 0.040))
    assert m.limits.amax_m_s2 == pytest.approx((0.800, 0.600))
    assert m.servo_period_s == pytest.approx(250e-6)
    base = load_machine("linuxcnc")
    assert m.x.kff == 1.0 and m.x.kaff == pytest.approx(0.0015 / base.x.tau_s)
    assert m.y.kff == base.y.kff  # no PID of Y in the HAL file: the base drive's


@pytest.mark.slow
@pytest.mark.oracle
@needs_samples
def test_every_linuxcnc_sample_ini_imports_or_is_refused_in_one_line(tmp_path, capsys):
    """All of LinuxCNC's sample configurations: an XY machine's INI becomes a
    preset that --machine reads; a lathe (X Z) or an INI without limits is
    refused in one line naming it; never a traceback."""
    inis = sorted(SAMPLES.rglob("*.ini"))
    done = refused = 0
    for k, ini in enumerate(inis):
        out = tmp_path / f"{k}.yaml"
        rc = run_preset("from-linuxcnc", ini, "--out", out)
        err = capsys.readouterr().err.strip()
        if rc == 0:
            load_machine(out)
            done += 1
        else:
            assert rc == 2 and "\n" not in err and str(ini) in err, err
            refused += 1
    assert done > 200 and done + refused == len(inis)


@needs_samples
def test_ini_with_includes(tmp_path):
    """LinuxCNC's #INCLUDE demo: the limits come from its .inc files."""
    demo = SAMPLES / "sim/axis/ini_with_includes/includes_demo.ini"
    out = tmp_path / "inc.yaml"
    assert run_preset("from-linuxcnc", demo, "--out", out) == 0
    m = load_machine(out)
    inc = demo.parent / "axis_x.inc"
    v = float(re.search(r"^MAX_VELOCITY\s*=\s*(\S+)", inc.read_text(), re.M).group(1))
    unit = 25.4e-3 if "inch" in (demo.parent / "traj.inc").read_text() else 1e-3
    assert m.limits.vmax_m_s[0] == pytest.approx(v * unit)
    assert "not found, ignored" in out.read_text()  # the demo's own #INCLUDE of a missing file: noted
