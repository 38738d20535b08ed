"""Shared test set-up: per-worker ROS isolation and a few fixtures."""

import os
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

# Every test process gets its own ROS domain, and discovery stays on this host.
_worker = os.environ.get("PYTEST_XDIST_WORKER", "gw0")
_wid = int("".join(c for c in _worker if c.isdigit()) or 0)
# 1..101: the IDs whose ports stay clear of the ephemeral range (ROS 2 docs)
os.environ["ROS_DOMAIN_ID"] = str(1 + (_wid * 13 + os.getpid()) % 101)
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
