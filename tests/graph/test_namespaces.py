"""A namespace moves a whole machine: two machines in their own namespaces
run at once on one ROS domain, and each gives the samples and figures of its
batch simulation (as a solo graph run does: tests/graph/test_graph_inprocess.py)."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from rosutil import processes_mentioning, ros_env

pytestmark = [pytest.mark.graph, pytest.mark.ros, pytest.mark.timeout(300)]
DOMAIN = str(int(os.environ["ROS_DOMAIN_ID"]))
SMALL = ["--diameter", "8", "--feed", "3000", "--ts-rule", "fixed", "--ts", "1", "--settle", "0.03", "--no-plots"]


def sim(out, *args):
    cmd = [sys.executable, "-m", "cnc_bringup.runner", "--progress", "off", "--domain-id", DOMAIN, "--out", str(out),
           *SMALL, *args]
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ros_env(),
                            start_new_session=True)


def finish(p):
    try:
        so, se = p.communicate(timeout=240)
    finally:
        if p.poll() is None:
            os.killpg(p.pid, 9)
    assert p.returncode == 0, se[-3000:]
    return so


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    base = tmp_path_factory.mktemp("ns")
    both = {"paper": base / "cell1", "mismatched": base / "cell2"}
    procs = [sim(both["paper"], "--machine", "paper", "--namespace", "cell1"),
             sim(both["mismatched"], "--machine", "mismatched", "--namespace", "/cell2")]
    for p in procs:
        finish(p)
    for out in both.values():
        assert processes_mentioning(str(out)) == []
    return both


def test_each_namespaced_machine_equals_its_batch_run(runs):
    from batchref import assert_samples_equal_batch, batch_of
    from cnc_analysis.io.bags import read_bag

    for m, out in runs.items():
        b = read_bag(out / "bag")
        assert b.machine.name == m
        result, want = batch_of(out, m)
        assert_samples_equal_batch(b.samples, result)
        s = json.loads((out / "summary.json").read_text())
        assert s["gaps"] == 0 and s["contour_error"] == want["contour_error"] and s["axes"] == want["axes"]
        assert s["graph"]["received"] == dict.fromkeys(s["graph"]["received"], result.k.size)


def test_the_machines_differ_so_no_sample_crossed_over(runs):
    from cnc_analysis.io.bags import read_bag

    both = runs
    p, m = read_bag(both["paper"] / "bag"), read_bag(both["mismatched"] / "bag")
    # same setpoints, different Y drives: the Y feedback tells the machines apart
    assert np.array_equal(p.samples.sp, m.samples.sp)
    assert not np.array_equal(p.samples.fb["y"][:, 0], m.samples.fb["y"][:, 0])


def test_namespaced_bag_names_and_diagnostics(runs):
    from rosbags.highlevel import AnyReader

    both = runs
    with AnyReader([both["mismatched"] / "bag"]) as r:
        topics = {c.topic for c in r.connections}
        assert {"/cell2/cnc/setpoint", "/cell2/cnc/x/feedback", "/cell2/cnc/y/feedback", "/cell2/cnc/run_info",
                "/cell2/cnc/summary", "/diagnostics"} <= topics
        assert not any(t.startswith("/cnc/") or t.startswith("/cell1/") for t in topics)
        assert "/clock" not in topics  # global and shared by both machines: not recorded in a namespace
        names = set()
        for conn, _, raw in r.messages([c for c in r.connections if c.topic == "/diagnostics"]):
            for st in r.deserialize(raw, conn.msgtype).status:
                vals = {kv.key: kv.value for kv in st.values}
                assert vals["namespace"] == "/cell2"  # the other machine's diagnostics are not recorded
                names.add(st.name)
    assert names and names <= {"x_drive: x axis drive", "y_drive: y axis drive"}  # diagnostic_updater's "node: task"


def test_a_bad_namespace_is_refused_before_start(tmp_path):
    p = sim(tmp_path / "run", "--namespace", "9cell")
    so, se = p.communicate(timeout=60)
    assert p.returncode == 2 and "--namespace" in se and "9cell" in se and "Traceback" not in se
    assert not (tmp_path / "run").exists()
