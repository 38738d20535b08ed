"""``--out`` of all six commands goes through one
rule (:mod:`cnc_analysis.io.outdir`): an existing directory, a path below a
file or an unwritable place is refused with one line naming the option and
the path, exit code 2, before any work (nothing printed, nothing written)."""

import os
import subprocess
import sys

import pytest

from rosutil import ros_env

pytestmark = [pytest.mark.graph, pytest.mark.ros, pytest.mark.timeout(120)]

SMALL = ["--diameter", "10", "--feed", "3000", "--ts-rule", "fixed", "--ts", "1", "--settle", "0.05"]


#: the commands whose --out is checked (cliutil.MAINS names their mains) and their other arguments
OUT_ARGS = {
    "cnc-sim": ["--progress", "off", "--domain-id", str(int(os.environ["ROS_DOMAIN_ID"])), *SMALL],
    "cnc-replay": ["{nobag}"],
    "cnc-batch": SMALL,
    "cnc-analyze": ["{nobag}"],
    "cnc-compare": ["{nobag}", "{nobag}"],
    "cnc-study": ["--sweep", "kpy_ratio=1:2:3"],
    "cnc-study --paper": ["--paper"],
}


def argv_of(tmp_path, cmd: str) -> tuple:
    """``(main, argv)`` of ``cmd``."""
    from cliutil import main_of

    nobag = str(tmp_path / "no_such_bag")
    return main_of(cmd.split()[0]), [a.format(nobag=nobag) for a in OUT_ARGS[cmd]]


def bad_outs(tmp_path):
    existing = tmp_path / "existing"
    existing.mkdir()
    (existing / "study.csv").write_text("precious\n")
    a_file = tmp_path / "a_file"
    a_file.write_text("x")
    return {
        "existing": (existing, "already exists"),
        "under a file": (a_file / "sub" / "out", "is a file"),
        "unwritable": (__import__("pathlib").Path("/proc/cnc_out_probe/out"), "cannot write"),
    }


def _check_refused(tmp_path, out, needle, rc, stdout, stderr):
    assert rc == 2, (stdout, stderr)
    err = stderr.strip().splitlines()
    assert len(err) == 1 and "Traceback" not in stderr, stderr
    assert "--out" in err[0] and str(out) in err[0] and needle in err[0], err[0]
    assert stdout.strip() == ""  # no work was done
    assert (tmp_path / "existing" / "study.csv").read_text() == "precious\n"
    assert sorted(p.name for p in (tmp_path / "existing").iterdir()) == ["study.csv"]


@pytest.mark.parametrize("case", ["existing", "under a file", "unwritable"])
@pytest.mark.parametrize("cmd", list(OUT_ARGS))
def test_bad_out_is_refused_before_any_work(tmp_path, cmd, case, capsys):
    out, needle = bad_outs(tmp_path)[case]
    main, argv = argv_of(tmp_path, cmd)
    rc = main([*argv, "--out", str(out)])
    ran = capsys.readouterr()
    _check_refused(tmp_path, out, needle, rc, ran.out, ran.err)


def test_cnc_sim_refuses_an_existing_out_as_a_process(tmp_path):
    """The same, as ``python -m cnc_bringup.runner`` (a process of its own)."""
    out, needle = bad_outs(tmp_path)["existing"]
    _, argv = argv_of(tmp_path, "cnc-sim")
    r = subprocess.run([sys.executable, "-m", "cnc_bringup.runner", *argv, "--out", str(out)], capture_output=True,
                       text=True, timeout=100, env=ros_env())
    _check_refused(tmp_path, out, needle, r.returncode, r.stdout, r.stderr)


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into a read-only directory")
def test_read_only_directory_is_refused(tmp_path):
    from cnc_analysis.io.outdir import check_out_dir

    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    try:
        with pytest.raises(ValueError, match="cannot write"):
            check_out_dir(ro / "out")
    finally:
        ro.chmod(0o755)


def test_a_new_directory_below_new_parents_is_made(tmp_path):
    from cnc_analysis.io.outdir import make_out_dir

    p = make_out_dir(tmp_path / "a" / "b" / "c")
    assert p.is_dir() and list(tmp_path.glob(".cnc-probe-*")) == []


@pytest.mark.parametrize("case", ["missing directory", "below a file", "unwritable directory"])
def test_cnc_gcode_out_that_cannot_be_written_is_one_line(tmp_path, case):
    """``cnc-gcode --out`` into a missing or read-only directory: one line
    naming the file and why, exit status 2, before the drawing is read (a
    traceback of OutputFileError before)."""
    dxf = tmp_path / "part.dxf"
    dxf.write_text("not read: the output is checked first")
    (tmp_path / "file").write_text("x")
    out = {
        "missing directory": tmp_path / "no" / "such" / "part.ngc",
        "below a file": tmp_path / "file" / "part.ngc",
        # /proc takes no new files, for root too (a chmod 555 directory does not stop root)
        "unwritable directory": "/proc/part.ngc",
    }[case]
    r = subprocess.run(
        [sys.executable, "-m", "cnc_interp.drawing.options", str(dxf), "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=60,
    )
    err = r.stderr.strip().splitlines()
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
    assert len(err) == 1 and str(out) in err[0] and "cannot write the G-code file" in err[0], err
    assert not os.path.exists(out) and list(tmp_path.glob(".part.ngc.*")) == []


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into a read-only directory")
def test_cnc_gcode_out_into_a_read_only_directory_is_one_line(tmp_path):
    from cnc_base.files import check_output_file

    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    try:
        with pytest.raises(ValueError, match=r"cannot write the G-code file .*ro/part.ngc: .*ro: Permission denied"):
            check_output_file(ro / "part.ngc", "G-code file")
    finally:
        ro.chmod(0o755)
