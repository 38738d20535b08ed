"""The typed RunSummary: ``to_dict()`` written as JSON is byte for byte the
summary.json of the dict path it replaced (tests/summary_legacy.py, that
code kept verbatim), on a circle, a CW/CCW pair, a G-code program with the
blending planner, a cross-coupled run, a run with a following-error fault,
and the graph's reception figures with a latency report and a stall (the
live graph runs are checked in tests/graph/test_graph_inprocess.py); and
``from_dict`` reads summary.json back, older files too."""

import json

import numpy as np
import pytest

from cnc_analysis.io.bags import graph_extra
from cnc_analysis.metrics.run_summary import (
    AxisSummary,
    CircleSummary,
    GraphSummary,
    LatencyReport,
    RunSummary,
    StallReport,
)
from cnc_analysis.metrics.summary import format_summary, summarize
from cnc_analysis.model.machine import load_machine
from cnc_analysis.simulation.batch import simulate, simulate_spec
from cnc_interp.program.geometry import MM_PER_MIN, Line, Program, circle_program
from cnc_ros.contract import dumps, json_default
from summary_legacy import legacy_graph_extra, legacy_json

TS = dict(ts_rule="fixed", ts_s=1e-3)


def as_json(summary: RunSummary) -> str:
    return json.dumps(summary.to_dict(), indent=2, default=json_default)


def check_run(result, graph_args=None, stalled=None) -> RunSummary:
    """summary.json of the typed path == that of the dict path, and it reads back to the same bytes."""
    graph = None if graph_args is None else graph_extra(*graph_args, stalled=stalled)
    extra = None if graph_args is None else legacy_graph_extra(*graph_args)
    s = summarize(result, graph=graph)
    text = as_json(s)
    assert text == legacy_json(result, extra, stalled)
    back = RunSummary.from_dict(json.loads(text))
    assert as_json(back) == text
    assert format_summary(back) == format_summary(s)
    return s


@pytest.fixture(scope="module")
def circle_run():
    return simulate(circle_program(10.0, 3000.0), load_machine("mismatched"), settle_s=0.05, **TS)


def test_circle_run(circle_run):
    s = check_run(circle_run)
    assert isinstance(s.circle, CircleSummary) and s.circle_pair is None and s.graph is None
    assert s.circle.metrics.nominal_radius_m == pytest.approx(5e-3)
    assert s.circle.omega_rad_s == pytest.approx(s.circle.feed_m_s / 5e-3)
    # the attributes are the figures of the run
    assert s.x.max_following_error_m == float(np.max(np.abs(circle_run.x.ferr_m)))
    assert s.axis("y").ks_per_s == circle_run.machine.y.ks_per_s
    assert s.sampling.ts_ns == 1_000_000 and s.sampling.ts_rule == "fixed" and s.sampling.scheme == "exact"
    assert s.sampling.n_samples == circle_run.k.size and not s.interrupted


def test_circle_pair_run():
    from pathlib import Path

    from cnc_interp.rs274.reader import read_program

    prog = read_program(Path(__file__).resolve().parents[2] / "src/cnc_bringup/cnc_bringup/programs/circle44_ccw_cw.ngc")
    s = check_run(simulate(prog, load_machine("mismatched"), **TS))
    assert s.circle.hysteresis_m is not None and s.circle.hysteresis_m > 0
    assert set(s.circle_pair) == {"CCW", "CW"}


def test_gcode_program_with_the_planner(tmp_path):
    from cnc_interp.planner import PlannerConfig
    from cnc_interp.runspec import InterpOptions, ProgramSource, RunSpec

    prog = tmp_path / "part.ngc"
    prog.write_text("G21 G90 G0 X0 Y0\nG1 X20 Y0 F3000\nG3 X25 Y5 I0 J5\nG1 X25 Y10\nG0 X0 Y0\nM2\n")
    m = load_machine("linuxcnc")
    spec = RunSpec(ProgramSource.gcode(prog), InterpOptions(planner=PlannerConfig("blend", m.limits), **TS), m.blu_m)
    s = check_run(simulate_spec(spec, m))
    assert s.sampling.planner["mode"] == "blend"
    assert s.run_spec == spec.to_dict() and s.spec() == spec
    assert s.program.cutting_segments < s.program.segments  # the rapids


@pytest.mark.slow
def test_cross_coupled_run():
    from cnc_axis_drive.params import CrossCouplingParams

    r = simulate(circle_program(10.0, 3000.0), load_machine("mismatched"), settle_s=0.05,
                 cross_coupling=CrossCouplingParams(kcc=2.0), **TS)
    s = check_run(r)
    p = s.circle.predicted
    assert p.mismatch_ellipse_m == pytest.approx(p.mismatch_ellipse_uncoupled_m / 3.0)
    assert s.cross_coupling["kcc"] == 2.0


def test_run_with_a_following_error_fault():
    # X at 38.8 m/min is over the drive's top speed at 10 V: the DAC saturates,
    # the following error runs away over the 8 mm alarm limit
    prog = Program((Line((0, 0), (0.2, 0.05), 40000 * MM_PER_MIN),), name="fast line")
    r = simulate(prog, load_machine("paper").replace_axis("x", ferror_limit_m=0.008), **TS)
    s = check_run(r)
    assert s.x.fault_sample == r.x.fault_sample is not None and s.x.saturated_samples > 0
    assert s.y.fault_sample is None and s.circle is None


def test_graph_figures_with_latency_and_stall(circle_run, tmp_path):
    from cnc_interp.node.realtime import latency_report

    n = int(circle_run.k.size)
    lateness = np.abs(np.sin(np.arange(n))) * 2e-3  # some over one Ts
    # the program-end message as the analysis gets it: through the topic contract's JSON
    end = json.loads(dumps({"mode": "realtime", "machine_s": 0.68, "wall_s": 0.7, "run_id": "r1",
                            "latency": latency_report(lateness, 1e-3)}))
    topics = ("/cnc/setpoint", "/cnc/x/feedback", "/cnc/y/feedback")
    received = {t: n - i for i, t in enumerate(topics)}
    dups = {t: i % 2 for i, t in enumerate(topics)}
    stalled = {"node": "y_drive", "stalled_at_sample": n - 2, "others_at_sample": n, "timeout_s": 5.0}
    s = check_run(circle_run, (n, n - 2, received, dups, 3, end, tmp_path / "bag", True, "r1"), stalled)
    g = s.graph
    assert isinstance(g, GraphSummary) and s.interrupted and g.run_id == "r1"
    assert g.gaps == sum(n - received[t] + dups[t] for t in topics) and g.received_samples == n - 2
    assert g.latency.samples == n and g.latency.late_samples == int(np.count_nonzero(lateness > 1e-3))
    assert g.latency.worst_overruns[0].lateness_s == pytest.approx(lateness.max())
    assert g.stalled == StallReport("y_drive", n - 2, n, 5.0)
    # a graph run without a latency report (lockstep) and an empty report
    check_run(circle_run, (n, n, {t: n for t in topics}, dict.fromkeys(topics, 0), 0, None, "bag", False))
    empty = json.loads(dumps(dict(end, latency=latency_report(np.zeros(0), 1e-3))))
    s = check_run(circle_run, (n, n, {t: n for t in topics}, dict.fromkeys(topics, 0), 0, empty, "bag", False))
    assert s.graph.latency == LatencyReport.from_dict(empty["latency"]) and s.graph.latency.samples == 0


def test_an_older_summary_json_reads_back(circle_run):
    """A file of an earlier version (no run_spec, no run id, latency or
    interrupted flag) reads with defaults; an unknown key is kept."""
    n = int(circle_run.k.size)
    topics = ("/cnc/setpoint", "/cnc/x/feedback", "/cnc/y/feedback")
    d = json.loads(legacy_json(circle_run, legacy_graph_extra(n, n, dict.fromkeys(topics, n), dict.fromkeys(topics, 0),
                                                              0, None, "bag", False)))
    for k in ("latency", "interrupted"):
        del d[k]
    del d["graph"]["run_id"]
    d["wall_s"] = 1.5  # a key this version does not write
    s = RunSummary.from_dict(d)
    assert s.graph.run_id == "" and s.graph.latency is None and not s.interrupted
    assert s.run_spec is None and s.spec() is None and s.extra == {"wall_s": 1.5}
    assert s.to_dict()["wall_s"] == 1.5
    assert s.x == AxisSummary.from_dict(d["axes"]["x"])


@pytest.mark.parametrize("bad", [{}, {"axes": {}}, {"sampling": {"ts_ns": 1}, "axes": {"x": {}}}, []])
def test_what_is_not_a_summary_is_refused_in_one_line(bad):
    with pytest.raises(ValueError, match="not a run summary"):
        RunSummary.from_dict(bad)
