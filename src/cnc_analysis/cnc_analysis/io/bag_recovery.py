"""Bags that survive a crash: metadata written early and refreshed, and the
complete prefix of an unclosed or truncated MCAP file read back.

rosbag2 writes ``metadata.yaml`` and the MCAP summary (schemas, channels,
chunk indexes, statistics, footer) only when a recording is closed; a
recorder killed with ``kill -9`` leaves the file without them, and readers
that start from the footer (rosbags, ``mcap info``) refuse it. Two measures
keep such a recording usable:

- :func:`checkpoint` (called by the recorder about once a second) closes the
  pending chunk, flushes the file and rewrites ``metadata.yaml`` with the
  messages now on disk, so ``ros2 bag info`` describes a crashed bag, and at
  most the last second of messages is lost;
- :func:`scan_mcap` walks the file record by record from its start, as
  ``ros2 bag reindex`` does, and keeps every record that lies wholly inside
  the file and parses; it stops at the first one that does not (a cut in the
  middle of a chunk, a torn write). The messages of that complete prefix are
  what :func:`cnc_analysis.io.bags.read_bag` reads from an unclosed bag.
"""

from __future__ import annotations

import os
import struct
from dataclasses import dataclass, field
from io import BytesIO
from pathlib import Path

import numpy as np

MCAP_MAGIC = b"\x89MCAP0\r\n"
_FOOTER_LEN = 37  # opcode 1 + length 8 + footer 20 + magic 8
_HDR = struct.Struct("<BQ")


def mcap_file(bag_dir: Path) -> Path | None:
    """The bag directory's single ``.mcap`` file (None when there is none)."""
    files = sorted(Path(bag_dir).glob("*.mcap"))
    return files[0] if len(files) == 1 else None


def is_closed(mcap_path: Path) -> bool:
    """True when the file ends with an MCAP footer and magic (a closed recording)."""
    p = Path(mcap_path)
    size = p.stat().st_size
    if size < 8 + _FOOTER_LEN:
        return False
    with open(p, "rb") as f:
        head = f.read(8)
        f.seek(size - _FOOTER_LEN)
        tail = f.read(_FOOTER_LEN)
    return head == MCAP_MAGIC and tail[-8:] == MCAP_MAGIC and tail[0] == 0x02


def writer_of(path: Path) -> str | None:
    """``"process PID (NAME)"`` of a process that holds ``path`` open for
    writing (a recorder still at work), from ``/proc/*/fd`` and the open
    flags in ``/proc/*/fdinfo``; None when there is none, or none this user
    may see (other users' processes, no ``/proc``)."""
    try:
        target = os.path.realpath(path)
        pids = [d for d in os.listdir("/proc") if d.isdigit() and int(d) != os.getpid()]
    except OSError:
        return None
    for pid in pids:
        fd_dir = f"/proc/{pid}/fd"
        try:
            fds = os.listdir(fd_dir)
        except OSError:
            continue  # gone, or another user's
        for fd in fds:
            try:
                if os.readlink(f"{fd_dir}/{fd}") != target:
                    continue
                with open(f"/proc/{pid}/fdinfo/{fd}") as info:
                    flags = next((int(ln.split()[1], 8) for ln in info if ln.startswith("flags:")), 0)
                if flags & os.O_ACCMODE in (os.O_WRONLY, os.O_RDWR):
                    with open(f"/proc/{pid}/comm") as comm:
                        return f"process {pid} ({comm.read().strip()})"
            except (OSError, ValueError, IndexError):
                continue
    return None


@dataclass
class ScannedMcap:
    """The complete prefix of an MCAP file: its channels (id -> (topic,
    message type)) and messages in file order, as three columns (channel id,
    log time [ns], CDR bytes; :attr:`messages` zips them); ``end`` is the byte
    offset where the prefix stops and ``size`` the file's size (equal for a
    closed file read to its end)."""

    channels: dict = field(default_factory=dict)
    msg_channel: np.ndarray = field(default_factory=lambda: np.empty(0, np.int64))
    msg_time_ns: np.ndarray = field(default_factory=lambda: np.empty(0, np.int64))
    msg_data: list = field(default_factory=list)
    end: int = 0
    size: int = 0
    closed: bool = False
    stopped_by: str = ""
    corrupt: list = field(default_factory=list)  # "the chunk at byte P (...): why" per chunk skipped

    @property
    def messages(self) -> list:
        """``(channel id, log time [ns], CDR bytes)`` of every message, in file order."""
        return list(zip(self.msg_channel.tolist(), self.msg_time_ns.tolist(), self.msg_data))


def scan_mcap(mcap_path: Path) -> ScannedMcap:
    """Read every whole, parseable record of ``mcap_path`` from the start.

    Raises ValueError naming the file when it is not MCAP at all (empty, or no
    magic)."""
    from mcap.data_stream import ReadDataStream  # lazy: mcap loads only when this is used
    from mcap.exceptions import McapError  # lazy: mcap loads only when this is used
    from mcap.records import Channel, Chunk, Message, Schema  # lazy: mcap loads only when this is used
    from mcap.stream_reader import get_chunk_data_stream  # lazy: mcap loads only when this is used

    p = Path(mcap_path)
    out = ScannedMcap()
    schemas: dict[int, str] = {}
    cid_parts, time_parts = [], []
    with open(p, "rb") as f:
        out.size = os.fstat(f.fileno()).st_size
        if f.read(8) != MCAP_MAGIC:
            raise ValueError(f"{p} is not an MCAP file ({'empty' if out.size == 0 else 'no MCAP magic at its start'})")
        pos = 8
        while True:
            if pos + _HDR.size > out.size:
                out.stopped_by = "" if pos == out.size else f"a record header cut at byte {pos}"
                break
            f.seek(pos)
            op, length = _HDR.unpack(f.read(_HDR.size))
            end = pos + _HDR.size + length
            if op == 0x00:  # no MCAP record has opcode 0: zeroed bytes (a torn or zero-filled block)
                out.stopped_by = f"zeroed bytes at byte {pos}"
                break
            if end > out.size:
                out.stopped_by = f"a record cut at byte {out.size} (it needs {end})"
                break
            body = f.read(length)
            try:
                hints = _index_offsets(f, end, out.size) if op == 0x06 else None
                records, messages = _records(
                    op, body, Chunk, Schema, Channel, Message, get_chunk_data_stream, ReadDataStream, hints
                )
            except CorruptChunk as exc:  # a whole chunk whose content is damaged: skipped, its messages lost
                out.corrupt.append(f"the chunk at byte {pos} ({length} bytes): {exc.why(end)}")
                pos = out.end = end
                continue
            except (McapError, ValueError, struct.error, EOFError, UnicodeDecodeError, IndexError) as exc:
                if op == 0x06:  # the chunk record is whole (its length fits the file): its content is bad
                    out.corrupt.append(f"the chunk at byte {pos} ({length} bytes): unreadable ({type(exc).__name__})")
                    pos = out.end = end
                    continue
                out.stopped_by = f"an unreadable record at byte {pos} ({type(exc).__name__})"
                break
            for r in records:
                if isinstance(r, Schema):
                    schemas[r.id] = r.name
                elif isinstance(r, Channel):
                    out.channels[r.id] = (r.topic, schemas.get(r.schema_id, ""))
            cids, times, datas = messages
            keep = np.isin(cids, list(out.channels))
            if not keep.all():  # a message of no channel (yet): dropped
                cids, times, datas = cids[keep], times[keep], [d for d, k in zip(datas, keep.tolist()) if k]
            cid_parts.append(cids)
            time_parts.append(times)
            out.msg_data.extend(datas)
            pos = end
            out.end = pos
            if op == 0x02:  # footer, then the closing magic
                out.closed = f.read(8) == MCAP_MAGIC
                break
    if cid_parts:
        out.msg_channel = np.concatenate(cid_parts)
        out.msg_time_ns = np.concatenate(time_parts)
    return out


class CorruptChunk(ValueError):
    """A chunk whose records are damaged: ``at`` is the offset into its
    records where (zeroed bytes, a bad CRC: None), ``size`` their length."""

    def __init__(self, what: str, at: int | None = None, size: int = 0):
        super().__init__(what)
        self.what, self.at, self.size = what, at, size

    def why(self, chunk_end: int) -> str:
        """The damage, at its byte in the file when known (an uncompressed
        chunk ends with its records)."""
        if self.at is None:
            return self.what
        return f"{self.what} at byte {chunk_end - self.size + self.at}"


#: the shortest run of zero bytes taken for a zero-filled block; this project's messages hold at
#: most a few zero doubles in a row (JointState: arrays of two, each after a non-zero length)
ZERO_RUN = 128
_ZEROS = bytes(ZERO_RUN)

_MESSAGE_HEAD = struct.Struct("<HIQQ")  # channel id, sequence, log time, publish time (22 bytes)


_NONE: tuple = (np.empty(0, np.int64), np.empty(0, np.int64), [])


def _records(op, body, Chunk, Schema, Channel, Message, get_chunk_data_stream, ReadDataStream, hints=None):
    """``(schemas and channels, messages as (channel ids, log times, data))``
    of one record; ``hints``: for a chunk, where its message index says its
    messages start (:func:`_index_offsets`)."""
    stream = ReadDataStream(BytesIO(body))
    if op == 0x06:
        return _chunk_records(Chunk.read(stream), Schema, Channel, get_chunk_data_stream, ReadDataStream, hints)
    if op == 0x03:
        return [Schema.read(stream)], _NONE
    if op == 0x04:
        return [Channel.read(stream)], _NONE
    if op == 0x05:
        m = Message.read(stream, len(body))
        return [], (np.array([m.channel_id], np.int64), np.array([m.log_time], np.int64), [bytes(m.data)])
    return [], _NONE  # indexes, statistics, metadata, footer: rebuilt, not needed


def _index_offsets(f, pos: int, size: int) -> np.ndarray:
    """Offsets (into the uncompressed chunk) of the messages named by the
    MessageIndex records (opcode 0x07) that follow a chunk ending at ``pos``:
    per record a channel id (u16) and (log time, offset) pairs (u64, u64).
    Only hints: whatever they say is checked against the chunk's records."""
    parts = []
    while pos + _HDR.size <= size:
        f.seek(pos)
        op, length = _HDR.unpack(f.read(_HDR.size))
        end = pos + _HDR.size + length
        if op != 0x07 or end > size or length < 6:
            break
        body = f.read(length)
        (n,) = struct.unpack_from("<I", body, 2)
        if 6 + n > length or n % 16:
            break
        parts.append(np.frombuffer(body, "<u8", n // 8, 6)[1::2])
        pos = end
    # sorted; an offset named twice overlaps itself and makes the chunk walked
    return np.sort(np.concatenate(parts).astype(np.int64)) if parts else np.empty(0, np.int64)


_U64 = np.dtype("<u8")


def _chunk_records(chunk, Schema, Channel, get_chunk_data_stream, ReadDataStream, hints=None):
    """The records of a chunk (decompressed and its CRC checked by the mcap
    package). Where the chunk's message index gives the message records'
    offsets, they are read as numpy columns after checking that those
    records and the ones walked between them tile the chunk exactly (so the
    result is the record-by-record walk's); else every record is walked. An
    object per record (the mcap package's ``breakup_chunk``) cost several
    microseconds each, and a bag holds three or four messages per sample."""
    try:
        stream, size = get_chunk_data_stream(chunk, validate_crc=True)
    except Exception as exc:  # noqa: BLE001 - the mcap package's CRC or decompression error
        raise CorruptChunk(f"{type(exc).__name__}: {exc}".replace("\n", " ")) from None
    data = stream.read(size)
    if len(data) != size:
        raise CorruptChunk(f"{len(data)} bytes of records where its header says {size}")
    zeros = data.find(_ZEROS)
    if zeros >= 0:
        raise CorruptChunk(f"{ZERO_RUN}+ zeroed bytes", zeros, size)
    if hints is not None and hints.size:
        got = _indexed_records(data, hints, Schema, Channel, ReadDataStream)
        if got is not None:
            return got
    meta, walked = _walk(data, 0, size, Schema, Channel, ReadDataStream)
    return meta, _columns(walked)


def _columns(walked: list) -> tuple:
    if not walked:
        return _NONE
    return (
        np.array([w[1] for w in walked], np.int64),
        np.array([w[2] for w in walked], np.int64),
        [w[3] for w in walked],
    )


def _walk(data: bytes, off: int, stop: int, Schema, Channel, ReadDataStream) -> tuple[list, list]:
    """Records of ``data[off:stop]`` one by one: (schemas and channels,
    messages as (offset, channel id, log time, data)); raises ValueError
    unless the records end exactly at ``stop``."""
    meta, msgs = [], []
    hdr, head = _HDR.unpack_from, _MESSAGE_HEAD.unpack_from
    while off < stop:
        if off + _HDR.size > stop:
            raise ValueError("a record header cut inside a chunk")
        op, length = hdr(data, off)
        body = off + _HDR.size
        end = body + length
        if end > stop:
            raise ValueError("a record cut inside a chunk")
        if op == 0x00:
            raise CorruptChunk("zeroed bytes", off, len(data))
        if op == 0x05:
            if length < _MESSAGE_HEAD.size:
                raise ValueError("a message record shorter than its header")
            cid, _, t, _ = head(data, body)
            msgs.append((off, cid, t, data[body + _MESSAGE_HEAD.size : end]))
        elif op in (0x03, 0x04):
            rec = ReadDataStream(BytesIO(data[body:end]))
            meta.append(Schema.read(rec) if op == 0x03 else Channel.read(rec))
        off = end
    return meta, msgs


def _gather(buf: np.ndarray, offs: np.ndarray, n: int) -> np.ndarray:
    """(m, n) bytes of ``buf`` from each offset."""
    return buf[offs[:, None] + np.arange(n)]


def _indexed_records(data: bytes, offs: np.ndarray, Schema, Channel, ReadDataStream):
    """The chunk's records with the message records at ``offs`` (sorted) read
    as columns, or None when they do not tile the chunk with the records
    walked in the gaps between them."""
    size = len(data)
    if offs[0] < 0 or offs[-1] + _HDR.size + _MESSAGE_HEAD.size > size:
        return None
    buf = np.frombuffer(data, np.uint8)
    length = _gather(buf, offs + 1, 8).view(_U64)[:, 0].astype(np.int64)
    ends = offs + _HDR.size + length
    if (
        (buf[offs] != 0x05).any()
        or (length < _MESSAGE_HEAD.size).any()
        or ends[-1] > size
        or (ends[:-1] > offs[1:]).any()
    ):
        return None
    meta, walked = [], []
    gap_from = np.concatenate([[0], ends])
    gap_to = np.concatenate([offs, [size]])
    for a, b in zip(*(x[gap_from < gap_to].tolist() for x in (gap_from, gap_to))):
        try:
            m, w = _walk(data, a, b, Schema, Channel, ReadDataStream)
        except CorruptChunk:
            raise
        except ValueError:
            return None
        meta += m
        walked += w
    cid = _gather(buf, offs + _HDR.size, 2).view("<u2")[:, 0].astype(np.int64)
    t = _gather(buf, offs + _HDR.size + 6, 8).view(_U64)[:, 0].astype(np.int64)
    start = (offs + _HDR.size + _MESSAGE_HEAD.size).tolist()
    datas = [data[a:b] for a, b in zip(start, ends.tolist())]
    if walked:  # messages between the indexed ones: merged in file order
        at = np.concatenate([offs, [w[0] for w in walked]])
        order = np.argsort(at, kind="stable")
        cid = np.concatenate([cid, [w[1] for w in walked]])[order]
        t = np.concatenate([t, [w[2] for w in walked]])[order]
        allds = datas + [w[3] for w in walked]
        datas = [allds[i] for i in order.tolist()]
    return meta, (cid, t, datas)


def metadata_dict(writer, counts: dict, distro: str = "rosbags") -> dict:
    """rosbag2 ``metadata.yaml`` content (as rosbags' ``Writer.close`` writes
    it) for the messages of ``counts`` (topic -> messages on disk), with
    ``distro`` as its ``ros_distro``."""
    from rosbags.rosbag2.metadata import dump_qos_v8, dump_qos_v9  # lazy: rosbags loads only when this is used

    dump_qos = dump_qos_v9 if writer.version >= 9 else dump_qos_v8
    count = int(sum(counts.values()))
    start = writer.min_timestamp if count else 0
    duration = max(0, writer.max_timestamp - writer.min_timestamp) if count else 0
    name = writer.storage.path.name
    return {
        "rosbag2_bagfile_information": {
            "version": writer.version,
            "storage_identifier": "mcap",
            "relative_file_paths": [name],
            "duration": {"nanoseconds": duration},
            "starting_time": {"nanoseconds_since_epoch": start},
            "message_count": count,
            "topics_with_message_count": [
                {
                    "topic_metadata": {
                        "name": x.topic,
                        "type": x.msgtype,
                        "serialization_format": x.ext.serialization_format,
                        "offered_qos_profiles": dump_qos(x.ext.offered_qos_profiles),
                        "type_description_hash": x.digest,
                    },
                    "message_count": int(counts.get(x.topic, 0)),
                }
                for x in writer.connections
            ],
            "compression_format": "",
            "compression_mode": "",
            "files": [
                {
                    "path": name,
                    "starting_time": {"nanoseconds_since_epoch": start},
                    "duration": {"nanoseconds": duration},
                    "message_count": count,
                }
            ],
            "custom_data": None,
            "ros_distro": distro,
        }
    }


def checkpoint(writer, counts: dict, distro: str = "rosbags") -> None:
    """Put every message written so far on disk and describe them in
    ``metadata.yaml`` (written atomically: a reader sees the old or the new)."""
    import yaml  # lazy: PyYAML loads only when this is used

    storage = writer.storage
    if storage is None:
        return
    if storage.chunk.bio.tell():
        storage.close_chunk()
    storage.bio.flush()
    meta = writer.metapath
    tmp = meta.with_suffix(".yaml.tmp")
    tmp.write_text(yaml.safe_dump(metadata_dict(writer, counts, distro), sort_keys=False))
    tmp.replace(meta)
