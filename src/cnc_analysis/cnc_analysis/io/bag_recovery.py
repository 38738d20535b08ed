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


@dataclass
class ScannedMcap:
    """The complete prefix of an MCAP file: its channels (id -> (topic,
    message type)) and messages (channel id, log time [ns], CDR bytes) in
    file order; ``end`` is the byte offset where the prefix stops and
    ``size`` the file's size (equal for a closed file read to its end)."""

    channels: dict = field(default_factory=dict)
    messages: list = field(default_factory=list)
    end: int = 0
    size: int = 0
    closed: bool = False
    stopped_by: str = ""


def scan_mcap(mcap_path: Path) -> ScannedMcap:
    """Read every whole, parseable record of ``mcap_path`` from the start.

    Raises ValueError naming the file when it is not MCAP at all (empty, or no
    magic)."""
    from mcap.exceptions import McapError
    from mcap.records import Channel, Chunk, Message, Schema
    from mcap.stream_reader import breakup_chunk
    from mcap.data_stream import ReadDataStream

    p = Path(mcap_path)
    out = ScannedMcap()
    schemas: dict[int, str] = {}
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
            if end > out.size:
                out.stopped_by = f"a record cut at byte {out.size} (it needs {end})"
                break
            body = f.read(length)
            try:
                records = _records(op, body, Chunk, Schema, Channel, Message, breakup_chunk, ReadDataStream)
            except (McapError, ValueError, struct.error, EOFError, UnicodeDecodeError, IndexError) as exc:
                out.stopped_by = f"an unreadable record at byte {pos} ({type(exc).__name__})"
                break
            for r in records:
                if isinstance(r, Schema):
                    schemas[r.id] = r.name
                elif isinstance(r, Channel):
                    out.channels[r.id] = (r.topic, schemas.get(r.schema_id, ""))
                elif isinstance(r, Message):
                    if r.channel_id in out.channels:
                        out.messages.append((r.channel_id, int(r.log_time), bytes(r.data)))
            pos = end
            out.end = pos
            if op == 0x02:  # footer, then the closing magic
                out.closed = f.read(8) == MCAP_MAGIC
                break
    return out


def _records(op, body, Chunk, Schema, Channel, Message, breakup_chunk, ReadDataStream) -> list:
    stream = ReadDataStream(BytesIO(body))
    if op == 0x06:
        return breakup_chunk(Chunk.read(stream), validate_crc=True)
    if op == 0x03:
        return [Schema.read(stream)]
    if op == 0x04:
        return [Channel.read(stream)]
    if op == 0x05:
        return [Message.read(stream, len(body))]
    return []  # indexes, statistics, metadata, footer: rebuilt, not needed


def metadata_dict(writer, counts: dict, distro: str = "rosbags") -> dict:
    """rosbag2 ``metadata.yaml`` content (as rosbags' ``Writer.close`` writes
    it) for the messages of ``counts`` (topic -> messages on disk), with
    ``distro`` as its ``ros_distro``."""
    from rosbags.rosbag2.metadata import dump_qos_v8, dump_qos_v9

    dump_qos = dump_qos_v9 if writer.version >= 9 else dump_qos_v8
    count = int(sum(counts.values()))
    start = writer.min_timestamp if count else 0
    duration = max(0, writer.max_timestamp - writer.min_timestamp) if count else 0
    name = writer.storage.path.name
    return {"rosbag2_bagfile_information": {
        "version": writer.version,
        "storage_identifier": "mcap",
        "relative_file_paths": [name],
        "duration": {"nanoseconds": duration},
        "starting_time": {"nanoseconds_since_epoch": start},
        "message_count": count,
        "topics_with_message_count": [
            {"topic_metadata": {"name": x.topic, "type": x.msgtype,
                                "serialization_format": x.ext.serialization_format,
                                "offered_qos_profiles": dump_qos(x.ext.offered_qos_profiles),
                                "type_description_hash": x.digest},
             "message_count": int(counts.get(x.topic, 0))}
            for x in writer.connections
        ],
        "compression_format": "",
        "compression_mode": "",
        "files": [{"path": name, "starting_time": {"nanoseconds_since_epoch": start},
                   "duration": {"nanoseconds": duration}, "message_count": count}],
        "custom_data": None,
        "ros_distro": distro,
    }}


def checkpoint(writer, counts: dict, distro: str = "rosbags") -> None:
    """Put every message written so far on disk and describe them in
    ``metadata.yaml`` (written atomically: a reader sees the old or the new)."""
    import yaml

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
