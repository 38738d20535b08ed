"""The ``axis_drive`` node: one DC servo feed drive, started once per axis.

``ros2 run cnc_axis_drive axis_drive --ros-args -p axis:=x --params-file <preset>``

Every drive parameter is a ROS parameter ``<axis>.<name>`` (the preset's
``x:``/``y:`` sections) with a descriptor giving its unit and range, and is
validated on set (the whole parameter set must make a valid
:class:`DriveParams`; a refused change says why). One core step per setpoint
(:meth:`DcServoDrive.step_array`, the kernel the batch simulation runs);
publishes ``/cnc/<axis>/feedback`` with the setpoint's stamp, and
``/diagnostics`` (following-error fault, DAC saturation, gaps and
out-of-order samples). The sampling period comes from ``/cnc/run_info``;
setpoints that arrive before it are held until it does.

Ready, acknowledged, real time. Once the run info is read the drive warms
up (its kernel compiled by a step on a scratch state, its encoder run once,
its buffers allocated) and only then creates its acknowledgement publisher
``/cnc/<axis>/ack``: the interpolator takes t0 when it sees both drives'. It
acknowledges every ``ACK_EVERY`` samples (the interpolator's flow control in
realtime mode, and without the analysis). In realtime mode the whole process
(its executor and the middleware's threads) runs at SCHED_FIFO
``rt_priority`` with memory locked and the garbage collector frozen
(:mod:`cnc_ros.rt`), blocking between samples; where that is not allowed it
says so once and goes on. It records when each setpoint arrived and, once
the interpolator's ``/cnc/program_end`` gives t0, publishes its receive
lateness report (``t_recv,k - (t0 + k Ts)``, as the interpolator's publish
lateness) on ``/cnc/<axis>/latency``.
"""

from __future__ import annotations

import dataclasses
import json
import math
import sys
import threading
import time
from typing import NamedTuple, cast

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, ParameterType, SetParametersResult
from rclpy.clock import Clock as RclpyClock
from rclpy.clock import ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.publisher import Publisher
from rclpy.timer import Timer
from sensor_msgs.msg import JointState
from std_msgs.msg import String, UInt64

from cnc_axis_drive.cross_coupling import cross_coupling_correction, path_table
from cnc_axis_drive.drive import DcServoDrive
from cnc_axis_drive.layout import FLAG_FAULT_TRIPPED, FLAG_SATURATED, N_O, O_CUR, O_DAC, O_ENC, O_FLAGS, O_LOAD, O_VEL
from cnc_axis_drive.params import BOOL_FIELDS, INT_FIELDS, PARAM_SPECS, CrossCouplingParams, DriveParams
from cnc_base import exits
from cnc_interp.node.realtime import latency_report
from cnc_interp.planner.limits import limit_parameter_names
from cnc_interp.runspec import RunSpec
from cnc_ros import contract as c
from cnc_ros import rt
from cnc_ros.cdr import JointStateEncoder, frame_id_of, pack_diagnostic_array, pack_uint64, parse_joint_state
from cnc_ros.main import run_node
from cnc_ros.params import accept_whole_numbers_for_doubles
from cnc_ros.run_end import EndsWithTheRun

DIAG_PERIOD_S = 1.0
READY_POLL_S = 0.02  # how often a drive that has read the run info looks whether its readers are matched
ANALYSIS_GONE_S = 2.0  # the analysis' acknowledgement publisher gone this long: the run is over [s]


class Setpoint(NamedTuple):
    """One /cnc/setpoint sample, decoded from its CDR bytes."""

    sec: int
    nanosec: int
    position: tuple
    velocity: tuple


def _descriptor(name: str) -> ParameterDescriptor:
    unit, desc, lo, lo_incl, hi = PARAM_SPECS[name]
    d = ParameterDescriptor(description=f"{desc} [{unit}]")
    if name in BOOL_FIELDS:
        d.type = ParameterType.PARAMETER_BOOL
    elif name in INT_FIELDS:
        d.type = ParameterType.PARAMETER_INTEGER
        d.integer_range = [IntegerRange(from_value=int(lo), to_value=int(hi), step=1)]
    else:
        d.type = ParameterType.PARAMETER_DOUBLE  # static: a whole number is taken as a double (ros/params.py)
        if math.isfinite(hi):
            d.floating_point_range = [FloatingPointRange(from_value=float(lo), to_value=float(hi), step=0.0)]
        elif lo_incl:
            d.additional_constraints = f">= {lo:g}"
        else:
            d.additional_constraints = f"> {lo:g}"
    return d


def _unused_descriptor(name: str, owner: str) -> ParameterDescriptor:
    """A preset entry this drive does not use (the other axis' section, the
    machine's Fmax): declared so that ``ros2 param load`` of a whole preset
    succeeds; a change is accepted and ignored, with a warning."""
    d = _descriptor(name) if name in PARAM_SPECS else ParameterDescriptor(type=ParameterType.PARAMETER_DOUBLE)
    d.description = f"not used by this drive: {owner} (declared so that a whole preset file loads)"
    d.floating_point_range, d.integer_range, d.additional_constraints = [], [], ""
    return d


def _by_prefix(node: Node, prefix: str) -> dict[str, Parameter]:
    """``node.get_parameters_by_prefix(prefix)``: the Parameter objects it
    returns (rclpy annotates them as bare parameter values)."""
    return cast("dict[str, Parameter]", node.get_parameters_by_prefix(prefix))


class AxisDriveNode(EndsWithTheRun, Node):
    """See the module docstring. ``composed``: this drive runs in the
    interpolator's process (``cnc_bringup.servo``), which hands it each
    setpoint in the servo thread (:meth:`take_setpoint`) instead of the
    ``/cnc/setpoint`` subscription, and the other axis' encoder for
    cross-coupling directly (:meth:`couple_with`)."""

    def __init__(self, axis: str | None = None, composed: bool = False, **kwargs):
        super().__init__(kwargs.pop("node_name", None) or f"{axis or 'axis'}_drive", **kwargs)
        self.composed = composed
        self.peer: AxisDriveNode | None = None  # composed: the other axis' drive, for cross-coupling
        self.declare_parameter(
            "axis",
            axis,
            ParameterDescriptor(description="which axis: x or y (required)", read_only=True, dynamic_typing=True),
        )
        self.axis = self.get_parameter("axis").value
        if self.axis is True:
            self.axis = "y"  # `-p axis:=y` reaches rclpy as YAML 1.1's boolean true
        if self.axis is None:
            raise ValueError("parameter axis is required: -p axis:=x or -p axis:=y")
        if self.axis not in c.AXES:
            raise ValueError(f"parameter axis must be 'x' or 'y', got {self.axis!r}")
        self.other = "y" if self.axis == "x" else "x"
        drive_doubles = [
            f.name for f in dataclasses.fields(DriveParams) if f.name not in BOOL_FIELDS and f.name not in INT_FIELDS
        ] + ["ks_per_s"]
        accept_whole_numbers_for_doubles(
            self,
            [f"{ax}.{n}" for ax in c.AXES for n in drive_doubles]
            + [
                "cross_coupling.kcc",
                "cross_coupling.max_correction_m",
                "machine.fmax_mm_min",
                "machine.servo_period_s",
                *limit_parameter_names(),
            ],
        )
        self.declare_parameter(
            "window",
            c.DEFAULT_WINDOW,
            ParameterDescriptor(description="lockstep window [samples] (QoS depth)", read_only=True),
        )
        self.declare_parameter(
            "machine.name", "machine", ParameterDescriptor(description="machine preset name (for reports)")
        )
        self.declare_parameter(
            "exit_on_end",
            True,
            ParameterDescriptor(description="exit when the run's summary is published", read_only=True),
        )
        self.declare_parameter(
            c.PARAM_RUN_ID, "", ParameterDescriptor(description=c.RUN_ID_DESCRIPTION, read_only=True)
        )
        self.declare_parameter(c.PARAM_DEPTH, 0, ParameterDescriptor(description=c.DEPTH_DESCRIPTION, read_only=True))
        self.declare_parameter(
            c.PARAM_RT_PRIORITY, 0, ParameterDescriptor(description=c.RT_PRIORITY_DESCRIPTION, read_only=True)
        )
        self.run_id = str(self.get_parameter(c.PARAM_RUN_ID).value)
        self.foreign = 0  # messages of another run, ignored
        defaults = DriveParams()
        for f in dataclasses.fields(DriveParams):
            self.declare_parameter(f"{self.axis}.{f.name}", getattr(defaults, f.name), _descriptor(f.name))
        self.declare_parameter(
            f"{self.axis}.ks_per_s",
            0.0,
            ParameterDescriptor(
                description="servo gain K_s [1/s]; > 0 sets Kp from it, 0 = use kp_bit_per_m",
                type=ParameterType.PARAMETER_DOUBLE,
            ),
        )
        self.unused = {
            f"{self.other}.{f.name}": (getattr(defaults, f.name), f"the {self.other} drive's")
            for f in dataclasses.fields(DriveParams)
        }
        self.unused[f"{self.other}.ks_per_s"] = (0.0, f"the {self.other} drive's")
        self.unused["machine.fmax_mm_min"] = (10000.0, "the machine's maximum feed [mm/min], for the reports")
        for name in limit_parameter_names():  # the preset's limits: section is the planner's
            self.unused[name] = (0.0, "the motion planner's machine limit (SI units; docs/planner.md)")
        for name, (default, owner) in self.unused.items():
            self.declare_parameter(name, default, _unused_descriptor(name.split(".", 1)[1], owner))
        # the controller's entries of machine: (cnc-preset; docs/presets.md): declared so that the preset loads
        self.declare_parameter(
            "machine.servo_period_s",
            0.0,
            _unused_descriptor("servo_period_s", "the controller's servo period [s], the default Ts of programs"),
        )
        for key in ("linear_units", "tool_table", "subroutine_path", "parameter_file"):
            d = ParameterDescriptor(
                type=ParameterType.PARAMETER_STRING,
                description=f"not used by this drive: the G-code reader's machine.{key} "
                "(declared so that a whole preset file loads)",
            )
            self.declare_parameter(f"machine.{key}", "mm" if key == "linear_units" else "", d)
        self.declare_parameter(
            "cross_coupling.kcc",
            0.0,
            ParameterDescriptor(
                description="cross-coupled contour control gain [1] (Koren): metres of command per metre of contour "
                "error, shared by both drives; 0 = off",
                type=ParameterType.PARAMETER_DOUBLE,
                floating_point_range=[FloatingPointRange(from_value=0.0, to_value=100.0, step=0.0)],
            ),
        )
        self.declare_parameter(
            "cross_coupling.max_correction_m",
            0.001,
            ParameterDescriptor(
                description="largest cross-coupling correction [m]", type=ParameterType.PARAMETER_DOUBLE
            ),
        )
        self.params = self._params_from(self._current_values())  # ValueError: exit 2 at start-up
        self.cc = self._cc_from({n: p.value for n, p in _by_prefix(self, "cross_coupling").items()})
        self.add_on_set_parameters_callback(self._on_set_parameters)

        window = int(self.get_parameter("window").value)
        depth = int(self.get_parameter(c.PARAM_DEPTH).value)
        self.rt_priority = rt.check_priority(
            int(self.get_parameter(c.PARAM_RT_PRIORITY).value), "parameter rt_priority"
        )
        self.rt_status: dict | None = None
        self.pub_ack: Publisher | None = None  # created once warmed up: the interpolator starts when it sees it
        self.n_samples = 0
        self.realtime = False
        self.recv_ns: np.ndarray | None = None  # realtime: each setpoint's arrival (monotonic ns)
        self._t_in = 0
        self.program_end: dict | None = None
        self.latency_sent = False
        self._latency_lock = threading.Lock()
        self.latency_report: dict | None = None
        self.exit_on_end = bool(self.get_parameter("exit_on_end").value)
        self.exit_code = exits.OK
        self.done = False
        self.drive: DcServoDrive | None = None
        self.state: np.ndarray | None = None
        self.out = np.zeros(N_O)
        self.next_k = 0
        self.pending: list[Setpoint] = []
        self.counts = {"samples": 0, "gaps": 0, "missing": 0, "out_of_order": 0, "saturated": 0}
        self.fault_sample: int | None = None
        self.was_saturated = False
        self.index = c.AXES.index(self.axis)

        self.pub_fb = self.create_publisher(JointState, c.feedback_topic(self.axis), c.data_qos(window, depth))
        self.pub_latency = self.create_publisher(String, c.drive_latency_topic(self.axis), c.latched_qos())
        self.pub_params = self.create_publisher(String, c.drive_params_topic(self.axis), c.latched_qos())
        self.pub_diag = self.create_publisher(DiagnosticArray, c.TOPIC_DIAGNOSTICS, 50)
        self.create_subscription(String, c.TOPIC_RUN_INFO, self._on_run_info, c.latched_sub_qos())
        self._sub_sp = None
        if not composed:  # composed: the interpolator's servo thread calls take_setpoint
            self._sub_sp = self.create_subscription(
                JointState, c.TOPIC_SETPOINT, self._on_setpoint, c.data_sub_qos(window, depth), raw=True
            )
        self._ready_timer: Timer | None = None
        self.create_subscription(String, c.TOPIC_SUMMARY, self._on_summary, c.latched_sub_qos())
        self.create_subscription(String, c.TOPIC_PROGRAM_END, self._on_program_end, c.latched_sub_qos())
        # the steady clock: 1 Hz of wall time whatever use_sim_time says (the stamps are ROS time)
        self.create_timer(DIAG_PERIOD_S, self._publish_diagnostics, clock=RclpyClock(clock_type=ClockType.STEADY_TIME))
        self.other_enc: dict[int, float] = {}  # the other axis' encoder by sample (cross-coupling)
        self.segment: np.ndarray | None = None
        self.paths: np.ndarray | None = None
        self.held: list[Setpoint] = []
        self._window = window
        self._depth = depth
        # acknowledged every ACK_EVERY samples, but never so seldom that a small window stalls
        self.ack_every = max(1, min(c.ACK_EVERY, window // 2))
        self._sub_other = None
        self._ensure_coupling_subscription()
        self.frame_id = self.run_id  # every message of this run carries its id
        # feedback goes out as CDR bytes of one struct.pack (byte-identical to rclpy's JointState)
        self._fb_enc = JointStateEncoder([self.axis, f"{self.axis}_load"], 2, 2, 2, frame_id=self.frame_id)
        # the setpoints' shape (name [x, y], 2 positions, 2 velocities, this run's frame_id): any other is parsed
        self._sp_dec = JointStateEncoder(list(c.AXES), 2, 2, 0, frame_id=self.frame_id).unpack
        self._publish_params()
        p = self.params
        self.get_logger().info(
            f"{self.axis} drive: K_s = {p.ks_per_s:.3f} 1/s, tau = {p.tau_s * 1e3:.3f} ms, "
            f"K_omega = {p.k_omega:.3f} rad/s/V, BLU = {p.blu_m * 1e6:.3f} um"
        )

    # ------------------------------------------------------------ parameters
    def _current_values(self) -> dict:
        return {n: p.value for n, p in _by_prefix(self, self.axis).items()}

    def _params_from(self, values: dict) -> DriveParams:
        values = dict(values)
        ks = values.pop("ks_per_s", 0.0)
        if ks:
            values.pop("kp_bit_per_m", None)
            values["ks_per_s"] = ks
        return DriveParams.from_mapping(values, where=f"{self.axis} axis parameters")

    @staticmethod
    def _cc_from(values: dict) -> CrossCouplingParams:
        # the graph can only couple on the encoders of sample k-1 (see cross_coupling.py)
        return CrossCouplingParams(kcc=values["kcc"], delay_samples=1, max_correction_m=values["max_correction_m"])

    def _on_set_parameters(self, params) -> SetParametersResult:
        # a whole preset loaded again changes none of them: say so only when a value does change
        ignored = [p.name for p in params if p.name in self.unused and p.value != self.get_parameter(p.name).value]
        if ignored:
            self.get_logger().warning(f"{', '.join(ignored)}: not used by the {self.axis} drive; ignored")
        params = [p for p in params if p.name not in self.unused]
        values = self._current_values()
        cc_values = {n: p.value for n, p in _by_prefix(self, "cross_coupling").items()}
        pre = f"{self.axis}."
        for p in params:
            if p.name.startswith(pre):
                values[p.name[len(pre) :]] = p.value
            elif p.name.startswith("cross_coupling."):
                cc_values[p.name[len("cross_coupling.") :]] = p.value
        names = {p.name for p in params}
        if f"{pre}kp_bit_per_m" in names and values.get("ks_per_s") and f"{pre}ks_per_s" not in names:
            return SetParametersResult(
                successful=False,
                reason=(
                    f"{pre}ks_per_s = {values['ks_per_s']:g} 1/s sets the position gain; set {pre}ks_per_s "
                    f"to 0 to give it as {pre}kp_bit_per_m"
                ),
            )
        try:
            new = self._params_from(values)
            cc = self._cc_from(cc_values)
        except ValueError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        self.params = new
        self.cc = cc
        self._ensure_coupling_subscription()
        if self.drive is not None:
            self.drive = DcServoDrive(new, self.drive.ts_ns)  # the state carries over
        name = next((p.value for p in params if p.name == "machine.name"), None)  # not set until this returns
        self._publish_params(name)
        return SetParametersResult(successful=True)

    def _publish_params(self, machine: str | None = None):
        machine = machine or self.get_parameter("machine.name").value
        self.pub_params.publish(
            String(
                data=c.dumps(
                    {
                        "axis": self.axis,
                        "run_id": self.run_id,
                        "machine": machine,
                        "params": self.params.to_dict(),
                        "cross_coupling": self.cc.to_dict(),
                    }
                )
            )
        )

    # ------------------------------------------------------------ samples
    def couple_with(self, peer: AxisDriveNode) -> None:
        """Composed: the other axis' drive in this process; each of its
        encoder readings reaches this drive as it is stepped (cross-coupling),
        not over ``/cnc/<other>/feedback``."""
        self.peer = peer

    def take_setpoint(self, sec: int, nanosec: int, position: tuple, velocity: tuple) -> None:
        """Composed: setpoint k from the interpolator's servo thread, stepped
        at once (its receive time is now)."""
        self._t_in = time.monotonic_ns()
        self._accept(Setpoint(sec, nanosec, position, velocity))

    def _take_other_encoder(self, stamp_ns: int, position: float) -> None:
        self.other_enc[stamp_ns] = position  # by stamp: Ts may not be known yet
        if self.drive is not None:
            self._drain()

    def _ensure_coupling_subscription(self):
        if self.composed:  # the peer hands its encoder over in _process
            return
        if self.cc.kcc > 0 and self._sub_other is None:
            self._sub_other = self.create_subscription(
                JointState,
                c.feedback_topic(self.other),
                self._on_other_feedback,
                c.data_sub_qos(self._window, self._depth),
            )

    def _ignore(self, what: str) -> None:
        """A message of another run (another graph on this ROS domain)."""
        self.foreign += 1
        if self.foreign == 1:
            self.get_logger().warning(f"ignoring {what} of another run (this run is {self.run_id!r})")

    def _on_run_info(self, msg: String):
        info = json.loads(msg.data)
        if not c.of_run(info, self.run_id):  # checked before the (maybe large) program is built
            return self._ignore(f"{c.TOPIC_RUN_INFO} {info.get('run_id', '')!r}")
        spec = RunSpec.from_dict(info)
        interp = spec.interpolator
        ts_ns = interp.ts_ns
        if self.drive is None or self.drive.ts_ns != ts_ns:
            self.drive = DcServoDrive(self.params, ts_ns)
            self.segment = interp.segment
            self.paths = path_table(interp.program)
        self.n_samples = interp.n_samples
        if spec.mode != c.LOCKSTEP:  # wall-clock modes: the interpolator's flow limit is a queue depth away
            self.ack_every = max(1, min(c.REALTIME_ACK_EVERY, self._window // 2))
        self.realtime = spec.mode != c.LOCKSTEP  # a wall-clock mode: realtime, or a replay's original timing
        self.mode = spec.mode
        if self.pub_ack is None and self._ready_timer is None:
            self._warm_up()
            if self.realtime:
                self._enter_realtime()
            if not self._maybe_ready():
                self._ready_timer = self.create_timer(
                    READY_POLL_S, self._maybe_ready, clock=RclpyClock(clock_type=ClockType.STEADY_TIME)
                )
        pending, self.pending = self.pending, []
        for m in pending:
            self._accept(m)

    def _maybe_ready(self) -> bool:
        """Make the acknowledgement publisher (this drive is ready: the
        interpolator starts when every peer's is there) once the setpoint
        subscription, and with cross-coupling the other axis' feedback
        subscription, has matched its publisher. A reliable sample sent before
        its reader knows the writer is dropped and sent again only at the
        writer's next heartbeat (3 s in Fast DDS); see the analysis'
        ``_maybe_ready``."""
        if self.pub_ack is None:
            for sub in (self._sub_sp, self._sub_other):
                if sub is not None and sub.get_publisher_count() < 1:
                    return False
            self.pub_ack = self.create_publisher(UInt64, c.drive_ack_topic(self.axis), c.ack_qos())
        if self._ready_timer is not None:
            self.destroy_timer(self._ready_timer)
            self._ready_timer = None
        return True

    def _warm_up(self):
        """Before this drive says it is ready: the kernel compiled (one step on
        a scratch state), the feedback encoder run once, the buffers allocated."""
        scratch = self.drive.initial_state(0.0)
        out = np.zeros(N_O)
        self.drive.step_array(scratch, 0.0, 0.0, out)
        self._fb_enc.pack2(0, 0, *(float(v) for v in out[[O_ENC, O_LOAD, O_VEL, O_VEL, O_CUR, O_DAC]]))
        if self.realtime:
            self.recv_ns = np.zeros(self.n_samples, dtype=np.int64)

    def _enter_realtime(self):
        """Every thread of this process (the executor's, the middleware's) at
        SCHED_FIFO ``rt_priority``, memory locked, no garbage collection while
        the run streams (:mod:`cnc_ros.rt`)."""
        if not self.rt_priority:
            self.rt_status = rt.OFF.to_dict()
            return
        if self.composed:  # stepped in the interpolator's servo thread, which takes real time (its _realtime_loop)
            return
        status = rt.enter(self.rt_priority)
        if status.granted:
            rt.every_thread(self.rt_priority)
            rt.begin_stream()
            self.get_logger().info(f"real-time scheduling: SCHED_FIFO {status.priority}, memory locked")
        else:
            self.get_logger().warning(f"real-time scheduling: {status.reason}; the run goes on without it")
        self.rt_status = status.to_dict()

    def _leave_realtime(self, dropped: str = ""):
        """Every thread back to normal scheduling (the end of the stream, or
        ``dropped``: why the drive gave real time up during it)."""
        if self.composed:
            return
        if self.rt_status and self.rt_status.get("policy") == "SCHED_FIFO":
            rt.end_stream()
            rt.every_thread(0)
            if dropped:
                self.rt_status = {**self.rt_status, "policy": "SCHED_OTHER", "dropped": dropped}
                self.get_logger().warning(f"real-time scheduling: {dropped}")

    _cpu_mark: tuple[float, float] | None = None

    def _check_overload(self):
        """(1 Hz) At SCHED_FIFO and busy more than :data:`cnc_ros.rt.OVERLOAD_BUSY`
        of the last second: the drive cannot keep Ts, normal priority from here."""
        if self.composed:  # the servo thread is the interpolator's; it gives real time up itself
            return
        now = (time.monotonic(), time.process_time())
        last = self._cpu_mark
        if last is None or self.next_k == 0:  # the second is counted from the first sample on
            self._cpu_mark = now
            return
        if now[0] - last[0] < 0.5 * DIAG_PERIOD_S:  # too short a window to call the drive overloaded
            return
        self._cpu_mark = now
        if not self.rt_status or self.rt_status.get("policy") != "SCHED_FIFO":
            return
        busy = (now[1] - last[1]) / max(1e-9, now[0] - last[0])
        if busy > rt.OVERLOAD_BUSY:
            self._leave_realtime(
                f"busy {busy * 100:.0f} % of a core at sample {self.next_k}: the drive cannot keep Ts; "
                "normal priority from here"
            )

    def _on_program_end(self, msg: String):
        d = json.loads(msg.data)
        if not c.of_run(d, self.run_id):
            return self._ignore(c.TOPIC_PROGRAM_END)
        self.program_end = d
        self._program_end_at = time.monotonic()
        self._maybe_report_latency()

    _program_end_at = 0.0

    def _maybe_report_latency(self, force: bool = False):
        """Realtime: once the interpolator's t0 is known and every sample it
        sent has been stepped, the receive lateness report on
        ``/cnc/<axis>/latency`` (and normal scheduling again)."""
        with self._latency_lock:  # composed: the servo thread (last sample) and the executor (program_end) both ask
            end = self.program_end
            if end is None or self.latency_sent or self.drive is None or not self.realtime:
                return
            sent = int(end.get("samples_sent", end.get("n_samples", self.n_samples)))
            if self.next_k < sent and not end.get("interrupted") and not force:
                return
            self.latency_sent = True
        self._leave_realtime()
        report = None
        t0 = end.get("t0_monotonic_ns")
        if self.mode == c.REALTIME and self.recv_ns is not None and t0 is not None:
            m = min(self.next_k, self.recv_ns.size)
            got = self.recv_ns[:m] > 0
            k = np.flatnonzero(got)
            lat = (self.recv_ns[k] - int(t0) - k * self.drive.ts_ns) * 1e-9
            report = latency_report(lat, self.drive.ts_ns * 1e-9)
            for w in report.get("worst_overruns", []):  # by the sample's own index (only received ones counted)
                w["sample"] = int(k[w["sample"]])
                w["due_s"] = w["sample"] * self.drive.ts_ns * 1e-9
        self.latency_report = report
        self.pub_latency.publish(
            String(data=c.dumps({"axis": self.axis, "run_id": self.run_id, "latency": report, "rt": self.rt_status}))
        )

    def _on_other_feedback(self, msg: JointState):
        if msg.header.frame_id != self.run_id:
            return self._ignore(f"{self.other} feedback")
        st = msg.header.stamp
        self._take_other_encoder(st.sec * 1_000_000_000 + st.nanosec, msg.position[0])

    def _drain(self):
        while self.held and self._ready(self.held[0]):
            self._process(self.held.pop(0))

    def _ready(self, msg: Setpoint) -> bool:
        """With cross-coupling on, sample k waits for the other axis' encoder of k-1."""
        if self.cc.kcc <= 0:
            return True
        assert self.drive is not None, "samples are held once the run info made the drive"
        k = c.k_of(msg.sec, msg.nanosec, self.drive.ts_ns)
        return k == 0 or (k - 1) * self.drive.ts_ns in self.other_enc

    def _on_setpoint(self, raw: bytes):
        self._t_in = time.monotonic_ns()
        v = self._sp_dec(raw)  # the interpolator's own bytes: one struct.unpack, the run id included
        if v is not None:
            self._accept(Setpoint(v[0], v[1], (v[2], v[3]), (v[4], v[5])))
            return
        if frame_id_of(raw) != self.run_id:
            return self._ignore(f"setpoints {frame_id_of(raw)!r}")
        sec, nsec, pos, vel, _ = parse_joint_state(raw)  # a few us against tens for a JointState object
        self._accept(Setpoint(sec, nsec, pos, vel))

    def _accept(self, msg: Setpoint):
        if self.drive is None:
            self.pending.append(msg)
            return
        if self.cc.kcc <= 0 and not self.held:
            self._process(msg)  # the hot path: no coupling, nothing held
            return
        self.held.append(msg)
        self._drain()

    def _process(self, msg: Setpoint):
        assert self.drive is not None, "samples are processed once the run info made the drive"
        k = c.k_of(msg.sec, msg.nanosec, self.drive.ts_ns)
        if k < self.next_k:
            self.counts["out_of_order"] += 1
            self._event(DiagnosticStatus.WARN, f"sample {k} arrived after {self.next_k - 1}: ignored", k)
            return
        pos = msg.position[self.index]
        if self.state is None:
            self.state = self.drive.initial_state(pos)
        if k > self.next_k:
            self.counts["gaps"] += 1
            self.counts["missing"] += k - self.next_k
            self._event(DiagnosticStatus.ERROR, f"samples {self.next_k}..{k - 1} missing", k)
        if self.cc.kcc > 0 and k > 0:
            own, other = self.out[O_ENC], self.other_enc.pop((k - 1) * self.drive.ts_ns)
            assert self.paths is not None and self.segment is not None, "set with the drive"
            ex, ey = (own, other) if self.axis == "x" else (other, own)
            pos = pos + cross_coupling_correction(ex, ey, self.paths[self.segment[k]], self.cc)[self.index]
        self.drive.step_array(self.state, pos, msg.velocity[self.index], self.out)
        if self.recv_ns is not None and k < self.recv_ns.size:
            self.recv_ns[k] = self._t_in
        self.next_k = k + 1
        self.counts["samples"] += 1
        o = self.out
        self.pub_fb.publish(
            self._fb_enc.pack2(msg.sec, msg.nanosec, o[O_ENC], o[O_LOAD], o[O_VEL], o[O_VEL], o[O_CUR], o[O_DAC])
        )
        peer = self.peer
        if peer is not None and peer.cc.kcc > 0:
            peer._take_other_encoder(msg.sec * 1_000_000_000 + msg.nanosec, float(o[O_ENC]))
        last = k + 1 >= self.n_samples
        if self.pub_ack is not None and (k % self.ack_every == self.ack_every - 1 or last):
            self.pub_ack.publish(pack_uint64(c.ack_word(k, self.run_id)))
            if last and self.program_end is not None:
                self._maybe_report_latency()
        flags = int(o[O_FLAGS])
        sat = bool(flags & FLAG_SATURATED)
        if sat:
            self.counts["saturated"] += 1
        if sat and not self.was_saturated:
            self._event(DiagnosticStatus.WARN, f"DAC saturated at +-{self.params.dac_limit_v:g} V", k)
        self.was_saturated = sat
        if flags & FLAG_FAULT_TRIPPED:
            self.fault_sample = k
            self._event(
                DiagnosticStatus.ERROR,
                f"following error {abs(o[6]) * 1e3:.3f} mm over the limit {self.params.ferror_limit_m * 1e3:.3f} mm: "
                "output disabled",
                k,
            )
        if last:
            # the report that covers the last sample, at once: the analysis ends the run on it (the 1 Hz
            # status would keep it waiting up to a second)
            self._publish_status(*self._current_status())

    _analysis_seen = False
    _analysis_gone_since: float | None = None

    def _check_analysis(self):
        """(1 Hz) The analysis is gone (killed: it published no summary) for
        ANALYSIS_GONE_S: the run is over, exit 4. A killed process leaves the
        graph only when DDS notices it, within its participant lease."""
        if not self.exit_on_end or self.done:
            return
        if self.count_publishers(c.TOPIC_ANALYSIS_ACK):
            self._analysis_seen, self._analysis_gone_since = True, None
        elif self._analysis_seen:
            now = time.monotonic()
            if self._analysis_gone_since is None:
                self._analysis_gone_since = now
            elif now - self._analysis_gone_since >= ANALYSIS_GONE_S:
                self.get_logger().error("the analysis is gone without a summary; the run is over, exiting")
                self.exit_code = exits.ENDED_EARLY
                self.done = True

    # ------------------------------------------------------------ diagnostics
    def _status(self, level, message: str, k: int | None = None) -> tuple:
        """One status for :func:`pack_diagnostic_array`."""
        # diagnostic_updater's naming, "node: task"; /diagnostics is global, so the machine's namespace goes along
        vals = {c.DIAG_NAMESPACE: self.get_namespace(), **self.counts}
        vals["next_sample"] = self.next_k
        vals["fault_sample"] = -1 if self.fault_sample is None else self.fault_sample
        if k is not None:
            vals["sample"] = k
        values = [(key, str(v)) for key, v in vals.items()]
        return (level, f"{self.get_name()}: {self.axis} axis drive", message, f"axis_{self.axis}", values)

    def _publish_status(self, level, message: str, k: int | None = None) -> None:
        """One DiagnosticArray as CDR bytes (the servo thread's: no rclpy message objects)."""
        sec, nsec = self.get_clock().now().seconds_nanoseconds()
        self.pub_diag.publish(pack_diagnostic_array(sec, nsec, self.run_id, [self._status(level, message, k)]))

    def _event(self, level, message: str, k: int):
        self._publish_status(level, message, k)
        # one call site per severity: rclpy refuses a call site whose severity changes
        # ("Logger severity cannot be changed between calls")
        if level == DiagnosticStatus.ERROR:
            self.get_logger().error(f"sample {k}: {message}")
        else:
            self.get_logger().warning(f"sample {k}: {message}")

    def _publish_diagnostics(self):
        self._check_analysis()
        self._check_overload()
        if self.program_end is not None and time.monotonic() - self._program_end_at > 2 * DIAG_PERIOD_S:
            self._maybe_report_latency(force=True)  # samples still missing after the end: report what came
        self._publish_status(*self._current_status())

    def _current_status(self) -> tuple:
        """``(level, message)`` of the drive as it is now."""
        if self.fault_sample is not None:
            return DiagnosticStatus.ERROR, f"following-error fault at sample {self.fault_sample}: output disabled"
        if self.counts["gaps"] or self.counts["out_of_order"]:
            return (
                DiagnosticStatus.ERROR,
                f"{self.counts['missing']} samples missing, {self.counts['out_of_order']} out of order",
            )
        if self.was_saturated:
            return DiagnosticStatus.WARN, "DAC saturated"
        return DiagnosticStatus.OK, f"{self.counts['samples']} samples"


def axis_from_argv(argv) -> str | None:
    """The ``axis:=...`` given with ``-p``, to name the node before rclpy parses it."""
    for a in argv:
        if a.startswith("axis:="):
            return a.split(":=", 1)[1]
    return None


def main(args=None) -> int:
    axis = axis_from_argv(sys.argv if args is None else args)
    return run_node(lambda: AxisDriveNode(axis), "axis_drive", args)


if __name__ == "__main__":
    sys.exit(main())
