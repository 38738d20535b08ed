"""A full disk loses nothing already written and leaves no file cut short:
every output goes to a temporary name and is renamed when complete
(cnc_base/files.py), and a write error is one line naming the file and what
was kept. Tested on a small tmpfs (mounted here where the tests run as root;
skipped with the reason otherwise) and with standard output on /dev/full."""

import json
import os
import subprocess
import sys

import pytest

from cnc_base import exits
from cnc_base.files import OutputFileError, atomic_output, write_atomic

pytestmark = pytest.mark.timeout(180)
SMALL = ["--diameter", "10", "--feed", "3000", "--ts-rule", "fixed", "--ts", "1", "--settle", "0.05"]


@pytest.fixture
def small_fs(tmp_path):
    """A 160 kB tmpfs: room for a summary, not for the plots and report."""
    if os.geteuid() != 0:
        pytest.skip("mounting a tmpfs needs root")
    mnt = tmp_path / "fs"
    mnt.mkdir()
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=160k", "tmpfs", str(mnt)], capture_output=True, text=True)
    if r.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {r.stderr.strip()}")
    try:
        yield mnt
    finally:
        subprocess.run(["umount", "-l", str(mnt)], capture_output=True)


def complete(path):
    """A file that is whole for its kind."""
    data = path.read_bytes()
    if path.suffix == ".json":
        json.loads(data)
    elif path.suffix == ".png":
        assert data.startswith(b"\x89PNG") and data.rstrip().endswith(b"IEND\xaeB`\x82"), path
    elif path.suffix == ".svg":
        assert data.rstrip().endswith(b"</svg>"), path
    elif path.suffix == ".html":
        assert data.rstrip().endswith(b"</html>"), path
    return True


def test_write_atomic_is_complete_or_absent(small_fs):
    ok = write_atomic(small_fs / "a.txt", "x" * 1000, "note")
    assert ok.read_text() == "x" * 1000
    with pytest.raises(OutputFileError) as e:
        write_atomic(small_fs / "big.bin", b"y" * (400 * 1024), "table")
    assert "cannot write the table" in str(e.value) and "big.bin" in str(e.value)
    assert sorted(p.name for p in small_fs.iterdir()) == ["a.txt"]  # no cut file, no temporary left
    with pytest.raises(RuntimeError), atomic_output(small_fs / "c.txt") as tmp:
        tmp.write_text("half")
        raise RuntimeError("the writer failed")
    assert not (small_fs / "c.txt").exists() and sorted(p.name for p in small_fs.iterdir()) == ["a.txt"]


def test_cnc_batch_on_a_full_disk_keeps_complete_files(small_fs, capsys):
    from cnc_analysis.cli.run_args import batch_main

    out = small_fs / "run"
    rc = batch_main([*SMALL, "--out", str(out)])
    err = capsys.readouterr().err
    assert rc == exits.FAILED, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    assert "cannot write the" in lines[0] and "No space left" in lines[0] and "kept in" in lines[0], lines[0]
    left = [p for p in out.rglob("*") if p.is_file()]
    assert (out / "summary.json") in left  # what fitted is there, whole
    assert all(complete(p) for p in left)
    assert not any(p.name.startswith(".") for p in left)  # no temporary file left behind


@pytest.mark.slow
def test_standard_output_on_dev_full_is_one_line():
    with open("/dev/full", "w") as full:
        r = subprocess.run([sys.executable, "-m", "cnc_analysis.cli.run_args", *SMALL], stdout=full,
                           stderr=subprocess.PIPE, text=True, timeout=150)
    assert r.returncode == exits.FAILED, r.stderr[-2000:]
    lines = r.stderr.strip().splitlines()
    assert "Traceback" not in r.stderr and "Exception ignored" not in r.stderr, r.stderr[-2000:]
    assert lines[-1] == "cnc-batch: error: cannot write the standard output: No space left on device", lines
