"""The analysis' CDR fast path against rclpy's and rosbags' serialisers."""

import pytest

rclpy = pytest.importorskip("rclpy")

from rclpy.serialization import deserialize_message, serialize_message  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

from cnc_ros.cdr import pack_vector3_stamped, parse_joint_state  # noqa: E402

pytestmark = [pytest.mark.ros]


@pytest.mark.parametrize("names,frame", [(["x", "y"], ""), (["x", "x_load"], "base"), (["axis_with_long_name"], "odd7")])
def test_joint_state_parse_equals_rclpy(names, frame):
    m = JointState()
    m.header.stamp.sec, m.header.stamp.nanosec = 12, 376_991_000
    m.header.frame_id = frame
    m.name = names
    m.position = [0.022 * (i + 1) for i in range(len(names))]
    m.velocity = [-0.0333 * (i + 1) for i in range(len(names))]
    m.effort = [1.5 * i for i in range(len(names))] if len(names) > 1 else []
    sec, nsec, pos, vel, eff = parse_joint_state(serialize_message(m))
    back = deserialize_message(serialize_message(m), JointState)
    assert (sec, nsec) == (12, 376_991_000)
    assert list(pos) == list(back.position) and list(vel) == list(back.velocity) and list(eff) == list(back.effort)


def test_vector3_stamped_bytes_equal_rosbags():
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_JAZZY)
    t = ts.types
    msg = t["geometry_msgs/msg/Vector3Stamped"](
        header=t["std_msgs/msg/Header"](stamp=t["builtin_interfaces/msg/Time"](sec=3, nanosec=999), frame_id=""),
        vector=t["geometry_msgs/msg/Vector3"](x=1.5e-6, y=-3.2e-4, z=0.0),
    )
    ref = bytes(ts.serialize_cdr(msg, "geometry_msgs/msg/Vector3Stamped"))
    assert pack_vector3_stamped(3, 999, 1.5e-6, -3.2e-4, 0.0) == ref


def test_clock_and_uint64_bytes_equal_rclpy_and_rosbags():
    """/clock (interpolator) and the acknowledgement (analysis) go out as these bytes."""
    from rosbags.typesys import Stores, get_typestore
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import UInt64

    from cnc_ros.cdr import pack_clock, pack_uint64

    t = get_typestore(Stores.ROS2_JAZZY)
    for sec, nsec in [(0, 0), (12, 376_991_000), (2**31 - 1, 999_999_999)]:
        m = Clock()
        m.clock.sec, m.clock.nanosec = sec, nsec
        assert pack_clock(sec, nsec) == bytes(serialize_message(m))
        assert deserialize_message(pack_clock(sec, nsec), Clock) == m
        ref = t.serialize_cdr(t.types["rosgraph_msgs/msg/Clock"](
            clock=t.types["builtin_interfaces/msg/Time"](sec=sec, nanosec=nsec)), "rosgraph_msgs/msg/Clock")
        assert pack_clock(sec, nsec) == bytes(ref)
    for v in [0, 1, 2**40 + 5, 2**64 - 1]:
        assert pack_uint64(v) == bytes(serialize_message(UInt64(data=v)))
        assert deserialize_message(pack_uint64(v), UInt64).data == v
        ref = t.serialize_cdr(t.types["std_msgs/msg/UInt64"](data=v), "std_msgs/msg/UInt64")
        assert pack_uint64(v) == bytes(ref)


def test_not_cdr_is_refused():
    with pytest.raises(ValueError, match="CDR"):
        parse_joint_state(b"\x00\x00\x00\x00" + bytes(40))


# ---------------------------------------------------------------- encoders
import numpy as np  # noqa: E402

from cnc_ros.cdr import (  # noqa: E402
    JointStateEncoder,
    Vector3StampedEncoder,
    joint_state_layout,
    parse_joint_states,
)

SHAPES = [
    # names, frame_id, (n_pos, n_vel, n_eff): the graph's two (setpoint, feedback), odd string lengths for the padding
    (["x", "y"], "", (2, 2, 0)),
    (["x", "x_load"], "", (2, 2, 2)),
    (["y", "y_load"], "run-20261216-070000-abcd", (2, 2, 2)),
    (["a"], "f", (1, 0, 3)),
    (["joint_1", "j2", "j3"], "odd7xyz", (3, 3, 0)),
    ([], "", (0, 0, 0)),
]


def _joint_state(names, frame, counts, k):
    m = JointState()
    m.header.stamp.sec, m.header.stamp.nanosec = divmod(k * 376_991, 1_000_000_000)
    m.header.frame_id = frame
    m.name = list(names)
    m.position = [0.022 * (i + 1) + k * 1e-7 for i in range(counts[0])]
    m.velocity = [-0.0333 * (i + 1) for i in range(counts[1])]
    m.effort = [1.5 * i - 0.25 for i in range(counts[2])]
    return m


@pytest.mark.parametrize("names,frame,counts", SHAPES)
def test_joint_state_encoder_bytes_equal_rclpy(names, frame, counts):
    enc = JointStateEncoder(names, *counts, frame_id=frame)
    for k in (0, 1, 2653, 10**7):
        m = _joint_state(names, frame, counts, k)
        ref = bytes(serialize_message(m))
        got = enc.pack(m.header.stamp.sec, m.header.stamp.nanosec, list(m.position), list(m.velocity), list(m.effort))
        # every byte but the alignment padding (Fast-CDR leaves it as its buffer had it); rclpy's buffer may be
        # longer than the message (the bytes past it are not part of it: its decoder stops where ours ends)
        assert len(ref) >= len(got)
        assert [b for i, b in enumerate(got) if i not in enc.padding] == \
            [b for i, b in enumerate(ref[: len(got)]) if i not in enc.padding]
        assert all(got[i] == 0 for i in enc.padding)
        assert deserialize_message(got, JointState) == m
        assert enc.layout == joint_state_layout(ref) and enc.layout.size == len(got)
        if hasattr(enc, "pack2"):
            e = list(m.effort) or [0.0, 0.0]
            assert enc.pack2(m.header.stamp.sec, m.header.stamp.nanosec, *m.position, *m.velocity, *e) == got


@pytest.mark.parametrize("names,frame,counts", SHAPES)
def test_joint_state_encoder_bytes_equal_rosbags(names, frame, counts):
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_JAZZY)
    t = ts.types
    msg = t["sensor_msgs/msg/JointState"](
        header=t["std_msgs/msg/Header"](stamp=t["builtin_interfaces/msg/Time"](sec=7, nanosec=123_456_789),
                                        frame_id=frame),
        name=list(names), position=np.array([1e-3, -2e-3, 4e-3][: counts[0]]),
        velocity=np.array([0.5, 0.25, -1.0][: counts[1]]), effort=np.array([3.0, -10.0, 0.5][: counts[2]]),
    )
    ref = bytes(ts.serialize_cdr(msg, "sensor_msgs/msg/JointState"))
    enc = JointStateEncoder(names, *counts, frame_id=frame)
    assert enc.pack(7, 123_456_789, msg.position, msg.velocity, msg.effort) == ref


@pytest.mark.parametrize("names,frame,counts", SHAPES)
def test_joint_state_encoder_unpack_reads_its_shape_and_only_it(names, frame, counts):
    """The drives' fast read of a setpoint: the stamp and doubles that rclpy
    decodes from the bytes, and None (the generic reader's turn) for a message
    of any other size, frame_id, names or array lengths."""
    enc = JointStateEncoder(names, *counts, frame_id=frame)
    for k in (0, 1, 2653, 10**7):
        m = _joint_state(names, frame, counts, k)
        buf = enc.pack(m.header.stamp.sec, m.header.stamp.nanosec, list(m.position), list(m.velocity),
                       list(m.effort))
        back = deserialize_message(buf, JointState)
        assert enc.unpack(buf) == (back.header.stamp.sec, back.header.stamp.nanosec, *back.position,
                                   *back.velocity, *back.effort)
    for other_names, other_frame, other_counts in SHAPES:
        if (other_names, other_frame, other_counts) == (names, frame, counts):
            continue
        m = _joint_state(other_names, other_frame, other_counts, 5)
        assert enc.unpack(bytes(serialize_message(m))) is None
    m = _joint_state(names, frame + "z", counts, 5)  # another run's frame_id
    assert enc.unpack(bytes(serialize_message(m))) is None


def test_joint_state_encoder_refuses_wrong_lengths():
    with pytest.raises(ValueError, match="2 values got 3"):
        JointStateEncoder(["x", "y"], 2, 2, 0).pack(0, 0, [1.0, 2.0, 3.0], [0.0, 0.0])


def test_parse_joint_states_of_one_shape():
    names, frame, counts = SHAPES[0]
    enc = JointStateEncoder(names, *counts, frame_id=frame)
    bufs = [enc.pack2(*divmod(k * 376_991, 10**9), k * 1e-6, -k * 1e-6, 0.03, -0.01) for k in range(64)]
    blk = parse_joint_states(bufs)
    assert list(blk.stamp_ns) == [k * 376_991 for k in range(64)]
    assert np.array_equal(blk.position, [[k * 1e-6, -k * 1e-6] for k in range(64)])
    assert np.array_equal(blk.velocity, [[0.03, -0.01]] * 64) and blk.effort.shape == (64, 0)


def test_parse_joint_states_equals_rclpy_per_message():
    # a block of the graph's feedback, with one odd message (another frame_id) and one of other lengths in it
    names, frame, counts = SHAPES[1]
    msgs = [_joint_state(names, frame, counts, k) for k in range(40)]
    msgs[7] = _joint_state(names, "other", counts, 7)
    msgs[21] = _joint_state(["x"], "", (1, 1, 1), 21)
    bufs = [bytes(serialize_message(m)) for m in msgs]  # rclpy's: garbage in the padding, a longer buffer
    enc = JointStateEncoder(names, *counts, frame_id=frame)
    for i in (3, 30, 31):  # and a few of our own bytes among them
        m = msgs[i]
        bufs[i] = enc.pack(m.header.stamp.sec, m.header.stamp.nanosec, m.position, m.velocity, m.effort)
    blk = parse_joint_states(bufs)
    assert blk.position.shape == (40, 2)
    for i, b in enumerate(bufs):
        back = deserialize_message(b, JointState)
        assert blk.stamp_ns[i] == back.header.stamp.sec * 10**9 + back.header.stamp.nanosec
        for col, ref in ((blk.position, back.position), (blk.velocity, back.velocity), (blk.effort, back.effort)):
            n = len(ref)
            assert list(col[i, :n]) == list(ref)
            assert np.all(np.isnan(col[i, n:]))


def test_vector3_stamped_many_equal_rclpy():
    from geometry_msgs.msg import Vector3Stamped

    rng = np.random.default_rng(1)
    xyz = rng.normal(size=(17, 3)) * 1e-5
    xyz[3, 0] = np.nan  # the contour error on a rapid
    stamps = np.arange(17, dtype=np.int64) * 376_991 + 999_999_000
    for frame in ("", "run-abc"):
        got = Vector3StampedEncoder(frame).pack_many(stamps, xyz)
        for i in range(17):
            m = Vector3Stamped()
            m.header.stamp.sec, m.header.stamp.nanosec = divmod(int(stamps[i]), 10**9)
            m.header.frame_id = frame
            m.vector.x, m.vector.y, m.vector.z = (float(v) for v in xyz[i])
            ref = bytes(serialize_message(m))
            g = got[i]
            pad = range(16 + len(frame) + 1, len(g) - 24)  # between the frame_id's NUL and the vector
            assert len(ref) >= len(g) and g[: pad.start] == ref[: pad.start] and g[pad.stop:] == ref[pad.stop: len(g)]
            assert all(g[j] == 0 for j in pad)
            back = deserialize_message(g, Vector3Stamped)
            assert (back.header.stamp.sec, back.header.stamp.nanosec, back.header.frame_id) == \
                (m.header.stamp.sec, m.header.stamp.nanosec, frame)
            assert np.array_equal([back.vector.x, back.vector.y, back.vector.z], xyz[i], equal_nan=True)
            if frame == "":
                assert got[i] == pack_vector3_stamped(m.header.stamp.sec, m.header.stamp.nanosec, *xyz[i])


@pytest.mark.parametrize("n_status, n_values", [(0, 0), (1, 0), (1, 11), (2, 3)])
def test_diagnostic_array_bytes_equal_rosbags_and_rclpy_reads_them(n_status, n_values):
    """The drives' diagnostics go out as these bytes (odd string lengths: every pad)."""
    from diagnostic_msgs.msg import DiagnosticArray
    from rosbags.typesys import Stores, get_typestore

    from cnc_ros.cdr import pack_diagnostic_array

    statuses = [(i + 1, f"x_drive: x axis drive{'!' * i}", f"{123 + i} samples", f"axis_{'x' * (i + 1)}",
                 [(f"key{'k' * j}", str(10**j)) for j in range(n_values)]) for i in range(n_status)]
    data = pack_diagnostic_array(12, 376_991_000, "run-7f3a", statuses)
    ts = get_typestore(Stores.ROS2_JAZZY)
    t = ts.types
    msg = t["diagnostic_msgs/msg/DiagnosticArray"](
        header=t["std_msgs/msg/Header"](stamp=t["builtin_interfaces/msg/Time"](sec=12, nanosec=376_991_000),
                                        frame_id="run-7f3a"),
        status=[t["diagnostic_msgs/msg/DiagnosticStatus"](
            level=lv, name=nm, message=ms, hardware_id=hw,
            values=[t["diagnostic_msgs/msg/KeyValue"](key=k, value=v) for k, v in vals])
            for lv, nm, ms, hw, vals in statuses],
    )
    assert data == bytes(ts.serialize_cdr(msg, "diagnostic_msgs/msg/DiagnosticArray"))
    back = deserialize_message(data, DiagnosticArray)
    assert (back.header.stamp.sec, back.header.stamp.nanosec, back.header.frame_id) == (12, 376_991_000, "run-7f3a")
    assert [(int.from_bytes(s.level, "little") if isinstance(s.level, bytes) else s.level, s.name, s.message,
             s.hardware_id, [(kv.key, kv.value) for kv in s.values]) for s in back.status] == statuses
