"""A recorded bag plays back into fresh drives as ``ros2 bag play`` plays it,
and they give the recorded feedback.

ros2cli/rosbag2 are not on PyPI, so the player here does with rclpy what
rosbag2's player does: one publisher per played topic, offering the QoS its
recorded publishers offered (rosbag2's ``adapt_offer_to_recorded_offers``:
their reliability and durability, the default history of depth 10), the
messages' CDR bytes published as they are, paced by their log times (in
lockstep the sample time k Ts, so the bag plays at machine speed), after a
start delay for discovery (``ros2 bag play --delay``)."""

import os
import signal
import subprocess
import sys
import time

import pytest

from rosutil import ros_context, ros_env, spin_until, started

pytestmark = [pytest.mark.graph, pytest.mark.ros, pytest.mark.timeout(240)]
DOMAIN = str(int(os.environ["ROS_DOMAIN_ID"]))
SMALL = ["--machine", "mismatched", "--diameter", "6", "--feed", "3000", "--ts-rule", "fixed", "--ts", "2",
         "--settle", "0.05", "--no-plots"]
PLAYED = ("/cnc/run_info", "/cnc/setpoint")


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    out = tmp_path_factory.mktemp("play") / "run"
    r = subprocess.run([sys.executable, "-m", "cnc_bringup.runner", "--progress", "off", "--domain-id", DOMAIN,
                        "--out", str(out), *SMALL], capture_output=True, text=True, timeout=180, env=ros_env())
    assert r.returncode == 0, r.stderr[-3000:]
    return out


def played_qos(offers):
    """rosbag2's offer for playback from the recorded offers."""
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    assert offers and len({(q.reliability, q.durability) for q in offers}) == 1
    return QoSProfile(depth=10, reliability=ReliabilityPolicy(offers[0].reliability.value),
                      durability=DurabilityPolicy(offers[0].durability.value))


def test_played_setpoints_give_fresh_drives_the_recorded_feedback(recorded):
    import rclpy
    from rosbags.highlevel import AnyReader
    from sensor_msgs.msg import JointState
    from std_msgs.msg import String

    from cnc_ros import contract as c
    from cnc_ros.cdr import header_stamp_ns

    with AnyReader([recorded / "bag"]) as r:
        conns = {x.topic: x for x in r.connections}
        play = [(t, x.topic, bytes(raw)) for x, t, raw in r.messages([conns[p] for p in PLAYED])]
        want = {ax: {header_stamp_ns(raw): bytes(raw) for _, _, raw in r.messages([conns[f"/cnc/{ax}/feedback"]])}
                for ax in "xy"}
        qos = {p: played_qos(conns[p].ext.offered_qos_profiles) for p in PLAYED}
    n = len(want["x"])
    assert n == len(want["y"]) == sum(1 for _, t, _ in play if t == "/cnc/setpoint") > 100

    # the bag's messages carry the recorded run's id: the drives take it (docs/ros.md)
    import json

    run_id = json.loads((recorded / "run_info.json").read_text())["run_id"]
    assert run_id
    drives = [[sys.executable, "-m", "cnc_axis_drive.axis_drive_node", "--ros-args", "--params-file",
               str(recorded / "machine.yaml"), "-p", f"axis:={ax}", "-r", f"__node:={ax}_drive",
               "-p", "exit_on_end:=false", "-p", f"{c.PARAM_RUN_ID}:={run_id}"] for ax in "xy"]
    with started(drives[0], env=ros_env()) as px, started(drives[1], env=ros_env()) as py:
        with ros_context() as ctx:
            node = rclpy.create_node("bag_player", context=ctx)
            from cnc_ros.main import make_executor

            ex = make_executor(ctx)
            ex.add_node(node)
            got = {"x": {}, "y": {}}
            for ax in "xy":
                node.create_subscription(JointState, c.feedback_topic(ax),
                                         lambda raw, ax=ax: got[ax].__setitem__(header_stamp_ns(raw), bytes(raw)),
                                         c.data_qos(), raw=True)
            pubs = {"/cnc/run_info": node.create_publisher(String, "/cnc/run_info", qos["/cnc/run_info"]),
                    "/cnc/setpoint": node.create_publisher(JointState, "/cnc/setpoint", qos["/cnc/setpoint"])}
            # --delay: the drives discover the player before the first message
            assert spin_until(ex, lambda: pubs["/cnc/setpoint"].get_subscription_count() == 2
                              and all(node.count_publishers(c.feedback_topic(a)) == 1 for a in "xy"), 60)
            spin_until(ex, lambda: False, 1.0)
            t0, log0 = time.monotonic(), play[0][0]
            for t_log, topic, raw in play:
                due = t0 + (t_log - log0) * 1e-9
                while time.monotonic() < due:
                    ex.spin_once(timeout_sec=max(0.0, min(0.001, due - time.monotonic())))
                pubs[topic].publish(raw)
            span = time.monotonic() - t0
            assert spin_until(ex, lambda: all(len(got[a]) >= n for a in "xy"), 30), {a: len(got[a]) for a in got}
            ex.remove_node(node)
            node.destroy_node()
        for p in (px, py):
            os.killpg(p.pid, signal.SIGINT)
            p.wait(timeout=20)
    assert span >= (play[-1][0] - log0) * 1e-9  # paced by the log times: machine time
    for ax in "xy":
        assert got[ax] == want[ax]  # every feedback message, byte for byte
