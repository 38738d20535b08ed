"""Realtime start-up and flow control in one process (own Context): the
interpolator starts only once both drives say they are ready, never waits
for the analysis in realtime mode (it would in lockstep), and each drive
reports the receive lateness of every sample it stepped."""

import contextlib

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy")

from rclpy.node import Node  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import UInt64  # noqa: E402

from cnc_analysis.model.machine import load_machine  # noqa: E402
from cnc_axis_drive.axis_drive_node import AxisDriveNode  # noqa: E402
from cnc_interp.node.interpolator_node import InterpolatorNode  # noqa: E402
from cnc_ros import contract as c  # noqa: E402
from cnc_ros.main import make_executor  # noqa: E402
from rosutil import ros_context, spin_until  # noqa: E402

pytestmark = [pytest.mark.graph, pytest.mark.ros, pytest.mark.timeout(120)]

CIRCLE = dict(circle_diameter_m=0.004, feed_m_s=0.05, ts_rule="fixed", ts_s=0.001, settle_s=0.02)


class SilentAnalysis(Node):
    """Subscribes to the setpoints and shows an acknowledgement publisher, as
    the analysis does when it is ready, but never acknowledges a sample."""

    def __init__(self, context):
        super().__init__("analysis", context=context)
        self.got = 0
        self.create_subscription(JointState, c.TOPIC_SETPOINT, self._on, c.data_sub_qos())
        self.pub_ack = self.create_publisher(UInt64, c.TOPIC_ANALYSIS_ACK, c.ack_qos())

    def _on(self, msg):
        self.got += 1


def _graph(ctx, mode, window=c.DEFAULT_WINDOW):
    machine = load_machine("paper")
    blu = [Parameter(f"{ax}.{k}", value=machine.axis(ax).to_dict()[k])
           for ax in ("x", "y") for k in ("kg_m_per_rad", "ke_pulses_per_rad", "quadrature")]
    interp = InterpolatorNode(context=ctx, parameter_overrides=[
        Parameter("timing_mode", value=mode), Parameter("window", value=window),
        *[Parameter(k, value=v) for k, v in CIRCLE.items()], *blu])
    drives = [AxisDriveNode(ax, context=ctx, parameter_overrides=[
        Parameter(f"{ax}.{k}", value=v) for k, v in machine.axis(ax).to_dict().items()]
        + [Parameter("window", value=window)]) for ax in ("x", "y")]
    return interp, drives


@contextlib.contextmanager
def _started(mode, window=c.DEFAULT_WINDOW, without_y=False):
    """``(interpolator, drives, silent analysis, executor)`` of a graph in its own
    Context, every node destroyed after; ``without_y``: the y drive is never there."""
    with ros_context() as ctx:
        interp, drives = _graph(ctx, mode, window)
        if without_y:
            drives.pop().destroy_node()
        analysis = SilentAnalysis(ctx)
        ex = make_executor(ctx)
        nodes = [interp, *drives, analysis]
        for n in nodes:
            ex.add_node(n)
        try:
            yield interp, drives, analysis, ex
        finally:
            for n in nodes:
                ex.remove_node(n)
                n.destroy_node()


def _run(mode, window, timeout_s):
    with _started(mode, window) as (interp, drives, analysis, ex):
        spin_until(ex, lambda: interp.ended and all(d.next_k == interp.n for d in drives)
                   and analysis.got == interp.n, timeout_s)
        return interp.ended, interp.next_k, interp.n, [d.next_k for d in drives], analysis.got


def test_realtime_never_waits_for_the_analysis():
    # an analysis that never acknowledges: in realtime the stream runs to its end, flow-controlled
    # by the drives alone, and every sample reaches the analysis' queue all the same
    ended, sent, n, stepped, got = _run("realtime", 16, 30)
    assert ended and sent == n
    assert stepped == [n, n]
    assert got == n


def test_lockstep_waits_for_the_analysis():
    # the same silent analysis in lockstep: the interpolator stops a window ahead of it. The start (run info,
    # both drives warmed up) gets a bounded wait of its own; only "it sends no more" is a fixed 1.5 s, in
    # which a stream without flow control would have sent all its samples many times over
    with _started("lockstep", 16) as (interp, drives, analysis, ex):
        assert spin_until(ex, lambda: interp.next_k >= 16 or interp.ended, 30), "the stream never started"
        spin_until(ex, lambda: interp.ended, 1.5)
        assert not interp.ended and interp.next_k == 16 < interp.n


def test_the_interpolator_starts_only_when_both_drives_are_ready():
    # the y drive is not there: its acknowledgement publisher never appears
    with _started("realtime", without_y=True) as (interp, drives, analysis, ex):
        spin_until(ex, lambda: drives[0].pub_ack is not None, 20)
        assert drives[0].pub_ack is not None  # the x drive read the run info and warmed up
        spin_until(ex, lambda: interp.started, 1.5)
        assert not interp.started and interp.next_k == 0


def test_each_drive_reports_the_receive_lateness_of_every_sample():
    with _started("realtime") as (interp, drives, analysis, ex):
        assert spin_until(ex, lambda: all(d.latency_sent for d in drives), 30)
        t0 = interp.t0_ns
        for d in drives:
            rep = d.latency_report
            assert rep is not None and rep["samples"] == interp.n
            # each arrival is after its sample was published, which is after it fell due
            due = t0 + np.arange(interp.n, dtype=np.int64) * interp.ts_ns
            lat = (d.recv_ns - due) * 1e-9
            assert np.all(lat >= interp.lateness_s - 1e-9)
            assert rep["max_s"] == pytest.approx(lat.max(), abs=1e-9)
            assert rep["p50_s"] == pytest.approx(np.percentile(lat, 50), abs=1e-9)
            assert rep["late_samples"] == int(np.count_nonzero(lat > interp.ts_ns * 1e-9))
            assert d.rt_status["requested_priority"] == 0  # a node's default: normal scheduling
