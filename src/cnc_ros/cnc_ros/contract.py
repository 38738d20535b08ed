"""The graph's topic contract: names, QoS, stamps and run descriptions.

Every node imports its topic names and QoS from here, so the contract is
written down once (and in the README's topic table). Only standard
``common_interfaces`` types are used.

The machine's topics are relative names (``cnc/setpoint``): they resolve in
the node's namespace, so ``-r __ns:=/cell4`` (``cnc-sim --namespace cell4``,
PushRosNamespace in a launch file) moves a whole machine to
``/cell4/cnc/...`` and two machines share one domain. ``/diagnostics`` and
``/clock`` stay global, as ROS tools expect them there. In the root namespace
the names below are the fully qualified ones.

=========================== ============================ =====================================
topic                       type                         content
=========================== ============================ =====================================
/cnc/setpoint               sensor_msgs/JointState       name [x, y]; position [m]; velocity [m/s];
                                                         stamp t_k = k Ts
/cnc/<axis>/feedback        sensor_msgs/JointState       name [<axis>, <axis>_load]; position
                                                         [encoder m, table m]; velocity: motor speed
                                                         Kg omega [m/s] in both; effort [motor
                                                         current A, DAC output held V];
                                                         stamp t_k (the setpoint's)
/cnc/contour_error          geometry_msgs/Vector3Stamped x: contour error [m] (+ outside, NaN on G0),
                                                         y, z: following error X, Y [m]; stamp t_k
/cnc/run_info               std_msgs/String (latched)    JSON: program, Ts, sample count, options
/cnc/<axis>/drive_params    std_msgs/String (latched)    JSON: the drive's parameters
/cnc/analysis/ack           std_msgs/UInt64              highest k the analysis holds complete
/cnc/<axis>/ack             std_msgs/UInt64              highest k the drive has stepped (every
                                                         ACK_EVERY samples); its publisher appears
                                                         once the drive is warmed up (ready)
/cnc/<axis>/latency         std_msgs/String (latched)    JSON: realtime, the drive's receive
                                                         lateness report and its scheduling
/cnc/program_end            std_msgs/String (latched)    JSON: samples published, timing figures
/cnc/summary                std_msgs/String (latched)    JSON: the end-of-run summary
/diagnostics                diagnostic_msgs/DiagnosticArray  faults, saturation, gaps
/clock                      rosgraph_msgs/Clock          simulated time (lockstep mode)
=========================== ============================ =====================================

The sample index travels in the stamp: ``stamp_ns = k * ts_ns`` exactly, so
``k = stamp_ns // ts_ns``. Data topics are reliable and transient-local with a
depth larger than the lockstep window, so a sample is never lost silently: a
subscriber that matches late still gets the window's history, and a gap in k
is counted.

Readiness and flow control. A node shows that it is ready by creating its
acknowledgement publisher only once it is warmed up (run info read, kernels
compiled, buffers allocated, its peers matched): the drives their
``/cnc/<axis>/ack``, the analysis ``/cnc/analysis/ack``. The interpolator
takes t0 (sample 0 falls due) only when it sees all three. In lockstep it
never runs more than a window ahead of the slowest acknowledgement (the
analysis', which covers the drives); in realtime the flow control is between
the interpolator and the drives alone, as on a fieldbus, and the analysis
falls behind as far as it must: the data topics' history is then
:func:`queue_depth` deep (:data:`REALTIME_QUEUE_S` of samples), so it loses
nothing.
"""

from __future__ import annotations

import re
import secrets
import zlib

# The shared vocabulary that is part of the contract, re-exported: the joint
# names, the run's pacing, the exit statuses and the JSON of the String
# messages. Their home is cnc_base, which the cores import too.
from cnc_base import exits  # noqa: F401
from cnc_base.axes import AXES  # noqa: F401
from cnc_base.jsonfmt import dumps, json_default  # noqa: F401
from cnc_base.timing import DEFAULT_WINDOW, GRAPH_MODES, LOCKSTEP, REALTIME, REPLAY_MODES  # noqa: F401

TOPIC_SETPOINT = "cnc/setpoint"
TOPIC_CONTOUR_ERROR = "cnc/contour_error"
TOPIC_RUN_INFO = "cnc/run_info"
TOPIC_ANALYSIS_ACK = "cnc/analysis/ack"
TOPIC_PROGRAM_END = "cnc/program_end"
TOPIC_SUMMARY = "cnc/summary"
TOPIC_DIAGNOSTICS = "/diagnostics"
TOPIC_CLOCK = "/clock"

ACK_EVERY = 8  # the analysis and the drives acknowledge every this many samples
REALTIME_ACK_EVERY = 64  # ... the drives in realtime mode, where the flow limit is half the queue depth away
REALTIME_QUEUE_S = 10.0  # realtime: the data topics hold this much machine time the analysis may lag [s]


def feedback_topic(axis: str) -> str:
    return f"cnc/{axis}/feedback"


def drive_ack_topic(axis: str) -> str:
    """``cnc/<axis>/ack``: the drive's highest stepped sample (and, by its publisher, its readiness)."""
    return f"cnc/{axis}/ack"


def drive_latency_topic(axis: str) -> str:
    """``cnc/<axis>/latency``: realtime, the drive's receive lateness report (latched JSON)."""
    return f"cnc/{axis}/latency"


def drive_params_topic(axis: str) -> str:
    return f"cnc/{axis}/drive_params"


def qualified(topic: str, namespace: str = "/") -> str:
    """The fully qualified name of a contract topic in ``namespace``
    (``cnc/setpoint`` in ``/cell4`` is ``/cell4/cnc/setpoint``; a global
    name stays as it is)."""
    if topic.startswith("/"):
        return topic
    ns = "/" + namespace.strip("/")
    return f"{ns.rstrip('/')}/{topic}"


def namespace_of(fq_topic: str, topic: str) -> str | None:
    """The namespace in which ``topic`` (relative) has the fully qualified
    name ``fq_topic``; None if it is not that topic."""
    suffix = "/" + topic
    if not fq_topic.endswith(suffix):
        return None
    return fq_topic[: -len(suffix)] or "/"


def valid_namespace(name: str) -> str:
    """``name`` as an absolute ROS namespace (``cell4`` -> ``/cell4``);
    ValueError naming it when it breaks the ROS 2 name rules (tokens of
    letters, digits and underscores, not starting with a digit)."""

    ns = "/" + str(name).strip().strip("/")
    if ns != "/" and not re.fullmatch(r"(/[A-Za-z_][A-Za-z0-9_]*)+", ns):
        raise ValueError(
            f"namespace {name!r} is not a valid ROS 2 namespace "
            "(tokens of letters, digits and _ separated by /, none starting with a digit)"
        )
    if "__" in ns:
        raise ValueError(f"namespace {name!r} is not a valid ROS 2 namespace (no double underscores)")
    return ns


#: the drives' DiagnosticStatus key naming their machine's namespace (/diagnostics is global)
DIAG_NAMESPACE = "namespace"


def own_statuses(statuses, namespace: str) -> list:
    """The statuses of a DiagnosticArray that come from the machine in
    ``namespace`` (a status without the key counts as the machine's own)."""
    out = []
    for st in statuses:
        ns = next((kv.value for kv in st.values if kv.key == DIAG_NAMESPACE), namespace)
        if ns == namespace:
            out.append(st)
    return out


def data_depth(window: int) -> int:
    """History depth of the data topics: more than a window in flight."""
    return int(window) * 2 + 4 * ACK_EVERY + 16


#: samples in flight before the first acknowledgement (lockstep's start, see :func:`lockstep_window`)
START_WINDOW = 4 * ACK_EVERY


def lockstep_window(window: int, acked: int) -> int:
    """How far ahead of the slowest acknowledgement (sample ``acked``; -1:
    none yet) lockstep publishes: the window, opened gradually at the start
    as TCP's slow start does, ``min(window, START_WINDOW + 2 (acked + 1))``.

    A whole window at once (256 setpoints, and the drives' 512 feedbacks
    with them, within a millisecond) overflows a starting reader's
    shared-memory port queue (512 messages in Fast DDS); what it drops, the
    writer sends again at its next heartbeat, 3 s later: the run stood still
    for 3 s after about 46 samples. Opened this way the window is whole
    after ``(window - START_WINDOW) / 2`` acknowledged samples (112 with
    the default window), a few milliseconds of the run."""
    return min(int(window), START_WINDOW + 2 * (int(acked) + 1))


def queue_depth(mode: str, window: int, ts_ns: int, n_samples: int) -> int:
    """History depth of a run's data topics [samples]. Lockstep:
    :func:`data_depth` (the window bounds what is in flight). Realtime: the
    analysis is outside the flow control, so the history holds
    :data:`REALTIME_QUEUE_S` of machine time (never more than the run), and
    at least :func:`data_depth`."""
    base = data_depth(window)
    if mode == LOCKSTEP:
        return base
    return max(base, min(int(n_samples) + ACK_EVERY, int(REALTIME_QUEUE_S * 1e9 // max(1, int(ts_ns)))))


def _reliable_qos(depth: int, transient_local: bool):
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy  # rclpy only for the nodes

    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if transient_local else DurabilityPolicy.VOLATILE,
    )


def data_qos(window: int = DEFAULT_WINDOW, depth: int = 0):
    """Setpoints, feedback, contour error: reliable, transient-local, deep.

    Transient-local, the setpoints too: a reader that matches late (a drive
    whose discovery is slow under load, while another run's drives on the
    same domain already fill the interpolator's subscription count) still
    gets the window's history, and the lockstep window never lets the
    interpolator run further ahead of this run's acknowledgements than that
    history holds. A late ``ros2 topic echo`` is therefore told of the
    samples older than the history as lost; ``--qos-durability volatile`` (or
    ``--no-lost-messages``) asks for the live samples alone. ``depth``: the
    history (:func:`queue_depth`); 0: :func:`data_depth` of the window."""
    return _reliable_qos(depth or data_depth(window), True)


def data_sub_qos(window: int = DEFAULT_WINDOW, depth: int = 0):
    """Subscriptions to the data topics: as :func:`data_qos`, but the reader
    keeps every sample it has not taken yet (KEEP_ALL; reliable delivery
    then holds a writer back instead of a full reader dropping). With one run
    per domain the lockstep window bounds the queue anyway; a second run on
    the same domain (whose samples this run ignores) must not push this run's
    samples out of it."""
    from rclpy.qos import (  # lazy: rclpy loads only when this is used
        DurabilityPolicy,
        HistoryPolicy,
        QoSProfile,
        ReliabilityPolicy,
    )

    return QoSProfile(
        history=HistoryPolicy.KEEP_ALL,
        depth=depth or data_depth(window),
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL,
    )


def latched_qos():
    """Run info, parameters, program end, summary: the last one, for late joiners."""
    return _reliable_qos(1, True)


def latched_sub_qos():
    """Subscriptions to the latched topics: each publisher's last message, and
    room for several publishers' at once (another run on the same domain must
    not push this run's run_info out of a depth-1 reader queue)."""
    return _reliable_qos(16, True)


def ack_qos():
    """Acknowledgements: reliable, only the newest matters."""
    return _reliable_qos(16, False)


def stamp_of(k: int, ts_ns: int) -> tuple[int, int]:
    """``(sec, nanosec)`` of sample k."""
    return divmod(int(k) * int(ts_ns), 1_000_000_000)


def k_of(sec: int, nanosec: int, ts_ns: int) -> int:
    """Sample index of a stamp made by :func:`stamp_of`."""
    ns = int(sec) * 1_000_000_000 + int(nanosec)
    k, rem = divmod(ns, int(ts_ns))
    if rem:
        raise ValueError(f"stamp {sec}.{nanosec:09d} is not a whole number of samples of {ts_ns} ns")
    return k


# ---------------------------------------------------------------- run identity
# Every message of a run names the run, so two runs that share a ROS domain
# ignore each other: JointState, Vector3Stamped and DiagnosticArray carry the
# run id in header.frame_id, the JSON messages (run_info, drive_params,
# program_end, summary) as "run_id", and the acknowledgement word holds a
# 16-bit tag of it above the sample index (ack = tag << 48 | k). Only
# /clock (rosgraph_msgs/Clock) has no field for it. Nodes started without a
# run id (ros2 run by hand) use "" and accept only "".

PARAM_RUN_ID = "run_id"
PARAM_DEPTH = "depth"
DEPTH_DESCRIPTION = "history depth of the data topics [samples] (queue_depth of the run); 0: from the window"
PARAM_RT_PRIORITY = "rt_priority"
RT_PRIORITY_DESCRIPTION = (
    "realtime: SCHED_FIFO priority (1..99) of the servo path (the interpolator's publisher, the drives), "
    "memory locked; 0: normal scheduling"
)
RUN_ID_DESCRIPTION = "the run's id: every message of the run carries it, messages of other runs are ignored"
_K_BITS = 48
_K_MASK = (1 << _K_BITS) - 1


def new_run_id() -> str:
    """A fresh run id (``r`` + 12 hex digits: never read as a number by a parameter parser)."""

    return "r" + secrets.token_hex(6)


def run_tag(run_id: str) -> int:
    """The 16-bit tag of a run id in the acknowledgement word (0 for "")."""

    return 0 if not run_id else (zlib.crc32(run_id.encode()) & 0xFFFF) or 1


def ack_word(k: int, run_id: str) -> int:
    """The acknowledgement value (/cnc/analysis/ack, /cnc/<axis>/ack) for sample k of run ``run_id``."""
    return (run_tag(run_id) << _K_BITS) | (int(k) & _K_MASK)


def ack_sample(word: int, run_id: str) -> int | None:
    """Sample index of an acknowledgement word, or None when another run sent it."""
    word = int(word)
    if word >> _K_BITS != run_tag(run_id):
        return None
    return word & _K_MASK


def of_run(d: dict, run_id: str) -> bool:
    """True when a JSON message (a dict) belongs to run ``run_id``."""
    return isinstance(d, dict) and d.get("run_id", "") == run_id
