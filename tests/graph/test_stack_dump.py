"""``kill -USR1`` on a node prints every thread's Python stack to its stderr
and the node goes on (cnc_ros.main registers faulthandler): how a node that
hangs says where, and what the graph tests' ``wait_all`` asks of a node that
has not ended in time."""

import os
import signal
import subprocess
import sys
import time

import pytest

from rosutil import ros_env

pytestmark = [pytest.mark.ros, pytest.mark.timeout(60)]

# a node that never ends by itself: it runs until a signal stops it
NODE = """
from rclpy.node import Node
from cnc_ros.main import run_node

class Idle(Node):
    done = False
    def __init__(self):
        super().__init__("idle_probe", enable_rosout=False, start_parameter_services=False)
        print("ready", flush=True)

raise SystemExit(run_node(Idle, "idle_probe"))
"""


def test_sigusr1_prints_the_stacks_and_the_node_goes_on(tmp_path):
    err = tmp_path / "err.txt"
    with open(err, "w") as fh:
        p = subprocess.Popen([sys.executable, "-c", NODE], stdout=subprocess.PIPE, stderr=fh, text=True,
                             env=ros_env(), start_new_session=True)
    try:
        assert p.stdout.readline().strip() == "ready"
        time.sleep(0.3)  # into the spin loop
        os.kill(p.pid, signal.SIGUSR1)
        t_end = time.monotonic() + 10
        while "spin_until_done" not in err.read_text() and time.monotonic() < t_end:
            time.sleep(0.1)
        dump = err.read_text()
        assert "Current thread" in dump and "spin_until_done" in dump, dump
        assert p.poll() is None  # still running
        os.kill(p.pid, signal.SIGINT)
        assert p.wait(timeout=20) == 0
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait(timeout=5)
