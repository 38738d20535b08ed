"""No run is started that cannot fit in memory (the
estimate and the way out, before anything is allocated), and no node
outlives its runner (kill -9 of cnc-sim), also when another node died first."""

import json
import math
import os
import signal
import subprocess
import time

import pytest

from rosutil import processes_mentioning, ros_env, sim_command, started, wait_until_recorded

pytestmark = [pytest.mark.graph, pytest.mark.ros, pytest.mark.timeout(240)]


def test_a_run_too_large_for_memory_is_refused_with_the_figure(monkeypatch):
    from cnc_interp.interpolation import budget
    from cnc_interp.interpolation.interpolators import Interpolator
    from cnc_interp.program.geometry import circle_program

    avail = budget.available_bytes()
    assert avail and avail > 10**8  # /proc/meminfo is read
    prog = circle_program(44.0, 2000.0)

    def count(ts_s, settle_s):  # closed form: ceil(L / (F Ts)) samples per move, the start, the settle
        return 1 + sum(math.ceil(s.length / (s.feed_m_s * ts_s) - 1e-9) for s in prog.segments) \
            + math.ceil(settle_s / ts_s - 1e-9)

    assert Interpolator(prog, 1_000_000, settle_s=0.1).n_samples == count(1e-3, 0.1)  # 1 ms: fits
    monkeypatch.setattr(budget, "available_bytes", lambda: 10**9)
    with pytest.raises(ValueError) as e:
        Interpolator(prog, 1000, settle_s=0.1)  # 1 us: about 4.2 million samples
    msg = str(e.value)
    n = count(1e-6, 0.1)
    assert f"{n:,} samples" in msg and f"{budget.estimate_bytes(n, len(prog.segments)) / 1e9:.1f} GB of memory" in msg
    assert "1.0 GB are available" in msg and "--ts" in msg


@pytest.mark.parametrize("argv", [
    ["--ts-rule", "fixed", "--ts", "0.000001", "--diameter", "440"],  # about 4e10 samples
    ["--diameter", "1e308"],
    ["--settle", "1e308"],
    ["--ts-rule", "fixed", "--ts", "1e308"],
])
def test_cnc_batch_refuses_unbounded_runs_in_one_line(argv, capsys):
    from cliutil import assert_one_line, runner
    from cnc_analysis.cli.batch import batch_main

    t0 = time.monotonic()
    line = assert_one_line(runner(capsys)(batch_main, *argv))
    assert line.startswith("cnc-batch: error:")
    assert time.monotonic() - t0 < 60  # refused, not attempted


def test_cnc_study_refuses_a_sweep_of_1e8_configurations(capsys):
    from cliutil import assert_one_line, runner
    from cnc_analysis.cli.study import main as study_main

    assert_one_line(runner(capsys)(study_main, "--sweep", "kpy_ratio=1:2:100000000"), "100,000,000")


def _started_run(out, *extra):
    return started(sim_command(out, *extra), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                   env=ros_env())


def _wait_until_gone(out, timeout_s: float = 45.0) -> list[str]:
    t_end = time.monotonic() + timeout_s
    while time.monotonic() < t_end and processes_mentioning(str(out)):
        time.sleep(0.2)
    return processes_mentioning(str(out))


@pytest.mark.parametrize("servo_process, processes", [("one", 3), ("per-node", 5)])
def test_nodes_end_when_the_runner_is_killed(tmp_path, servo_process, processes):
    """kill -9 of cnc-sim in the middle of the paper circle: every node ends
    by itself (PR_SET_PDEATHSIG / parent watch) and the bag is left closed."""
    from cnc_analysis.io.bags import read_bag

    out = tmp_path / "run"
    with _started_run(out, "--servo-process", servo_process) as p:
        assert wait_until_recorded(p, out / "bag", 2000, timeout_s=150) > 2000, "the run did not record enough"
        nodes = processes_mentioning(str(out))
        assert len(nodes) == processes, nodes  # the runner, the analysis and the servo process or each node's
        os.kill(p.pid, signal.SIGKILL)  # the runner alone, not its group
        p.wait(timeout=10)
        assert _wait_until_gone(out) == []
    b = read_bag(out / "bag")
    assert b.recovered is None  # the analysis closed its bag on the way out
    assert json.loads((out / "summary.json").read_text())["interrupted"] is True


def _node_pid(out, name: str) -> int:
    v = [ln for ln in processes_mentioning(str(out)) if f"__node:={name}" in ln]
    assert len(v) == 1, v
    return int(v[0].split(":")[0])


def test_nodes_end_when_the_runner_is_killed_after_another_node_died(tmp_path):
    """The issue's worst case: a drive dies (kill -9) and the runner is
    killed before it can react. The interpolator then waits for the dead
    drive's acknowledgements for ever and nobody would stop the others; with
    the parent-death signal the interpolator, the other drive and the
    analysis end within seconds, and the analysis still closes its bag."""
    from cnc_analysis.io.bags import read_bag

    out = tmp_path / "run"
    with _started_run(out, "--servo-process", "per-node") as p:  # a drive's own process dies
        assert wait_until_recorded(p, out / "bag", 2000, timeout_s=150) > 2000, "the run did not record enough"
        drive = _node_pid(out, "x_drive")
        os.kill(drive, signal.SIGKILL)
        os.kill(p.pid, signal.SIGKILL)  # at once: the runner has no time to stop the others
        p.wait(timeout=10)
        assert _wait_until_gone(out) == []
    b = read_bag(out / "bag")
    assert b.recovered is None  # closed by the analysis, not cut
    n = b.samples.complete_prefix()
    assert 0 < n < b.samples.n
    s = json.loads((out / "summary.json").read_text())
    assert s["interrupted"] is True and s["graph"]["complete_samples"] == n
