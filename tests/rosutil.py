"""Helpers for the ROS tests: isolated contexts, bounded spinning, processes
started in their own group and always stopped."""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import time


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


def wait_for_messages(run_dir, p, count: int, timeout_s: float = 120.0) -> None:
    """Until the recording of the run in ``run_dir`` (its metadata.yaml,
    refreshed once a second) holds more than ``count`` messages: the run is
    streaming. Fails if the runner ``p`` ends first or the time runs out."""
    import yaml

    meta = run_dir / "bag" / "metadata.yaml"
    t_end = time.monotonic() + timeout_s
    while time.monotonic() < t_end and p.poll() is None:
        try:
            n = yaml.safe_load(meta.read_text())["rosbag2_bagfile_information"]["message_count"]
        except (OSError, TypeError, KeyError):
            n = 0  # not written yet
        if n > count:
            return
        time.sleep(0.1)
    raise AssertionError(f"the recording in {run_dir} never held {count} messages (runner exit code {p.poll()})")
