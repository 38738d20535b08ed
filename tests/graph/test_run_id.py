"""Two runs on one ROS domain ignore each other (a run id in
every message, checked by every node), and the runner picks a domain with no
other participant on this host."""

import json
import os
import subprocess
import sys

import pytest

from batchref import batch_of
from rosutil import processes_mentioning, ros_env, started

pytestmark = [pytest.mark.graph, pytest.mark.ros, pytest.mark.timeout(300)]

SMALL = ["--diameter", "10", "--feed", "3000", "--ts-rule", "fixed", "--ts", "1", "--settle", "0.05"]


def test_ack_word_carries_the_run_and_the_sample():
    from cnc_ros import contract as c

    a, b = c.new_run_id(), c.new_run_id()
    assert a != b and a.startswith("r") and len(a) == 13
    for k in (0, 1, 255, 10**9, 2**48 - 1):
        assert c.ack_sample(c.ack_word(k, a), a) == k
        assert c.ack_sample(c.ack_word(k, ""), "") == k  # no run id: the plain sample index
    assert c.ack_word(17, "") == 17
    assert c.ack_sample(c.ack_word(17, a), "") is None and c.ack_sample(17, a) is None
    if c.run_tag(a) != c.run_tag(b):
        assert c.ack_sample(c.ack_word(5, a), b) is None
    assert c.of_run({"run_id": a}, a) and not c.of_run({"run_id": a}, b) and not c.of_run({}, a)


def test_free_domain_avoids_a_domain_with_a_participant():
    """A participant is opened on domain d: d shows as busy, and of {d, d'} the
    free one is chosen."""
    import rclpy

    from cnc_bringup.domain import busy_domains, domain_ports, free_domain

    assert domain_ports(0)[0] == 7400 and domain_ports(1)[0] == 7650  # the RTPS port formula
    d = 1 + (os.getpid() * 7) % 100
    other = 1 + (d % 100)
    before = busy_domains([d, other])
    if before:
        pytest.skip(f"domains {before} are in use by someone else right now")
    from rclpy.context import Context

    ctx = Context()
    rclpy.init(context=ctx, domain_id=d)
    try:
        node = rclpy.create_node("probe", context=ctx)
        assert d in busy_domains([d, other])
        assert all(free_domain([d, other]) == other for _ in range(20))
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)


def test_two_runs_on_one_domain_ignore_each_other(tmp_path):
    """The issue's reproduction (--domain-id 7 twice, at once): both runs
    complete without a gap and each gives its batch run's figures."""
    domain = str(int(os.environ["ROS_DOMAIN_ID"]))
    runs = {"a": "paper", "b": "mismatched"}
    procs = {}
    with started([sys.executable, "-m", "cnc_bringup.runner", "--progress", "off", "--no-plots", "--domain-id", domain,
                  "--machine", runs["a"], *SMALL, "--out", str(tmp_path / "a")],
                 stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ros_env()) as pa, \
         started([sys.executable, "-m", "cnc_bringup.runner", "--progress", "off", "--no-plots", "--domain-id", domain,
                  "--machine", runs["b"], *SMALL, "--out", str(tmp_path / "b")],
                 stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ros_env()) as pb:
        for name, p in (("a", pa), ("b", pb)):
            _so, se = p.communicate(timeout=240)
            procs[name] = (p.returncode, se)
    logs = ""
    for name, machine in runs.items():
        rc, se = procs[name]
        assert rc == 0, se[-3000:]
        out = tmp_path / name
        s = json.loads((out / "summary.json").read_text())
        assert s["gaps"] == 0 and s["interrupted"] is False
        info = json.loads((out / "run_info.json").read_text())
        assert s["graph"]["run_id"] == info["run_id"]
        _, want = batch_of(out, machine)  # the batch run of this run's spec on the preset
        assert want["machine"]["name"] == s["machine"]["name"] == machine
        assert s["contour_error"] == want["contour_error"] and s["axes"] == want["axes"]
        text = "".join(p.read_text(errors="replace") for p in (out / "logs").glob("*.log"))
        assert "arrived after" not in text
        logs += text
        assert processes_mentioning(str(out)) == []
    assert "of another run" in logs  # the runs did overlap and saw each other's messages
