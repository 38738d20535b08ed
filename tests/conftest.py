"""Shared test set-up: per-worker ROS isolation and a few fixtures."""

import os
import sys
import zlib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

# Every test process gets its own ROS domain, and discovery stays on this host.
# The IDs 1..101 (whose ports stay clear of the ephemeral range, ROS 2 docs) are
# cut into blocks of one ID per worker: the workers of one run take one block
# (chosen by the run's id, so that two suites at once most likely differ) and
# never share a domain, however many there are.
_worker = os.environ.get("PYTEST_XDIST_WORKER", "gw0")
_wid = int("".join(c for c in _worker if c.isdigit()) or 0)
_workers = max(1, int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "1")))
_run = os.environ.get("PYTEST_XDIST_TESTRUNUID", str(os.getpid()))
_block = zlib.crc32(_run.encode()) % max(1, 101 // _workers)
os.environ["ROS_DOMAIN_ID"] = str(1 + (_block * _workers + _wid) % 101)
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")


@pytest.fixture
def ideal_params():
    """The paper's drive with quantisation switched off (a linear loop)."""
    from cnc_axis_drive.params import DriveParams

    return DriveParams(dac_bits=0, quantize_encoder=False, ferror_limit_m=0.0)


@pytest.fixture
def ideal_machine(ideal_params):
    from cnc_analysis.model.machine import Machine

    return Machine(ideal_params, ideal_params, name="ideal paper")


@pytest.fixture
def sched_fifo_slot(tmp_path_factory):
    """One test at a time, across the suite's workers, for the runs at
    SCHED_FIFO: an exclusive lock on a file every worker of this run shares
    (the parent of the workers' basetemp). pytest-xdist's ``xdist_group`` would
    do it, but with pytest 9.2 its ``--dist loadgroup`` groups nothing (it
    renames ``item._nodeid``, which pytest 9 no longer reads). Two FIFO runs
    on two workers compete for the 2 cores above everything else: the
    overloaded servo path holds a core at FIFO 50 until it is 0.5 s late, and
    a FIFO 20 run beside it once fell 822 ms behind at sample 146 and dropped
    its priority (2026-12-24, fresh-clone CI)."""
    import fcntl

    base = tmp_path_factory.getbasetemp()
    shared = base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base
    with open(shared / "sched_fifo.lock", "w") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


def pytest_report_header(config):
    return f"ROS_DOMAIN_ID={os.environ['ROS_DOMAIN_ID']} python={sys.executable}"


@pytest.fixture(autouse=True, scope="session")
def _stop_leftover_processes(tmp_path_factory):
    """Whatever a test started that still runs at the end (a node of a runner
    killed by a timeout, say) is stopped: every run writes below basetemp,
    and every node's command line names its run directory."""
    yield
    import signal

    from rosutil import processes_mentioning

    base = str(tmp_path_factory.getbasetemp())
    for line in processes_mentioning(base):
        pid = int(line.split(":", 1)[0])
        try:
            pgid = os.getpgid(pid)
            if pgid == os.getpgid(0):
                os.kill(pid, signal.SIGKILL)  # in pytest's own group: that process alone
            else:
                os.killpg(pgid, signal.SIGKILL)
        except (ProcessLookupError, PermissionError):
            pass


#: the small graph run several test modules read (a 10 mm circle at 1 ms on the mismatched machine)
SMALL_RUN = ["--machine", "mismatched", "--diameter", "10", "--feed", "3000", "--ts-rule", "fixed", "--ts", "1",
             "--settle", "0.05"]


@pytest.fixture(scope="session")
def small_run(tmp_path_factory):
    """One ``cnc-sim`` run of :data:`SMALL_RUN` per test process, shared by the
    modules that only read it (the runner's output, bag metadata and layout,
    offline analysis): its run dir; what cnc-sim printed is beside it, in
    ``cnc-sim.stdout``."""
    import subprocess

    from rosutil import processes_mentioning, ros_env, sim_command, started

    out = tmp_path_factory.mktemp("small") / "run"
    with started(sim_command(out, *SMALL_RUN), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                 env=ros_env()) as p:
        so, se = p.communicate(timeout=240)
    assert p.returncode == 0, se[-3000:]
    (out.parent / "cnc-sim.stdout").write_text(so)
    assert processes_mentioning(str(out)) == []  # the runner stopped every node
    return out
