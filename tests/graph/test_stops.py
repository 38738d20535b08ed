"""A stalled node is named and ends the run;
bad --timeout values are refused; Ctrl-C at any moment gives one line, never a
traceback; SIGTERM gives 143 from the runner and a clean exit 0 from a node;
an interrupted bag is refused by cnc-replay before a graph starts."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from rosutil import processes_mentioning, ros_env, started, wait_until_recorded

pytestmark = [pytest.mark.graph, pytest.mark.ros, pytest.mark.timeout(240)]

DOMAIN = str(int(os.environ["ROS_DOMAIN_ID"]))
SMALL = ["--diameter", "10", "--feed", "3000", "--ts-rule", "fixed", "--ts", "1", "--settle", "0.05"]
LONG = ["--mode", "realtime", "--ts-rule", "fixed", "--ts", "1", "--diameter", "200"]  # about 19 s of machine time
RUNNER = [sys.executable, "-m", "cnc_bringup.runner", "--progress", "off", "--no-plots", "--domain-id", DOMAIN]


def _wait_for(out: Path, name: str, timeout_s: float = 60.0) -> int:
    t_end = time.monotonic() + timeout_s
    while time.monotonic() < t_end:
        v = [ln for ln in processes_mentioning(str(out)) if f"__node:={name}" in ln]
        if v:
            return int(v[0].split(":")[0])
        time.sleep(0.2)
    raise AssertionError(f"{name} never started")


def test_a_stopped_drive_is_named_and_ends_the_run(tmp_path):
    out = tmp_path / "stalled"
    with started([*RUNNER, "--out", str(out), *LONG, "--servo-process", "per-node"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                 env=ros_env()) as p:
        pid = _wait_for(out, "y_drive")
        assert wait_until_recorded(p, out / "bag", 2000, timeout_s=150) > 2000  # streaming: stopped in the middle of the run
        t0 = time.monotonic()
        os.kill(pid, signal.SIGSTOP)
        _, err = p.communicate(timeout=90)
        took = time.monotonic() - t0
    assert p.returncode == 1, err
    assert "node y_drive" in err and ("stalled" in err or "stopped" in err), err
    assert took < 30  # named after the stall timeout (5 s), not the run's timeout
    assert processes_mentioning(str(out)) == []
    _assert_closed_bag_of_a_cut_run(out, stalled_node="y_drive")


def _assert_closed_bag_of_a_cut_run(out: Path, stalled_node: str | None = None) -> None:
    """The analysis closed its bag on the way out: it reads without recovery,
    holds a complete prefix shorter than the run, and summary.json says why
    the run was cut (the stalled node, or interrupted) over that prefix."""
    from cnc_analysis.io.bags import read_bag

    b = read_bag(out / "bag")
    assert b.recovered is None  # closed, not reindexed
    n = b.samples.complete_prefix()
    assert 0 < n < b.samples.n
    s = json.loads((out / "summary.json").read_text())
    if stalled_node is not None and "stalled" in s:  # the analysis named it (else the runner saw state T first)
        assert s["stalled"]["node"] == stalled_node, s["stalled"]
    else:
        assert s["interrupted"] is True
    assert s["graph"]["complete_samples"] == n


@pytest.mark.parametrize("bad", ["nan", "inf", "0", "-1"])
def test_bad_timeout_is_refused(tmp_path, bad, capsys):
    from cliutil import assert_one_line, runner
    from cnc_bringup.runner import main

    assert_one_line(runner(capsys)(main, *RUNNER[3:], "--out", tmp_path / "o", *SMALL, "--timeout", bad), "--timeout")
    assert not (tmp_path / "o").exists()


def _loading_numpy(pid: int) -> bool:
    """The process is past CPython's start-up and into the program's imports: numpy's
    extension is mapped (/proc/PID/maps); the command imports it only after its first line."""
    try:
        return "numpy" in Path(f"/proc/{pid}/maps").read_text()
    except OSError:
        return False


# Each case sets the disposition the command starts with, so that the test means the same however pytest
# itself was started: "default" as from an interactive shell, "ignored" as a shell without job control
# starts `cmd &` (CI scripts, sh -c), where CPython installs no KeyboardInterrupt handler of its own.
@pytest.mark.parametrize("delay_s, inherited", [(0.3, "default"), (1.0, "default"), (0.3, "ignored"), (1.0, "ignored")])
def test_ctrl_c_early_gives_one_line(tmp_path, delay_s, inherited):
    exe = Path(sys.executable).parent / "cnc-sim"
    disposition = signal.SIG_IGN if inherited == "ignored" else signal.SIG_DFL
    for attempt in range(3):
        out = tmp_path / f"early{attempt}"
        with started([str(exe), "--progress", "off", "--no-plots", "--domain-id", DOMAIN, "--out", str(out), *LONG],
                     stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ros_env(),
                     preexec_fn=lambda: signal.signal(signal.SIGINT, disposition)) as p:
            if inherited == "ignored":
                # an ignored SIGINT that lands inside CPython's own start-up is lost before
                # any line of ours ran: count the delay from the program's imports
                t_end = time.monotonic() + 60
                while time.monotonic() < t_end and p.poll() is None and not _loading_numpy(p.pid):
                    time.sleep(0.01)
            time.sleep(delay_s + 0.5 * attempt)
            os.kill(p.pid, signal.SIGINT)
            _, err = p.communicate(timeout=60)
        # on a loaded machine the signal can still land inside CPython's own start-up
        # (importing site, or the installed script finding the package) before any
        # line of the project ran: that is Python's message, not ours (no frame of
        # the project's files in it), so the signal is sent again a little later
        if "Traceback" not in err or "/cnc_" in err:
            break
    # -2: the signal came before the interpreter had installed any handler (its first milliseconds)
    assert p.returncode in (130, -signal.SIGINT), err
    assert "Traceback" not in err and "KeyboardInterrupt" not in err, err
    assert processes_mentioning(str(out)) == []
    if (out / "bag" / "bag.mcap").exists():
        assert "no bag was written" not in err


@pytest.mark.parametrize("inherited", ["default", "ignored"])
def test_ctrl_c_while_the_entry_point_loads_gives_one_line(inherited):
    """The moment the installed script's import of the entry module ends and before the
    runner is imported (the window the timed test above can only hit by chance): a
    SIGINT there is the one line and exit code 130, whatever the inherited disposition."""
    code = ("import os, signal, time, sys; sys.argv[0] = 'cnc-sim'; import cnc_bringup.entry; "
            "os.kill(os.getpid(), signal.SIGINT); time.sleep(10)")
    disposition = signal.SIG_IGN if inherited == "ignored" else signal.SIG_DFL
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60,
                       preexec_fn=lambda: signal.signal(signal.SIGINT, disposition))
    assert r.returncode == 130, r.stderr
    assert r.stderr.strip() == "cnc-sim: interrupted before the run started; nothing was written"


def test_ctrl_c_while_plots_are_written(tmp_path, monkeypatch, capsys):
    from cnc_bringup import runner

    def interrupted(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(runner, "_artifacts", interrupted)
    out = tmp_path / "plots"
    rc = runner.main(["--progress", "off", "--domain-id", DOMAIN, "--out", str(out), *SMALL])
    err = capsys.readouterr().err
    assert rc == 130 and "interrupted while writing the plots" in err and "cnc-analyze" in err
    assert json.loads((out / "summary.json").read_text())["interrupted"] is False


def test_sigterm_gives_143_and_the_nodes_stop_cleanly(tmp_path):
    out = tmp_path / "term"
    with started([*RUNNER, "--out", str(out), *LONG], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                 env=ros_env()) as p:
        _wait_for(out, "interpolator")
        mcap = out / "bag" / "bag.mcap"
        t_end = time.monotonic() + 60
        while time.monotonic() < t_end and not (mcap.exists() and mcap.stat().st_size > 100_000):
            time.sleep(0.2)
        os.kill(p.pid, signal.SIGTERM)
        _, err = p.communicate(timeout=60)
    assert p.returncode == 143, err
    assert "Traceback" not in err
    assert json.loads((out / "summary.json").read_text())["interrupted"] is True
    assert processes_mentioning(str(out)) == []


def test_a_node_stopped_by_sigterm_exits_0(tmp_path):
    from cnc_analysis.model.machine import preset_path

    cmd = [sys.executable, "-m", "cnc_axis_drive.axis_drive_node", "--ros-args", "--params-file",
           str(preset_path("paper")), "-p", "axis:=x", "-r", f"__node:=x_drive_{tmp_path.name[-8:]}"]
    log = tmp_path / "drive.log"
    with open(log, "w") as fh, started(cmd, stdout=fh, stderr=subprocess.STDOUT, env=ros_env(ROS_DOMAIN_ID=DOMAIN)) as p:
        t_end = time.monotonic() + 60
        while time.monotonic() < t_end and "x drive: K_s" not in log.read_text():
            time.sleep(0.2)  # up and spinning
        assert p.poll() is None, log.read_text()
        os.kill(p.pid, signal.SIGTERM)
        p.wait(timeout=30)
    assert p.returncode == 0, log.read_text()


def test_replay_of_an_interrupted_bag_is_refused_before_start(tmp_path):
    from cnc_analysis.io.bag_writer import write_result_bag
    from cnc_analysis.model.machine import load_machine
    from cnc_analysis.simulation.batch import simulate
    from cnc_interp.program.geometry import circle_program
    from cnc_interp.runspec import InterpOptions, ProgramSource, RunSpec

    m = load_machine("paper")
    info = RunSpec(ProgramSource.circle(10.0, 3000.0), InterpOptions(ts_rule="fixed", ts_s=1e-3, settle_s=0.05), m.blu_m)
    r = simulate(circle_program(10.0, 3000.0), m, ts_rule="fixed", ts_s=1e-3, settle_s=0.05)
    b = tmp_path / "b"
    write_result_bag(r, info, b / "bag", checkpoint_every=50)  # chunks as the recorder's, about one a second
    mcap = b / "bag" / "bag.mcap"
    data = mcap.read_bytes()
    mcap.write_bytes(data[: len(data) // 2])  # as a recorder killed half way leaves it
    out = tmp_path / "replayed"
    t0 = time.monotonic()
    r = subprocess.run([sys.executable, "-m", "cnc_bringup.replay", str(b), "--out", str(out), "--domain-id", DOMAIN],
                       capture_output=True, text=True, timeout=60, env=ros_env())
    assert r.returncode == 2, r.stderr
    assert "lacks" in r.stderr and "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) == 1
    assert not out.exists() and time.monotonic() - t0 < 30
