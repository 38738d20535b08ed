"""A node stops on SIGINT/SIGTERM while its callbacks never pause.

An analysis in a lockstep stream always has the next sample queued. rclpy
7.1's EventsExecutor (and Kilted's 9.1) does not return from ``spin_until_future_complete``
at its timeout while callbacks keep coming, so a Ctrl-C on the analysis was
read only when the program had ended (measured: 4.9 s after the signal, at
the last of 12,818 samples). ``cnc_ros.main`` completes the future it spins
on from its signal handler; here a node that keeps itself busy (each message
publishes the next) must stop within a fraction of a second of the signal.
"""

import os
import signal
import threading
import time

import pytest

rclpy = pytest.importorskip("rclpy")

from rclpy.node import Node  # noqa: E402
from std_msgs.msg import UInt64  # noqa: E402

from cnc_ros import main  # noqa: E402
from rosutil import ros_context  # noqa: E402

pytestmark = [pytest.mark.ros, pytest.mark.timeout(60)]


class _Busy(Node):
    """Publishes a message for every one it receives: the queue is never empty."""

    def __init__(self, context):
        super().__init__("busy_probe", context=context, enable_rosout=False, start_parameter_services=False)
        self.done = False
        self.handled = 0
        self.stop_feeding = threading.Event()  # the fallback that ends a spin which ignored the signal
        self._pub = self.create_publisher(UInt64, "busy_probe_loop", 10)
        self.create_subscription(UInt64, "busy_probe_loop", self._on_msg, 10)

    def _on_msg(self, msg):
        self.handled += 1
        if not self.stop_feeding.is_set():
            self._pub.publish(UInt64(data=msg.data + 1))

    def kick(self):
        self._pub.publish(UInt64(data=0))


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_a_signal_ends_the_spin_although_callbacks_keep_coming(signum):
    old = {s: signal.signal(s, main._on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    main._STOP["signal"] = None
    try:
        with ros_context() as ctx:
            node = _Busy(ctx)
            node.kick()
            sent_at = []

            def send():
                sent_at.append(time.monotonic())
                os.kill(os.getpid(), signum)

            threading.Timer(0.5, send).start()
            fallback = threading.Timer(10.0, node.stop_feeding.set)
            fallback.start()
            main.spin_until_done([node], ctx)
            returned = time.monotonic()
            fallback.cancel()
            fed_to_the_end = node.stop_feeding.is_set()
            node.destroy_node()
        assert sent_at and main._STOP["signal"] == signum
        assert not fed_to_the_end, "the spin ended only when the messages stopped, not at the signal"
        assert node.handled > 100  # the callbacks really kept coming
        assert returned - sent_at[0] < 1.0, returned - sent_at[0]
    finally:
        main._STOP["signal"] = None
        for s, h in old.items():
            signal.signal(s, h)
