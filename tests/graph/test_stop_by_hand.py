"""Stopping one node of a hand-started graph (Ctrl-C on one ``ros2 run``):
the others end within a few seconds with the documented exit codes
(docs/ros.md, "Exit codes"), the analysis' summary says what happened, and
an interrupted run counts gaps only among the samples that were sent."""

import contextlib
import json
import os
import signal
import time

import pytest

from byhand import graph, graph_commands, log_of, wait_all
from cnc_interp.runspec import RunSpec
from cnc_ros import contract as c
from rosutil import ros_context

pytestmark = [pytest.mark.graph, pytest.mark.ros, pytest.mark.timeout(300)]

# 40 mm circle at F600 and 0.2 ms: about 63,000 samples, 8 s of lockstep streaming on a fast machine, so that
# the stop lands mid-stream even when the probe matches the analysis' writer late. The run stops at sample
# 500 or so, so the length costs nothing. At F3000 (12,818 samples) the stream took 1.6 s on 2026-12-24 and,
# with SCHED_FIFO runs of another worker beside it, twice ended before the probe had seen one acknowledgement;
# with 6,500 samples a fresh-clone CI once stopped the analysis after the last sample
LONG = ["--diameter", "40", "--feed", "600", "--ts-rule", "fixed", "--ts", "0.2", "--settle", "0.05"]


@contextlib.contextmanager
def _ack_probe(run_id: str):
    """A reader of the analysis' /cnc/analysis/ack, made before the graph starts
    so that it has matched its writer by the first sample and the stop lands
    early in the stream, however fast the machine streams; yields
    ``wait(k_min)``: spin until the analysis has acknowledged sample ``k_min``."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from std_msgs.msg import UInt64

    seen = [-1]
    with ros_context() as ctx:
        node = rclpy.create_node("stop_test_probe", context=ctx, enable_rosout=False, start_parameter_services=False)
        node.create_subscription(UInt64, c.TOPIC_ANALYSIS_ACK,
                                 lambda m: seen.__setitem__(0, max(seen[0], c.ack_sample(m.data, run_id) or -1)),
                                 c.ack_qos())
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)

        def wait(k_min: int, timeout_s: float = 90.0) -> int:
            t_end = time.monotonic() + timeout_s
            while seen[0] < k_min and time.monotonic() < t_end:
                ex.spin_once(timeout_sec=0.01)
            assert seen[0] >= k_min, (f"no acknowledgement of sample {k_min} in {timeout_s:g} s: last seen {seen[0]}, "
                                      f"{node.count_publishers(c.TOPIC_ANALYSIS_ACK)} writer(s) of it matched")
            return seen[0]

        try:
            yield wait
        finally:
            ex.shutdown()
            node.destroy_node()


#: Fast DDS's participant lease (how long the others take to drop a participant that stopped
#: announcing itself, a process killed with -9), 20 s by default, here 2 s: a profile for every
#: participant of the test's graph (FASTRTPS_DEFAULT_PROFILES_FILE for Fast DDS 2, Jazzy; FASTDDS_ for 3, Kilted)
SHORT_LEASE = """<?xml version="1.0" encoding="UTF-8" ?>
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="short_lease" is_default_profile="true">
    <rtps><builtin><discovery_config>
      <leaseDuration><sec>2</sec></leaseDuration>
      <leaseAnnouncement><sec>0</sec><nanosec>500000000</nanosec></leaseAnnouncement>
    </discovery_config></builtin></rtps>
  </participant>
</profiles>
"""


def _stop_one(tmp_path, victim: str, sig=signal.SIGINT, wait_s: float = 30, lease_s: float | None = None):
    out = tmp_path / victim
    cmds = graph_commands(out, LONG)
    info = json.loads((out / "run_info.json").read_text())
    env = None
    if lease_s is not None:
        profile = tmp_path / "short_lease.xml"
        profile.write_text(SHORT_LEASE.replace("<sec>2</sec>", f"<sec>{lease_s:g}</sec>"))
        env = {"FASTRTPS_DEFAULT_PROFILES_FILE": str(profile), "FASTDDS_DEFAULT_PROFILES_FILE": str(profile)}
    with _ack_probe(info["run_id"]) as wait_for_ack, graph(cmds, out, env) as procs:
        wait_for_ack(500)
        os.killpg(procs[victim].pid, sig)
        t0 = time.monotonic()
        codes = wait_all(procs, wait_s)
        took = time.monotonic() - t0
    logs = {n: log_of(out, n)[-1200:] for n in procs}
    assert None not in codes.values(), logs
    summary = json.loads((out / "summary.json").read_text()) if (out / "summary.json").exists() else None
    info["n_samples"] = RunSpec.from_dict(info).interpolator.n_samples  # the whole program's
    return codes, took, summary, info, logs


def _gaps_among_sent(summary) -> tuple[int, int]:
    """``(gaps, sent)``: the summary's gaps, and the highest count of any topic's messages received."""
    g = summary["graph"]
    return summary["gaps"], max(g["received"].values())


def test_stopping_the_interpolator_ends_the_run_at_once(tmp_path):
    codes, took, s, info, logs = _stop_one(tmp_path, "interpolator")
    assert codes == {"interpolator": 0, "analysis": 4, "x_drive": 4, "y_drive": 4}, logs
    # announced on /cnc/program_end: no stall timeout to wait for (timeout_s == 0 below says so); the bound is
    # loose, as the ending waits for the drives' last reports (up to 3 s) and four processes' shutdown
    assert took < 20, took
    assert s["interrupted"] is True
    st = s["stalled"]
    sent = s["graph"]["program_end"]["samples_sent"]
    assert st["node"] == "interpolator" and st["stalled_at_sample"] == sent and st["timeout_s"] == 0.0
    n = info["n_samples"]
    assert 500 < sent < n and s["graph"]["program_end"]["n_samples"] == n
    # every sample sent arrived: no gaps, although n - sent samples were never sent
    assert s["gaps"] == 0 and s["received"] == sent
    assert s["graph"]["received"] == dict.fromkeys(s["graph"]["received"], sent)


def test_stopping_a_drive_ends_the_others_with_a_summary_naming_it(tmp_path):
    codes, took, s, info, logs = _stop_one(tmp_path, "x_drive")
    assert codes == {"interpolator": 4, "analysis": 4, "x_drive": 0, "y_drive": 4}, logs
    assert took < 20, took  # the analysis' stall timeout (5 s) and the shutdown
    assert s["interrupted"] is True and s["stalled"]["node"] == "x_drive"
    gaps, sent = _gaps_among_sent(s)
    n = info["n_samples"]
    window = info["window"]
    # gaps only among what was sent: the x feedback missing behind the setpoints, at most the window's
    # worth and the queued history, never the samples after the stop that were never sent
    assert sent < n and 0 < gaps <= 3 * c.data_depth(window)
    miss = s["graph"]["missing"]
    assert miss[c.TOPIC_SETPOINT] == 0 and miss[c.feedback_topic("x")] == gaps - miss[c.feedback_topic("y")]


def test_stopping_the_analysis_ends_the_others_and_keeps_an_honest_summary(tmp_path):
    codes, took, s, info, logs = _stop_one(tmp_path, "analysis")
    assert codes == {"interpolator": 4, "analysis": 0, "x_drive": 4, "y_drive": 4}, logs
    # a loose bound, as above: the drives' last reports (up to 3 s) and four processes' shutdown, at any load
    assert took < 20, took
    assert s["interrupted"] is True
    gaps, sent = _gaps_among_sent(s)
    assert sent < info["n_samples"]
    assert gaps <= 3 * c.data_depth(info["window"])  # not the samples that were never sent


def test_killing_the_analysis_ends_the_others_once_dds_notices(tmp_path):
    """kill -9: no summary can go out; the drives and the interpolator see the
    analysis' publisher leave the graph (when DDS drops its participant, after
    the participant lease: 20 s by default, 2 s here) and end 2 s later with
    exit code 4."""
    codes, took, s, info, logs = _stop_one(tmp_path, "analysis", signal.SIGKILL, wait_s=60, lease_s=2)
    assert codes == {"interpolator": 4, "analysis": -signal.SIGKILL, "x_drive": 4, "y_drive": 4}, logs
    assert s is None and "the analysis is gone" in logs["x_drive"]
    assert (tmp_path / "analysis" / "bag" / "metadata.yaml").is_file()  # (reading it back: bags/test_bag_crash_recovery.py)
    assert took < 19, took  # the 2 s lease, not the default 20 s (+ 2 s): the profile reached every participant
    print(f"ended {took:.1f} s after kill -9 of the analysis")


def test_gaps_are_counted_among_the_samples_sent():
    from pathlib import Path

    from cnc_analysis.io.bags import graph_extra

    topics = (c.TOPIC_SETPOINT, c.feedback_topic("x"), c.feedback_topic("y"))
    rx = dict(zip(topics, (500, 450, 500)))
    dup = dict.fromkeys(topics, 0)
    whole = graph_extra(1000, 450, rx, dup, 0, None, Path("bag"), True)
    assert whole.gaps == 500 + 550 + 500  # against the whole program: what the issue saw
    sent = graph_extra(1000, 450, rx, dup, 0, None, Path("bag"), True, sent=500)
    assert sent.gaps == 50 and sent.missing == dict(zip(topics, (0, 50, 0)))
    dup[c.feedback_topic("x")] = 5  # a duplicate does not count as received
    assert graph_extra(1000, 450, rx, dup, 0, None, Path("bag"), True, sent=500).gaps == 55
    assert graph_extra(1000, 1000, dict.fromkeys(topics, 1000), dict.fromkeys(topics, 0), 0, None, Path("bag"),
                       False).gaps == 0
