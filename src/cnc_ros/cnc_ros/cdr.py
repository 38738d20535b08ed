"""Just enough CDR (XCDR1, little endian, as ROS 2 puts on the wire) to read
and write the graph's ``sensor_msgs/JointState`` samples, the analysis'
``geometry_msgs/Vector3Stamped`` and the drives' ``diagnostic_msgs/DiagnosticArray``
without building message objects.

Layout of a JointState (offsets count from the end of the 4-byte
encapsulation header; a primitive of size n sits at an offset that is a
multiple of n, zero bytes pad it there)::

    int32 sec, uint32 nanosec            header.stamp
    uint32 len, char[len]                header.frame_id (len counts the NUL)
    uint32 count, count x (uint32 len, char[len])   name
    uint32 n, [pad to 8], float64[n]     position, then velocity, then effort

Every sample of a topic has the same frame_id, names and array lengths, so
everything but the stamp and the doubles is the same bytes in every message:
:class:`JointStateEncoder` packs those once and a sample is one
``struct.pack`` (about 1 us against tens of microseconds for a JointState
object that rclpy serialises), and :func:`parse_joint_states` reads a whole
block of messages as numpy columns. All functions are tested byte for byte
against rosbags' serialiser and against rclpy's (tests/bags/test_cdr.py); rclpy
(Fast-CDR) leaves its padding bytes as they were in its buffer and may hand
out a few bytes more than the message, so there the test compares every
byte but the padding, and rclpy's decoding of our bytes.
"""

from __future__ import annotations

import operator
import struct
from collections.abc import Callable, Sequence
from typing import Any, NamedTuple

import numpy as np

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


def _after_names(buf) -> int:
    """Offset just past a JointState's header frame_id and name sequence."""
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
    return off


def parse_joint_state(buf) -> tuple[int, int, tuple, tuple, tuple]:
    """``(sec, nanosec, position, velocity, effort)`` of a serialised JointState."""
    if bytes(buf[:4]) != _ENCAP_LE:
        raise ValueError("not a little-endian CDR message")
    sec, nsec = _STAMP.unpack_from(buf, 4)
    off = _after_names(buf)
    pos, off = _doubles(buf, off)
    vel, off = _doubles(buf, off)
    eff, off = _doubles(buf, off)
    return sec, nsec, pos, vel, eff


def _pad(out: bytearray, n: int, pads: list | None = None) -> None:
    """Zero bytes up to the next multiple of n (their offsets into ``pads``)."""
    k = _align(len(out), n) - len(out)
    if pads is not None:
        pads.extend(range(len(out), len(out) + k))
    out.extend(b"\x00" * k)


def _put_string(out: bytearray, s: str, pads: list | None = None) -> None:
    b = s.encode("utf-8") + b"\x00"
    _pad(out, 4, pads)
    out.extend(_U32.pack(len(b)))
    out.extend(b)


class JointStateLayout(NamedTuple):
    """Where the doubles of a JointState with a given frame_id, names and
    array lengths are: byte offsets of position, velocity, effort (each the
    first double; -1 for an empty array), their lengths, the message size."""

    offsets: tuple[int, int, int]
    counts: tuple[int, int, int]
    size: int


class JointStateEncoder:
    """Serialises JointStates of one fixed shape (frame_id, names, array
    lengths) from a stamp and the doubles, in one ``struct.pack``.

    The constant parts (encapsulation, frame_id, names, sequence lengths and
    the zero padding before each double array) are packed once here; the
    bytes equal rclpy's ``serialize_message`` of the same JointState."""

    def __init__(self, names: Sequence[str], n_position: int, n_velocity: int, n_effort: int, frame_id: str = ""):
        self.names = tuple(names)
        self.frame_id = frame_id
        counts = (int(n_position), int(n_velocity), int(n_effort))
        fmt = ["<4siI"]
        consts: list[bytes] = [_ENCAP_LE]
        pads: list[int] = []
        chunk = bytearray(_ENCAP_LE + bytes(8))  # stamp: variable, packed by 'iI'
        mark = len(chunk)
        _put_string(chunk, frame_id, pads)
        _pad(chunk, 4, pads)
        chunk.extend(_U32.pack(len(self.names)))
        for name in self.names:
            _put_string(chunk, name, pads)
        offsets = []
        for n in counts:
            _pad(chunk, 4, pads)
            chunk.extend(_U32.pack(n))
            if n == 0:
                offsets.append(-1)
                continue
            _pad(chunk, 8, pads)
            const = bytes(chunk[mark:])
            fmt.append(f"{len(const)}s{n}d")
            consts.append(const)
            offsets.append(len(chunk))
            chunk.extend(bytes(8 * n))
            mark = len(chunk)
        tail = bytes(chunk[mark:])
        if tail:
            fmt.append(f"{len(tail)}s")
        self._struct = struct.Struct("".join(fmt))
        self._consts = consts
        self._tail = tail
        # where the constant parts sit in the struct's unpacked tuple, and the doubles
        const_at, var_at, i = [0], [1, 2], 3
        for n in counts:
            if n:
                const_at.append(i)
                var_at.extend(range(i + 1, i + 1 + n))
                i += 1 + n
        if tail:
            const_at.append(i)
        self._const_of = operator.itemgetter(*const_at)
        self._var_of = operator.itemgetter(*var_at)
        self._const_val = tuple(consts) + ((tail,) if tail else ())
        self.layout = JointStateLayout((offsets[0], offsets[1], offsets[2]), counts, self._struct.size)
        #: offsets of the alignment padding (zero here; rclpy's serialiser leaves whatever was in its buffer)
        self.padding = tuple(pads)
        # the graph's two shapes (setpoint: 2, 2, 0; feedback: 2, 2, 2) get a closure
        # without argument juggling: ``pack2(sec, nsec, p0, p1, v0, v1[, e0, e1])``
        c = consts
        pk = self._struct.pack
        self.pack2: Callable[..., bytes]
        if counts == (2, 2, 0):
            self.pack2 = lambda sec, nsec, p0, p1, v0, v1, _e0=0.0, _e1=0.0: pk(
                c[0], sec, nsec, c[1], p0, p1, c[2], v0, v1, tail
            )
        elif counts == (2, 2, 2) and not tail:
            self.pack2 = lambda sec, nsec, p0, p1, v0, v1, e0, e1: pk(
                c[0], sec, nsec, c[1], p0, p1, c[2], v0, v1, c[3], e0, e1
            )

    def unpack(self, buf) -> tuple | None:
        """``(sec, nanosec, *doubles)`` of a message of exactly this shape (its
        size, and the same bytes outside the stamp and the doubles, padding
        included: the bytes :meth:`pack` makes); None for any other message,
        which :func:`parse_joint_state` reads. One ``struct.unpack``."""
        if len(buf) != self._struct.size:
            return None
        v = self._struct.unpack(buf)
        if self._const_of(v) != self._const_val:
            return None
        return self._var_of(v)

    def pack(self, sec: int, nanosec: int, position=(), velocity=(), effort=()) -> bytes:
        """The message's bytes; the arrays must have the encoder's lengths."""
        args: list = [self._consts[0], sec, nanosec]
        i = 1
        for vals, n in zip((position, velocity, effort), self.layout.counts):
            if len(vals) != n:
                raise ValueError(f"JointState encoder for {n} values got {len(vals)}")
            if n:
                args.append(self._consts[i])
                args.extend(float(v) for v in vals)
                i += 1
        if self._tail:
            args.append(self._tail)
        return self._struct.pack(*args)


def joint_state_layout(buf) -> JointStateLayout:
    """The :class:`JointStateLayout` of one serialised JointState."""
    if bytes(buf[:4]) != _ENCAP_LE:
        raise ValueError("not a little-endian CDR message")
    off = _after_names(buf)
    offsets, counts = [], []
    for _ in range(3):
        off = _align(off, 4)
        (n,) = _U32.unpack_from(buf, off)
        off += 4
        counts.append(n)
        if n:
            off = _align(off, 8)
            offsets.append(off)
            off += 8 * n
        else:
            offsets.append(-1)
    return JointStateLayout((offsets[0], offsets[1], offsets[2]), (counts[0], counts[1], counts[2]), off)


class JointStateBlock(NamedTuple):
    """A block of JointStates as columns: ``stamp_ns`` (m,) int64 and
    ``position``, ``velocity``, ``effort`` (m, n) float64 (n = the most
    values any message of the block has; NaN where a message has fewer)."""

    stamp_ns: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    effort: np.ndarray


class _Shape(NamedTuple):
    size: int
    const_idx: np.ndarray  # byte offsets that every message of the shape has alike (not stamp, doubles, padding)
    const_val: np.ndarray  # their values
    dtype: np.dtype
    counts: tuple[int, int, int]


def _shape_of(buf: bytes) -> _Shape:
    lay = joint_state_layout(buf)
    names = parse_joint_state_names(buf)
    frame = parse_frame_id(buf)
    enc = JointStateEncoder(names, *lay.counts, frame_id=frame)
    var = np.zeros(lay.size, dtype=bool)
    var[4:12] = True
    var[list(enc.padding)] = True
    for off, n in zip(lay.offsets, lay.counts):
        if n:
            var[off : off + 8 * n] = True
    idx = np.flatnonzero(~var)
    f_names = ["sec", "nsec"]
    f_formats: list[Any] = ["<i4", "<u4"]
    f_offsets = [4, 8]
    for name, off, n in zip(("position", "velocity", "effort"), lay.offsets, lay.counts):
        if n:
            f_names.append(name)
            f_formats.append(("<f8", (n,)))
            f_offsets.append(off)
    ref = np.frombuffer(bytes(buf[: lay.size]), np.uint8)
    dtype = np.dtype({"names": f_names, "formats": f_formats, "offsets": f_offsets, "itemsize": lay.size})
    return _Shape(lay.size, idx, ref[idx].copy(), dtype, lay.counts)


def parse_frame_id(buf) -> str:
    (ln,) = _U32.unpack_from(buf, 12)
    return bytes(buf[16 : 16 + ln - 1]).decode("utf-8")


def parse_joint_state_names(buf) -> list[str]:
    off = 12
    (ln,) = _U32.unpack_from(buf, off)
    off = _align(off + 4 + ln, 4)
    (n_names,) = _U32.unpack_from(buf, off)
    off += 4
    out = []
    for _ in range(n_names):
        off = _align(off, 4)
        (ln,) = _U32.unpack_from(buf, off)
        out.append(bytes(buf[off + 4 : off + 3 + ln]).decode("utf-8"))
        off += 4 + ln
    return out


_SHAPES: dict[tuple[int, bytes], _Shape] = {}


def parse_joint_states(bufs: Sequence[bytes]) -> JointStateBlock:
    """Decode many serialised JointStates at once.

    Messages of the first message's shape (same size, same bytes outside
    the stamp, the doubles and the alignment padding: frame_id, names,
    sequence lengths) are read as numpy columns of one ``frombuffer`` with a
    structured dtype; any other message is decoded with
    :func:`parse_joint_state`. The values are the same either way."""
    m = len(bufs)
    if m == 0:
        e = np.empty((0, 0))
        return JointStateBlock(np.empty(0, np.int64), e, e, e)
    first = bufs[0]
    key = (len(first), bytes(first[12:48]))
    sh = _SHAPES.get(key)
    if sh is None:
        sh = _shape_of(first)
        if len(_SHAPES) < 64:
            _SHAPES[key] = sh
    size = sh.size
    same_len = [len(b) == size for b in bufs]
    rows = bufs if all(same_len) else [b for b, o in zip(bufs, same_len) if o]
    joined = b"".join(rows)
    raw = np.frombuffer(joined, np.uint8).reshape(len(rows), size)
    ok_rows = (raw[:, sh.const_idx] == sh.const_val).all(axis=1)
    arr = np.frombuffer(joined, dtype=sh.dtype)
    names = ("position", "velocity", "effort")
    if len(rows) == m and ok_rows.all():
        stamp = arr["sec"].astype(np.int64) * 1_000_000_000 + arr["nsec"]
        cols = [arr[nm] if n else np.empty((m, 0)) for nm, n in zip(names, sh.counts)]
        return JointStateBlock(stamp, *cols)
    ok = np.zeros(m, dtype=bool)
    ok[np.flatnonzero(same_len)[ok_rows]] = True
    arr = arr[ok_rows]
    others = [parse_joint_state(b) for b, o in zip(bufs, ok) if not o]
    ncol = [max([n] + [len(p[2:][j]) for p in others]) for j, n in enumerate(sh.counts)]
    good = np.flatnonzero(ok)
    stamp = np.empty(m, np.int64)
    stamp[good] = arr["sec"].astype(np.int64) * 1_000_000_000 + arr["nsec"]
    cols = [np.full((m, n), np.nan) for n in ncol]
    for j, (nm, n) in enumerate(zip(names, sh.counts)):
        if n:
            cols[j][good, :n] = arr[nm]
    for i, p in zip(np.flatnonzero(~ok), others):
        stamp[i] = int(p[0]) * 1_000_000_000 + int(p[1])
        for j in range(3):
            cols[j][i, : len(p[2:][j])] = p[2:][j]
    return JointStateBlock(stamp, *cols)


_CLOCK = struct.Struct("<4siI")  # encapsulation, clock.sec, clock.nanosec
_UINT64 = struct.Struct("<4sQ")  # encapsulation, data (offset 0 of the body: aligned)


def pack_clock(sec: int, nanosec: int) -> bytes:
    """A serialised ``rosgraph_msgs/Clock``."""
    return _CLOCK.pack(_ENCAP_LE, sec, nanosec)


def pack_uint64(value: int) -> bytes:
    """A serialised ``std_msgs/UInt64``."""
    return _UINT64.pack(_ENCAP_LE, value)


_V3S = struct.Struct("<4siII4x3d")  # encapsulation, sec, nanosec, frame_id "" (len 1 + NUL + pad), x, y, z


def pack_vector3_stamped(sec: int, nanosec: int, x: float, y: float, z: float) -> bytes:
    """A serialised ``geometry_msgs/Vector3Stamped`` with an empty frame_id."""
    return _V3S.pack(_ENCAP_LE, sec, nanosec, 1, x, y, z)


class Vector3StampedEncoder:
    """Serialised ``geometry_msgs/Vector3Stamped`` of one frame_id, many at once."""

    def __init__(self, frame_id: str = ""):
        chunk = bytearray(_ENCAP_LE + bytes(8))
        _put_string(chunk, frame_id)
        chunk.extend(b"\x00" * (_align(len(chunk), 8) - len(chunk)))
        self._head = bytes(chunk[12:])
        self.size = len(chunk) + 24
        self._struct = struct.Struct(f"<4siI{len(self._head)}s3d")

    def pack(self, sec: int, nanosec: int, x: float, y: float, z: float) -> bytes:
        return self._struct.pack(_ENCAP_LE, sec, nanosec, self._head, x, y, z)

    def pack_many(self, stamp_ns: np.ndarray, xyz: np.ndarray) -> list[bytes]:
        """One message per row: ``stamp_ns`` (m,) int, ``xyz`` (m, 3) float,
        built as one numpy array of m rows and cut into bytes."""
        m = len(stamp_ns)
        buf = np.zeros((m, self.size), dtype=np.uint8)
        buf[:, :4] = np.frombuffer(_ENCAP_LE, np.uint8)
        sec, nsec = np.divmod(np.asarray(stamp_ns, dtype=np.int64), 1_000_000_000)
        buf[:, 4:8] = sec.astype("<i4").view(np.uint8).reshape(m, 4)
        buf[:, 8:12] = nsec.astype("<u4").view(np.uint8).reshape(m, 4)
        buf[:, 12 : 12 + len(self._head)] = np.frombuffer(self._head, np.uint8)
        buf[:, self.size - 24 :] = np.ascontiguousarray(xyz, dtype="<f8").view(np.uint8).reshape(m, 24)
        flat = buf.tobytes()
        s = self.size
        return [flat[i * s : (i + 1) * s] for i in range(m)]


def pack_diagnostic_array(sec: int, nanosec: int, frame_id: str, statuses: Sequence[tuple]) -> bytes:
    """A serialised ``diagnostic_msgs/DiagnosticArray``: ``statuses`` holds
    ``(level, name, message, hardware_id, values)`` per status (``level`` an
    int or one byte, as rclpy's ``DiagnosticStatus.WARN``), ``values``
    ``(key, value)`` string pairs. Layout: the header, then ``uint32 count``
    and each status as ``byte level``, three strings and ``uint32 count`` of
    key/value string pairs. A drive publishes these once a second and at
    every event from its servo thread: built here in tens of microseconds,
    where rclpy's message objects took a millisecond or more."""
    out = bytearray(_ENCAP_LE)
    out.extend(_STAMP.pack(sec, nanosec))
    _put_string(out, frame_id)
    _pad(out, 4)
    out.extend(_U32.pack(len(statuses)))
    for level, name, message, hardware_id, values in statuses:
        out.append(level[0] if isinstance(level, bytes | bytearray) else int(level) & 0xFF)  # rclpy's are bytes
        _put_string(out, name)
        _put_string(out, message)
        _put_string(out, hardware_id)
        _pad(out, 4)
        out.extend(_U32.pack(len(values)))
        for key, value in values:
            _put_string(out, key)
            _put_string(out, value)
    return bytes(out)


_ENCODERS: dict[tuple, JointStateEncoder] = {}


def pack_joint_state(sec: int, nanosec: int, frame_id: str, name, position, velocity, effort) -> bytes:
    """A serialised ``sensor_msgs/JointState`` (the inverse of :func:`parse_joint_state`),
    by a :class:`JointStateEncoder` of its shape (kept for the next message of that shape)."""
    key = (frame_id, tuple(name), len(position), len(velocity), len(effort))
    enc = _ENCODERS.get(key)
    if enc is None:
        enc = JointStateEncoder(name, len(position), len(velocity), len(effort), frame_id=frame_id)
        if len(_ENCODERS) < 64:
            _ENCODERS[key] = enc
    return enc.pack(sec, nanosec, position, velocity, effort)


def frame_id_of(buf) -> str:
    """``header.frame_id`` of any serialised message that starts with a std_msgs/Header."""
    (ln,) = _U32.unpack_from(buf, 12)
    return bytes(buf[16 : 16 + max(0, ln - 1)]).decode(errors="replace")
