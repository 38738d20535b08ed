"""use_sim_time:=true on every node (as a ROS user passes it to a graph that
publishes /clock): the start, watchdog and diagnostics timers run on the
steady clock, so the run does not wait for a /clock that only the started
interpolator publishes; the samples are those of the batch simulation, as
without it."""

import json

import pytest

from batchref import assert_samples_equal_batch, batch_of
from byhand import graph, graph_commands, log_of, wait_all
from cnc_analysis.io.bags import read_bag

pytestmark = [pytest.mark.graph, pytest.mark.ros, pytest.mark.timeout(300)]


def _run(out, mode: str):
    extra = {n: ["-p", "use_sim_time:=true"] for n in ("analysis", "x_drive", "y_drive", "interpolator")}
    cmds = graph_commands(out, extra=extra, mode=mode)
    with graph(cmds, out) as procs:
        codes = wait_all(procs, 120)
    assert codes == dict.fromkeys(procs, 0), {n: log_of(out, n)[-1500:] for n in procs}
    return json.loads((out / "summary.json").read_text())


@pytest.mark.parametrize("mode", ["lockstep", "realtime"])
def test_a_graph_with_use_sim_time_runs_to_its_end(tmp_path, mode):
    s = _run(tmp_path / "sim", mode)
    assert s["gaps"] == 0 and not s["interrupted"] and s["received"] == s["sampling"]["n_samples"]
    if mode == "lockstep":
        result, want = batch_of(tmp_path / "sim")
        assert_samples_equal_batch(read_bag(tmp_path / "sim" / "bag").samples, result)
        assert s["contour_error"] == want["contour_error"]
