"""Real-time scheduling of the servo path, the way LinuxCNC's uspace servo
thread and ros2_control's controller manager do it.

A servo-path thread (the interpolator's publisher, a drive's executor) asks for

- ``SCHED_FIFO`` at a fixed priority (``sched_setscheduler(2)`` on the calling
  thread; allowed to root, to CAP_SYS_NICE or within ``RLIMIT_RTPRIO``). A
  FIFO thread runs as soon as it is runnable and until it blocks, ahead of
  every normal (``SCHED_OTHER``) thread, so a busy best-effort process no
  longer delays a sample. It must block between samples, never spin: the
  kernel's RT throttling (``/proc/sys/kernel/sched_rt_runtime_us``, 95 % by
  default) is the only other brake.
- its memory locked (``mlockall(MCL_CURRENT | MCL_FUTURE)``): no page fault
  in the loop;
- the garbage collector frozen for the stream (``gc.freeze()`` moves every
  object alive now out of the collector's generations, ``gc.disable()`` keeps
  a collection from stopping the loop; :func:`end_stream` turns it on again).

Threads a FIFO thread creates inherit its policy (glibc's default
``PTHREAD_INHERIT_SCHED``): a drive that enters real time before rclpy is
initialised has its middleware threads (DDS receive and event threads) at the
same priority, so a sample is received, stepped and sent without a normal
thread in its way.

Where the system does not allow it, :func:`enter` says why in one line (the
caller logs it once and records it in the run's summary) and the run goes on
at normal priority. No rclpy here.
"""

from __future__ import annotations

import ctypes
import gc
import os
import threading
from dataclasses import dataclass

# A servo path that cannot keep its period must not starve the machine: the interpolator's publisher
# leaves SCHED_FIFO once a sample is this late [s], a drive once it was busy this fraction of the last
# second (LinuxCNC reports such an overrun and goes on; a FIFO thread that never blocks would take
# its whole core, bar the kernel's RT throttling)
OVERLOAD_S = 0.5
OVERLOAD_BUSY = 0.9
DEFAULT_PRIORITY = 50  # ros2_control's controller manager and LinuxCNC's RTAPI use the middle of 1..99
MCL_CURRENT, MCL_FUTURE = 1, 2
_LIBC = ctypes.CDLL(None, use_errno=True)  # the process' own C library (mlockall)


@dataclass(frozen=True)
class RtStatus:
    """What a thread got: ``policy`` "SCHED_FIFO" or "SCHED_OTHER", its
    ``priority``, whether memory is ``locked``, and ``reason``: "" when every
    request was granted, else the one line that says what was refused."""

    requested: int
    policy: str
    priority: int
    locked: bool
    reason: str = ""

    @property
    def granted(self) -> bool:
        return self.requested > 0 and self.policy == "SCHED_FIFO"

    def to_dict(self) -> dict:
        return {
            "requested_priority": self.requested,
            "policy": self.policy,
            "priority": self.priority,
            "memory_locked": self.locked,
            "reason": self.reason,
        }


OFF = RtStatus(0, "SCHED_OTHER", 0, False, "off (--rt-priority off)")


def check_priority(priority: int, where: str = "--rt-priority") -> int:
    """A SCHED_FIFO priority 1..99, or 0 for off (ValueError otherwise)."""
    if isinstance(priority, bool) or not isinstance(priority, int):
        raise ValueError(f"{where} must be a whole number 1..99 or off, got {priority!r}")
    lo, hi = os.sched_get_priority_min(os.SCHED_FIFO), os.sched_get_priority_max(os.SCHED_FIFO)
    if priority != 0 and not lo <= priority <= hi:
        raise ValueError(f"{where} must be within {lo}..{hi} (SCHED_FIFO) or off, got {priority}")
    return priority


def parse_priority(text: str) -> int:
    """``--rt-priority N|off|on`` as an int (0 = off; on = :data:`DEFAULT_PRIORITY`)."""
    t = str(text).strip().lower()
    if t in ("off", "0", "none"):
        return 0
    if t in ("on", "default"):
        return DEFAULT_PRIORITY
    try:
        return check_priority(int(t))
    except ValueError:
        raise ValueError(f"--rt-priority must be a whole number 1..99, on or off, got {text!r}") from None


def _lock_memory() -> str:
    """mlockall through libc: "" when locked, else why not."""
    if _LIBC.mlockall(MCL_CURRENT | MCL_FUTURE) == 0:
        return ""
    err = ctypes.get_errno()
    return f"mlockall refused ({os.strerror(err)}; needs root, CAP_IPC_LOCK or a larger RLIMIT_MEMLOCK)"


def _to_fifo(priority: int) -> str:
    """The calling thread at SCHED_FIFO ``priority``: "" if granted, else why not."""
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
        return ""
    except PermissionError:
        return (
            f"SCHED_FIFO {priority} not allowed (needs root, CAP_SYS_NICE or RLIMIT_RTPRIO >= {priority}; "
            "e.g. a line '@realtime - rtprio 99' in /etc/security/limits.conf)"
        )
    except OSError as exc:
        return f"SCHED_FIFO {priority} refused ({exc.strerror})"


def enter(priority: int, lock_memory: bool = True) -> RtStatus:
    """Put the calling thread at SCHED_FIFO ``priority`` and lock the
    process' memory. ``priority`` 0: nothing is changed (:data:`OFF`)."""
    if priority <= 0:
        return OFF
    why = _to_fifo(priority)
    reasons = [why] if why else []
    locked = False
    if lock_memory:
        why = _lock_memory()
        locked = not why
        if why:
            reasons.append(why)
    return current(priority, locked, "; ".join(reasons))


def current(requested: int, locked: bool, reason: str = "") -> RtStatus:
    """The calling thread's scheduling as an :class:`RtStatus`."""
    pol = os.sched_getscheduler(0)
    name = "SCHED_FIFO" if pol == os.SCHED_FIFO else "SCHED_RR" if pol == os.SCHED_RR else "SCHED_OTHER"
    return RtStatus(requested, name, os.sched_getparam(0).sched_priority, locked, reason)


def every_thread(fifo_priority: int) -> None:
    """Every thread of this process (those rclpy and the middleware made
    before, too) at SCHED_FIFO ``fifo_priority``, or back to normal
    scheduling with 0; a thread that ends meanwhile is passed over."""
    policy = os.SCHED_FIFO if fifo_priority > 0 else os.SCHED_OTHER
    for tid in os.listdir("/proc/self/task"):
        try:
            os.sched_setscheduler(int(tid), policy, os.sched_param(max(0, fifo_priority)))
        except OSError:
            pass


def leave() -> None:
    """The calling thread back to normal scheduling (after the stream)."""
    try:
        os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
    except OSError:
        pass


def probe(priority: int) -> str:
    """Whether SCHED_FIFO ``priority`` is allowed here: "" if so, else the
    reason. Tried on a short-lived thread of the caller, which changes
    nothing else (the runner says so in one line before the nodes start)."""
    if priority <= 0:
        return OFF.reason
    out: list[str] = []
    t = threading.Thread(target=lambda: out.append(_to_fifo(priority)), name="rt-probe")
    t.start()
    t.join()
    return out[0] if out else "the probe thread failed"


def begin_stream() -> None:
    """No garbage collection while the samples stream (see the module docstring)."""
    gc.collect()
    gc.freeze()
    gc.disable()


def end_stream() -> None:
    """The garbage collector on again after the stream."""
    gc.enable()
    gc.unfreeze()
