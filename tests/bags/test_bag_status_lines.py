"""The status lines of cnc-analyze and cnc-replay say what is true of a bag:
one still being recorded is not "interrupted", a damaged chunk is named (file
and byte) rather than left to look like gaps, gaps are counted among the
samples that were sent, and ``--timing original`` refuses setpoint stamps
that go backwards before any node starts."""

import json
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from cnc_base import exits

pytestmark = [pytest.mark.timeout(120)]


@pytest.fixture(scope="module")
def run():
    from cnc_analysis.model.machine import load_machine
    from cnc_analysis.simulation.batch import simulate
    from cnc_interp.program.geometry import circle_program
    from cnc_interp.runspec import InterpOptions, ProgramSource, RunSpec

    m = load_machine("mismatched")
    opts = InterpOptions(ts_rule="fixed", ts_s=1e-3, settle_s=0.05)
    spec = RunSpec(ProgramSource.circle(10.0, 3000.0), opts, m.blu_m, mode="batch")
    return simulate(circle_program(10.0, 3000.0), m, ts_rule="fixed", ts_s=1e-3, settle_s=0.05), spec


@pytest.fixture(scope="module")
def closed_bag(run, tmp_path_factory):
    from cnc_analysis.io.bag_writer import write_result_bag

    r, spec = run
    return write_result_bag(r, spec, tmp_path_factory.mktemp("bags") / "bag", checkpoint_every=40)


# a recorder writing the samples of a closed bag into a new one; after argv[3] samples it
# checkpoints, says "ready" and then waits (holding the file open) until its stdin closes
RECORDER = textwrap.dedent("""
    import json, sys
    import cnc_ros.contract as c
    from cnc_analysis.io.bags import BagRecorder, read_bag
    from cnc_ros.cdr import pack_joint_state
    src = read_bag(sys.argv[1])
    rec = BagRecorder(sys.argv[2])
    rec.write_string(c.TOPIC_RUN_INFO, 1, json.dumps(src.info))
    for ax in ("x", "y"):
        rec.write_string(c.drive_params_topic(ax), 1, json.dumps({"axis": ax, "machine": "m",
                         "params": src.machine.axis(ax).to_dict(), "cross_coupling": src.cross_coupling}))
    s = src.samples
    for k in range(int(sys.argv[3])):
        sec, nsec = c.stamp_of(k, src.info["ts_ns"])
        rec.write(c.TOPIC_SETPOINT, k + 2, pack_joint_state(sec, nsec, "", ("x", "y"), s.sp[k, :2], s.sp[k, 2:], ()))
        for ax in ("x", "y"):
            f = s.fb[ax][k]
            rec.write(c.feedback_topic(ax), k + 2,
                      pack_joint_state(sec, nsec, "", (ax, ax + "_load"), f[:2], (f[2], f[2]), f[3:]))
    rec.checkpoint()
    print("ready", flush=True)
    sys.stdin.read()
""")


def _analyze(bag, out, capsys):
    from cnc_analysis.cli.offline import analyze_main

    rc = analyze_main([str(bag), "--out", str(out), "--no-plots"])
    return rc, capsys.readouterr().out, json.loads((out / "summary.json").read_text())


def test_a_bag_still_being_recorded_is_not_called_interrupted(closed_bag, tmp_path, capsys):
    bag = tmp_path / "live"
    p = subprocess.Popen(
        [sys.executable, "-c", RECORDER, str(closed_bag), str(bag), "200"],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert p.stdout.readline().strip() == "ready"
        rc, text, s = _analyze(bag, tmp_path / "a1", capsys)
    finally:
        p.stdin.close()
        p.wait(timeout=60)
    assert rc == 0
    status = [ln for ln in text.splitlines() if "still being recorded" in ln]
    assert len(status) == 2, text  # the bag's line (who writes it, what it holds) and the INCOMPLETE line
    assert f"process {p.pid}" in status[0] and "600" not in status[0] and "messages" in status[0]
    assert "interrupted" not in text.lower()
    assert s["interrupted"] is False and s["graph"]["complete_samples"] == 200
    assert s["gaps"] == 0  # the samples not yet recorded are not gaps
    # the writer gone and the bag never closed: now it is an interrupted recording
    rc, text, s = _analyze(bag, tmp_path / "a2", capsys)
    assert rc == 0 and "still being recorded" not in text
    assert "not closed: no end record" in text and s["interrupted"] is True


def test_gaps_are_counted_among_the_samples_sent(closed_bag, tmp_path, capsys):
    """An interrupted recording of 200 of 680 samples, then one with a hole:
    the gaps never exceed the samples sent (it said 1,440 for 680 samples)."""
    from cnc_analysis.io.bags import read_bag

    bag = tmp_path / "cut"
    p = subprocess.Popen(
        [sys.executable, "-c", RECORDER, str(closed_bag), str(bag), "200"],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
    )
    assert p.stdout.readline().strip() == "ready"
    p.kill()
    p.wait(timeout=60)
    n = read_bag(closed_bag).samples.n
    rc, _text, s = _analyze(bag, tmp_path / "a", capsys)
    assert rc == 0 and n > 600 and s["interrupted"] is True
    assert s["gaps"] == 0 and s["graph"]["missing"] == {t: 0 for t in s["graph"]["missing"]}


@pytest.mark.parametrize("where", ["inside a chunk's messages", "across a chunk's head"])
def test_zeroed_bytes_are_a_corrupt_chunk_named_with_its_byte(closed_bag, tmp_path, capsys, where):
    import shutil

    from cnc_analysis.io.bag_recovery import scan_mcap

    bag = tmp_path / "bag"
    shutil.copytree(closed_bag, bag)
    mcap = bag / "bag.mcap"
    data = bytearray(mcap.read_bytes())
    scan = scan_mcap(mcap)
    assert scan.closed and not scan.corrupt
    chunks = [
        i for i in range(len(data) - 9) if data[i] == 0x06 and data[i + 1 : i + 9] == (16560).to_bytes(8, "little")
    ]
    assert len(chunks) > 6
    at = chunks[5] + 100 if where == "inside a chunk's messages" else chunks[5] - 200
    data[at : at + 3000] = bytes(3000)  # a zero-filled block, as a crashed file system leaves it
    mcap.write_bytes(bytes(data))
    rc, text, s = _analyze(bag, tmp_path / "a", capsys)
    assert rc == exits.INCOMPLETE  # samples were lost to the damage (it exited 0 before); the prefix is written
    line = next(ln for ln in text.splitlines() if "cnc-analyze: bag" in ln)
    assert "bag.mcap" in line and "zeroed bytes at byte" in line
    byte = int(line.split("zeroed bytes at byte ")[1].split()[0].rstrip(";,"))
    assert at - 64 <= byte < at + 3000  # where the run of zeros starts (a value before may end in zeros)
    assert "INCOMPLETE: the bag has a corrupt chunk" in text
    assert "interrupted" not in text.lower() and "finished with gaps" not in text
    n = s["graph"]["complete_samples"]
    assert s["interrupted"] is False and 0 < n < 680 and 0 < s["gaps"] < 680


def _bag_with_log_times(run, path, log_time):
    """A closed bag of ``run`` whose setpoint k is logged at ``log_time(k)`` [ns]."""
    import cnc_ros.contract as c
    from cnc_analysis.io.bags import BagRecorder
    from cnc_ros.cdr import pack_joint_state

    r, spec = run
    rec = BagRecorder(path)
    rec.write_string(c.TOPIC_RUN_INFO, 0, spec.to_json())
    for ax in ("x", "y"):
        rec.write_string(
            c.drive_params_topic(ax),
            0,
            c.dumps(
                {"axis": ax, "machine": r.machine.name, "params": r.machine.axis(ax).to_dict(), "cross_coupling": None}
            ),
        )
    x, y = r.x, r.y
    for k in range(r.k.size):
        sec, nsec = c.stamp_of(k, r.ts_ns)
        t = int(log_time(k))
        rec.write(
            c.TOPIC_SETPOINT,
            t,
            pack_joint_state(
                sec, nsec, "", ("x", "y"), (x.cmd_m[k], y.cmd_m[k]), (x.vel_cmd_m_s[k], y.vel_cmd_m_s[k]), ()
            ),
        )
        for ax, a in (("x", x), ("y", y)):
            rec.write(
                c.feedback_topic(ax),
                t,
                pack_joint_state(
                    sec,
                    nsec,
                    "",
                    (ax, ax + "_load"),
                    (a.enc_m[k], a.load_m[k]),
                    (a.vel_m_s[k], a.vel_m_s[k]),
                    (a.current_a[k], a.dac_v[k]),
                ),
            )
    rec.close()
    return path


def test_original_timing_refuses_stamps_that_go_backwards(run, tmp_path):
    r, _ = run
    ts = int(r.ts_ns)
    bag = _bag_with_log_times(run, tmp_path / "bag", lambda k: (k if k < 300 else k - 150) * ts + 10**9)
    cmd = [sys.executable, "-m", "cnc_bringup.replay", str(bag), "--out", str(tmp_path / "o"), "--no-plots"]
    p = subprocess.run([*cmd, "--timing", "original"], capture_output=True, text=True, timeout=90)
    assert p.returncode == 2, p.stderr
    err = p.stderr.strip().splitlines()
    assert len(err) == 1 and "Traceback" not in p.stderr, p.stderr
    assert str(bag) in err[0] and "k = 300" in err[0] and "backwards" in err[0]
    assert not (tmp_path / "o").exists()  # refused before any node started
    # the same bag in lockstep timing passes the check (its stamps are not used there)
    from cnc_analysis.io.bags import check_replayable, read_bag

    b = read_bag(bag)
    check_replayable(b, bag, "lockstep")
    with pytest.raises(ValueError, match="k = 300"):
        check_replayable(b, bag, "original")
    # and a bag recorded in order replays in original timing as far as the check goes
    good = read_bag(_bag_with_log_times(run, tmp_path / "good", lambda k: k * ts))
    check_replayable(good, tmp_path / "good", "original")
    assert np.all(np.diff(good.setpoint_log_ns) >= 0)


@pytest.mark.parametrize(
    ("argv", "want"),
    [
        (["bag", "--timing", "original"], "original"),
        (["bag", "--timing=original"], "original"),
        (["bag", "--timi", "realtime"], "realtime"),
        (["bag", "--timeout", "3"], None),
        (["bag", "--timing", "original", "--timing", "lockstep"], "lockstep"),
        (["--", "--timing", "original"], None),
    ],
)
def test_cnc_replay_knows_its_timing_before_the_bag_is_read(argv, want):
    from cnc_bringup.replay import timing_option

    assert timing_option(argv) == want
