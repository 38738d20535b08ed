"""The ``analysis`` node: pairs setpoints and feedbacks by sample index,
publishes the contour error live, records every topic of the run to a rosbag2
MCAP bag (from raw subscriptions), and at program end writes ``summary.json``
next to the bag and exits.

Output directory layout (``out_dir`` must not hold a bag already)::

    <out_dir>/bag/metadata.yaml, <out_dir>/bag/bag.mcap
    <out_dir>/summary.json

It acknowledges on ``/cnc/analysis/ack`` the highest k it holds complete, so
the interpolator never runs more than a window ahead of it in lockstep. That
publisher is made only once the node is ready (the run info read, its
buffers allocated, the contour error computed once, the setpoint and both
feedback publishers matched, and with ``live_wait_s`` a viewer there): the
interpolator starts the run when it sees it. In realtime mode the analysis
is outside the flow control: its queues (``depth``) hold every sample while
it falls behind, and it takes its messages in bursts (:data:`BATCH_S`
between wake-ups, :func:`cnc_ros.main.spin_until_done`), so that it never
delays the servo path, which runs at real-time priority. It waits for each
drive's receive lateness report (``/cnc/<axis>/latency``) before it writes
the summary.

Per message the executor only queues the raw bytes (for the bag, written by
a thread of its own, and for the analysis); the samples are decoded, stored,
paired and acknowledged per block of ACK_EVERY samples with numpy
(:func:`cnc_ros.cdr.parse_joint_states`); their contour error is
computed per CE_BLOCK samples and goes out as CDR bytes made in one array.
On Ctrl-C it closes the bag (so it opens and holds every sample recorded so far) and writes
a summary of the complete samples, marked ``"interrupted": true``.
"""

from __future__ import annotations

import json
import struct
import sys
import time
from pathlib import Path

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Vector3Stamped
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.clock import Clock as RclpyClock
from rclpy.clock import ClockType
from rclpy.node import Node
from rclpy.serialization import deserialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import String, UInt64

from cnc_analysis.io.bags import (
    FB_CUR,
    FB_DAC,
    FB_ENC,
    FB_LOAD,
    HAVE_ALL,
    RUN_TOPICS,
    SP_X,
    SP_Y,
    BagRecorder,
    BagWriteError,
    RunSamples,
    bag_qos,
    contract_history,
    graph_extra,
    machine_from_params,
    result_from_samples,
)
from cnc_analysis.metrics.contour import contour_error, lag_window_m
from cnc_analysis.metrics.run_summary import RunSummary
from cnc_analysis.metrics.summary import format_summary, summarize
from cnc_analysis.model.machine import AXES
from cnc_base import exits
from cnc_base.files import OutputFileError, write_atomic
from cnc_base.timing import LOCKSTEP
from cnc_interp.runspec import RunSpec
from cnc_ros import contract as c
from cnc_ros.cdr import Vector3StampedEncoder, frame_id_of, header_stamp_ns, pack_uint64, parse_joint_states
from cnc_ros.main import run_node

PARAMS = {
    "out_dir": ("", "run output directory: the bag goes to <out_dir>/bag, the summary to <out_dir>/summary.json"),
    "window": (c.DEFAULT_WINDOW, "lockstep window [samples] (QoS depth)"),
    "stall_timeout_s": (
        5.0,
        "a node whose stream makes no progress this long while the others wait is named and the "
        "run ends (the first sample gets at least FIRST_SAMPLE_GRACE_S = 20 s from the first "
        "setpoint) [s]",
    ),
    "end_timeout_s": (
        10.0,
        "after program end, give up waiting for missing samples after this long without progress [s]",
    ),
    "exit_on_end": (True, "exit once the summary is written"),
    c.PARAM_RUN_ID: ("", c.RUN_ID_DESCRIPTION),
    "live_port": (-1, "live view: serve the run to Foxglove on ws://127.0.0.1:<port> (0: a free port; -1: off)"),
    "live_wait_s": (0.0, "live view: hold the run up to this long (at most 15 s) until a client subscribes [s]"),
    "live_magnify": (1000.0, "live view: magnification of the contour error in the scene's table path"),
    c.PARAM_DEPTH: (0, c.DEPTH_DESCRIPTION),
}
CHECKPOINT_S = 1.0  # the bag's metadata.yaml and file are brought up to date this often [s]
# Once every sample is complete, the run waits this long at most for each
# drive's diagnostics to report that it has processed them all: a drive's
# fault event travels on /diagnostics, not with its feedback, and under load
# it can arrive after the last feedback sample [s]. The drives publish their
# status every second, so a drive that is alive answers well within it.
DRIVE_REPORT_GRACE_S = 3.0
# the first complete sample may take this long after the first setpoint before a
# stream counts as stalled (then stall_timeout_s between samples) [s]
FIRST_SAMPLE_GRACE_S = 20.0
CE_BLOCK = 64  # the contour error is computed and published every this many complete samples (at most a window)
RUN_MAX = 4096  # a block of more consecutive samples than this is stored by index
BATCH_S = 0.005  # realtime: the analysis sleeps this long between bursts of messages [s]


class AnalysisNode(Node):
    def __init__(self, **kwargs):
        super().__init__(kwargs.pop("node_name", "analysis"), **kwargs)
        for name, (default, desc) in PARAMS.items():
            self.declare_parameter(name, default, ParameterDescriptor(description=desc, read_only=True))
        out = self.get_parameter("out_dir").value
        if not out:
            raise ValueError("parameter out_dir is required (the run's output directory)")
        self.out_dir = Path(out)
        self.out_dir.mkdir(parents=True, exist_ok=True)
        if (self.out_dir / "summary.json").exists():
            raise ValueError(f"{self.out_dir / 'summary.json'} already exists; not overwriting a recorded run")
        # each topic's connection carries its publishers' offered QoS, as rosbag2 records it;
        # /clock is global: with machines in namespaces it carries every machine's time, so only a
        # machine in the root namespace records it (the stamps hold the machine time anyway)
        self.record_clock = self.get_namespace() == "/"
        topics = {t: ty for t, ty in RUN_TOPICS.items() if t != c.TOPIC_CLOCK or self.record_clock}
        # (history and depth, which DDS does not share, as the contract's publishers use them)
        window = int(self.get_parameter("window").value)
        self.depth = int(self.get_parameter(c.PARAM_DEPTH).value)
        self.bag = BagRecorder(
            self.out_dir / "bag",
            topics,
            background=True,
            namespace=self.get_namespace(),
            offered=lambda name: [
                bag_qos(i.qos_profile, contract_history(self.bag.by_name[name], window, self.depth))
                for i in self.get_publishers_info_by_topic(name)
            ],
        )
        # the bag thread must not hold the GIL for CPython's default 5 ms when a message comes in
        sys.setswitchinterval(min(sys.getswitchinterval(), 5e-4))
        self.window = int(self.get_parameter("window").value)
        self.end_timeout_s = float(self.get_parameter("end_timeout_s").value)
        self.stall_timeout_s = float(self.get_parameter("stall_timeout_s").value)
        self.stalled: dict | None = None
        self.exit_on_end = bool(self.get_parameter("exit_on_end").value)
        self.run_id = str(self.get_parameter(c.PARAM_RUN_ID).value)
        self.foreign = 0  # messages of other runs, ignored
        self.exit_code = exits.OK
        self.done = False
        self.finished = False
        self.bag_error: BagWriteError | None = None  # the bag could not be written on (a full disk)

        self.spec: RunSpec | None = None
        self.interp = None
        self.samples: RunSamples | None = None
        self.params: dict = {}
        self.cross_coupling: dict | None = None
        self._lag: float | None = None
        self.machine_name = "machine"
        self.fault_samples: dict = {}
        self.drive_next_sample: dict = {}  # per axis: the next sample its drive expects, from its diagnostics
        self.drive_reports: dict = {}  # realtime: per axis, its /cnc/<axis>/latency message
        self.spin_batch_s = 0.0  # realtime: BATCH_S (cnc_ros.main.spin_until_done reads it)
        self.complete_since: float | None = None  # when every sample became complete (monotonic)
        self.program_end: dict | None = None
        self.sent: int | None = None  # samples the interpolator sent, when it announced an early end
        self.unrecorded: list[tuple[str, bytes, int]] = []  # what came before the run info: its log time needs it
        self.lockstep = True
        self.t_machine_ns = 0  # lockstep: the latest sample time k Ts seen
        self.inbox: dict[str, list[bytes]] = {}  # raw samples not yet decoded, by topic
        self.inbox_n = 0
        self.frame_id = self.run_id  # every message of this run carries its id
        self._ce_enc = Vector3StampedEncoder(self.frame_id)
        self.received = {t: 0 for t in (c.TOPIC_SETPOINT, c.feedback_topic("x"), c.feedback_topic("y"))}
        self.inbox = {t: [] for t in self.received}
        self.duplicates = dict.fromkeys(self.received, 0)
        self.out_of_range = 0
        self.ce_done = 0  # contour error published for samples < ce_done
        self.complete_to = 0  # samples < complete_to have setpoint and both feedbacks
        self.stored_to = 0  # no sample >= stored_to has been stored
        self.acked = -1
        self.block = c.ACK_EVERY
        self.take_at = 3 * self.block  # the inbox is decoded once it holds this many messages
        self.last_progress = time.monotonic()  # when a sample last became complete (or the stream started)
        self.stream_t0: float | None = None  # when the watchdog first saw a setpoint
        self.summary: RunSummary | None = None
        self.next_checkpoint = time.monotonic() + CHECKPOINT_S
        self.live = None  # the live view (cnc_analysis.live), with live_port >= 0
        self._sp_recv: list[int] | None = None  # live, realtime: the setpoints' receive times (monotonic ns)
        if int(self.get_parameter("live_port").value) >= 0:
            from cnc_analysis.live.server import LiveView  # foxglove-sdk only with the live view

            self.live = LiveView(
                int(self.get_parameter("live_port").value),
                self.get_namespace(),
                float(self.get_parameter("live_wait_s").value),
                float(self.get_parameter("live_magnify").value),
                log=self.get_logger().info,
            )
            self._sp_recv = []
            self._recv_ns: np.ndarray | None = None

        dq, lq, lqs = c.data_qos(self.window, self.depth), c.latched_qos(), c.latched_sub_qos()
        dqs = c.data_sub_qos(self.window, self.depth)
        self.pub_ce = self.create_publisher(Vector3Stamped, c.TOPIC_CONTOUR_ERROR, dq)
        # the acknowledgement publisher comes once this node is ready (_maybe_ready): the interpolator
        # starts only when it sees it, so the run, realtime too, starts then
        self.pub_ack = None
        self.pub_summary = self.create_publisher(String, c.TOPIC_SUMMARY, lq)
        raw = lambda topic: lambda data: self._on_raw(topic, data)  # noqa: E731
        self.on_data = {t: self._data_callback(t) for t in self.received}  # the data topics' callbacks
        self.create_subscription(String, c.TOPIC_RUN_INFO, raw(c.TOPIC_RUN_INFO), lqs, raw=True)
        for ax in AXES:
            self.create_subscription(String, c.drive_params_topic(ax), raw(c.drive_params_topic(ax)), lqs, raw=True)
            self.create_subscription(String, c.drive_latency_topic(ax), raw(c.drive_latency_topic(ax)), lqs, raw=True)
        # the data topics' subscriptions: this node is ready once each has matched its writer
        self.data_subs = {
            t: self.create_subscription(JointState, t, self.on_data[t], dqs, raw=True) for t in self.received
        }
        self.create_subscription(DiagnosticArray, c.TOPIC_DIAGNOSTICS, raw(c.TOPIC_DIAGNOSTICS), 100, raw=True)
        if self.record_clock:
            self.create_subscription(Clock, c.TOPIC_CLOCK, raw(c.TOPIC_CLOCK), 100, raw=True)
        self.create_subscription(String, c.TOPIC_PROGRAM_END, raw(c.TOPIC_PROGRAM_END), lqs, raw=True)
        # the steady clock: with use_sim_time:=true a ROS-time timer would wait for /clock, which the
        # interpolator publishes only once the run streams (and not at all in realtime mode)
        self.create_timer(0.25, self._watchdog, clock=RclpyClock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info(f"recording to {self.bag.path}")

    def _maybe_ready(self) -> None:
        """Make the acknowledgement publisher (this node is ready) once the
        run info is read and warmed up, every data subscription has matched its
        publisher and, with ``live_wait_s``, a viewer is there (or the wait is
        over).

        Matched by this node's own readers, not only seen in the graph: DDS
        discovers the two ends of a topic one after the other, and a sample a
        reliable writer sends before the reader knows the writer is dropped
        there and sent again only at the writer's next heartbeat (3 s in Fast
        DDS). (The 3 s stall measured at the start of lockstep runs had
        another cause, the first window's burst: see
        :func:`cnc_ros.contract.lockstep_window`.)"""
        if self.pub_ack is not None or self.samples is None:
            return
        if self.live is not None and self.live.wait_s > 0 and not self.live.ready():
            return
        if any(sub.get_publisher_count() < 1 for sub in self.data_subs.values()):
            return
        self.pub_ack = self.create_publisher(UInt64, c.TOPIC_ANALYSIS_ACK, c.ack_qos())

    def _warm_up(self) -> None:
        """The contour error and the block decoding once, on the run's first
        two path samples, before this node says it is ready."""
        assert self.samples is not None, "the run info came first"
        n = min(2, self.samples.n)
        if n < 1:
            return
        pos = self.interp.sample(0)[0]
        pts = np.tile(np.asarray(pos, dtype=float), (n, 1))
        contour_error(self.interp.program, pts, self.interp.segment[:n], path_s=self.interp.path_s[:n], lag_m=0.0)

    # ------------------------------------------------------------ input
    def _now_ns(self) -> int:
        return time.time_ns()

    def _log_ns(self, topic: str, data: bytes, wall_ns: int) -> int:
        """A message's log time in the bag. Lockstep: the machine time, so the
        bag plays back as the machine ran: k Ts for a sample message (its
        stamp), the latest sample time for the others (run info and
        parameters at 0). Realtime: the wall-clock receive time."""
        if not self.lockstep:
            return wall_ns
        if topic in self.received or topic == c.TOPIC_CONTOUR_ERROR:
            stamp = header_stamp_ns(data)
            if stamp > self.t_machine_ns:
                self.t_machine_ns = stamp
            return stamp
        return self.t_machine_ns

    def _record(self, topic: str, data: bytes, wall_ns: int | None = None):
        """Into the bag at its log time; held back until the run info says the timing mode."""
        wall_ns = time.time_ns() if wall_ns is None else wall_ns
        if self.spec is None:
            self.unrecorded.append((topic, bytes(data), wall_ns))
        else:
            self._to_bag(self.bag.write, topic, self._log_ns(topic, data, wall_ns), data)

    def _to_bag(self, write, *args) -> None:
        """A write into the bag; one that fails (a full disk) ends the run, once."""
        if self.bag_error is not None:
            return
        try:
            write(*args)
        except BagWriteError as exc:
            self.bag_error = exc
            self.exit_code = exits.WRITE_FAILED
            self.get_logger().error(f"{exc}; ending the run")
            self.finish(interrupted=True)

    def _ignore(self, topic: str, run_id: str) -> None:
        """A message of another run (another graph on this ROS domain): not recorded."""
        self.foreign += 1
        if self.foreign == 1:
            self.get_logger().warning(f"ignoring {topic} of another run ({run_id!r}; this run is {self.run_id!r})")

    def _data_callback(self, topic: str):
        """The callback of a data topic (setpoints, feedback): the hot path, per
        message. It checks the run id on the serialised header (the frame_id's
        length and bytes, as :func:`frame_id_of` reads them), hands the bytes to
        the bag and queues them; the decoding is per block (:meth:`_take_inbox`).
        In realtime mode the bag's log time is when this node took the
        message; the middleware's own receive time (a callback with message
        info) fails in rclpy 7.1's EventsExecutor ("SystemError: null argument
        to internal routine"), so a lagging analysis logs late."""
        rid = self.run_id.encode()
        tag = struct.pack("<I", len(rid) + 1) + rid  # header.frame_id == run_id, without its NUL
        hi = 12 + len(tag)
        inbox, record = self.inbox[topic], self._record
        recv = self._sp_recv if topic == c.TOPIC_SETPOINT else None  # live view only

        def on_data(data: bytes):
            if self.finished:
                return
            if data[12:hi] != tag:
                return self._ignore(topic, frame_id_of(data))
            if recv is not None:  # taken before the bag write: the first one (the channel, a chunk) takes ms
                recv.append(time.monotonic_ns())
            record(topic, data)
            inbox.append(data)
            self.inbox_n += 1
            if self.inbox_n >= self.take_at and self.samples is not None:
                self._take_inbox()

        return on_data

    def _on_raw(self, topic: str, data: bytes):
        if self.finished:
            return
        if topic in self.received:
            return self.on_data[topic](data)  # a data topic's message (its subscription calls that directly)
        if topic == c.TOPIC_CLOCK:  # rosgraph_msgs/Clock has no field for a run id
            self._record(topic, data)
            return
        own = None
        if topic == c.TOPIC_DIAGNOSTICS:
            diag = deserialize_message(data, DiagnosticArray)
            if diag.header.frame_id != self.run_id:
                return self._ignore(topic, diag.header.frame_id)
            own = c.own_statuses(diag.status, self.get_namespace())
            if diag.status and not own:
                return  # another machine's drive, on the same domain in another namespace
            if self.live is not None and own:
                self.live.diagnostics(self.t_machine_ns, own)
        else:
            d = json.loads(deserialize_message(data, String).data)
            if not c.of_run(d, self.run_id):
                return self._ignore(topic, d.get("run_id", "") if isinstance(d, dict) else "?")
        if topic == c.TOPIC_RUN_INFO:
            return self._on_run_info(d, data)  # records it, and what came before it
        self._record(topic, data)
        if topic == c.TOPIC_PROGRAM_END:
            self.program_end = d
            if d.get("interrupted"):  # the interpolator was stopped: it says how many samples it sent
                self.sent = int(d.get("samples_sent", 0))
                self.get_logger().warning(
                    f"the interpolator was stopped after {self.sent} of {d.get('n_samples')} "
                    "samples; ending the run with them"
                )
            self._check_end()
        elif topic == c.TOPIC_DIAGNOSTICS:
            assert own is not None, "a diagnostics message has its statuses (above)"
            for st in own:
                ax = st.hardware_id.removeprefix("axis_")
                for kv in st.values:
                    if kv.key == "fault_sample" and int(kv.value) >= 0 and ax in AXES:
                        self.fault_samples[ax] = int(kv.value)
                    elif kv.key == "next_sample" and ax in AXES:
                        self.drive_next_sample[ax] = max(self.drive_next_sample.get(ax, 0), int(kv.value))
            self._check_end()
        elif topic in (c.drive_latency_topic("x"), c.drive_latency_topic("y")):
            self.drive_reports[d["axis"]] = d
            self._check_end()
        elif topic in (c.drive_params_topic("x"), c.drive_params_topic("y")):
            self.params[d["axis"]] = d["params"]
            self.cross_coupling = d.get("cross_coupling")
            self._lag = None  # recomputed from the new parameters
            self.machine_name = d.get("machine", self.machine_name)

    def _on_run_info(self, info: dict, data: bytes):
        if self.spec is not None:
            return
        self.spec = RunSpec.from_dict(info)
        self.lockstep = self.spec.mode == LOCKSTEP
        self._record(c.TOPIC_RUN_INFO, data)
        unrecorded, self.unrecorded = self.unrecorded, []
        for topic, d, wall_ns in unrecorded:
            self._record(topic, d, wall_ns)
        self.interp = self.spec.interpolator
        self.ts_ns = self.interp.ts_ns
        self.samples = RunSamples(self.interp.n_samples)
        # acknowledge in blocks, but never so seldom that a small window stalls
        self.block = max(1, min(c.ACK_EVERY, self.spec.window // 2))
        self.take_at = 3 * self.block
        # the contour error goes out in blocks of up to CE_BLOCK samples, never more than a window at once
        self.ce_block = max(self.block, min(CE_BLOCK, self.spec.window))
        self._run_ns = np.arange(RUN_MAX, dtype=np.int64) * self.ts_ns  # stamps of a run of samples, from its first
        self.outside = self.interp.program.outside_sign()
        if self.live is not None:
            self.live.set_run(
                self.interp.program, self.ts_ns, self.interp.segment, self.interp.path_s, self.spec.program.name
            )
            if not self.lockstep:
                self._recv_ns = np.zeros(self.samples.n, dtype=np.int64)
        if not self.lockstep:
            self.spin_batch_s = BATCH_S
        self._warm_up()
        self._take_inbox()
        self._maybe_ready()

    def _take_inbox(self):
        """Decode and store every queued sample (per topic, as numpy columns),
        then acknowledge (and publish the contour error of) what became complete."""
        if self.samples is None or not self.inbox_n:
            return
        for topic, queued in self.inbox.items():
            if queued:
                bufs = queued[:]
                queued.clear()  # the same list: the topic's callback holds it
                if topic == c.TOPIC_SETPOINT and self._sp_recv is not None:
                    self._note_arrivals(bufs)
                self._store(topic, bufs)
        self.inbox_n = 0
        s = self.samples
        lo = self.complete_to
        if lo < s.n and s.have[lo] == HAVE_ALL:
            upto = min(s.n, self.stored_to)  # no sample past the highest one stored is complete
            bad = np.flatnonzero(s.have[lo:upto] != HAVE_ALL)
            self.complete_to = lo + int(bad[0]) if bad.size else upto
            self._advance(flush=False)

    def _note_arrivals(self, bufs: list[bytes]):
        """Live view, realtime: each setpoint's receive time by its k (for its arrival lateness)."""
        assert self._sp_recv is not None, "called when the setpoints' receive times are kept"
        recv, self._sp_recv[:] = self._sp_recv[: len(bufs)], self._sp_recv[len(bufs) :]
        if self._recv_ns is None:
            return
        for data, t in zip(bufs, recv):
            k = header_stamp_ns(data) // self.ts_ns
            if 0 <= k < self._recv_ns.size:
                self._recv_ns[k] = t

    def _store(self, topic: str, bufs: list[bytes]):
        """Samples of one topic into :class:`RunSamples` (by their stamp's k).
        Consecutive samples (the usual block: k0, k0 + 1, ...) are stored as
        slices (:meth:`RunSamples.store_run`), any other block by index."""
        blk = parse_joint_states(bufs)
        st = blk.stamp_ns
        s = self.samples
        assert s is not None, "the run info came first"
        m = st.size
        k0, r0 = divmod(int(st[0]), self.ts_ns)
        if r0 == 0 and 0 <= k0 and k0 + m <= s.n and m <= self._run_ns.size and (st - st[0] == self._run_ns[:m]).all():
            self.received[topic] += m
            self.duplicates[topic] += s.store_run(topic, k0, blk.position, blk.velocity, blk.effort)
            self.stored_to = max(self.stored_to, k0 + m)
            return
        k, rem = np.divmod(st, self.ts_ns)
        if np.any(rem):
            bad = int(st[np.flatnonzero(rem)[0]])
            raise ValueError(
                f"stamp {bad // 1_000_000_000}.{bad % 1_000_000_000:09d} is not a whole number "
                f"of samples of {self.ts_ns} ns"
            )
        ok = (k >= 0) & (k < s.n)
        self.out_of_range += int(np.count_nonzero(~ok))
        k = k[ok]
        if not k.size:
            return
        self.received[topic] += int(k.size)
        self.duplicates[topic] += s.store_block(topic, k, blk.position[ok], blk.velocity[ok], blk.effort[ok])
        self.stored_to = max(self.stored_to, int(k.max()) + 1)

    def _advance(self, flush: bool = True):
        """Acknowledge the newly complete samples (every ``block`` of them) and
        publish their contour error (every ``ce_block``: one numpy pass shares
        its cost over more samples; the contour error of a sample does not
        depend on the block it is computed in). ``flush``: whatever is
        complete, block or not (the watchdog, the end)."""
        s = self.samples
        hi = self.complete_to
        if (hi == self.ce_done and hi - 1 == self.acked) or self._lag_m() is None:
            return  # the drives' parameters (latched) come first: the segment rule needs them
        if self.pub_ack is None:
            return  # live_wait_s: the run waits for a viewer
        assert s is not None, "the acknowledgement publisher comes after the run info"
        end = hi == s.n
        if hi - 1 > self.acked and (flush or end or hi - 1 - self.acked >= self.block):
            self.acked = hi - 1
            self.last_progress = time.monotonic()
            self.pub_ack.publish(pack_uint64(c.ack_word(self.acked, self.run_id)))
        lo = self.ce_done
        if hi > lo and (flush or end or hi - lo >= self.ce_block):
            pts = np.column_stack([s.fb["x"][lo:hi, FB_LOAD], s.fb["y"][lo:hi, FB_LOAD]])
            ce = contour_error(
                self.interp.program,
                pts,
                self.interp.segment[lo:hi],
                path_s=self.interp.path_s[lo:hi],
                lag_m=self._lag_m(),
            )
            # x: contour error (NaN on rapids, G0: no contour there); y, z: following error X, Y
            xyz = np.column_stack(
                [ce, s.sp[lo:hi, SP_X] - s.fb["x"][lo:hi, FB_ENC], s.sp[lo:hi, SP_Y] - s.fb["y"][lo:hi, FB_ENC]]
            )
            stamps = np.arange(lo, hi, dtype=np.int64) * self.ts_ns
            t_ns = self._now_ns()
            publish, record = self.pub_ce.publish, self._record
            for data in self._ce_enc.pack_many(stamps, xyz):
                publish(data)
                record(c.TOPIC_CONTOUR_ERROR, data, t_ns)
            if self.live is not None:
                self._push_live(lo, hi, ce)
            self.ce_done = hi
        self._check_end()

    def _push_live(self, lo: int, hi: int, ce: np.ndarray):
        """The block's samples to the live view (copied; it never waits)."""
        s = self.samples
        assert s is not None, "the run info came first"
        fx, fy = s.fb["x"][lo:hi], s.fb["y"][lo:hi]
        col = lambda j: np.column_stack([fx[:, j], fy[:, j]])  # noqa: E731
        late = None
        if self._recv_ns is not None:
            late = self.live.arrival_lateness(np.arange(lo, hi), self._recv_ns[lo:hi])
        self.live.set_lag(self._lag_m())
        self.live.push(
            lo,
            s.sp[lo:hi, SP_X : SP_Y + 1],
            col(FB_ENC),
            col(FB_LOAD),
            col(FB_DAC),
            col(FB_CUR),
            ce,
            last=hi == s.n,
            late_ms=late,
        )

    def _lag_m(self) -> float | None:
        """The contour error's look-back along the path (as the batch's), once
        both drives' parameters are known."""
        if self._lag is None and all(ax in self.params for ax in AXES):
            machine = machine_from_params(self.params["x"], self.params["y"], self.machine_name)
            self._lag = lag_window_m(machine, self.interp.program)
        return self._lag

    # ------------------------------------------------------------ the end
    def _check_end(self):
        if self.finished or self.samples is None or self.program_end is None:
            return
        target = self.samples.n if self.sent is None else min(self.samples.n, self.sent)
        if self.ce_done >= target and all(ax in self.params for ax in AXES):
            # every drive's own report must cover the last sample, so that a fault
            # event still in flight on /diagnostics is counted (graph == batch)
            if self.complete_since is None:
                self.complete_since = time.monotonic()
            reported = all(self.drive_next_sample.get(ax, 0) >= target for ax in AXES)
            if not self.lockstep:  # and each drive's receive lateness report
                reported = reported and all(ax in self.drive_reports for ax in AXES)
            if reported or time.monotonic() - self.complete_since > DRIVE_REPORT_GRACE_S:
                if self.sent is None:
                    self.finish()
                else:
                    self._ended_early()

    def _watchdog(self):
        if self.finished:
            # linger until the other nodes have seen the summary and left (at most 3 s)
            others = self.count_publishers(c.TOPIC_SETPOINT) + sum(
                self.count_publishers(c.feedback_topic(a)) for a in AXES
            )
            if self.exit_on_end and (others == 0 or time.monotonic() > self.linger_until):
                self.done = True
            return
        self._maybe_ready()
        now = time.monotonic()
        if now >= self.next_checkpoint:
            self.next_checkpoint = now + CHECKPOINT_S
            self._to_bag(self.bag.checkpoint)  # a crash loses at most the last CHECKPOINT_S of the recording
        if self.samples is not None:
            self._take_inbox()
            self._advance()  # whatever is complete but not yet a whole block
            self._check_end()  # also ends a run waiting for a drive's report
            if self.finished:
                return
            if self.acked >= 0:
                # re-send the acknowledgement now and then: a lost one must not stall the run
                self.pub_ack.publish(pack_uint64(c.ack_word(self.acked, self.run_id)))
        if self.stream_t0 is None and self.received[c.TOPIC_SETPOINT]:
            # the stall clock starts with the stream, not with this node
            self.stream_t0 = time.monotonic()
            self.last_progress = max(self.last_progress, self.stream_t0)
        # before the first complete sample the drives may still be building the program from
        # run_info and compiling their kernel: seconds on a loaded machine
        stall_s = self.stall_timeout_s if self.acked >= 0 else max(self.stall_timeout_s, FIRST_SAMPLE_GRACE_S)
        if (
            self.program_end is None
            and self.samples is not None
            and self.received[c.TOPIC_SETPOINT]
            and time.monotonic() - self.last_progress > stall_s
        ):
            self._on_stall()
            return
        if self.program_end is not None and time.monotonic() - self.last_progress > self.end_timeout_s:
            self.get_logger().error(
                f"program ended but only {self.ce_done} of {self.samples.n if self.samples else '?'} samples are complete "
                f"after {self.end_timeout_s:.0f} s: finishing with gaps"
            )
            self.finish()

    def _ended_early(self):
        """The interpolator announced that it was stopped after ``sent``
        samples and every one of them is complete: the run ends at once, its
        summary names the interpolator (as a stall with no timeout) and goes
        out, so that the drives end too."""
        self.stalled = {
            "node": "interpolator",
            "stalled_at_sample": int(self.sent),
            "others_at_sample": int(self.stored_to),
            "timeout_s": 0.0,
        }
        self.exit_code = exits.STALLED
        self.finish(interrupted=True)

    def _on_stall(self):
        """No sample has become complete for stall_timeout_s: the stream that
        stops first names the node (setpoints: the interpolator, feedback:
        that axis' drive). The run ends with a summary of what is complete."""
        s = self.samples
        names = {
            c.TOPIC_SETPOINT: ("interpolator", 1, "setpoints"),
            c.feedback_topic("x"): ("x_drive", 2, "feedback"),
            c.feedback_topic("y"): ("y_drive", 4, "feedback"),
        }
        upto = {}
        for topic, (_node, bit, _what) in names.items():
            miss = np.nonzero((s.have & bit) == 0)[0]
            upto[topic] = int(miss[0]) if miss.size else s.n
        topic = min(upto, key=lambda t: (upto[t], t != c.TOPIC_SETPOINT))
        node, _bit, what = names[topic]
        ahead = max(upto.values())
        self.stalled = {
            "node": node,
            "stalled_at_sample": upto[topic],
            "others_at_sample": ahead,
            "timeout_s": self.stall_timeout_s,
        }
        self.get_logger().error(
            f"node {node} stalled: its {what} stop at sample {upto[topic]} (others are at {ahead}) and nothing "
            f"has progressed for {self.stall_timeout_s:g} s; ending the run"
        )
        self.exit_code = exits.STALLED
        self.finish(interrupted=True)

    def finish(self, interrupted: bool = False):
        """Write the summary and close the bag (also on Ctrl-C)."""
        if self.finished:
            return
        self._take_inbox()  # what is still queued (this may finish the run by itself)
        if self.finished:
            return
        self.finished = True
        for topic, data, wall_ns in self.unrecorded:  # no run info ever came: the receive times
            self._to_bag(self.bag.write, topic, wall_ns, data)
        self.unrecorded = []
        summary = None
        n_ok = self.samples.complete_prefix() if self.samples is not None else 0
        if self.samples is not None and n_ok >= 2 and all(ax in self.params for ax in AXES):
            machine = machine_from_params(self.params["x"], self.params["y"], self.machine_name)
            assert self.spec is not None, "the samples come with the run info's spec"
            result = result_from_samples(
                self.spec, machine, self.samples, n_ok, self.fault_samples, self.cross_coupling
            )
            # an interrupted run counts gaps among the samples that were sent: as many as the
            # interpolator announced, else up to the highest one received
            sent = self.sent if self.sent is not None else (self.stored_to if interrupted else None)
            summary = summarize(
                result,
                graph=graph_extra(
                    self.samples.n,
                    n_ok,
                    self.received,
                    self.duplicates,
                    self.out_of_range,
                    self.program_end,
                    self.bag.path,
                    interrupted,
                    run_id=self.run_id,
                    stalled=self.stalled,
                    sent=sent,
                    drives=self.drive_reports,
                ),
            )
            text = json.dumps(summary.to_dict(), indent=2, default=c.json_default)
            try:
                write_atomic(self.out_dir / "summary.json", text, "summary")
            except OutputFileError as exc:  # a full disk: no summary.json rather than a cut one
                self.exit_code = exits.WRITE_FAILED
                self.get_logger().error(str(exc))
            log_ns = self._log_ns(c.TOPIC_SUMMARY, b"", self._now_ns())
            self._to_bag(self.bag.write_string, c.TOPIC_SUMMARY, log_ns, c.dumps(summary))
            self.summary = summary
            if not interrupted:
                self.get_logger().info("summary:\n" + format_summary(summary))
        self._to_bag(self.bag.close)
        if self.live is not None:
            self.live.finish(
                None if summary is None else json.loads(c.dumps(summary)),
                self.samples.n if self.samples is not None else 0,
                n_ok,
                interrupted,
            )
        if summary is not None:
            # also when the run ended early: the drives and the interpolator (exit_on_end) end with it
            self.pub_summary.publish(String(data=c.dumps(summary)))
            assert summary.graph is not None, "the node's summary has its graph part"
            if summary.graph.gaps and not interrupted:
                self.exit_code = exits.INCOMPLETE
        else:
            if not interrupted:
                self.exit_code = exits.INCOMPLETE
            # no summary could be made (fewer than 2 complete samples): still tell the others the run is over
            self.pub_summary.publish(
                String(data=c.dumps({"graph": {"run_id": self.run_id}, "interrupted": True, "stalled": self.stalled}))
            )
        if interrupted:
            from rclpy.duration import Duration  # lazy: only an interrupted run waits for its acks

            self.pub_summary.wait_for_all_acked(Duration(seconds=2.0))  # before this node goes away
        self.linger_until = time.monotonic() + 3.0
        if interrupted:
            self.done = True

    def close(self, interrupted: bool = False):
        self.finish(interrupted=interrupted)
        if self.live is not None:
            self.live.close()
            self.live = None

    def profile_extra(self) -> dict:
        """For ``CNC_PROFILE_DIR`` (cnc_ros.main): the bag writer thread's CPU seconds."""
        return {"threads_cpu_s": {"bag-writer": self.bag.writer_cpu_s}}


def main(args=None) -> int:
    return run_node(AnalysisNode, "analysis", args)


if __name__ == "__main__":
    sys.exit(main())
