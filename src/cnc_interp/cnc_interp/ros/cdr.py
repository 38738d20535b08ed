"""Just enough CDR (XCDR1, little endian, as ROS 2 puts on the wire) to read
the graph's ``sensor_msgs/JointState`` samples and to write the analysis'
``geometry_msgs/Vector3Stamped`` without building message objects.

The analysis node receives three JointStates per sample; decoding them with
``struct`` costs a few microseconds against tens for
``rclpy.serialization.deserialize_message``, and it is what lets the graph
keep up with the machine in real time. Both functions are tested byte for
byte against rclpy's and rosbags' own serialisers.
"""

from __future__ import annotations

import struct

_ENCAP_LE = b"\x00\x01\x00\x00"
_U32 = struct.Struct("<I")
_STAMP = struct.Struct("<iI")


def _align(off: int, n: int) -> int:
    # alignment counts from the end of the 4-byte encapsulation header
    r = (off - 4) % n
    return off if r == 0 else off + n - r


def _doubles(buf, off: int) -> tuple[tuple, int]:
    off = _align(off, 4)
    (n,) = _U32.unpack_from(buf, off)
    off += 4
    if n == 0:
        return (), off
    off = _align(off, 8)
    vals = struct.unpack_from(f"<{n}d", buf, off)
    return vals, off + 8 * n


def header_stamp_ns(buf) -> int:
    """``header.stamp`` [ns] of a serialised message that begins with a
    ``std_msgs/Header`` (JointState, Vector3Stamped)."""
    if bytes(buf[:4]) != _ENCAP_LE:
        raise ValueError("not a little-endian CDR message")
    sec, nsec = _STAMP.unpack_from(buf, 4)
    return sec * 1_000_000_000 + nsec


def parse_joint_state(buf) -> tuple[int, int, tuple, tuple, tuple]:
    """``(sec, nanosec, position, velocity, effort)`` of a serialised JointState."""
    if bytes(buf[:4]) != _ENCAP_LE:
        raise ValueError("not a little-endian CDR message")
    sec, nsec = _STAMP.unpack_from(buf, 4)
    off = 12
    (ln,) = _U32.unpack_from(buf, off)  # frame_id, with its NUL
    off += 4 + ln
    off = _align(off, 4)
    (n_names,) = _U32.unpack_from(buf, off)
    off += 4
    for _ in range(n_names):
        off = _align(off, 4)
        (ln,) = _U32.unpack_from(buf, off)
        off += 4 + ln
    pos, off = _doubles(buf, off)
    vel, off = _doubles(buf, off)
    eff, off = _doubles(buf, off)
    return sec, nsec, pos, vel, eff


_V3S = struct.Struct("<4siII4x3d")  # encapsulation, sec, nanosec, frame_id "" (len 1 + NUL + pad), x, y, z


def pack_vector3_stamped(sec: int, nanosec: int, x: float, y: float, z: float) -> bytes:
    """A serialised ``geometry_msgs/Vector3Stamped`` with an empty frame_id."""
    return _V3S.pack(_ENCAP_LE, sec, nanosec, 1, x, y, z)


def _pad(buf: bytearray, n: int) -> None:
    r = (len(buf) - 4) % n
    if r:
        buf.extend(b"\0" * (n - r))


def _put_string(buf: bytearray, text: str) -> None:
    _pad(buf, 4)
    b = text.encode()
    buf.extend(_U32.pack(len(b) + 1))
    buf.extend(b + b"\0")


def pack_joint_state(sec: int, nanosec: int, frame_id: str, name, position, velocity, effort) -> bytes:
    """A serialised ``sensor_msgs/JointState`` (the inverse of :func:`parse_joint_state`)."""
    buf = bytearray(_ENCAP_LE)
    buf.extend(_STAMP.pack(sec, nanosec))
    _put_string(buf, frame_id)
    _pad(buf, 4)
    buf.extend(_U32.pack(len(name)))
    for n in name:
        _put_string(buf, n)
    for seq in (position, velocity, effort):
        _pad(buf, 4)
        buf.extend(_U32.pack(len(seq)))
        if len(seq):
            _pad(buf, 8)
            buf.extend(struct.pack(f"<{len(seq)}d", *seq))
    return bytes(buf)
