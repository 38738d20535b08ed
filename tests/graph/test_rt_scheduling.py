"""Real-time scheduling of the servo path (cnc_ros.rt) and the realtime
queue depth of the contract: what is asked for, what is granted, what is
said when it is not."""

import gc
import os
import subprocess
import sys
import threading

import pytest

from cnc_ros import contract as c
from cnc_ros import rt

ROOT = os.geteuid() == 0


@pytest.mark.parametrize("text, want", [("off", 0), ("0", 0), ("on", rt.DEFAULT_PRIORITY), ("1", 1), ("99", 99)])
def test_priority_option_values(text, want):
    assert rt.parse_priority(text) == want


@pytest.mark.parametrize("text", ["100", "-3", "high", "1.5", ""])
def test_bad_priority_option_names_the_option(text):
    with pytest.raises(ValueError, match="--rt-priority"):
        rt.parse_priority(text)


def test_off_changes_nothing():
    st = rt.enter(0)
    assert st == rt.OFF and not st.granted and os.sched_getscheduler(0) == os.SCHED_OTHER


def _on_a_thread(fn):
    out = []
    t = threading.Thread(target=lambda: out.append(fn()))
    t.start()
    t.join()
    return out[0]


@pytest.mark.skipif(not ROOT, reason="SCHED_FIFO needs root (or CAP_SYS_NICE / RLIMIT_RTPRIO) here")
def test_a_thread_gets_sched_fifo_and_gives_it_back():
    def body():
        st = rt.enter(7, lock_memory=False)
        during = (os.sched_getscheduler(0), os.sched_getparam(0).sched_priority)
        rt.leave()
        return st, during, os.sched_getscheduler(0)

    st, during, after = _on_a_thread(body)
    assert st.granted and st.policy == "SCHED_FIFO" and st.priority == 7 and st.reason == ""
    assert during == (os.SCHED_FIFO, 7)
    assert after == os.SCHED_OTHER
    # only that thread: this one never changed
    assert os.sched_getscheduler(0) == os.SCHED_OTHER
    assert rt.probe(7) == ""


PROBE_AS_NOBODY = """
import os, json, resource
from cnc_ros import rt
resource.setrlimit(resource.RLIMIT_RTPRIO, (0, 0))
resource.setrlimit(resource.RLIMIT_MEMLOCK, (0, 0))
os.setgid(65534); os.setuid(65534)
st = rt.enter(50)
print(json.dumps({**st.to_dict(), "probe": rt.probe(50), "policy_now": os.sched_getscheduler(0)}))
"""


@pytest.mark.skipif(not ROOT, reason="dropping to an unprivileged user needs root")
def test_not_allowed_is_said_in_one_line_and_the_thread_stays_normal():
    import json

    r = subprocess.run([sys.executable, "-c", PROBE_AS_NOBODY], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert d["policy"] == "SCHED_OTHER" and d["policy_now"] == os.SCHED_OTHER
    assert "SCHED_FIFO 50 not allowed" in d["reason"] and "RLIMIT_RTPRIO" in d["reason"]
    assert "mlockall refused" in d["reason"] and not d["memory_locked"]
    assert "\n" not in d["reason"]
    assert "SCHED_FIFO 50 not allowed" in d["probe"]


def test_no_garbage_collection_while_streaming():
    rt.begin_stream()
    try:
        assert not gc.isenabled() and gc.get_freeze_count() > 0
    finally:
        rt.end_stream()
    assert gc.isenabled() and gc.get_freeze_count() == 0


def test_realtime_queue_holds_ten_seconds_of_samples_lockstep_a_window():
    w = c.DEFAULT_WINDOW
    assert c.queue_depth(c.LOCKSTEP, w, 377_000, 10**6) == c.data_depth(w)
    # the paper's Ts: 10 s of machine time
    assert c.queue_depth(c.REALTIME, w, 377_000, 10**6) == int(c.REALTIME_QUEUE_S * 1e9 // 377_000)
    # never more than the run (and its last acknowledgement block), never less than the lockstep depth
    assert c.queue_depth(c.REALTIME, w, 377_000, 5000) == 5000 + c.ACK_EVERY
    assert c.queue_depth(c.REALTIME, w, 377_000, 10) == c.data_depth(w)
