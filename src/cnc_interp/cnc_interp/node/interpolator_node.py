"""The ``interpolator`` node: the CNC's reference-word interpolator.

Publishes one ``/cnc/setpoint`` per sample k (stamp ``k Ts``), ``/clock`` in
lockstep mode, the run description on ``/cnc/run_info`` and, after the last
sample, ``/cnc/program_end``. The run comes as one
:class:`~cnc_interp.runspec.RunSpec`: the runner writes it to ``run_info.json``
and passes that file as the parameter ``run_spec``; the node builds no second
description of the run. Started alone (``ros2 run cnc_interp interpolator``)
without ``run_spec`` it makes the spec from its other parameters (program or
circle, feed, Ts rule, scheme) and the BLU of each axis from the machine
preset's ``x.*``/``y.*`` entries (pass the same ``--params-file`` as to the
drives).

Timing modes:

- ``lockstep``: as fast as the graph allows; never more than ``window``
  samples ahead of the analysis' acknowledgement, so nothing is dropped
  however fast it runs. The analysis acknowledges a sample only once it holds
  its setpoint and both drives' feedback, so the drives are covered too;
  without the analysis (``wait_for_analysis`` false) the drives'
  acknowledgements (``/cnc/<axis>/ack``) are.
- ``realtime``: a thread of its own sleeps until the next sample falls due
  (``k Ts`` after t0) and publishes it, catching up after a stall in
  bursts of at most ``window`` samples (:class:`cnc_interp.node.realtime.CatchUpSchedule`);
  the lateness of every sample is measured and its latency report (p50, p99,
  p99.9, max, histogram, the worst overruns) goes out in ``/cnc/program_end``.
  Flow control is with the drives' acknowledgements alone, never the
  analysis' (which may fall behind: the history is ``depth`` deep). The
  thread runs at SCHED_FIFO ``rt_priority`` with memory locked and the garbage
  collector frozen while it streams (:mod:`cnc_ros.rt`); where that is not
  allowed it says so once and goes on at normal priority.

Start-up: every peer shows that it is warmed up by its acknowledgement
publisher (the drives' and, with ``wait_for_analysis``, the analysis');
t0, the due time of sample 0, is taken only once all are there and this
node's own publishing path has run once.

Setpoints go out as CDR bytes packed in one ``struct.pack``
(:class:`cnc_ros.cdr.JointStateEncoder`, byte-identical to rclpy's
serialisation of the JointState), not as message objects.
"""

from __future__ import annotations

import math
import sys
import threading
import time

import numpy as np
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.clock import Clock as RclpyClock
from rclpy.clock import ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import String, UInt64

from cnc_base import exits
from cnc_base.timing import GRAPH_MODES, LOCKSTEP, check_mode
from cnc_base.units import M_S_TO_MM_MIN, shop_units
from cnc_interp.drawing.options import dxf_options_from_params, is_dxf, node_parameters
from cnc_interp.interpolation.interpolators import SCHEMES, TS_RULES
from cnc_interp.node.realtime import CatchUpSchedule, latency_report
from cnc_interp.runspec import InterpOptions, ProgramSource, RunSpec, blu_of
from cnc_ros import contract as c
from cnc_ros import rt
from cnc_ros.cdr import JointStateEncoder, pack_clock
from cnc_ros.main import run_node
from cnc_ros.params import accept_whole_numbers_for_doubles
from cnc_ros.run_end import EndsWithTheRun

PARAMS = {
    # name: (default, description)
    "run_spec": (
        "",
        "run description file (JSON, as cnc-sim writes run_info.json); if given, the parameters "
        "program .. window below are not read",
    ),
    "program": (
        "",
        "G-code program file or DXF drawing (.dxf, read with the dxf_* parameters); empty: the test circle below",
    ),
    "circle_diameter_m": (0.044, "test circle diameter [m]"),
    "circle_ccw": (True, "test circle counter-clockwise (G3) if true, clockwise (G2) if false"),
    "feed_m_s": (2000.0 / 60000.0, "feed F [m/s] of the test circle (a G-code program sets its feeds with F)"),
    "ts_rule": ("paper", "sampling-period rule: paper (Ts = BLU pi / F), chord, fixed"),
    "ts_s": (0.001, "sampling period [s] for ts_rule fixed"),
    "chord_tol_m": (1e-6, "chord (sagitta) tolerance [m] for ts_rule chord"),
    "scheme": ("exact", "circular interpolation scheme: " + ", ".join(SCHEMES)),
    "quantize_setpoints": (True, "quantise setpoints to BLU words"),
    "accel_m_s2": (0.0, "trapezoidal ramp acceleration [m/s^2]; 0 = none (as in the paper)"),
    "settle_s": (0.1, "hold the end point this long [s] after the program"),
    "timing_mode": (LOCKSTEP, "lockstep (as fast as the graph allows) or realtime (wall clock)"),
    "window": (
        c.DEFAULT_WINDOW,
        "lockstep: most samples ahead of the slowest acknowledgement; realtime: the largest catch-up burst",
    ),
    "wait_for_analysis": (True, "count the analysis node in the flow control (lockstep) and wait for it at start"),
    c.PARAM_DEPTH: (0, c.DEPTH_DESCRIPTION),
    c.PARAM_RT_PRIORITY: (0, c.RT_PRIORITY_DESCRIPTION),
    "start_timeout_s": (30.0, "give up if the drives (and analysis) are not there after this [s]"),
    "exit_on_end": (True, "exit once the run's summary is published (or all samples acknowledged)"),
    c.PARAM_RUN_ID: ("", c.RUN_ID_DESCRIPTION),
}
PARAMS.update(node_parameters())
AXIS_PARAMS = {
    "kg_m_per_rad": (0.01 / (2 * math.pi), "lead screw gain Kg [m/rad] (for the BLU)"),
    "ke_pulses_per_rad": (2500 / (2 * math.pi), "encoder gain Ke [pulse/rad] (for the BLU)"),
    "quadrature": (1, "encoder edge multiplication (for the BLU)"),
}


class InterpolatorNode(EndsWithTheRun, Node):
    """See the module docstring. Subclasses (the bag replay) override
    :meth:`_make_source` and may add timing modes."""

    NODE_NAME = "interpolator"
    MODES: tuple[str, ...] = GRAPH_MODES

    def __init__(self, **kwargs):
        super().__init__(kwargs.pop("node_name", self.NODE_NAME), **kwargs)
        accept_whole_numbers_for_doubles(
            self,
            [n for n, (d, _) in PARAMS.items() if isinstance(d, float)]
            + [f"{ax}.{n}" for ax in c.AXES for n, (d, _) in AXIS_PARAMS.items() if isinstance(d, float)],
        )
        for name, (default, desc) in PARAMS.items():
            self.declare_parameter(name, default, ParameterDescriptor(description=desc, read_only=True))
        for ax in c.AXES:
            for name, (default, desc) in AXIS_PARAMS.items():
                self.declare_parameter(f"{ax}.{name}", default, ParameterDescriptor(description=desc, read_only=True))
        g = lambda n: self.get_parameter(n).value  # noqa: E731
        self.due_times_s = None  # realtime: sample k falls due at k Ts unless a source says otherwise
        self.foreign = 0
        self.spec, self.interp = self._make_source(g)
        # the run's id: the runner's (parameter run_id), else the spec's; every message carries it
        self.run_id = str(g(c.PARAM_RUN_ID)) or self.spec.run_id
        self.spec = self.spec.replace(run_id=self.run_id)
        self.mode, self.window = self.spec.mode, self.spec.window
        check_mode(self.mode, self.MODES)
        # declared (and overridden) above; from now on nothing changes during a run
        self.add_on_set_parameters_callback(
            lambda params: SetParametersResult(
                successful=False, reason="the interpolator's parameters are fixed for a run; restart it to change them"
            )
        )
        self.ts_ns = self.interp.ts_ns
        self.n = self.interp.n_samples
        self._init_graph(g)

    def _make_source(self, g):
        """``(spec, source)``: the run's :class:`RunSpec` and what publishes its
        samples (``sample(k)``, ``n_samples``, ``ts_ns``), here its interpolator."""
        path = g("run_spec")
        if path:
            try:
                text = open(path, encoding="utf-8").read()
            except OSError as exc:
                raise ValueError(f"parameter run_spec: cannot read {path}: {exc.strerror}") from None
            spec = RunSpec.from_json(text)
        else:
            spec = self._spec_from_parameters(g)
        return spec, spec.interpolator

    @staticmethod
    def _spec_from_parameters(g) -> RunSpec:
        """The spec of a node started without ``run_spec`` (units converted here)."""
        mode, window = g("timing_mode"), int(g("window"))
        check_mode(mode, GRAPH_MODES, "parameter timing_mode")
        if window < 1:
            raise ValueError(f"parameter window must be >= 1 [samples], got {window}")
        if g("ts_rule") not in TS_RULES:
            raise ValueError(f"parameter ts_rule must be one of {', '.join(TS_RULES)}, got {g('ts_rule')!r}")
        if g("scheme") not in SCHEMES:
            raise ValueError(f"parameter scheme must be one of {', '.join(SCHEMES)}, got {g('scheme')!r}")
        feed = shop_units(g("feed_m_s"), M_S_TO_MM_MIN)  # the program spec is in the CNC's units, mm and mm/min
        if g("program"):
            if is_dxf(g("program")):
                source = ProgramSource.dxf(g("program"), feed, dxf_options_from_params(g))
            else:
                source = ProgramSource.gcode(g("program"))
        else:
            if not feed > 0:
                raise ValueError(f"parameter feed_m_s must be > 0 [m/s], got {g('feed_m_s')}")
            source = ProgramSource.circle(shop_units(g("circle_diameter_m"), 1e3), feed, g("circle_ccw"))
        bx, by = (blu_of(g(f"{ax}.kg_m_per_rad"), g(f"{ax}.ke_pulses_per_rad"), g(f"{ax}.quadrature")) for ax in c.AXES)
        blu = (bx, by)
        accel = float(g("accel_m_s2"))
        options = InterpOptions(
            ts_rule=g("ts_rule"),
            ts_s=float(g("ts_s")),
            chord_tol_m=float(g("chord_tol_m")),
            scheme=g("scheme"),
            quantize_setpoints=bool(g("quantize_setpoints")),
            accel_m_s2=accel if accel > 0 else None,
            settle_s=float(g("settle_s")),
        )
        return RunSpec(source, options, blu, mode=mode, window=window)

    def _init_graph(self, g):
        self.drives: list = []  # composed (cnc_bringup.servo): the drive nodes this process steps
        self.wait_for_analysis = bool(g("wait_for_analysis"))
        self.depth = int(g(c.PARAM_DEPTH)) or c.queue_depth(self.mode, self.window, self.ts_ns, self.n)
        self.rt_priority = int(g(c.PARAM_RT_PRIORITY))
        self.rt_status: dict | None = None
        self.start_timeout_s = float(g("start_timeout_s"))
        self.exit_on_end = bool(g("exit_on_end"))
        self.exit_code = exits.OK
        self.done = False

        self.pub_sp = self.create_publisher(JointState, c.TOPIC_SETPOINT, c.data_qos(self.window, self.depth))
        self.pub_info = self.create_publisher(String, c.TOPIC_RUN_INFO, c.latched_qos())
        self.pub_end = self.create_publisher(String, c.TOPIC_PROGRAM_END, c.latched_qos())
        self.pub_clock = self.create_publisher(Clock, c.TOPIC_CLOCK, 10) if self.mode == LOCKSTEP else None
        self.acks = {ax: -1 for ax in c.AXES}
        self.acks["analysis"] = -1
        self._drive_ack_subs: list = []
        if not self.wait_for_analysis or self.mode != LOCKSTEP:
            # realtime, or without the analysis: the drives' acknowledgements (every ACK_EVERY samples);
            # in lockstep with it, the analysis acknowledges only samples it holds with both feedbacks,
            # which covers the drives too
            self._drive_ack_subs = [
                self.create_subscription(UInt64, c.drive_ack_topic(ax), self._on_drive_ack(ax), c.ack_qos())
                for ax in c.AXES
            ]
        self._analysis_ack_sub = None
        if self.mode == LOCKSTEP:  # the wall-clock modes never wait for the analysis (its queue is depth deep)
            self._analysis_ack_sub = self.create_subscription(UInt64, c.TOPIC_ANALYSIS_ACK, self._on_ack, c.ack_qos())
        self.create_subscription(String, c.TOPIC_SUMMARY, self._on_summary, c.latched_sub_qos())

        self.pub_info.publish(String(data=self.spec.to_json()))
        self.next_k = 0
        self.started = False
        self.ended = False
        self.t_wall0 = 0.0
        self.t0_ns = 0
        self.late = 0
        self.max_late_s = 0.0
        self.t_create = time.monotonic()
        self.frame_id = self.run_id  # every message of this run carries its id
        self._sp_enc = JointStateEncoder(["x", "y"], 2, 2, 0, frame_id=self.frame_id)
        self._clock_every = max(1, round(1_000_000 / self.ts_ns))  # /clock at about 1 kHz of machine time
        # the steady clock: with use_sim_time:=true a ROS-time timer would wait for the /clock that this
        # node publishes only after it has started
        self._start_timer = self.create_timer(0.05, self._try_start, clock=RclpyClock(clock_type=ClockType.STEADY_TIME))
        self._rt_thread: threading.Thread | None = None
        self._ack_event = threading.Event()  # realtime: an acknowledgement arrived
        self._rt_stop = threading.Event()
        self.lateness_s: np.ndarray | None = None
        self.get_logger().info(
            f"{self.spec.program.name}: {self.n} samples at Ts = {self.ts_ns / 1e3:.3f} us "
            f"({self.spec.options.ts_rule} rule), scheme {self.spec.options.scheme}, {self.mode}"
        )

    def compose(self, drives) -> None:
        """The servo path in one process (``cnc_bringup.servo``): ``drives``,
        the two axis drive nodes of this process (``composed=True``), are
        handed each setpoint as it is published, in the publishing thread (in
        realtime mode the servo thread), and the flow control reads how far
        they are directly. Their topics, parameters and diagnostics are as
        before; only the setpoint no longer crosses the middleware to them."""
        self.drives = list(drives)
        for sub in self._drive_ack_subs:  # how far they are is read directly
            self.destroy_subscription(sub)
        self._drive_ack_subs = []

    # ------------------------------------------------------------ start-up
    def _peers_ready(self) -> bool:
        """Every reader of the setpoints is matched, and every peer says it is
        ready: a drive's or the analysis' acknowledgement publisher appears
        once it has read the run info, warmed up and matched its own data
        readers. Where this node reads those acknowledgements, its reader must
        have matched them too (not only seen them in the graph)."""
        need = (0 if self.drives else 2) + (1 if self.wait_for_analysis else 0)
        if self.pub_sp.get_subscription_count() < need:
            return False
        if self._drive_ack_subs:
            if any(sub.get_publisher_count() < 1 for sub in self._drive_ack_subs):
                return False
        elif any(self.count_publishers(c.drive_ack_topic(ax)) < 1 for ax in c.AXES):
            return False
        if self.wait_for_analysis:
            sub = self._analysis_ack_sub
            if (sub.get_publisher_count() if sub is not None else self.count_publishers(c.TOPIC_ANALYSIS_ACK)) < 1:
                return False
        return True

    def _try_start(self):
        if self.started:
            return
        if not self._peers_ready():
            if time.monotonic() - self.t_create > self.start_timeout_s:
                who = "two axis drives" + (" and the analysis" if self.wait_for_analysis else "")
                self.get_logger().fatal(
                    f"no {who} on {c.TOPIC_SETPOINT} after {self.start_timeout_s:.0f} s "
                    f"({self.pub_sp.get_subscription_count()} subscriptions); giving up"
                )
                self.exit_code = exits.INCOMPLETE
                self.done = True
            return
        self.started = True
        self._start_timer.cancel()
        if self.wait_for_analysis and self.exit_on_end:
            self._gone_since: float | None = None
            self.create_timer(1.0, self._check_analysis, clock=RclpyClock(clock_type=ClockType.STEADY_TIME))
        self._warm_up()
        self.t0_ns = time.monotonic_ns()
        self.t_wall0 = self.t0_ns * 1e-9
        if self.mode == LOCKSTEP:
            self._pump()
        else:  # realtime, or a source's own timing
            # the publishing thread must get the GIL within a fraction of Ts when it
            # wakes, not after CPython's default 5 ms switch interval
            sys.setswitchinterval(min(sys.getswitchinterval(), 1e-4))
            self._rt_thread = threading.Thread(target=self._realtime_loop, name="realtime", daemon=True)
            self._rt_thread.start()

    def _warm_up(self):
        """This node's own publishing path once before t0: the sample source
        and the encoder have run (and allocated) when sample 0 falls due."""
        pos, vel = self.interp.sample(0)
        sec, nsec = c.stamp_of(0, self.ts_ns)
        self._sp_enc.pack2(sec, nsec, float(pos[0]), float(pos[1]), float(vel[0]), float(vel[1]))
        if self.mode != LOCKSTEP:
            self.lateness_s = np.full(self.n, np.nan)

    # ------------------------------------------------------------ publishing
    def _publish(self, k: int):
        pos, vel = self.interp.sample(k)
        sec, nsec = c.stamp_of(k, self.ts_ns)
        px, py, vx, vy = float(pos[0]), float(pos[1]), float(vel[0]), float(vel[1])
        self.pub_sp.publish(self._sp_enc.pack2(sec, nsec, px, py, vx, vy))
        if self.pub_clock is not None and k % self._clock_every == 0:
            self.pub_clock.publish(pack_clock(sec, nsec))  # CDR bytes, as the setpoint
        for d in self.drives:  # composed: each drive steps sample k now, in this thread
            d.take_setpoint(sec, nsec, (px, py), (vx, vy))

    def _slowest_ack(self) -> int:
        if self.wait_for_analysis and self.mode == LOCKSTEP:
            return self.acks["analysis"]
        return self._drives_acked()

    def _pump(self):
        if not self.started or self.ended:
            return
        acked = self._slowest_ack()
        limit = min(self.n - 1, acked + c.lockstep_window(self.window, acked))
        while self.next_k <= limit:
            self._publish(self.next_k)
            self.next_k += 1
        if self.next_k >= self.n:
            self._end()

    def _flow_limit(self) -> int:
        """Realtime: the highest k the drives' queues take. Flow control
        still applies: a drive that cannot keep up stalls the stream (its
        samples come out late), it never loses one. The analysis is not
        counted: its queue is ``depth`` deep."""
        return self._slowest_ack() + max(self.window, self.depth // 2)

    def _realtime_loop(self):
        """The realtime publisher (own thread): real-time scheduling, then t0;
        sleep until the next sample is due, publish what the schedule
        releases, record each sample's lateness."""
        status = rt.enter(self.rt_priority)
        self.rt_status = status.to_dict()
        if self.drives and status.granted:
            # composed: the middleware's threads of this process as well, which send the drives' feedback
            # and take the readers' acknowledgements under the writers' locks; at normal priority a busy
            # analysis on the other core preempts them for a time slice (1-3 ms) while this thread waits
            rt.every_thread(status.priority)
        self._share_rt_status()
        if self.rt_priority and status.reason:
            self.get_logger().warning(f"real-time scheduling: {status.reason}; the run goes on without it")
        elif status.granted:
            who = "the servo path (interpolator and drives, one process)" if self.drives else "publisher"
            self.get_logger().info(f"real-time scheduling: {who} at SCHED_FIFO {status.priority}, memory locked")
        sched = CatchUpSchedule(self.ts_ns * 1e-9, self.n, burst=self.window, due_s=self.due_times_s)
        lat = self.lateness_s
        assert lat is not None  # allocated by _warm_up
        rt.begin_stream()
        try:
            self.t0_ns = time.monotonic_ns()  # t0: sample 0 falls due now
            self.t_wall0 = self.t0_ns * 1e-9
            self._stream(sched, lat)
        finally:
            rt.end_stream()
            self._normal_priority()
        if self.next_k >= self.n:
            self._end()

    def _stream(self, sched: CatchUpSchedule, lat: np.ndarray):
        t0 = self.t_wall0
        clock = time.monotonic
        fifo = bool(self.rt_status and self.rt_status.get("policy") == "SCHED_FIFO")
        while not self._rt_stop.is_set() and self.next_k < self.n:
            now = clock() - t0
            limit = self._flow_limit()
            burst = sched.release(now, self.next_k, limit)
            if burst:
                for k in burst:
                    lat[k] = clock() - t0 - sched.due_time_s(k)
                    self._publish(k)
                self.next_k = burst.stop
                if fifo and lat[burst.stop - 1] > rt.OVERLOAD_S:
                    fifo = False
                    self._drop_realtime(burst.stop - 1, float(lat[burst.stop - 1]))
                continue
            if self.next_k > limit:  # due, but the window is full: wait for an acknowledgement
                self._ack_event.wait(0.01)
                self._ack_event.clear()
                continue
            delay = sched.wake_s(self.next_k) - (clock() - t0)
            if delay > 0:
                time.sleep(delay)

    def _drop_realtime(self, k: int, late_s: float) -> None:
        """The servo path cannot keep its period (sample k is more than
        :data:`cnc_ros.rt.OVERLOAD_S` late): back to normal priority, so that
        a publisher that is always behind never starves the rest of the machine."""
        self._normal_priority()
        why = f"sample {k} was {late_s * 1e3:.0f} ms late: the servo path cannot keep Ts; normal priority from here"
        self.rt_status = {**(self.rt_status or {}), "policy": "SCHED_OTHER", "dropped": why}
        self._share_rt_status()
        self.get_logger().warning(f"real-time scheduling: {why}")

    def _normal_priority(self) -> None:
        """The servo thread back to normal scheduling, and composed every
        thread of the process (which :meth:`_realtime_loop` put at SCHED_FIFO
        with it; a no-op for threads that never left normal scheduling)."""
        if self.drives:
            rt.every_thread(0)
        else:
            rt.leave()

    def _share_rt_status(self) -> None:
        """Composed: the drives are stepped in the servo thread, so its
        scheduling is theirs (summary.json's ``scheduling``)."""
        for d in self.drives:
            d.rt_status = {**(self.rt_status or {}), "thread": "the interpolator's servo thread (composed)"}

    def latency(self) -> dict | None:
        """The latency report of the samples published so far (realtime)."""
        if self.lateness_s is None:
            return None
        lat = self.lateness_s[: self.next_k]
        due = None if self.due_times_s is None else np.asarray(self.due_times_s)
        return latency_report(lat, self.ts_ns * 1e-9, due_s=due)

    def _end(self):
        self.ended = True
        wall = time.monotonic() - self.t_wall0
        end = {
            "n_samples": self.n,
            "mode": self.mode,
            "wall_s": wall,
            "machine_s": self.n * self.ts_ns * 1e-9,
            "late_samples": self.late,
            "max_late_s": self.max_late_s,
            "run_id": self.run_id,
            "t0_monotonic_s": self.t_wall0,  # the streaming's start on this host's monotonic clock (profiling)
            # t0 in integer ns: the drives measure their receive lateness against t0 + k Ts
            "t0_monotonic_ns": self.t0_ns,
            "rt": self.rt_status,
        }
        lat = self.latency()
        if lat is not None:
            self.late = lat["late_samples"]
            self.max_late_s = lat["max_s"]
            end.update(late_samples=self.late, max_late_s=self.max_late_s, latency=lat)
        else:
            end.update(late_samples=0, max_late_s=0.0)
        self.pub_end.publish(String(data=c.dumps(end)))
        self.get_logger().info(
            f"program end: {self.n} samples, {end['machine_s']:.3f} s of machine time in {wall:.3f} s"
            + (
                f", {self.late} late (worst {self.max_late_s * 1e3:.3f} ms, p99 {lat['p99_s'] * 1e6:.0f} us)"
                if lat is not None
                else ""
            )
        )
        self._check_finished()

    # ------------------------------------------------------------ acknowledgements
    def _on_drive_ack(self, axis):
        def cb(msg: UInt64):
            k = c.ack_sample(msg.data, self.run_id)
            if k is None:
                return self._ignore(c.drive_ack_topic(axis))
            if k > self.acks[axis]:
                self.acks[axis] = k
            if self.mode == LOCKSTEP:
                self._pump()
            else:
                self._ack_event.set()
            self._check_finished()

        return cb

    def _check_analysis(self):
        """(1 Hz, once started) The analysis is gone (killed: it published no
        summary) for 2 s: the run is over, exit 4."""
        if self.done or self.count_publishers(c.TOPIC_ANALYSIS_ACK):
            self._gone_since = None
            return
        now = time.monotonic()
        if self._gone_since is None:
            self._gone_since = now
        elif now - self._gone_since >= 2.0:
            self.get_logger().error("the analysis is gone without a summary; the run is over, exiting")
            self.stop_realtime()
            self.exit_code = exits.ENDED_EARLY
            self.done = True

    def _ignore(self, what: str) -> None:
        """A message of another run (another graph on this ROS domain)."""
        self.foreign += 1
        if self.foreign == 1:
            self.get_logger().warning(f"ignoring {what} of another run (this run is {self.run_id!r})")

    def _on_ack(self, msg: UInt64):
        k = c.ack_sample(msg.data, self.run_id)
        if k is None:
            return self._ignore(c.TOPIC_ANALYSIS_ACK)
        if k > self.acks["analysis"]:
            self.acks["analysis"] = k
        if self.mode == LOCKSTEP:
            self._pump()
        else:
            self._ack_event.set()

    def close(self, interrupted: bool = False):
        """Stopped before the end of the program (Ctrl-C, SIGTERM): say on
        /cnc/program_end how many samples were sent, so that the analysis
        ends the run with them at once and the drives end with it."""
        if not interrupted or not self.started or self.ended:
            return
        self.stop_realtime()
        self.ended = True
        sent = int(self.next_k)
        self.pub_end.publish(
            String(
                data=c.dumps(
                    {
                        "n_samples": self.n,
                        "samples_sent": sent,
                        "interrupted": True,
                        "mode": self.mode,
                        "wall_s": time.monotonic() - self.t_wall0,
                        "machine_s": sent * self.ts_ns * 1e-9,
                        "late_samples": 0,
                        "max_late_s": 0.0,
                        "run_id": self.run_id,
                    }
                )
            )
        )
        from rclpy.duration import Duration  # lazy: rclpy loads only when this is used

        self.pub_end.wait_for_all_acked(Duration(seconds=2.0))  # before this node goes away
        self.get_logger().info(f"stopped after {sent} of {self.n} samples")

    def stop_realtime(self):
        """Stop the realtime thread (on shutdown)."""
        self._rt_stop.set()
        if self._rt_thread is not None and self._rt_thread is not threading.current_thread():
            self._rt_thread.join(timeout=2.0)

    def destroy_node(self):
        self.stop_realtime()
        return super().destroy_node()

    def _check_finished(self):
        if self.ended and self.exit_on_end and not self.wait_for_analysis:
            if self._drives_acked() >= self.n - 1:
                self.done = True

    def _drives_acked(self) -> int:
        """The last sample both drives have stepped: their acknowledgements, or
        composed (stepped in this process' publishing thread) how far they are."""
        if self.drives:
            return min(d.next_k for d in self.drives) - 1
        return min(self.acks["x"], self.acks["y"])


def main(args=None) -> int:
    return run_node(InterpolatorNode, "interpolator", args)


if __name__ == "__main__":
    sys.exit(main())
