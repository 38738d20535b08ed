"""A graph run's bag in the layout of a ROS 2 Jazzy rosbag2 MCAP recording,
read with the mcap reader and with rosbags: every channel's metadata holds
exactly the keys Jazzy's MCAP storage plugin writes, ``topic_type_hash``
equals the hash the ROS graph itself reports for the type (rclpy's endpoint
info, from the type support: independent of rosbags' own hashing), and the
offered QoS carries the contract's real history and depth."""

import json

import pytest
import yaml

from cnc_analysis.io.bags import contract_history
from cnc_ros import contract as c
from rosutil import ros_context

pytestmark = [pytest.mark.graph, pytest.mark.ros, pytest.mark.timeout(240)]

# What ROS 2 Jazzy's rosbag2 (rosbag2_storage_mcap, mcap_storage.cpp) writes, written down:
# the MCAP header's profile; per schema the type name and "ros2msg" (or "ros2idl") with the
# message definition; per channel the topic, message encoding "cdr" and a metadata map with
# the two keys below: the offered QoS profiles (the YAML string of metadata.yaml) and the
# type's hash "RIHS01_<64 hex digits>".
JAZZY_PROFILE = "ros2"
JAZZY_CHANNEL_METADATA_KEYS = {"offered_qos_profiles", "topic_type_hash"}
JAZZY_MESSAGE_ENCODING = "cdr"
JAZZY_SCHEMA_ENCODINGS = {"ros2msg", "ros2idl"}

@pytest.fixture(scope="module")
def run(small_run):
    """The session's small cnc-sim run (tests/conftest.py)."""
    return small_run


def graph_type_hashes(types) -> dict[str, str]:
    """The RIHS01 hash of each message type as the ROS graph reports it for a publisher of it."""
    import importlib

    import rclpy

    out = {}
    with ros_context() as ctx:
        node = rclpy.create_node("type_hash_probe", context=ctx, enable_rosout=False, start_parameter_services=False)
        for i, t in enumerate(sorted(types)):
            pkg, _, name = t.split("/")
            cls = getattr(importlib.import_module(f"{pkg}.msg"), name)
            topic = f"/type_hash_probe_{i}"
            node.create_publisher(cls, topic, 1)
            (info,) = node.get_publishers_info_by_topic(topic)
            out[t] = str(info.topic_type_hash)
        node.destroy_node()
    return out


def test_mcap_channels_carry_jazzy_s_metadata_keys(run):
    from mcap.reader import make_reader

    with open(run / "bag" / "bag.mcap", "rb") as f:
        reader = make_reader(f)
        header = reader.get_header()
        summary = reader.get_summary()
    assert header.profile == JAZZY_PROFILE
    chans = list(summary.channels.values())
    assert {ch.topic for ch in chans} >= {"/cnc/setpoint", "/cnc/x/feedback", "/cnc/run_info"}
    hashes = graph_type_hashes({summary.schemas[ch.schema_id].name for ch in chans})
    for ch in chans:
        sch = summary.schemas[ch.schema_id]
        assert set(ch.metadata) == JAZZY_CHANNEL_METADATA_KEYS, ch.topic
        assert ch.message_encoding == JAZZY_MESSAGE_ENCODING and sch.encoding in JAZZY_SCHEMA_ENCODINGS
        h = ch.metadata["topic_type_hash"]
        assert h.startswith("RIHS01_") and len(h) == 7 + 64
        assert h == hashes[sch.name], ch.topic  # what rclpy's type support says
        yaml.safe_load(ch.metadata["offered_qos_profiles"])


def test_offered_qos_has_the_contract_s_history_and_depth(run):
    meta = yaml.safe_load((run / "bag" / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    window = json.loads((run / "run_info.json").read_text())["window"]
    seen = set()
    for entry in meta["topics_with_message_count"]:
        tm = entry["topic_metadata"]
        rel = tm["name"].lstrip("/") if tm["name"] not in ("/clock", "/diagnostics") else tm["name"]
        want = contract_history(rel, window)
        profiles = yaml.safe_load(tm["offered_qos_profiles"])
        assert tm["type_description_hash"].startswith("RIHS01_")
        for p in profiles:
            if want is None:
                assert (p["history"], p["depth"]) == (3, 0)  # not the contract's publisher: as the graph says
            else:
                assert (p["history"], p["depth"]) == want, tm["name"]
                seen.add(rel)
    assert {c.TOPIC_SETPOINT, c.feedback_topic("x"), c.TOPIC_RUN_INFO} <= seen
    assert contract_history(c.TOPIC_SETPOINT, window) == (1, c.data_depth(window))


def test_rosbags_reads_the_same_hashes_and_qos(run):
    from rosbags.highlevel import AnyReader

    meta = yaml.safe_load((run / "bag" / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    by_topic = {e["topic_metadata"]["name"]: e["topic_metadata"] for e in meta["topics_with_message_count"]}
    with AnyReader([run / "bag"]) as r:
        for conn in r.connections:
            assert conn.digest == by_topic[conn.topic]["type_description_hash"]
            qos = conn.ext.offered_qos_profiles
            if conn.topic == "/cnc/setpoint":
                assert qos and qos[0].depth == c.data_depth(json.loads((run / "run_info.json").read_text())["window"])
