"""The bag's metadata as rosbag2 writes it: each topic's offered QoS profiles
(what ``ros2 bag play`` offers again) and the real ROS distribution."""

import os
from importlib import metadata

import pytest
import yaml

pytestmark = [pytest.mark.graph, pytest.mark.ros, pytest.mark.timeout(180)]

# rmw's enum values, as version 8 metadata stores them (rmw/types.h)
RELIABLE, TRANSIENT_LOCAL, VOLATILE = 1, 1, 2


@pytest.fixture(scope="module")
def bag(small_run):
    return small_run / "bag"


@pytest.fixture(scope="module")
def info(bag):
    return yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]


def offers(info) -> dict:
    """topic -> list of offered profiles, parsed from the YAML string."""
    out = {}
    for t in info["topics_with_message_count"]:
        text = t["topic_metadata"]["offered_qos_profiles"]
        assert isinstance(text, str), "version 8 keeps the profile list as one YAML string"
        out[t["topic_metadata"]["name"]] = yaml.safe_load(text)
    return out


def test_every_topic_records_its_publishers_offers(info):
    from cnc_ros import contract as c

    assert info["version"] == 8
    got = offers(info)
    # the contract's profiles, as each publisher was built with them
    want = {
        "/cnc/setpoint": c.data_qos(), "/cnc/x/feedback": c.data_qos(), "/cnc/y/feedback": c.data_qos(),
        "/cnc/contour_error": c.data_qos(), "/cnc/run_info": c.latched_qos(), "/cnc/x/drive_params": c.latched_qos(),
        "/cnc/program_end": c.latched_qos(), "/cnc/summary": c.latched_qos(),
    }
    for topic, q in want.items():
        assert got[topic], f"{topic}: no offered profile recorded"
        for p in got[topic]:
            assert (p["reliability"], p["durability"]) == (int(q.reliability), int(q.durability)), topic
            assert set(p) == {"history", "depth", "reliability", "durability", "deadline", "lifespan", "liveliness",
                              "liveliness_lease_duration", "avoid_ros_namespace_conventions"}
            assert set(p["deadline"]) == {"sec", "nsec"}
    assert all(p["durability"] == VOLATILE for p in got["/clock"])
    # both drives publish /diagnostics (1 Hz): when one arrived, its publisher's offer is recorded
    n_diag = next(t["message_count"] for t in info["topics_with_message_count"]
                  if t["topic_metadata"]["name"] == "/diagnostics")
    assert (1 if n_diag else 0) <= len(got["/diagnostics"]) <= 2


def test_rosbags_reads_the_profiles_back(bag):
    from rosbags.highlevel import AnyReader
    from rosbags.interfaces import QosDurability, QosReliability

    with AnyReader([bag]) as r:
        (sp,) = next(c for c in r.connections if c.topic == "/cnc/setpoint").ext.offered_qos_profiles
        (fb,) = next(c for c in r.connections if c.topic == "/cnc/x/feedback").ext.offered_qos_profiles
    assert sp.reliability == QosReliability.RELIABLE and sp.durability == QosDurability.TRANSIENT_LOCAL
    assert fb.reliability == QosReliability.RELIABLE and fb.durability == QosDurability.TRANSIENT_LOCAL


def test_lockstep_log_time_is_the_sample_time(bag):
    """In lockstep the bag's clock is the machine's: a sample message is
    logged at k Ts (its stamp), every other one at the latest sample time."""
    import json

    from rosbags.highlevel import AnyReader

    with AnyReader([bag]) as r:
        info = None
        last_sample_ns = 0
        for conn, t_log, raw in r.messages(connections=r.connections):
            msg = r.deserialize(raw, conn.msgtype)
            if conn.topic == "/cnc/run_info":
                info = json.loads(msg.data)
                assert t_log == 0
            if hasattr(msg, "header"):
                stamp = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
                if conn.topic != "/diagnostics":
                    assert t_log == stamp and stamp % info["ts_ns"] == 0, conn.topic
                    last_sample_ns = max(last_sample_ns, stamp)
            if conn.topic == "/cnc/summary":  # written once every sample is in
                assert t_log == (info["n_samples"] - 1) * info["ts_ns"]
            elif conn.topic == "/cnc/program_end":  # on its own reader: may overtake the last samples
                assert t_log <= (info["n_samples"] - 1) * info["ts_ns"]
        assert last_sample_ns == (info["n_samples"] - 1) * info["ts_ns"]
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["starting_time"]["nanoseconds_since_epoch"] == 0
    assert meta["duration"]["nanoseconds"] == (info["n_samples"] - 1) * info["ts_ns"]


def test_mcap_channels_carry_the_same_profiles(bag, info):
    from mcap.reader import make_reader

    with open(next(bag.glob("*.mcap")), "rb") as f:
        summary = make_reader(f).get_summary()
    channels = {ch.topic: ch.metadata["offered_qos_profiles"] for ch in summary.channels.values()}
    for t in info["topics_with_message_count"]:
        md = t["topic_metadata"]
        assert channels[md["name"]] == md["offered_qos_profiles"]


def test_ros_distro_is_the_real_one(bag, info):
    from mcap.reader import make_reader

    major = int(metadata.version("ros-rclpy").split(".")[0])
    want = os.environ.get("ROS_DISTRO") or {7: "jazzy", 9: "kilted"}[major]
    assert info["ros_distro"] == want
    with open(next(bag.glob("*.mcap")), "rb") as f:
        (rec,) = [m for m in make_reader(f).iter_metadata() if m.name == "rosbag2"]
    assert yaml.safe_load(rec.metadata["serialized_metadata"])["ros_distro"] == want
