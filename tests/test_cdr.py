"""The analysis' CDR fast path against rclpy's and rosbags' serialisers."""

import pytest

rclpy = pytest.importorskip("rclpy")

from rclpy.serialization import deserialize_message, serialize_message  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

from cnc_interp.ros.cdr import pack_vector3_stamped, parse_joint_state  # noqa: E402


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


def test_not_cdr_is_refused():
    with pytest.raises(ValueError, match="CDR"):
        parse_joint_state(b"\x00\x00\x00\x00" + bytes(40))
