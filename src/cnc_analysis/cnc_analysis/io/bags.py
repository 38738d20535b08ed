"""rosbag2 MCAP bags of a run: writing (from raw CDR bytes) and reading back
into a :class:`SimResult`, so the offline analysis gives the live summary.

A bag is a directory with ``metadata.yaml`` and one ``.mcap`` file, written by
rosbags (metadata version 8, readable by ROS 2 Jazzy and Kilted). Messages
arrive as the raw CDR bytes of the subscriptions (``raw=True``); the few
messages the analysis writes itself are serialised with rosbags.
"""

from __future__ import annotations

import contextlib
import json
import os
import queue
import re
import struct
import threading
import time
from contextvars import ContextVar
from dataclasses import dataclass, field
from importlib import metadata
from io import BytesIO
from pathlib import Path

import numpy as np

from cnc_analysis.io.bag_recovery import checkpoint, is_closed, mcap_file, scan_mcap, writer_of
from cnc_analysis.metrics.run_summary import GraphSummary, LatencyReport, StallReport
from cnc_analysis.model.machine import AXES, Machine
from cnc_analysis.model.result import AxisResult, SimResult
from cnc_axis_drive.layout import (
    FLAG_FAULT,
    FLAG_FAULT_TRIPPED,
    FLAG_SATURATED,
    N_O,
    O_CUR,
    O_DAC,
    O_ENC,
    O_FLAGS,
    O_LOAD,
    O_VEL,
    O_WORD,
)
from cnc_axis_drive.params import DriveParams
from cnc_base.files import OutputFileError, write_atomic
from cnc_base.timing import ORIGINAL
from cnc_interp.runspec import RunSpec
from cnc_ros import contract as c
from cnc_ros.cdr import parse_joint_state, parse_joint_states

BAG_VERSION = 8

#: every topic of a run (contract names, relative to the machine's namespace)
#: and its type (rosbag2 "pkg/msg/Type" names)
_DATA_TOPICS = (c.TOPIC_SETPOINT, c.feedback_topic("x"), c.feedback_topic("y"))  # a sample is one of each
RUN_TOPICS = {
    c.TOPIC_RUN_INFO: "std_msgs/msg/String",
    c.drive_params_topic("x"): "std_msgs/msg/String",
    c.drive_params_topic("y"): "std_msgs/msg/String",
    c.TOPIC_SETPOINT: "sensor_msgs/msg/JointState",
    c.feedback_topic("x"): "sensor_msgs/msg/JointState",
    c.feedback_topic("y"): "sensor_msgs/msg/JointState",
    c.TOPIC_CONTOUR_ERROR: "geometry_msgs/msg/Vector3Stamped",
    c.TOPIC_DIAGNOSTICS: "diagnostic_msgs/msg/DiagnosticArray",
    c.TOPIC_CLOCK: "rosgraph_msgs/msg/Clock",
    c.TOPIC_PROGRAM_END: "std_msgs/msg/String",
    c.TOPIC_SUMMARY: "std_msgs/msg/String",
    c.drive_latency_topic("x"): "std_msgs/msg/String",
    c.drive_latency_topic("y"): "std_msgs/msg/String",
}


def typestore():
    from rosbags.typesys import Stores, get_typestore  # rosbags only when a bag is read or written

    return get_typestore(Stores.ROS2_JAZZY)


def ros_distro() -> str:
    """The ROS 2 distribution these nodes run on: ``$ROS_DISTRO`` (set by an
    apt install's setup.bash), else the PyPI wheels' own name
    (``ros-jazzy-rclpy``), else rclpy's major version (7 Jazzy, 9 Kilted)."""
    env = os.environ.get("ROS_DISTRO", "").strip()
    if env:
        return env
    names = {(d.metadata["Name"] or "").lower() for d in metadata.distributions()}
    for name in sorted(names):
        if name.startswith("ros-") and name.endswith("-rclpy") and name != "ros-rclpy":
            return name[len("ros-") : -len("-rclpy")]
    try:
        major = int(metadata.version("ros-rclpy").split(".")[0])
    except (metadata.PackageNotFoundError, ValueError):
        return "unknown"
    return {3: "humble", 7: "jazzy", 9: "kilted"}.get(major, "unknown")


def contract_history(topic: str, window: int, depth: int = 0) -> tuple[int, int] | None:
    """``(history, depth)`` the contract's publishers of ``topic`` (a contract
    name, ``cnc/setpoint``) use (rmw's numbers: 1 KEEP_LAST), or None for a
    topic the contract does not publish itself (``/diagnostics``). DDS does
    not tell a reader the writer's history, so the graph reports UNKNOWN and
    depth 0; the recorder fills in what the contract says (``depth``: the
    run's :func:`cnc_ros.contract.queue_depth`, 0: from the window)."""
    keep_last = 1
    if topic in (c.TOPIC_SETPOINT, c.TOPIC_CONTOUR_ERROR, c.feedback_topic("x"), c.feedback_topic("y")):
        return keep_last, depth or c.data_depth(window)
    if topic in (
        c.TOPIC_RUN_INFO,
        c.TOPIC_PROGRAM_END,
        c.TOPIC_SUMMARY,
        c.drive_params_topic("x"),
        c.drive_params_topic("y"),
        c.drive_latency_topic("x"),
        c.drive_latency_topic("y"),
    ):
        return keep_last, 1
    if topic == c.TOPIC_ANALYSIS_ACK:
        return keep_last, 16
    if topic == c.TOPIC_CLOCK:
        return keep_last, 10
    return None


def bag_qos(profile, history_depth: tuple[int, int] | None = None):
    """rosbags' :class:`Qos` of an rclpy ``QoSProfile`` (as the graph reports a
    publisher's offer: history UNKNOWN and depth 0 come from DDS, which does
    not share them, unless ``history_depth`` gives them, see
    :func:`contract_history`; infinite durations are ``RMW_DURATION_INFINITE``)."""
    from rosbags.interfaces import (  # lazy: rosbags loads only when this is used
        Qos,
        QosDurability,
        QosHistory,
        QosLiveliness,
        QosReliability,
        QosTime,
    )

    t = lambda d: QosTime(*divmod(int(d.nanoseconds), 1_000_000_000))  # noqa: E731
    hist, depth = (int(profile.history), int(profile.depth)) if history_depth is None else history_depth
    return Qos(
        history=QosHistory(hist),
        depth=int(depth),
        reliability=QosReliability(int(profile.reliability)),
        durability=QosDurability(int(profile.durability)),
        deadline=t(profile.deadline),
        lifespan=t(profile.lifespan),
        liveliness=QosLiveliness(int(profile.liveliness)),
        liveliness_lease_duration=t(profile.liveliness_lease_duration),
        avoid_ros_namespace_conventions=bool(profile.avoid_ros_namespace_conventions),
    )


_CHECKPOINT = ("checkpoint",)  # a queue item: bring file and metadata.yaml up to date
_DRAIN_PAUSE_S = 0.02  # the background writer's pause when its queue is empty
_HAND_OVER = 64  # background: messages handed to the writer thread at once (one queue put)
# an MCAP Message record's head: opcode 0x05, record length (u64), channel id (u16),
# sequence (u32, 0), log time and publish time (u64 ns), then the data
_MCAP_MESSAGE = struct.Struct("<BQHIQQ")
_MCAP_MESSAGE_FIELDS = 22  # the record's length without the data
_MCAP_CHUNK_BYTES = 2**20  # rosbags' McapWriter closes a chunk past this many bytes


def _add_type_hash_to_channels(writer) -> None:
    """Make the writer's MCAP channels carry ``topic_type_hash`` (the type's
    RIHS01 hash) beside ``offered_qos_profiles``, as Jazzy's rosbag2 MCAP
    storage writes them; rosbags writes the QoS alone. The channel record is
    otherwise rosbags' own (tests/bags/test_bag_layout.py reads both keys back)."""
    storage = getattr(writer, "storage", None)
    if storage is None or not hasattr(storage, "channels") or not hasattr(storage, "chunk"):
        return

    from rosbags.rosbag2 import storage_mcap as sm  # lazy: rosbags loads only when this is used

    def add_connection(connection, offered_qos_profiles: str) -> None:
        metadata = BytesIO()
        # an MCAP map: u32 byte length, then key and value strings
        body = BytesIO()
        for key, value in (("offered_qos_profiles", offered_qos_profiles), ("topic_type_hash", connection.digest)):
            sm.write_string(body, key)
            sm.write_string(body, value)
        metadata.write(body.getvalue())
        storage.channels.append(
            sm.Channel(
                connection.id,
                connection.msgtype,
                connection.topic,
                connection.ext.serialization_format,
                metadata.getvalue(),
            )
        )
        storage.channel_stats[connection.id] = 0
        sm.write_channel(storage.chunk.bio, storage.channels[-1], storage.schemas)

    storage.add_connection = add_connection


class BagWriteError(OutputFileError):
    """The bag could not be written on (a full disk, an I/O error).

    The recorder has cut its MCAP file back to the end of its last
    checkpoint (:meth:`BagRecorder.checkpoint`: every message before it in
    whole chunks on disk) and left the metadata.yaml of that checkpoint, so
    the two agree and the bag reads as an interrupted recording of its
    first ``kept_samples`` samples."""

    def __init__(self, path, reason: str, kept_samples: int):
        super().__init__(path, "bag", reason)
        self.kept_samples = kept_samples
        kept = f"the first {kept_samples:,} samples" if kept_samples else "no sample"
        self.args = (f"{self.args[0]}; it keeps {kept} (up to its last checkpoint, readable)",)

    def __str__(self) -> str:
        return str(self.args[0])


class BagRecorder:
    """Writes a run's topics into a new bag directory (never overwrites).

    Topics are written by their contract names (``cnc/setpoint``; a fully
    qualified name is taken too) and stored fully qualified in ``namespace``
    (``/cnc/setpoint``, ``/cell4/cnc/setpoint``). A topic's connection is
    added when its first message is written, with the QoS profiles its
    publishers offer at that moment (``offered(name)``, a list of rosbags
    :class:`Qos`, as rosbag2's recorder takes them from the graph):
    metadata.yaml then holds them as rosbag2 writes version 8, one YAML
    string of the profile list per topic, which ``ros2 bag play`` reads to
    offer the same reliability and durability. ``ros_distro`` is the real
    distribution (rosbags itself writes ``rosbags`` there).

    With ``background=True`` the writes go through a queue to a thread of
    their own, so the caller (the analysis' executor) only appends the bytes
    to a list, handed over :data:`_HAND_OVER` at a time (and at every
    :meth:`checkpoint`, at a new topic's connection and at :meth:`close`), in
    the order they came (the offered QoS is still asked for in the caller's
    thread). The thread writes each batch straight into the MCAP chunk
    (:meth:`_write_many`): the same bytes rosbags' ``Writer.write`` writes,
    at a fraction of its cost. :meth:`close` writes what is queued, then
    closes the bag. An error of the writer thread is raised by a later
    :meth:`write` or by :meth:`close`.

    A write that fails with an OSError (a full disk) ends the recording: the
    MCAP file is cut back to the end of the last :meth:`checkpoint` (in
    background mode one is also made whenever a chunk is full), whose
    metadata.yaml is the one left, and :class:`BagWriteError` says how many
    samples that keeps. The recorder is closed from then on: a later
    :meth:`write` raises the same error, :meth:`close` does nothing."""

    def __init__(
        self,
        path: str | Path,
        topics: dict[str, str] = RUN_TOPICS,
        background: bool = False,
        offered=None,
        distro: str | None = None,
        namespace: str = "/",
    ):
        from rosbags.rosbag2 import StoragePlugin, Writer  # rosbags only when a bag is read or written

        self.path = Path(path)
        if self.path.exists():
            raise ValueError(f"bag directory {self.path} already exists; not overwriting it")
        self.store = typestore()
        self.writer = Writer(self.path, version=BAG_VERSION, storage_plugin=StoragePlugin.MCAP)
        self.writer.open()
        self._fast = _fast_mcap(self.writer)
        _add_type_hash_to_channels(self.writer)
        self.types = dict(topics)
        self.namespace = namespace
        self.by_name = {c.qualified(t, namespace): t for t in topics}
        self.offered = offered or (lambda name: [])
        self.distro = distro or ros_distro()
        self.conns = {}  # topic -> connection (the writer's thread's)
        self._announced: set = set()  # topics whose connection is made or queued (the caller's thread's)
        self.counts = {t: 0 for t in topics}
        self.closed = False
        self._queue = None
        self._thread = None
        self._pending: list | None = None  # background: (topic, t_ns, data) not yet handed to the thread
        self._error: BaseException | None = None
        self._on_disk = dict(self.counts)  # what the writer has written (the writer thread's, in background)
        self.writer_cpu_s: float | None = None  # the writer thread's CPU time, once it has ended (background)
        # (MCAP bytes, messages per topic) at the last checkpoint: what a write error cuts the bag back to
        self._kept: tuple[int, dict] = (self.writer.storage.bio.tell() if self._fast else 0, dict(self.counts))
        self.failed: BagWriteError | None = None
        if background:
            self._queue = queue.SimpleQueue()
            self._pending = []
            self._thread = threading.Thread(target=self._drain, name="bag-writer", daemon=True)
            self._thread.start()
        self.checkpoint()  # metadata.yaml from the start: a crashed recording stays a bag

    def _do(self, item) -> None:
        """One queue item: a checkpoint, a new connection, or a batch of messages."""
        if item is _CHECKPOINT:
            self._checkpoint_now()
        elif isinstance(item, tuple):  # ("connect", topic, offered profiles)
            _, topic, offers = item
            self.conns[topic] = self.writer.add_connection(
                c.qualified(topic, self.namespace), self.types[topic], typestore=self.store, offered_qos_profiles=offers
            )
        else:
            self._write_many(item)

    def _drain(self) -> None:
        """The writer thread: everything queued, in order, then a pause, so the
        thread takes the GIL once per batch and a put never has to wake it."""

        q = self._queue
        while True:
            try:
                item = q.get_nowait()
            except queue.Empty:
                time.sleep(_DRAIN_PAUSE_S)
                continue
            if item is None:
                self.writer_cpu_s = time.thread_time()
                return
            if self._error is None:
                try:
                    self._do(item)
                except BaseException as exc:  # noqa: BLE001 - handed to the caller's thread
                    self._error = exc

    def _write_many(self, items: list) -> None:
        """Write ``(topic, t_ns, data)`` messages in order: as rosbags'
        ``Writer.write`` for each would (the same file, byte for byte:
        tests/bags/test_bag_writer_batch.py), with its bookkeeping of times, counts and
        chunks done here, when the bag is rosbags' uncompressed MCAP (else by
        ``Writer.write``)."""
        w = self.writer
        st = w.storage
        on_disk = self._on_disk
        if not self._fast:
            for topic, t_ns, data in items:
                w.write(self.conns[topic], int(t_ns), bytes(data))
                on_disk[topic] += 1
            return
        conns, head = self.conns, _MCAP_MESSAGE.pack
        w_counts, ch_stats = w.counts, st.channel_stats
        chunk = st.chunk
        pos = chunk.bio.tell()  # where the next record goes (what bio.tell() would say)
        parts = []  # records not yet written to the chunk, from pos0 on
        for topic, t_ns, data in items:
            cid = conns[topic].id
            t = int(t_ns)
            # Writer.write
            w_counts[cid] += 1
            if t < w.min_timestamp:
                w.min_timestamp = t
            if t > w.max_timestamp:
                w.max_timestamp = t
            # McapWriter.write
            if t < st.message_start_time:
                st.message_start_time = t
            if t > st.message_end_time:
                st.message_end_time = t
            ch_stats[cid] += 1
            if t < chunk.message_start_time:
                chunk.message_start_time = t
            if t > chunk.message_end_time:
                chunk.message_end_time = t
            chunk.msgs[cid].append((t, pos))
            n = len(data)
            parts.append(head(0x05, _MCAP_MESSAGE_FIELDS + n, cid, 0, t, t))
            parts.append(data)
            pos += _MCAP_MESSAGE.size + n
            on_disk[topic] += 1
            if pos > _MCAP_CHUNK_BYTES:
                chunk.bio.write(b"".join(parts))
                parts = []
                self._checkpoint_now()  # the chunk goes to disk, described: a full disk keeps every whole chunk
                chunk = st.chunk
                pos = chunk.bio.tell()
        if parts:
            chunk.bio.write(b"".join(parts))

    def _hand_over(self) -> None:
        if self._pending:
            self._queue.put(self._pending)
            self._pending = []

    def _submit(self, item) -> None:
        """A checkpoint or a connection, after every message written before it."""
        if self._queue is not None:
            self._hand_over()
            self._queue.put(item)
        else:
            self._foreground(item)

    def _announce(self, topic: str) -> None:
        if topic not in self._announced:
            self._announced.add(topic)
            self._submit(("connect", topic, list(self.offered(c.qualified(topic, self.namespace)))))

    def checkpoint(self) -> None:
        """Every message so far on disk and in metadata.yaml (see :mod:`bag_recovery`);
        in background mode the writer thread does it after the messages queued before."""
        if not self.closed:
            self._submit(_CHECKPOINT)

    def _checkpoint_now(self) -> None:
        checkpoint(self.writer, {c.qualified(t, self.namespace): n for t, n in self._on_disk.items()}, self.distro)
        if self._fast:  # rosbags' uncompressed MCAP: its file offset is what a failed write cuts back to
            self._kept = (self.writer.storage.bio.tell(), dict(self._on_disk))

    def _foreground(self, item) -> None:
        """One item done in the caller's thread; a write error ends the recording."""
        try:
            self._do(item)
        except OSError as exc:
            raise self._salvage(exc) from None

    def _salvage(self, exc: BaseException) -> BagWriteError:
        """Cut the bag back to its last checkpoint after a failed write (class doc)."""
        if self.failed is not None:
            return self.failed
        self.closed = True
        if self._thread is not None:  # the writer thread does nothing more after its error: let it end
            self._queue.put(None)
            self._thread.join()
        offset, counts = self._kept
        storage = self.writer.storage
        with contextlib.suppress(OSError, AttributeError):
            storage.bio.close()  # what is still buffered lies after the checkpoint: it may fail to go out
        if self._fast:
            with contextlib.suppress(OSError):
                os.truncate(storage.path, offset)  # freeing bytes works on a full disk
        with contextlib.suppress(OSError):
            self.writer.metapath.with_suffix(".yaml.tmp").unlink(missing_ok=True)  # a checkpoint cut short
        data = [n for t, n in counts.items() if t in _DATA_TOPICS]
        reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
        self.failed = BagWriteError(self.path, reason, min(data) if data else 0)
        return self.failed

    def write(self, topic: str, t_ns: int, data: bytes) -> None:
        if self.failed is not None:
            raise self.failed
        topic = self.by_name.get(topic, topic)
        if topic not in self._announced:
            self._announce(topic)
        self.counts[topic] += 1
        if self._pending is not None:
            self._pending.append((topic, t_ns, data))
            if len(self._pending) >= _HAND_OVER:
                if self._error is not None:
                    self._raise_error()
                self._hand_over()
            return
        try:
            self.writer.write(self.conns[topic], int(t_ns), bytes(data))
        except OSError as exc:
            raise self._salvage(exc) from None
        self._on_disk[topic] += 1

    def _raise_error(self):
        """The writer thread's error, in the caller's thread."""
        exc = self._error
        if isinstance(exc, OSError):
            raise self._salvage(exc) from None
        raise RuntimeError(f"writing the bag {self.path} failed: {exc}") from exc

    def write_string(self, topic: str, t_ns: int, text: str) -> None:
        String = self.store.types["std_msgs/msg/String"]
        self.write(topic, t_ns, self.store.serialize_cdr(String(data=text), "std_msgs/msg/String"))

    def close(self) -> None:
        """Close the bag; ``ros_distro`` goes into metadata.yaml and into the
        copy of it that the MCAP file holds."""
        if self.closed:
            return
        for topic in self.types:  # every topic recorded is listed, as rosbag2 lists a topic without messages
            self._announce(topic)
        if self._thread is not None:
            self._hand_over()
            self._queue.put(None)
            self._thread.join()
            self._thread = None
            if isinstance(self._error, OSError):
                raise self._salvage(self._error) from None
        self.closed = True
        pattern = re.compile(r"^(\s*ros_distro: )rosbags$", re.M)
        fix = lambda text: pattern.sub(lambda m: m.group(1) + self.distro, text)  # noqa: E731
        storage = self.writer.storage
        close_storage = storage.close
        storage.close = lambda version, text: close_storage(version, fix(text))
        meta = self.path / "metadata.yaml"
        kept = meta.with_name(".metadata.yaml.checkpoint")  # rosbags rewrites metadata.yaml in place
        os.replace(meta, kept)
        try:
            self.writer.close()  # the summary section, the footer and metadata.yaml
            write_atomic(meta, fix(meta.read_text()), "bag's metadata")
        except OSError as exc:
            os.replace(kept, meta)  # the last checkpoint's, which the salvage cuts the MCAP back to
            raise self._salvage(exc) from None
        kept.unlink()
        if self._error is not None:  # not an OSError (that one was salvaged above)
            self._raise_error()


def _fast_mcap(writer) -> bool:
    """Whether :meth:`BagRecorder._write_many` may write into ``writer``'s
    chunk itself: rosbags' uncompressed MCAP storage, with the attributes
    its ``write`` keeps (rosbags 0.11)."""
    from rosbags.rosbag2.enums import CompressionMode  # lazy: rosbags loads only when this is used

    st = writer.storage
    return (
        type(st).__name__ == "McapWriter"
        and writer.compression_mode == CompressionMode.NONE
        and all(hasattr(writer, a) for a in ("counts", "min_timestamp", "max_timestamp"))
        and all(
            hasattr(st, a) for a in ("chunk", "channel_stats", "message_start_time", "message_end_time", "close_chunk")
        )
    )


# the named layout of the samples a graph run leaves (live in the analysis node, offline from its bag);
# the messages carry them as the topic contract says (cnc_ros.contract):
#   setpoint JointState: position [x, y], velocity [vx, vy]
#   feedback JointState: position [enc, load], velocity [vel, vel], effort [current, dac]
SP_X, SP_Y, SP_VX, SP_VY = range(4)  # columns of RunSamples.sp [m, m, m/s, m/s]
FB_ENC, FB_LOAD, FB_VEL, FB_CUR, FB_DAC = range(5)  # columns of RunSamples.fb[axis] [m, m, m/s, A, V]
HAVE_SETPOINT, HAVE_X, HAVE_Y = 1, 2, 4  # presence bits of RunSamples.have
HAVE_ALL = HAVE_SETPOINT | HAVE_X | HAVE_Y
HAVE_BIT = {c.TOPIC_SETPOINT: HAVE_SETPOINT, c.feedback_topic("x"): HAVE_X, c.feedback_topic("y"): HAVE_Y}


@dataclass
class RunSamples:
    """Samples of a run by index k, as the analysis holds them (layout above)."""

    n: int
    sp: np.ndarray = field(init=False)  # (n, 4): SP_X, SP_Y, SP_VX, SP_VY
    fb: dict = field(init=False)  # axis -> (n, 5): FB_ENC, FB_LOAD, FB_VEL, FB_CUR, FB_DAC
    have: np.ndarray = field(init=False)  # HAVE_* bits

    def store(self, topic: str, k: int, pos, vel, eff) -> bool:
        """Hold sample ``k`` of ``topic`` (a setpoint or a feedback message's
        fields); True if that sample was already held (a duplicate)."""
        bit = HAVE_BIT[topic]
        if bit == HAVE_SETPOINT:
            self.sp[k] = (pos[0], pos[1], vel[0], vel[1])
        else:
            self.fb["x" if bit == HAVE_X else "y"][k] = (pos[0], pos[1], vel[0], eff[0], eff[1])
        dup = bool(self.have[k] & bit)
        self.have[k] |= bit
        return dup

    def store_block(self, topic: str, k: np.ndarray, pos: np.ndarray, vel: np.ndarray, eff: np.ndarray) -> int:
        """:meth:`store` for a block of messages of one topic at once (``k``
        in range; ``pos``, ``vel``, ``eff`` with one row per message); returns
        the number of duplicates (already held, or twice in the block). A
        sample given twice in the block keeps its last message, as one
        :meth:`store` per message in order does."""
        bit = HAVE_BIT[topic]
        had = (self.have[k] & bit) != 0
        fresh = np.sort(k[~had])  # in order already, as a rule: cheap
        dups = int(np.count_nonzero(had)) + int(np.count_nonzero(fresh[1:] == fresh[:-1]))
        if dups:
            rows = last_of_each(k)
            k, pos, vel, eff = k[rows], pos[rows], vel[rows], eff[rows]
        if bit == HAVE_SETPOINT:
            self.sp[k, SP_X : SP_Y + 1] = pos[:, 0:2]
            self.sp[k, SP_VX : SP_VY + 1] = vel[:, 0:2]
        else:
            f = self.fb["x" if bit == HAVE_X else "y"]
            f[k, FB_ENC : FB_LOAD + 1] = pos[:, 0:2]
            f[k, FB_VEL] = vel[:, 0]
            f[k, FB_CUR : FB_DAC + 1] = eff[:, 0:2]
        self.have[k] |= bit
        return dups

    def store_run(self, topic: str, k0: int, pos: np.ndarray, vel: np.ndarray, eff: np.ndarray) -> int:
        """:meth:`store_block` for the consecutive samples ``k0``, ``k0 + 1``, ...
        (one row each, all in range), by slices; returns the number of duplicates."""
        bit = HAVE_BIT[topic]
        m = pos.shape[0]
        if bit == HAVE_SETPOINT:
            self.sp[k0 : k0 + m, SP_X : SP_Y + 1] = pos[:, 0:2]
            self.sp[k0 : k0 + m, SP_VX : SP_VY + 1] = vel[:, 0:2]
        else:
            f = self.fb["x" if bit == HAVE_X else "y"]
            f[k0 : k0 + m, FB_ENC : FB_LOAD + 1] = pos[:, 0:2]
            f[k0 : k0 + m, FB_VEL] = vel[:, 0]
            f[k0 : k0 + m, FB_CUR : FB_DAC + 1] = eff[:, 0:2]
        have = self.have[k0 : k0 + m]
        dup = int(np.count_nonzero(have & bit))
        have |= bit
        return dup

    def __post_init__(self):
        self.sp = np.full((self.n, 4), np.nan)
        self.fb = {ax: np.full((self.n, 5), np.nan) for ax in AXES}
        self.have = np.zeros(self.n, dtype=np.uint8)

    def complete_prefix(self) -> int:
        """Number of leading samples that have all three messages."""
        bad = np.nonzero(self.have != HAVE_ALL)[0]
        return int(bad[0]) if bad.size else self.n


def last_of_each(k: np.ndarray) -> np.ndarray:
    """Row numbers of the last occurrence of each distinct value of ``k``."""
    _, first_from_end = np.unique(k[::-1], return_index=True)
    return k.size - 1 - first_from_end


def machine_from_params(px: dict, py: dict, name: str = "machine") -> Machine:
    return Machine(
        DriveParams.from_mapping(px, where="x drive_params"),
        DriveParams.from_mapping(py, where="y drive_params"),
        name=name,
    )


def result_from_samples(
    spec: RunSpec,
    machine: Machine,
    s: RunSamples,
    n_used: int | None = None,
    fault_samples: dict | None = None,
    cross_coupling: dict | None = None,
) -> SimResult:
    """A :class:`SimResult` of the first ``n_used`` samples of a graph run."""
    n = s.n if n_used is None else n_used
    axes = {}
    for ax, i_cmd, i_vel in (("x", SP_X, SP_VX), ("y", SP_Y, SP_VY)):
        p = machine.axis(ax)
        f = s.fb[ax][:n]
        # the feedback in the kernel's output layout: the DAC word from the held voltage, the flags
        # from saturation (against the DAC's limit: Umax, or the word's full scale where lower)
        # and the fault the drive reported on /diagnostics
        out = np.zeros((n, N_O))
        out[:, O_ENC], out[:, O_LOAD], out[:, O_VEL] = f[:, FB_ENC], f[:, FB_LOAD], f[:, FB_VEL]
        out[:, O_CUR], out[:, O_DAC] = f[:, FB_CUR], f[:, FB_DAC]
        out[:, O_WORD] = f[:, FB_DAC] / p.kc_v_per_bit
        flags = np.where(np.abs(f[:, FB_DAC]) >= p.dac_limit_v * (1 - 1e-12), FLAG_SATURATED, 0)
        k0 = (fault_samples or {}).get(ax)
        if k0 is not None and k0 < n:
            flags[k0:] |= FLAG_FAULT
            flags[k0] |= FLAG_FAULT_TRIPPED
        out[:, O_FLAGS] = flags
        axes[ax] = AxisResult.from_outputs(s.sp[:n, i_cmd].copy(), s.sp[:n, i_vel].copy(), out)
    o = spec.options
    cfg = {
        "ts_rule": o.ts_rule,
        "scheme": o.scheme,
        "blu_m": list(spec.blu_m) if o.quantize_setpoints else None,
        "accel_m_s2": o.accel_m_s2,
        "settle_s": o.settle_s,
        "mode": spec.mode,
        "window": spec.window,
        "planner": None if o.planner is None else o.planner.to_dict(),
    }
    if cross_coupling and cross_coupling.get("kcc"):
        cfg["cross_coupling"] = dict(cross_coupling)
    return SimResult.from_axes(
        spec.interpolator, machine, axes["x"], axes["y"], cfg, spec, n_samples=n, replace_config=True
    )


def graph_extra(
    n: int,
    n_ok: int,
    received: dict,
    duplicates: dict,
    out_of_range: int,
    program_end: dict | None,
    bag: Path,
    interrupted: bool,
    run_id: str = "",
    stalled: dict | None = None,
    sent: int | None = None,
    drives: dict | None = None,
) -> GraphSummary:
    """The graph's part of a run summary (live and offline alike): what
    arrived per topic, what is missing (gaps), duplicates, complete samples;
    a realtime run's latency report comes in the interpolator's program end.
    ``sent``: how many samples (0 .. sent - 1) the interpolator sent, when a
    run ended before all ``n`` were (the gaps are counted among those).
    ``drives``: realtime, each axis' ``/cnc/<axis>/latency`` message (its
    receive lateness report and scheduling)."""
    expect = n if sent is None else max(0, min(n, int(sent)))
    drives = drives or {}
    scheduling = {}
    if (program_end or {}).get("rt") is not None:
        scheduling["interpolator"] = (program_end or {})["rt"]
    for ax, d in sorted(drives.items()):
        if d.get("rt") is not None:
            scheduling[f"{ax}_drive"] = d["rt"]
    missing = {t: int(max(0, expect - v + duplicates[t])) for t, v in received.items()}
    return GraphSummary(
        received={t: int(v) for t, v in received.items()},
        missing=missing,
        duplicates={t: int(v) for t, v in duplicates.items()},
        out_of_range=int(out_of_range),
        complete_samples=int(n_ok),
        program_end=program_end,
        bag=str(bag),
        run_id=run_id,
        gaps=int(sum(missing.values())),
        received_samples=int(n_ok),
        latency=LatencyReport.from_dict((program_end or {}).get("latency")),
        interrupted=bool(interrupted),
        stalled=StallReport.from_dict(stalled),
        drive_latency={ax: LatencyReport.from_dict(d.get("latency")) for ax, d in sorted(drives.items())},
        scheduling=scheduling,
    )


@dataclass
class BagContents:
    info: dict  # the run spec as recorded (JSON)
    spec: RunSpec  # ... and read back
    machine: Machine
    samples: RunSamples
    counts: dict
    duplicates: dict
    program_end: dict | None
    summary: dict | None
    fault_samples: dict
    setpoint_log_ns: np.ndarray  # receive time of each setpoint k in the bag (NaN where missing)
    cross_coupling: dict | None = None
    recovered: str | None = None  # for an unclosed or damaged bag: what was recovered (see bag_messages)
    # "closed"; "recording" (a process writes it now); "unclosed" (its recorder stopped before closing
    # it); "corrupt" (closed, but chunks or records of it are damaged)
    state: str = "closed"
    drives: dict = field(default_factory=dict)  # realtime: each axis' /cnc/<axis>/latency message (JSON)


@dataclass
class BagMessages:
    """The messages of a bag as columns: ``channels`` (id -> (topic, message
    type)), and per message its channel id, log time [ns] and CDR bytes, in
    the order :func:`bag_messages` gives. Iterating gives ``(topic, message
    type, log time, CDR bytes)`` per message."""

    channels: dict
    channel: np.ndarray  # (m,) int64
    time_ns: np.ndarray  # (m,) int64
    data: list

    @classmethod
    def of_scan(cls, scan, time_order: bool) -> BagMessages:
        ch = np.asarray(scan.msg_channel, dtype=np.int64)
        t = np.asarray(scan.msg_time_ns, dtype=np.int64)
        data = scan.msg_data
        if time_order and t.size and (np.diff(t) < 0).any():
            order = np.argsort(t, kind="stable")  # equal times stay in file order
            ch, t, data = ch[order], t[order], [data[i] for i in order.tolist()]
        return cls(dict(scan.channels), ch, t, data)

    def __len__(self) -> int:
        return len(self.data)

    def __iter__(self):
        chs = self.channels
        return ((*chs[cid], t, raw) for cid, t, raw in zip(self.channel.tolist(), self.time_ns.tolist(), self.data))

    def topic_counts(self) -> dict:
        """Messages per topic, the topics in the order of their first message."""
        ids, first, n = np.unique(self.channel, return_index=True, return_counts=True)
        out: dict = {}
        for i in np.argsort(first, kind="stable").tolist():
            topic = self.channels[int(ids[i])][0]
            out[topic] = out.get(topic, 0) + int(n[i])
        return out

    def rows(self, topics) -> np.ndarray:
        """Indices of the messages on any of ``topics``, in order."""
        ids = [cid for cid, (topic, _) in self.channels.items() if topic in topics]
        return np.flatnonzero(np.isin(self.channel, ids))


@dataclass(frozen=True)
class BagState:
    """What :func:`bag_messages` found besides the messages: ``state`` (see
    :attr:`BagContents.state`) and ``note``, one line saying it (None for a
    closed, sound bag)."""

    state: str = "closed"
    note: str | None = None


def bag_messages(path: str | Path) -> tuple[BagMessages, str | None]:
    """``(messages, recovered)``: every message of the bag at ``path``
    (:class:`BagMessages`) and None for a closed bag, in the order rosbags'
    reader gives them (by log time, equal times in file order); or, for an
    unclosed or truncated bag (a crashed recorder, or one still at work),
    the messages of its complete prefix in file order
    (:func:`bag_recovery.scan_mcap`) and a line saying so; a chunk whose
    content is damaged (zeroed bytes) is skipped and named. Raises
    ValueError naming the path when it is no bag."""
    msgs, st = bag_messages_state(path)
    return msgs, st.note


def bag_messages_state(path: str | Path) -> tuple[BagMessages, BagState]:
    """:func:`bag_messages` with the bag's :class:`BagState`."""
    path = Path(path)
    if not path.is_dir():
        raise ValueError(f"{path} is not a rosbag2 bag directory")
    mcap = mcap_file(path)
    if mcap is None:
        if (path / "metadata.yaml").is_file():
            raise ValueError(f"bag {path} has a metadata.yaml but not one .mcap file (only MCAP bags are read)")
        raise ValueError(f"{path} is not a rosbag2 bag directory (no metadata.yaml, no .mcap file)")
    writer = None
    if (path / "metadata.yaml").is_file() and is_closed(mcap):
        scan = scan_mcap(mcap)
        if scan.closed and not scan.stopped_by:
            # every record read, footer included: a record walk costs about a microsecond per
            # message, where rosbags' reader (a heap merge of per-message objects) costs tens
            msgs = BagMessages.of_scan(scan, time_order=True)
            if not scan.corrupt:
                return msgs, BagState()
            return msgs, BagState("corrupt", _corrupt_note(path, mcap, scan, len(msgs)))
        from rosbags.highlevel import AnyReader  # rosbags only when a bag is read or written

        try:
            with AnyReader([path], default_typestore=typestore()) as reader:
                ids = {conn.id: (conn.topic, conn.msgtype) for conn in reader.connections}
                cols = ([], [], [])
                for conn, t, raw in reader.messages(connections=reader.connections):
                    cols[0].append(conn.id)
                    cols[1].append(t)
                    cols[2].append(raw)
                msgs = BagMessages(ids, np.asarray(cols[0], np.int64), np.asarray(cols[1], np.int64), cols[2])
            # the walk stopped where the index reader went past: the damage is named, not left to "gaps"
            damage = "; ".join([*scan.corrupt, *([scan.stopped_by] if scan.stopped_by else [])])
            if not damage:  # pragma: no cover - a closed file the walk read to its footer comes back above
                return msgs, BagState()
            note = (
                f"bag {path}: {mcap.name} is damaged, {damage}; read the other {len(msgs)} messages "
                "through the file's chunk index (the damaged records' messages are lost)"
            )
            return msgs, BagState("corrupt", note)
        except Exception as exc:  # noqa: BLE001 - a damaged closed bag: read what the file holds
            why = f"{type(exc).__name__}: {exc}"
        else:  # pragma: no cover
            why = ""
    elif not mcap.stat().st_size:
        why = "empty"
    else:
        writer = writer_of(mcap)
        why = "not closed: no end record (MCAP footer); the recorder stopped before it closed the bag"
    scan = scan_mcap(mcap)
    msgs = BagMessages.of_scan(scan, time_order=False)
    if writer is not None:
        # a recording at work: its summary and footer come when it ends; not "interrupted"
        note = (
            f"bag {path} is still being recorded ({writer} is writing {mcap.name}; no end record yet): "
            f"read what it holds so far, {len(msgs)} messages in {scan.end} of {scan.size} bytes"
        )
        return msgs, BagState("recording", note)
    if scan.corrupt:  # an unclosed file with damaged chunks: its recorder stopped too
        return msgs, BagState("unclosed", _corrupt_note(path, mcap, scan, len(msgs), why))
    note = (
        f"bag {path}: {why}; recovered its complete prefix, {len(msgs)} messages "
        f"({scan.end} of {scan.size} bytes" + (f", stopped at {scan.stopped_by})" if scan.stopped_by else ")")
    )
    return msgs, BagState("unclosed", note)


def _corrupt_note(path: Path, mcap: Path, scan, n: int, also: str = "") -> str:
    """One line naming the damaged chunks of ``mcap`` and what was read."""
    first = scan.corrupt[0] + (f"; and {len(scan.corrupt) - 1} more" if len(scan.corrupt) > 1 else "")
    return (
        f"bag {path}: {mcap.name} has {len(scan.corrupt)} corrupt chunk{'s' if len(scan.corrupt) > 1 else ''}, "
        f"{first}; their messages are lost, read the other {n}"
        + (f" ({also}" + (f", stopped at {scan.stopped_by})" if scan.stopped_by else ")") if also else "")
    )


def joint_state_fields(raw: bytes, topic: str, path: Path) -> tuple:
    """``(sec, nanosec, position, velocity, effort)`` of a recorded setpoint or
    feedback (:func:`cnc_ros.cdr.parse_joint_state`), checked for the
    entries the run's contract puts there."""
    try:
        f = parse_joint_state(raw)
    except (ValueError, struct.error) as exc:
        raise ValueError(f"bag {path}: a {topic} message is not a JointState ({exc})") from None
    need = (2, 2, 0) if topic == c.TOPIC_SETPOINT else (2, 1, 2)
    if any(len(v) < n for v, n in zip(f[2:], need)):
        raise ValueError(f"bag {path}: a {topic} message has too few entries for this project's runs")
    return f


def bag_namespace(topics) -> str:
    """The machine namespace of a bag: where its run info is (``/`` for
    ``/cnc/run_info``, ``/cell4`` for ``/cell4/cnc/run_info``)."""
    found = sorted({ns for t in topics if (ns := c.namespace_of(t, c.TOPIC_RUN_INFO)) is not None})
    if len(found) > 1:
        raise ValueError(f"bag holds the runs of several machines ({', '.join(found)}); not one run")
    return found[0] if found else "/"


#: the JointState entries a run's contract puts in each sample topic (position, velocity, effort)
_ENTRIES = {c.TOPIC_SETPOINT: (2, 2, 0), c.feedback_topic("x"): (2, 1, 2), c.feedback_topic("y"): (2, 1, 2)}


def _store_block_of(
    s: RunSamples, topic: str, bufs: list, t_logs: np.ndarray, ts_ns: int, log_ns: np.ndarray, dup: dict
) -> bool:
    """Store a topic's recorded JointStates as one block (numpy columns,
    :func:`cnc_ros.cdr.parse_joint_states`, as the live analysis does)
    when every message has the contract's entries and a whole-sample stamp;
    False (nothing stored) otherwise, for the message-by-message path that
    names the first odd one. The values are the same either way."""
    if not bufs:
        return True
    try:
        blk = parse_joint_states(bufs)
    except (ValueError, struct.error, IndexError):
        return False
    cols = (blk.position, blk.velocity, blk.effort)
    need = _ENTRIES[topic]
    if any(a.shape[1] < n or np.isnan(a[:, :n]).any() for a, n in zip(cols, need)):
        return False  # a message with too few entries (NaN-filled), or NaN values: one by one
    k, rem = np.divmod(blk.stamp_ns, ts_ns)
    if rem.any():
        return False
    ok = (k >= 0) & (k < s.n)
    k = k[ok]
    if topic == c.TOPIC_SETPOINT:
        t = t_logs[ok]
        rows = last_of_each(k)
        log_ns[k[rows]] = t[rows]
    dup[topic] += s.store_block(topic, k, blk.position[ok], blk.velocity[ok], blk.effort[ok])
    return True


def read_bag(path: str | Path) -> BagContents:
    """Read a bag this project recorded (any rosbag2 reader would do too);
    an unclosed one over its complete prefix (``BagContents.recovered``)."""
    path = Path(path)
    store = typestore()
    info = None
    params = {}
    end = summary = None
    fault_samples: dict = {}
    drives: dict = {}
    messages, state = bag_messages_state(path)
    recovered = state.note
    ns = bag_namespace({topic for topic, _ in messages.channels.values()})
    names = {c.qualified(t, ns): t for t in RUN_TOPICS}
    # the channels by contract name (a machine in a namespace records /cell4/cnc/setpoint as cnc/setpoint)
    messages.channels = {cid: (names.get(topic, topic), msgtype) for cid, (topic, msgtype) in messages.channels.items()}
    counts = messages.topic_counts()
    # the samples (three JointStates each) by topic as blocks below; the few other messages one by one
    others = messages.rows([t for t in RUN_TOPICS if t not in HAVE_BIT]).tolist()
    for i in others:
        topic, msgtype = messages.channels[int(messages.channel[i])]
        raw = messages.data[i]
        if msgtype != RUN_TOPICS[topic]:
            continue
        try:
            msg = store.deserialize_cdr(raw, msgtype)
            if topic == c.TOPIC_RUN_INFO:
                info = json.loads(msg.data)
            elif topic in (c.drive_params_topic("x"), c.drive_params_topic("y")):
                d = json.loads(msg.data)
                params[d["axis"]] = d["params"]
                params["machine_name"] = d.get("machine", "from bag")
                params["cross_coupling"] = d.get("cross_coupling")
            elif topic == c.TOPIC_PROGRAM_END:
                end = json.loads(msg.data)
            elif topic in (c.drive_latency_topic("x"), c.drive_latency_topic("y")):
                d = json.loads(msg.data)
                drives[d["axis"]] = d
            elif topic == c.TOPIC_SUMMARY:
                summary = json.loads(msg.data)
            elif topic == c.TOPIC_DIAGNOSTICS:
                for st in c.own_statuses(msg.status, ns):
                    vals = {kv.key: kv.value for kv in st.values}
                    ax = st.hardware_id.removeprefix("axis_")
                    fs = int(vals.get("fault_sample", -1))
                    if fs >= 0 and ax in AXES:
                        fault_samples[ax] = fs
        except (ValueError, KeyError, TypeError, AttributeError, IndexError, struct.error) as exc:
            raise ValueError(f"bag {path}: a {topic} message cannot be read ({type(exc).__name__}: {exc})") from None
    if info is None:
        raise ValueError(
            f"bag {path} has no {c.TOPIC_RUN_INFO} message: not a run of this project"
            + (f" ({recovered})" if recovered else "")
        )
    missing = [ax for ax in AXES if ax not in params]
    if missing:
        raise ValueError(f"bag {path} has no drive parameters for axis {', '.join(missing)}")
    spec = RunSpec.from_dict(info)
    ts_ns = spec.interpolator.ts_ns
    s = RunSamples(spec.interpolator.n_samples)
    dup = {c.TOPIC_SETPOINT: 0, c.feedback_topic("x"): 0, c.feedback_topic("y"): 0}
    log_ns = np.full(s.n, np.nan)
    for topic in HAVE_BIT:
        rows = messages.rows([topic])
        bufs, t_logs = [messages.data[i] for i in rows.tolist()], messages.time_ns[rows]
        if not _store_block_of(s, topic, bufs, t_logs, ts_ns, log_ns, dup):
            for raw, t_log in zip(bufs, t_logs.tolist()):  # one by one: the first odd message is named as it is met
                sec, nsec, pos, vel, eff = joint_state_fields(raw, topic, path)
                k = c.k_of(sec, nsec, ts_ns)
                if not 0 <= k < s.n:
                    continue
                if topic == c.TOPIC_SETPOINT:
                    log_ns[k] = t_log
                dup[topic] += s.store(topic, k, pos, vel, eff)
    machine = machine_from_params(params["x"], params["y"], name=params.get("machine_name", "from bag"))
    return BagContents(
        info,
        spec,
        machine,
        s,
        counts,
        dup,
        end,
        summary,
        fault_samples,
        log_ns,
        params.get("cross_coupling"),
        recovered,
        state.state,
        drives,
    )


#: cnc-replay's ``--timing`` while it runs (set by :func:`cnc_bringup.replay.main`), for
#: :func:`check_replayable` called without one
REPLAY_TIMING: ContextVar[str | None] = ContextVar("replay_timing", default=None)


def check_replayable(bag: BagContents, path, timing: str | None = None) -> None:
    """Refuse (ValueError) a bag that lacks setpoints: only a complete
    recording can be replayed (cnc-replay checks before starting a graph).
    With ``timing`` ``original`` (default: :data:`REPLAY_TIMING`), each
    setpoint is due at its recorded time, so those times must not go
    backwards from one sample to the next (a bag whose stamps decrease was
    replayed "100 % late" before)."""
    have_sp = (bag.samples.have & 1).astype(bool)
    if not have_sp.all():
        missing = np.nonzero(~have_sp)[0]
        raise ValueError(
            f"bag {path} lacks {missing.size} of its {bag.samples.n} setpoints (first missing: "
            f"k = {missing[0]}{'; the recording was interrupted' if bag.summary is None else ''}); "
            "only complete recordings can be replayed"
        )
    if (REPLAY_TIMING.get() if timing is None else timing) == ORIGINAL:
        t = np.asarray(bag.setpoint_log_ns, dtype=float)
        back = np.flatnonzero(~(t[1:] >= t[:-1]))  # NaN counts as going back: no time to be due at
        if back.size:
            k = int(back[0]) + 1
            raise ValueError(
                f"bag {path}: --timing original cannot replay it: the recorded time of setpoint k = {k} "
                f"({(t[k] - t[0]) * 1e-6:.3f} ms after k = 0) is before that of k = {k - 1} "
                f"({(t[k - 1] - t[0]) * 1e-6:.3f} ms): its stamps go backwards "
                f"({back.size} time{'s' if back.size > 1 else ''}); use --timing lockstep or realtime"
            )


def result_from_bag(path: str | Path) -> tuple[SimResult, BagContents]:
    bag = read_bag(path)
    n = bag.samples.complete_prefix()
    if n < 2:
        raise ValueError(f"bag {path} holds fewer than 2 complete samples")
    return result_from_samples(bag.spec, bag.machine, bag.samples, n, bag.fault_samples, bag.cross_coupling), bag
