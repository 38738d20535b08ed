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


def _tmpfs(mnt, size: str):
    """A tmpfs of ``size`` mounted at ``mnt`` (skips where that cannot be done), unmounted after."""
    if os.geteuid() != 0:
        pytest.skip("mounting a tmpfs needs root")
    mnt.mkdir()
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(mnt)], capture_output=True,
                       text=True)
    if r.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {r.stderr.strip()}")
    try:
        yield mnt
    finally:
        subprocess.run(["umount", "-l", str(mnt)], capture_output=True)


@pytest.fixture
def small_fs(tmp_path):
    """A 160 kB tmpfs: room for a summary, not for the plots and report."""
    yield from _tmpfs(tmp_path / "fs", "160k")


@pytest.fixture
def bag_fs(tmp_path):
    """A 600 kB tmpfs: room for the summary and the bag's first checkpoint
    (1,000 samples, about 400 kB), not for its second."""
    yield from _tmpfs(tmp_path / "fs", "600k")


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
    from cnc_analysis.cli.batch import batch_main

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
        r = subprocess.run([sys.executable, "-m", "cnc_analysis.cli.batch", *SMALL], stdout=full,
                           stderr=subprocess.PIPE, text=True, timeout=150)
    assert r.returncode == exits.FAILED, r.stderr[-2000:]
    lines = r.stderr.strip().splitlines()
    assert "Traceback" not in r.stderr and "Exception ignored" not in r.stderr, r.stderr[-2000:]
    assert lines[-1] == "cnc-batch: error: cannot write the standard output: No space left on device", lines


@pytest.fixture
def graph_fs(tmp_path):
    """A 2 MB tmpfs: room for a graph run's first chunk of bag (1 MB, about 1,500 samples), not its whole bag."""
    yield from _tmpfs(tmp_path / "fs", "2m")


def _mcap_counts(mcap) -> dict:
    """Messages per topic in an MCAP file, read record by record from its chunks
    (the mcap library's own reader, no index: the file has no footer)."""
    from mcap.records import Channel, Message
    from mcap.stream_reader import StreamReader

    topics, n = {}, {}
    with open(mcap, "rb") as f:
        try:
            for rec in StreamReader(f, skip_magic=False).records:
                if isinstance(rec, Channel):
                    topics[rec.id] = rec.topic
                elif isinstance(rec, Message):
                    n[topics[rec.channel_id]] = n.get(topics[rec.channel_id], 0) + 1
        except Exception:  # noqa: BLE001 - the end of a file without its footer
            pass
    return n


def test_a_bag_on_a_full_disk_keeps_its_last_checkpoint(bag_fs, tmp_path, capsys):
    """cnc-batch --bag on a disk that fills: one line saying how many samples the
    bag keeps; the MCAP is cut back to its last checkpoint, metadata.yaml counts
    exactly the messages it holds, and cnc-analyze reads it (it said 0 messages
    while the MCAP held 5,071 samples, after two tracebacks, before)."""
    import yaml

    from cnc_analysis.cli.batch import batch_main
    from cnc_analysis.cli.offline import analyze_main
    from cnc_analysis.io.bags import read_bag

    out = bag_fs / "run"
    rc = batch_main(["--diameter", "40", "--feed", "3000", "--ts-rule", "fixed", "--ts", "1", "--no-plots",
                     "--bag", "--out", str(out)])
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert rc == exits.FAILED and len(lines) == 1 and "Traceback" not in err, err
    assert f"cannot write the bag {out / 'bag'}: No space left on device" in lines[0], lines[0]
    assert "it keeps the first 1,000 samples" in lines[0] and "summary.json" in lines[0], lines[0]
    assert sorted(p.name for p in (out / "bag").iterdir()) == ["bag.mcap", "metadata.yaml"]  # no temporary left
    meta = yaml.safe_load((out / "bag" / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    listed = {t["topic_metadata"]["name"]: t["message_count"] for t in meta["topics_with_message_count"]}
    held = _mcap_counts(out / "bag" / "bag.mcap")
    assert {t: n for t, n in listed.items() if n} == held  # metadata.yaml agrees with the file
    assert meta["message_count"] == sum(held.values()) and held["/cnc/setpoint"] == 1000
    b = read_bag(out / "bag")
    assert b.samples.complete_prefix() == 1000
    rc = analyze_main([str(out / "bag"), "--no-plots", "--out", str(tmp_path / "again")])
    err = capsys.readouterr().err
    assert rc in (0, exits.INCOMPLETE), err
    assert json.loads((tmp_path / "again" / "summary.json").read_text())["graph"]["complete_samples"] == 1000


@pytest.mark.graph
@pytest.mark.ros
def test_a_graph_run_on_a_full_disk_ends_in_one_line_with_a_readable_bag(graph_fs):
    """cnc-sim --out on a disk that fills while it records (a 100 mm circle, 6,285
    samples, about 4.3 MB of bag on 2 MB): the analysis node cuts its bag back to
    the last checkpoint (once a second, and at every whole chunk) and ends the run; cnc-sim says so in one line
    (what is free, how many samples the bag keeps) and exits 1, every node stopped
    (the node's traceback and a 0-byte summary.json before)."""
    import yaml

    from cnc_analysis.io.bags import read_bag
    from rosutil import processes_mentioning, ros_env

    out = graph_fs / "run"
    r = subprocess.run([sys.executable, "-m", "cnc_bringup.runner", "--progress", "off", "--no-plots",
                        "--domain-id", str(int(os.environ["ROS_DOMAIN_ID"])), "--out", str(out),
                        "--diameter", "100", "--feed", "3000", "--ts-rule", "fixed", "--ts", "1"],
                       capture_output=True, text=True, timeout=150, env=ros_env())
    assert r.returncode == exits.FAILED, r.stderr[-3000:]
    assert "Traceback" not in r.stderr, r.stderr[-3000:]
    last = r.stderr.strip().splitlines()[-1]
    assert last.startswith(f"cnc-sim: error: the analysis could not write into {out} (a full disk"), r.stderr[-3000:]
    assert processes_mentioning(str(out)) == []
    b = read_bag(out / "bag")
    n = b.samples.complete_prefix()
    assert 1000 < n < 6285 and f"keeps {n:,} complete samples" in last, last  # at least one whole chunk
    meta = yaml.safe_load((out / "bag" / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    listed = {t["topic_metadata"]["name"]: t["message_count"] for t in meta["topics_with_message_count"]}
    assert {t: k for t, k in listed.items() if k} == _mcap_counts(out / "bag" / "bag.mcap")
    assert all(complete(p) for p in out.rglob("*.json"))
