"""cnc-sim as separate processes: the bag it leaves, the ros2 run layout,
refusals before start, and Ctrl-C."""

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import yaml

from batchref import batch_of
from rosutil import processes_mentioning, ros_env, started

pytestmark = [pytest.mark.graph, pytest.mark.ros, pytest.mark.timeout(240)]

SMALL = ["--diameter", "10", "--feed", "3000", "--ts-rule", "fixed", "--ts", "1", "--settle", "0.05"]
DOMAIN = str(int(os.environ["ROS_DOMAIN_ID"]))


def cnc_sim_here(capsys, *args):
    """cnc-sim's main in this process (a refusal starts nothing): a ``cliutil.Ran``."""
    from cliutil import runner
    from cnc_bringup.runner import main

    return runner(capsys)(main, "--progress", "off", "--domain-id", DOMAIN, *args)


def cnc_sim(*args, timeout=180):
    return subprocess.run([sys.executable, "-m", "cnc_bringup.runner", "--progress", "off", "--domain-id", DOMAIN, *args],
                          capture_output=True, text=True, timeout=timeout, env=ros_env())


def test_runner_prints_the_summary_table(small_run):
    out = small_run  # the session's run of SMALL_RUN (tests/conftest.py): the mismatched machine, SMALL
    stdout = (out.parent / "cnc-sim.stdout").read_text()
    assert "circle test (ISO 230-4)" in stdout and "K_s servo gain" in stdout
    s = json.loads((out / "summary.json").read_text())
    assert s["gaps"] == 0 and s["interrupted"] is False
    assert processes_mentioning(str(out)) == []  # every node is gone


def test_run_info_bag_and_summary_carry_the_same_run_spec(small_run):
    from cnc_analysis.io.bags import read_bag
    from cnc_interp.runspec import RunSpec

    out = small_run
    written = json.loads((out / "run_info.json").read_text())
    bag = read_bag(out / "bag")
    summary = json.loads((out / "summary.json").read_text())
    assert written == bag.info == summary["run_spec"]
    spec = RunSpec.from_dict(written)
    assert spec == bag.spec and spec.to_dict() == written
    # the options as given on the command line (SMALL), in SI units
    o = spec.options
    assert (o.ts_rule, o.ts_s, o.settle_s) == ("fixed", 1e-3, 0.05)
    assert spec.program_source == spec.program_source.circle(10.0, 3000.0, ccw=True)
    assert spec.interpolator.ts_ns == 1_000_000 and spec.mode == "lockstep"


def test_bag_holds_every_sample_once(small_run):
    from rosbags.highlevel import AnyReader

    out = small_run
    info = json.loads((out / "run_info.json").read_text())
    n, ts = info["n_samples"], info["ts_ns"]
    ks = {"/cnc/setpoint": [], "/cnc/x/feedback": [], "/cnc/y/feedback": []}
    with AnyReader([out / "bag"]) as reader:
        for conn, _t, raw in reader.messages(connections=[c for c in reader.connections if c.topic in ks]):
            m = reader.deserialize(raw, conn.msgtype)
            ks[conn.topic].append((m.header.stamp.sec * 10**9 + m.header.stamp.nanosec) // ts)
        topics = {c.topic for c in reader.connections}
    assert {"/cnc/run_info", "/cnc/contour_error", "/diagnostics", "/cnc/summary", "/clock"} <= topics
    for topic, k in ks.items():
        assert sorted(k) == list(range(n)), topic  # exactly N, no gap, no duplicate


def test_bag_opens_with_mcap_reader_and_metadata_is_rosbag2(small_run):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    out = small_run
    info = json.loads((out / "run_info.json").read_text())
    meta = yaml.safe_load((out / "bag" / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["version"] in (8, 9)
    assert meta["storage_identifier"] == "mcap"
    mcaps = list((out / "bag").glob("*.mcap"))
    assert [p.name for p in mcaps] == meta["relative_file_paths"]
    counts = {}
    with open(mcaps[0], "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _schema, channel, _message, ros_msg in reader.iter_decoded_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            if channel.topic == "/cnc/x/feedback" and counts[channel.topic] == 1:
                assert list(ros_msg.name) == ["x", "x_load"]
    declared = {t["topic_metadata"]["name"]: t["message_count"] for t in meta["topics_with_message_count"]}
    assert {k: v for k, v in declared.items() if v} == counts
    assert meta["message_count"] == sum(counts.values())
    assert counts["/cnc/setpoint"] == info["n_samples"]


def test_offline_summary_of_the_bag_equals_the_live_one(small_run):
    from cnc_analysis.io.bags import result_from_bag
    from cnc_analysis.metrics.summary import summarize

    out = small_run
    live = json.loads((out / "summary.json").read_text())
    result, bag = result_from_bag(out / "bag")
    offline = summarize(result).to_dict()
    assert offline["contour_error"] == pytest.approx(live["contour_error"])
    assert offline["circle"]["ellipse_amplitude_m"] == pytest.approx(live["circle"]["ellipse_amplitude_m"])


def test_refuses_existing_output_directory(tmp_path, capsys):
    out = tmp_path / "taken"
    out.mkdir()
    (out / "keep.txt").write_text("recorded before")
    r = cnc_sim_here(capsys, "--out", str(out), *SMALL)
    assert r.returncode == 2
    assert "already exists" in r.stderr and str(out) in r.stderr
    assert [p.name for p in out.iterdir()] == ["keep.txt"]


@pytest.mark.parametrize("bad,needle", [
    (["--feed", "-5"], "feed"),
    (["--machine", "nonesuch"], "nonesuch"),
    (["--ts-rule", "fixed"], "ts_s"),
    (["--kpy-ratio", "0"], "kpy-ratio"),
    (["--ts-rule", "fixed", "--ts", "30"], "X axis unstable at Ts = 30.000 ms: K_s*Ts = 3.14"),
    (["--kcc", "-1"], "kcc"),
])
def test_bad_input_refused_before_start(tmp_path, bad, needle, capsys):
    r = cnc_sim_here(capsys, "--out", str(tmp_path / "r"), *bad)
    assert r.returncode == 2 and needle in r.stderr and "error" in r.stderr
    assert not (tmp_path / "r").exists()


def test_bad_machine_file_refused_before_start(tmp_path, capsys):
    bad = tmp_path / "bad_machine.yaml"
    from cnc_analysis.model.machine import preset_path

    doc = yaml.safe_load(preset_path("paper").read_text())
    doc["/**"]["ros__parameters"]["y"] = dict(doc["/**"]["ros__parameters"]["x"], umax_v=-1.0)
    bad.write_text(yaml.safe_dump(doc))
    # the runner validates the file itself first ...
    r = cnc_sim_here(capsys, "--out", str(tmp_path / "r"), "--machine", str(bad), *SMALL)
    assert r.returncode == 2 and "umax_v" in r.stderr


@pytest.mark.parametrize("servo_process", ["per-node", "one"])
def test_a_failing_node_is_named_and_ends_the_run(tmp_path, servo_process):
    # per-node: the y drive's process is killed; one: the servo process, which holds it
    out = tmp_path / "killed"
    cmd = [sys.executable, "-m", "cnc_bringup.runner", "--progress", "off", "--domain-id", DOMAIN, "--out", str(out),
           "--no-plots", "--mode", "realtime", "--ts-rule", "fixed", "--ts", "1", "--diameter", "200",
           "--servo-process", servo_process]
    with started(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ros_env()) as p:
        t_end = time.monotonic() + 60
        victim = []
        while time.monotonic() < t_end and not victim:
            victim = [ln for ln in processes_mentioning(str(out)) if "__node:=y_drive" in ln]
            time.sleep(0.2)
        assert victim, "the y drive never started"
        time.sleep(2.0)
        os.kill(int(victim[0].split(":")[0]), signal.SIGKILL)
        _, err = p.communicate(timeout=60)
    assert p.returncode == 1
    if servo_process == "one":
        assert "the servo process (interpolator, x_drive, y_drive) failed (exit code -9)" in err
    else:
        assert "node y_drive failed" in err
    assert processes_mentioning(str(out)) == []


def test_ctrl_c_stops_every_node_and_keeps_the_bag(tmp_path):
    from cnc_analysis.io.bags import read_bag

    out = tmp_path / "interrupted"
    cmd = [sys.executable, "-m", "cnc_bringup.runner", "--progress", "off", "--domain-id", DOMAIN, "--out", str(out),
           "--no-plots", "--mode", "realtime", "--ts-rule", "fixed", "--ts", "1", "--diameter", "200"]
    with started(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ros_env()) as p:
        t_end = time.monotonic() + 60
        mcap = out / "bag" / "bag.mcap"
        while time.monotonic() < t_end and not (mcap.exists() and mcap.stat().st_size > 200_000):
            time.sleep(0.2)
        assert mcap.exists(), "the run never started recording"
        os.kill(p.pid, signal.SIGINT)
        _, err = p.communicate(timeout=60)
        assert p.returncode == 130, err
    assert processes_mentioning(str(out)) == []
    bag = read_bag(out / "bag")
    n = bag.samples.complete_prefix()
    assert 100 < n < bag.samples.n
    # every sample recorded so far is there: setpoints are contiguous from 0
    have_sp = (bag.samples.have & 1).astype(bool)
    s = json.loads((out / "summary.json").read_text())
    missing = np.flatnonzero(~have_sp[: have_sp.sum()])
    assert missing.size == 0, (f"setpoints missing from the bag: {missing[:20].tolist()} of {have_sp.sum()} recorded "
                               f"(bag {bag.recovered or 'closed'}; summary graph {s.get('graph')})")
    assert s["interrupted"] is True and s["received"] == n


def test_bad_gcode_refused_naming_file_line_and_word(tmp_path, capsys):
    prog = tmp_path / "bad.ngc"
    prog.write_text("G21 G90\nG1 X10 Y0 F1000\nG2 X20 Y2 I5 J0\nM2\n")  # 0.39 mm off: LinuxCNC refuses it
    r = cnc_sim_here(capsys, "--out", str(tmp_path / "r"), "--program", str(prog))
    assert r.returncode == 2
    assert f"{prog}:3:" in r.stderr and "'X20'" in r.stderr
    assert not (tmp_path / "r").exists()


def test_dxf_program_through_cnc_sim_as_cnc_batch_cuts_it(tmp_path):
    """cnc-sim passes the DXF flags to the interpolator node (-p dxf_*): the
    graph's run_info carries the same G-code that cnc-gcode writes."""
    import ezdxf

    from cnc_interp.drawing.options import gcode_main

    doc = ezdxf.new("R2010")
    doc.units = ezdxf.units.MM
    doc.modelspace().add_lwpolyline([(0, 0), (12, 0), (12, 8), (0, 8)], close=True, dxfattribs={"layer": "CUT"})
    doc.modelspace().add_circle((20, 4), 2, dxfattribs={"layer": "NOTES"})
    dxf = tmp_path / "part.dxf"
    doc.saveas(dxf)
    flags = ["--layers", "CUT", "--kerf", "0.3", "--lead-in", "1", "--lead", "arc", "--direction", "cw"]
    out = tmp_path / "r"
    r = cnc_sim("--out", str(out), "--no-plots", "--program", str(dxf), "--feed", "3000", "--ts-rule", "fixed", "--ts", "1",
                "--settle", "0.05", *flags)
    assert r.returncode == 0, r.stderr[-3000:]
    info = json.loads((out / "run_info.json").read_text())
    ngc = tmp_path / "part.ngc"
    assert gcode_main([str(dxf), "--feed", "3000", "--out", str(ngc), *flags]) == 0
    assert info["program"]["kind"] == "dxf" and info["program"]["text"] == ngc.read_text()
    s = json.loads((out / "summary.json").read_text())
    assert s["gaps"] == 0 and s["sampling"]["n_samples"] == info["n_samples"]


def test_planner_options_travel_to_the_graph(tmp_path):
    """--planner and its options reach the interpolator node (the run_info
    in the bag names them) and the graph's run equals the batch's."""
    out = tmp_path / "planned"
    r = cnc_sim("--out", str(out), "--no-plots", "--machine", "linuxcnc", *SMALL, "--planner", "exact-stop",
                "--amax", "1500")
    assert r.returncode == 0, r.stderr[-3000:]
    s = json.loads((out / "summary.json").read_text())
    _, sb = batch_of(out, "linuxcnc")  # the batch run of the spec the graph ran
    assert s["contour_error"]["max_abs_m"] == pytest.approx(sb["contour_error"]["max_abs_m"], rel=1e-9)
    assert s["sampling"]["n_samples"] == sb["sampling"]["n_samples"]
    assert s["sampling"]["planner"]["mode"] == "exact-stop"
    assert s["sampling"]["planner"]["limits"]["amax_m_s2"] == [1.5, 1.5]


@pytest.mark.parametrize("bad, needle", [
    (["--planner", "blend", "--machine", "paper", "--blend-tol", "-1"], "--blend-tol"),
    (["--planner", "blend", "--machine", "paper", "--lookahead", "-3"], "--lookahead"),
    (["--planner", "exact-stop", "--machine", "paper", "--amax", "0"], "--amax"),
    (["--planner", "blend", "--machine", "paper", "--jmax", "1000"], "--jmax 1000 mm/s^3: the jerk filter"),
    (["--planner", "junction-deviation", "--machine", "paper", "--jmax", "1e6"], "junction-deviation has no jerk limit"),
])
def test_bad_planner_options_refused_in_user_units(bad, needle, capsys):
    from cliutil import assert_one_line, runner
    from cnc_analysis.cli.batch import batch_main

    assert_one_line(runner(capsys)(batch_main, *SMALL, *bad), needle)

