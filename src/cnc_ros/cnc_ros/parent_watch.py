"""A node ends when the runner that started it dies, even by ``kill -9``.

The runner puts its pid in ``CNC_PARENT_PID``. A node started that way asks
the kernel for SIGTERM when its parent dies (``prctl(PR_SET_PDEATHSIG)``,
Linux), and its spin loop also compares ``getppid()`` with that pid (the
parent may have died before the request, and other systems have no
PR_SET_PDEATHSIG). Either way the node stops as on SIGTERM: the analysis
closes its bag, marked interrupted. A node started by hand (no
``CNC_PARENT_PID``) is not watched.
"""

from __future__ import annotations

import ctypes
import os
import signal

PARENT_ENV = "CNC_PARENT_PID"
PR_SET_PDEATHSIG = 1


def watch_parent() -> int | None:
    """Request SIGTERM on the parent's death; the parent pid to poll, or None."""
    pid = os.environ.get(PARENT_ENV, "")
    if not pid.isdigit():
        return None
    try:
        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, int(signal.SIGTERM), 0, 0, 0)
    except (OSError, AttributeError):
        pass  # not Linux: the poll below still works
    return int(pid)


def parent_gone(pid: int | None) -> bool:
    """True when the watched parent has died (this process was re-parented)."""
    return pid is not None and os.getppid() != pid
