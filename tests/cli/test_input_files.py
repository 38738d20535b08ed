"""Every file a command reads is checked for its kind and size before a byte
is read (cnc_base/files.py): a device, FIFO or directory is refused in one
line naming it, and so is a file above its limit, naming the limit and
--max-input-mb, which raises it."""

import os

import pytest

from cliutil import assert_one_line, runner
from cnc_base import files

pytestmark = pytest.mark.timeout(60)  # a FIFO read would block: the timeout fails the test instead

TINY = "G21 G90 G17\nF2000\nG1 X1 Y0\nG1 X1 Y1\nM2\n"


@pytest.fixture(autouse=True)
def no_limit_override():
    """--max-input-mb sets an environment variable: none before a test, none after."""
    saved = os.environ.pop(files.ENV, None)
    yield
    os.environ.pop(files.ENV, None)
    if saved is not None:
        os.environ[files.ENV] = saved


@pytest.fixture
def run(capsys):
    """A command's main in this process."""
    return runner(capsys)


@pytest.fixture
def fifo(tmp_path):
    p = tmp_path / "pipe.ngc"
    os.mkfifo(p)
    return p


def batch(run, *argv):
    from cnc_analysis.cli.batch import batch_main

    return run(batch_main, *argv)


@pytest.mark.parametrize("kind", ["device", "fifo", "directory"])
def test_a_program_that_is_not_a_regular_file_is_refused(run, tmp_path, fifo, kind):
    path = {"device": "/dev/zero", "fifo": fifo, "directory": tmp_path}[kind]
    word = {"device": "character device", "fifo": "FIFO", "directory": "directory"}[kind]
    assert_one_line(batch(run, "--program", path), str(path), word)


def test_a_program_above_its_limit_names_the_limit_and_the_option(run, tmp_path):
    big = tmp_path / "big.ngc"
    big.write_text("(" + "x" * 1000 + ")\n" * 1 + ("(padding " + "y" * 200 + ")\n") * 6000 + TINY)  # about 1.2 MB
    line = assert_one_line(batch(run, "--max-input-mb", "1", "--program", big), str(big), "1 MB", "--max-input-mb")
    assert "above the limit" in line
    ok = batch(run, "--max-input-mb", "2", "--program", big)
    assert ok.returncode == 0, ok.stderr[-800:]


def test_the_default_limits_are_generous_for_real_work():
    """A 50 MB CAM program runs; presets are small files."""
    assert files.limit_bytes("G-code file") >= 50 * files.MB
    assert files.limit_bytes("DXF drawing") >= 50 * files.MB
    assert files.limit_bytes("point cloud") >= 50 * files.MB
    assert files.limit_bytes("machine file") == 1 * files.MB


def test_machine_file_that_is_a_device_or_too_large(run, tmp_path):
    assert_one_line(batch(run, "--machine", "/dev/zero"), "/dev/zero", "character device")
    big = tmp_path / "huge_machine.yaml"
    big.write_text("# " + "z" * 100 + "\n" * 1 + ("# " + "z" * 100 + "\n") * 12000)  # 1.2 MB of comments
    assert_one_line(batch(run, "--machine", big), str(big), "above the limit of 1 MB", "--max-input-mb")


def test_tool_table_point_cloud_and_drawing_are_checked(run, tmp_path, fifo):
    from cnc_analysis.cli.advise import main as advise_main
    from cnc_interp.drawing.options import gcode_main

    prog = tmp_path / "p.ngc"
    prog.write_text(TINY)
    assert_one_line(batch(run, "--program", prog, "--tool-table", "/dev/zero"), "/dev/zero", "tool table")
    assert_one_line(run(advise_main, "--points", fifo, "--diameter", "44", "--feed", "2000"), str(fifo), "point cloud",
             "FIFO")
    dxf_fifo = tmp_path / "pipe.dxf"
    os.mkfifo(dxf_fifo)
    assert_one_line(run(gcode_main, dxf_fifo), str(dxf_fifo), "DXF drawing", "FIFO")


@pytest.mark.parametrize("value", ["0", "-3", "nan", "lots"])
def test_a_bad_limit_is_refused(run, value):
    from cnc_analysis.cli.batch import batch_main

    with pytest.raises(SystemExit) as e:
        batch_main(["--max-input-mb", value])
    assert e.value.code == 2


def test_the_limit_reaches_the_nodes_a_command_starts():
    """--max-input-mb sets the environment the graph's nodes inherit."""
    import argparse

    ap = argparse.ArgumentParser()
    files.add_input_limit_argument(ap)
    ap.parse_args(["--max-input-mb", "512"])
    assert os.environ[files.ENV] == "512"
    assert files.limit_bytes("machine file") == 512 * files.MB
