"""Helpers for the ROS tests: isolated contexts, bounded spinning, processes
started in their own group and always stopped."""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import yaml


@contextlib.contextmanager
def ros_context():
    import rclpy
    from rclpy.context import Context

    ctx = Context()
    rclpy.init(context=ctx)
    try:
        yield ctx
    finally:
        rclpy.try_shutdown(context=ctx)


def spin_until(executor, predicate, timeout_s: float) -> bool:
    t_end = time.monotonic() + timeout_s
    while time.monotonic() < t_end:
        if predicate():
            return True
        executor.spin_once(timeout_sec=0.02)
    return predicate()


def ros_env(**extra) -> dict:
    env = dict(os.environ)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env.update({k: str(v) for k, v in extra.items()})
    return env


@contextlib.contextmanager
def started(cmd, **kw):
    """A process in its own process group; the whole group is killed on exit."""
    p = subprocess.Popen(cmd, start_new_session=True, **kw)
    try:
        yield p
    finally:
        if p.poll() is None:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(p.pid, signal.SIGINT)
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                pass
        with contextlib.suppress(ProcessLookupError, PermissionError):
            os.killpg(p.pid, signal.SIGKILL)
        with contextlib.suppress(subprocess.TimeoutExpired):
            p.wait(timeout=5)


def processes_mentioning(text: str) -> list[str]:
    """Command lines of live processes that contain ``text`` (not this one)."""
    out = []
    for pid in os.listdir("/proc"):
        if not pid.isdigit() or int(pid) == os.getpid():
            continue
        try:
            with open(f"/proc/{pid}/cmdline", "rb") as f:
                cmd = f.read().replace(b"\0", b" ").decode(errors="replace")
            with open(f"/proc/{pid}/stat") as f:
                state = f.read().rsplit(")", 1)[1].split()[0]
        except OSError:
            continue
        if text in cmd and state != "Z":
            out.append(f"{pid}: {cmd}")
    return out


def sim_command(out, *extra) -> list[str]:
    """cnc-sim (the runner module) on its default job, the paper circle,
    into the new run directory ``out``: no progress bar, no plots, this
    test's ROS domain."""
    return [sys.executable, "-m", "cnc_bringup.runner", "--progress", "off", "--no-plots",
            "--domain-id", os.environ["ROS_DOMAIN_ID"], "--out", str(out), *extra]


def recorded_messages(bag_dir) -> int:
    """The message count the bag's metadata.yaml states (0 before it exists)."""
    meta = Path(bag_dir) / "metadata.yaml"
    if not meta.is_file():
        return 0
    return int(yaml.safe_load(meta.read_text())["rosbag2_bagfile_information"]["message_count"])


def wait_until_recorded(p, bag_dir, more_than: int, timeout_s: float = 120.0) -> int:
    """Wait (at most ``timeout_s``) until the run of process ``p`` has
    recorded more than ``more_than`` messages into ``bag_dir``, or ``p``
    ends; returns the last count seen."""
    t_end = time.monotonic() + timeout_s
    count = 0
    while time.monotonic() < t_end and p.poll() is None:
        count = recorded_messages(bag_dir)
        if count > more_than:
            break
        time.sleep(0.1)
    return count
