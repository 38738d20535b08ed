"""The four nodes started by hand (as the README's four ``ros2 run`` lines,
with python -m), each in its own process group, for the tests of what a
ROS user does to a graph: use_sim_time, stopping one node, interrupted runs."""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import time
from pathlib import Path

from cnc_bringup.runner import machine_yaml, node_commands, parse_args, prepare
from cnc_ros import contract as c
from rosutil import ros_env

SMALL = ["--diameter", "10", "--feed", "3000", "--ts-rule", "fixed", "--ts", "1", "--settle", "0.05"]


def graph_commands(out: Path, args=SMALL, extra: dict | None = None, mode: str = "lockstep") -> dict[str, list[str]]:
    """The four nodes' command lines for a run of ``args`` (cnc-sim options)
    in ``out`` (made here); ``extra``: more arguments per node name."""
    machine, spec, cc = prepare(parse_args([*args, "--mode", mode]))
    out.mkdir(parents=True)
    params = out / "machine.yaml"
    params.write_text(machine_yaml(machine, cc))
    spec = spec.replace(run_id=c.new_run_id())
    (out / "run_info.json").write_text(spec.to_json(indent=2))
    cmds = node_commands(out, params, spec)
    for name, more in (extra or {}).items():
        cmds[name] = [*cmds[name], *more]
    return cmds


@contextlib.contextmanager
def graph(cmds: dict[str, list[str]], out: Path, env: dict | None = None):
    """Start every node (logs in ``out/logs``; ``env``: more environment
    variables for each); on exit stop each process group still there."""
    (out / "logs").mkdir(exist_ok=True)
    procs = {}
    try:
        for name, cmd in cmds.items():
            log = open(out / "logs" / f"{name}.log", "w")
            procs[name] = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                           env=ros_env(**(env or {})), start_new_session=True)
            log.close()
        yield procs
    finally:
        for p in procs.values():
            if p.poll() is None:
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(p.pid, signal.SIGINT)
        deadline = time.monotonic() + 10
        for p in procs.values():
            try:
                p.wait(timeout=max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(p.pid, signal.SIGKILL)
                p.wait(timeout=5)


def wait_all(procs: dict, timeout_s: float) -> dict[str, int | None]:
    """Exit codes after at most ``timeout_s`` (None: still running). A node
    still running then is asked for its threads' stacks (SIGUSR1, cnc_ros.main),
    which land at the end of its log: where it hangs."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and any(p.poll() is None for p in procs.values()):
        time.sleep(0.1)
    codes = {n: p.poll() for n, p in procs.items()}
    for n, code in codes.items():
        if code is None:
            with contextlib.suppress(ProcessLookupError):
                os.kill(procs[n].pid, signal.SIGUSR1)
    if None in codes.values():
        time.sleep(1.0)  # for the dumps to be written
    return codes


def log_of(out: Path, name: str) -> str:
    return (out / "logs" / f"{name}.log").read_text(errors="replace")
