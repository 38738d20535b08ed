"""A recording killed with ``kill -9`` or cut short
stays readable: metadata.yaml is written at the start and refreshed, and the
offline tools read an unclosed or truncated bag over its complete prefix (as
``ros2 bag reindex`` does). Damaged files give one line, never a traceback."""

import json
import os
import signal
import subprocess
import sys
import textwrap

import numpy as np
import pytest
import yaml

pytestmark = [pytest.mark.graph, pytest.mark.ros, pytest.mark.timeout(240)]


@pytest.fixture(scope="module")
def batch_run():
    from cnc_analysis.model.machine import load_machine
    from cnc_analysis.simulation.batch import simulate
    from cnc_interp.program.geometry import circle_program
    from cnc_interp.runspec import InterpOptions, ProgramSource, RunSpec

    m = load_machine("mismatched")
    spec = RunSpec(ProgramSource.circle(10.0, 3000.0), InterpOptions(ts_rule="fixed", ts_s=1e-3, settle_s=0.05),
                   m.blu_m, mode="batch")
    r = simulate(circle_program(10.0, 3000.0), m, ts_rule="fixed", ts_s=1e-3, settle_s=0.05)
    assert r.k.size == spec.interpolator.n_samples
    return r, spec


@pytest.fixture(scope="module")
def closed_bag(batch_run, tmp_path_factory):
    from cnc_analysis.io.bag_writer import write_result_bag

    r, info = batch_run
    return write_result_bag(r, info, tmp_path_factory.mktemp("bags") / "bag", checkpoint_every=40)


def test_a_bag_written_from_a_batch_run_reads_back_sample_for_sample(batch_run, closed_bag):
    from cnc_analysis.io.bags import read_bag

    r, info = batch_run
    b = read_bag(closed_bag)
    assert b.recovered is None and b.samples.complete_prefix() == r.k.size
    np.testing.assert_array_equal(b.samples.sp[:, 0], r.x.cmd_m)
    np.testing.assert_array_equal(b.samples.fb["y"][:, 1], r.y.load_m)
    meta = yaml.safe_load((closed_bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["message_count"] == 3 + 3 * r.k.size


def test_metadata_is_written_at_the_start_and_refreshed(tmp_path):
    from cnc_analysis.io.bags import BagRecorder

    rec = BagRecorder(tmp_path / "bag")
    meta = lambda: yaml.safe_load((tmp_path / "bag" / "metadata.yaml").read_text())["rosbag2_bagfile_information"]  # noqa: E731
    m0 = meta()  # before any message
    assert m0["message_count"] == 0 and m0["storage_identifier"] == "mcap"
    # a topic is added with its first message (its publishers' offered QoS known then), as rosbag2 adds it
    assert m0["topics_with_message_count"] == []
    for i in range(5):
        rec.write_string("/cnc/run_info", 10 + i, "{}")
    rec.checkpoint()
    m1 = meta()
    assert m1["message_count"] == 5 and m1["starting_time"]["nanoseconds_since_epoch"] == 10
    assert m1["duration"]["nanoseconds"] == 4
    assert [(x["topic_metadata"]["name"], x["message_count"]) for x in m1["topics_with_message_count"]] == [
        ("/cnc/run_info", 5)]
    rec.close()
    assert meta()["message_count"] == 5  # rosbags' own metadata at close agrees


def _count_in_whole_chunks(src, cut):
    from mcap.reader import make_reader
    from mcap.records import Chunk, Message
    from mcap.stream_reader import breakup_chunk

    with open(src, "rb") as f:
        summ = make_reader(f).get_summary()
    n = 0
    for ci in summ.chunk_indexes:
        if ci.chunk_start_offset + ci.chunk_length <= cut:
            with open(src, "rb") as f:
                from mcap.stream_reader import StreamReader

                f.seek(ci.chunk_start_offset)
                rec = next(StreamReader(f, skip_magic=True, emit_chunks=True).records)
                assert isinstance(rec, Chunk)
                n += sum(isinstance(r, Message) for r in breakup_chunk(rec))
    return n


def test_a_truncated_bag_gives_exactly_the_messages_of_its_whole_chunks(closed_bag, tmp_path):
    """Cut anywhere, the recovered messages are the file's first messages in
    file order, bit for bit, and exactly those of the chunks that lie wholly
    before the cut (counted with the mcap library's own readers)."""
    from mcap.reader import make_reader

    from cnc_analysis.io.bag_recovery import scan_mcap
    from cnc_analysis.io.bags import bag_messages

    src = closed_bag / "bag.mcap"
    data = src.read_bytes()
    with open(src, "rb") as f:
        reader = make_reader(f)
        n_chunks = len(reader.get_summary().chunk_indexes)
        every = [(ch.topic, m.log_time, bytes(m.data)) for _s, ch, m in reader.iter_messages(log_time_order=False)]
    assert n_chunks > 5  # the checkpoints closed many chunks
    rng = np.random.default_rng(7)
    cuts = sorted({int(x) for x in rng.integers(8, len(data), 10)} | {len(data) // 2, len(data) - 40, len(data) - 1})
    for cut in cuts:
        bag = tmp_path / f"cut{cut}"
        bag.mkdir()
        (bag / "bag.mcap").write_bytes(data[:cut])
        scan = scan_mcap(bag / "bag.mcap")
        assert scan.end <= cut and not scan.closed
        got = [(scan.channels[cid][0], t, raw) for cid, t, raw in scan.messages]
        assert got == every[:len(got)]
        assert len(got) == _count_in_whole_chunks(src, cut)
        msgs, note = bag_messages(bag)
        assert len(msgs) == len(got) and "recovered its complete prefix" in note


@pytest.mark.parametrize("spoil", ["none", "empty", "one byte late", "first missing", "last missing", "overlapping"])
def test_the_indexed_read_of_chunks_is_the_record_walk(closed_bag, monkeypatch, spoil):
    """A closed bag's messages read through its chunks' message indexes are
    the mcap package's own (file order, bit for bit); wrong or missing index
    entries change nothing: they are checked against the records, never
    trusted (a message the index misses is walked to, a wrong one makes the
    whole chunk walked)."""
    from mcap.reader import make_reader

    from cnc_analysis.io import bag_recovery as br

    with open(closed_bag / "bag.mcap", "rb") as f:
        every = [(ch.id, m.log_time, bytes(m.data)) for _s, ch, m in make_reader(f).iter_messages(log_time_order=False)]
    change = {"none": lambda o: o, "empty": lambda o: o[:0], "one byte late": lambda o: o + 1,
              "first missing": lambda o: o[1:], "last missing": lambda o: o[:-1],
              "overlapping": lambda o: np.append(o, o[-1] + 3) if o.size else o}[spoil]
    offsets, indexed = br._index_offsets, br._indexed_records
    taken = []
    monkeypatch.setattr(br, "_index_offsets", lambda *a: change(offsets(*a)))
    monkeypatch.setattr(br, "_indexed_records", lambda *a: taken.append(indexed(*a)) or taken[-1])
    assert br.scan_mcap(closed_bag / "bag.mcap").messages == every
    fast = [t is not None for t in taken]
    assert all(fast) and len(fast) > 5 if spoil in ("none", "first missing", "last missing") else not any(fast)


CRASH = textwrap.dedent("""
    import os, signal, sys, json
    from cnc_analysis.io.bags import BagRecorder, read_bag
    from cnc_ros.cdr import pack_joint_state
    src = read_bag(sys.argv[1])
    rec = BagRecorder(sys.argv[2])
    import cnc_ros.contract as c
    from rosbags.typesys import Stores, get_typestore
    rec.write_string(c.TOPIC_RUN_INFO, 1, json.dumps(src.info))
    for ax in ("x", "y"):
        rec.write_string(c.drive_params_topic(ax), 1, json.dumps({"axis": ax, "machine": "m",
                         "params": src.machine.axis(ax).to_dict(), "cross_coupling": src.cross_coupling}))
    s = src.samples
    n_ck = int(sys.argv[3])
    for k in range(s.n):
        sec, nsec = c.stamp_of(k, src.info["ts_ns"])
        rec.write(c.TOPIC_SETPOINT, k + 2, pack_joint_state(sec, nsec, "", ("x", "y"), s.sp[k, :2], s.sp[k, 2:], ()))
        for ax in ("x", "y"):
            f = s.fb[ax][k]
            rec.write(c.feedback_topic(ax), k + 2, pack_joint_state(sec, nsec, "", (ax, ax + "_load"), f[:2], (f[2], f[2]), f[3:]))
        if k + 1 == n_ck:
            rec.checkpoint()
        if k + 1 == n_ck + 25:
            os.kill(os.getpid(), signal.SIGKILL)  # as kill -9: no close, no flush
""")


def test_a_recorder_killed_with_sigkill_leaves_a_bag_that_is_analysed(closed_bag, batch_run, tmp_path, capsys):
    from cnc_analysis.cli.offline import analyze_main
    from cnc_analysis.io.bags import read_bag

    r, _ = batch_run
    bag = tmp_path / "killed"
    p = subprocess.run([sys.executable, "-c", CRASH, str(closed_bag), str(bag), "200"], timeout=120)
    assert p.returncode == -signal.SIGKILL
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["message_count"] == 3 + 3 * 200  # as of the last checkpoint
    b = read_bag(bag)
    assert b.recovered and "not closed" in b.recovered
    n = b.samples.complete_prefix()
    assert n >= 200  # everything up to the checkpoint survived
    np.testing.assert_array_equal(b.samples.fb["x"][:n, 0], r.x.enc_m[:n])
    out = tmp_path / "analysed"
    assert analyze_main([str(bag), "--out", str(out), "--no-plots"]) == 0
    text = capsys.readouterr().out
    assert "recovered its complete prefix" in text
    s = json.loads((out / "summary.json").read_text())
    assert s["interrupted"] is True and s["graph"]["complete_samples"] == n


@pytest.mark.parametrize("content", [b"", b"\x89MCAP0\r\n", bytes(range(256)) * 40, b"\x89MCAP0\r\n" + os.urandom(3000)])
@pytest.mark.parametrize("tool", ["cnc-analyze", "replay"])
def test_empty_or_random_mcap_gives_one_line(tmp_path, content, tool, capsys):
    from cliutil import assert_one_line, runner

    if tool == "replay":
        from cnc_bringup.replay import main
    else:
        from cnc_analysis.cli.offline import analyze_main as main
    bag = tmp_path / "bag"
    bag.mkdir()
    (bag / "bag.mcap").write_bytes(content)
    assert_one_line(runner(capsys)(main, bag, *(["--out", tmp_path / "o"] if tool == "replay" else [])), str(bag))
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("tool", ["cnc_analysis.cli.offline", "replay"])
def test_an_empty_mcap_gives_one_line_from_the_command_s_own_process(tmp_path, tool):
    bag = tmp_path / "bag"
    bag.mkdir()
    (bag / "bag.mcap").write_bytes(b"")
    if tool == "replay":
        cmd = [sys.executable, "-m", "cnc_bringup.replay", str(bag), "--out", str(tmp_path / "o")]
    else:
        cmd = [sys.executable, "-c", "import sys; from cnc_analysis.cli.offline import analyze_main; sys.exit(analyze_main(sys.argv[1:]))",
               str(bag)]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=60)
    assert r.returncode == 2, r.stderr
    assert "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert str(bag) in r.stderr
    assert not (tmp_path / "o").exists()


def test_kill_9_of_the_analysis_node_keeps_the_recording(tmp_path):
    """The issue's reproduction: cnc-sim's analysis node killed with SIGKILL
    in the middle of the paper circle. The runner names the failed node, the
    bag's metadata.yaml describes what is on disk, and cnc-analyze reads the
    complete prefix of the recording."""
    from cnc_analysis.cli.offline import analyze_bag
    from rosutil import processes_mentioning, ros_env, sim_command, started, wait_until_recorded

    out = tmp_path / "run"
    meta = out / "bag" / "metadata.yaml"
    with started(sim_command(out), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ros_env()) as p:
        count = wait_until_recorded(p, out / "bag", 3000)
        assert count > 3000, "the run did not record enough before the kill"
        analysis = [ln for ln in processes_mentioning(str(out)) if "__node:=analysis" in ln]
        assert len(analysis) == 1
        os.kill(int(analysis[0].split(":", 1)[0]), signal.SIGKILL)
        _so, se = p.communicate(timeout=60)
    assert p.returncode == 1 and "node analysis failed" in se
    m = yaml.safe_load(meta.read_text())["rosbag2_bagfile_information"]
    run = analyze_bag(out)
    assert run.bag.recovered and "not closed" in run.bag.recovered
    assert sum(run.bag.counts.values()) >= m["message_count"] > 3000  # metadata never claims more than the file has
    assert run.n_complete > 500 and run.summary.interrupted is True
    assert processes_mentioning(str(out)) == []


def test_cnc_batch_bag_reads_back_as_the_batch_summary(tmp_path):
    """``cnc-batch --bag``: cnc-analyze of the bag gives the batch run's own
    summary figure for figure (the graph's entries aside)."""
    from cnc_analysis.cli.batch import batch_main
    from cnc_analysis.cli.offline import analyze_bag

    out = tmp_path / "b"
    assert batch_main(["--machine", "mismatched", "--diameter", "10", "--feed", "3000", "--ts-rule", "fixed",
                       "--ts", "1", "--settle", "0.05", "--out", str(out), "--no-plots", "--bag"]) == 0
    want = json.loads((out / "summary.json").read_text())
    got = analyze_bag(out / "bag").summary.to_dict()
    for key in ("program", "axes", "contour_error", "circle"):
        assert got[key] == want[key], key
    assert got["graph"]["complete_samples"] == want["sampling"]["n_samples"]
