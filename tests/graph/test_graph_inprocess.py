"""The node graph in one process (rclpy executors, own Context): its samples
equal the batch simulation's, in lockstep and in realtime mode; parameters
are validated at run time."""

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy")

from rclpy.parameter import Parameter  # noqa: E402

from batchref import assert_samples_equal_batch  # noqa: E402
from cnc_analysis.metrics.contour import run_contour_error  # noqa: E402
from cnc_analysis.model.machine import load_machine  # noqa: E402
from cnc_analysis.nodes.analysis import AnalysisNode  # noqa: E402
from cnc_analysis.simulation.batch import simulate_interpolated  # noqa: E402
from cnc_axis_drive.axis_drive_node import AxisDriveNode  # noqa: E402
from cnc_interp.node.interpolator_node import InterpolatorNode  # noqa: E402
from cnc_ros.main import make_executor  # noqa: E402
from rosutil import ros_context, spin_until  # noqa: E402
from summary_legacy import assert_live_summary_is_legacy  # noqa: E402

pytestmark = [pytest.mark.graph, pytest.mark.ros, pytest.mark.timeout(180)]


def P(**kw):
    return [Parameter(k, value=v) for k, v in kw.items()]


def preset_overrides(machine, axis=None):
    out = []
    for ax in ("x", "y") if axis is None else (axis,):
        for k, v in machine.axis(ax).to_dict().items():
            out.append(Parameter(f"{ax}.{k}", value=v))
    return out


def run_graph(tmp_path, mode, machine_name="mismatched", drive_extra=(), composed=False, **interp):
    """The four nodes on one executor; ``composed``: the servo path wired as
    ``cnc_bringup.servo`` wires it (the drives stepped by the interpolator)."""
    machine = load_machine(machine_name)
    with ros_context() as ctx:
        nodes = [
            InterpolatorNode(context=ctx, parameter_overrides=P(timing_mode=mode, **interp) + [
                Parameter(f"{ax}.{k}", value=machine.axis(ax).to_dict()[k])
                for ax in ("x", "y") for k in ("kg_m_per_rad", "ke_pulses_per_rad", "quadrature")]),
            AxisDriveNode("x", context=ctx, composed=composed,
                          parameter_overrides=preset_overrides(machine, "x") + list(drive_extra)),
            AxisDriveNode("y", context=ctx, composed=composed,
                          parameter_overrides=preset_overrides(machine, "y") + list(drive_extra)),
            AnalysisNode(context=ctx, parameter_overrides=P(out_dir=str(tmp_path / "run"))),
        ]
        if composed:
            nodes[1].couple_with(nodes[2])
            nodes[2].couple_with(nodes[1])
            nodes[0].compose(nodes[1:3])
        ex = make_executor(ctx)
        for n in nodes:
            ex.add_node(n)
        try:
            assert spin_until(ex, lambda: nodes[3].summary is not None, 120), "the graph did not finish"
            spin_until(ex, lambda: nodes[0].done and nodes[1].done, 5)
            return machine, nodes, nodes[0].spec, nodes[3]
        finally:
            for n in nodes:
                ex.remove_node(n)
                n.destroy_node()


@pytest.mark.parametrize("composed", [False, True], ids=["per-node", "servo-process"])
@pytest.mark.parametrize("mode", ["lockstep", "realtime"])
def test_graph_samples_equal_batch(tmp_path, mode, composed):
    interp = dict(circle_diameter_m=0.010, feed_m_s=0.05, ts_rule="fixed", ts_s=0.001, settle_s=0.05)
    machine, nodes, spec, an = run_graph(tmp_path, mode, composed=composed, **interp)
    batch = simulate_interpolated(spec.interpolator, machine)
    s = an.samples
    assert_samples_equal_batch(s, batch)
    assert an.summary.graph.gaps == 0
    assert_live_summary_is_legacy(an)  # summary.json as the dict path wrote it, byte for byte
    # the live summary's contour error is the batch's
    ce = run_contour_error(batch)
    assert an.summary.contour_error.max_abs_m == pytest.approx(np.nanmax(np.abs(ce)), rel=1e-9)
    if mode == "realtime":
        end = an.summary.graph.program_end
        assert end["mode"] == "realtime"
        assert end["wall_s"] >= 0.9 * end["machine_s"]  # it kept to the wall clock
        # each drive's receive lateness, of every sample
        for ax in ("x", "y"):
            assert an.summary.graph.drive_latency[ax].samples == s.n


PART = """(a small part: lines, arcs both ways, a rapid and a hole)
G21 G90 G17
G0 X0 Y0
F3000
G1 X10 Y0
G3 X15 Y5 I0 J5
G1 X15 Y10
G3 X10 Y15 R5
G1 X0 Y15
G1 X0 Y0
G0 X5 Y7
M3
G2 X5 Y7 I2 J0
M5
M2
"""


def test_part_program_graph_equals_batch(tmp_path):
    prog = tmp_path / "part.ngc"
    prog.write_text(PART)
    machine, nodes, spec, an = run_graph(tmp_path, "lockstep", machine_name="paper", program=str(prog),
                                         ts_rule="fixed", ts_s=0.001, settle_s=0.05)
    assert spec.program_source.kind == "gcode" and spec.program_source.text == PART
    batch = simulate_interpolated(spec.interpolator, machine)
    segs = batch.program.segments  # the G0 to X0 Y0 has no length: the machine starts there
    assert len(segs) == 8 and sum(getattr(sg, "rapid", False) for sg in segs) == 1
    s = an.samples
    assert s.complete_prefix() == s.n == batch.k.size
    for i, ax in enumerate("xy"):
        assert np.array_equal(s.sp[:, i], batch.axis(ax).cmd_m)
        assert np.max(np.abs(s.fb[ax][:, 1] - batch.axis(ax).load_m)) <= 1e-12
    # the live contour error follows the part segment by segment, as the batch's does
    ce = run_contour_error(batch)
    assert an.summary.contour_error.max_abs_m == pytest.approx(np.nanmax(np.abs(ce)), rel=1e-9)
    assert an.summary.contour_error.samples == np.count_nonzero(np.isfinite(ce))


@pytest.mark.parametrize("composed", [False, True], ids=["per-node", "servo-process"])
def test_cross_coupled_graph_equals_the_coupled_batch(tmp_path, composed):
    from cnc_analysis.simulation.coupled import simulate_coupled
    from cnc_axis_drive.params import CrossCouplingParams

    interp = dict(circle_diameter_m=0.010, feed_m_s=0.05, ts_rule="fixed", ts_s=0.001, settle_s=0.05)
    machine, nodes, spec, an = run_graph(tmp_path, "lockstep", drive_extra=[Parameter("cross_coupling.kcc", value=2.0)],
                                         composed=composed, **interp)
    if composed:  # the encoders went from drive to drive in the process, not over the feedback topics
        assert nodes[1]._sub_other is None and nodes[2]._sub_other is None
    it = spec.interpolator
    coupled = simulate_coupled(it, machine, CrossCouplingParams(kcc=2.0, delay_samples=1))
    plain = simulate_interpolated(it, machine)
    s = an.samples
    assert s.complete_prefix() == s.n
    for ax in "xy":
        assert np.max(np.abs(s.fb[ax][:, 0] - coupled.axis(ax).enc_m)) <= 1e-12
        assert np.max(np.abs(s.fb[ax][:, 1] - coupled.axis(ax).load_m)) <= 1e-12
        assert np.max(np.abs(s.fb[ax][:, 4] - coupled.axis(ax).dac_v)) <= 1e-12
    # the same following error (setpoint - encoder) and summary figures
    from cnc_analysis.metrics.summary import summarize

    live = an.summary
    off = summarize(coupled)
    for ax in "xy":
        assert live.axis(ax).max_following_error_m == pytest.approx(off.axis(ax).max_following_error_m, rel=1e-12)
    assert live.contour_error.to_dict() == pytest.approx(off.contour_error.to_dict(), rel=1e-9)
    assert live.circle.predicted.mismatch_ellipse_m == pytest.approx(off.circle.predicted.mismatch_ellipse_m)
    # and the coupling did something: the contour error is smaller than uncoupled
    assert np.nanmax(np.abs(run_contour_error(coupled))) < 0.6 * np.nanmax(np.abs(run_contour_error(plain)))


@pytest.mark.parametrize("window", [1, 4])
def test_small_windows_do_not_stall(tmp_path, window):
    interp = dict(circle_diameter_m=0.004, feed_m_s=0.05, ts_rule="fixed", ts_s=0.001, settle_s=0.02, window=window)
    machine, nodes, spec, an = run_graph(tmp_path, "lockstep", **interp)
    assert an.samples.complete_prefix() == an.samples.n and an.summary.graph.gaps == 0


def test_invalid_parameters_refused_at_run_time():
    with ros_context() as ctx:
        node = AxisDriveNode("x", context=ctx)
        try:
            ks0 = node.params.ks_per_s
            res = node.set_parameters([Parameter("x.r_ohm", value=-0.5)])
            assert not res[0].successful and "r_ohm" in res[0].reason and "ohm" in res[0].reason
            res = node.set_parameters([Parameter("x.kff", value=float("nan"))])
            assert not res[0].successful and "kff" in res[0].reason
            assert node.params.r_ohm == 0.18  # nothing changed
            res = node.set_parameters([Parameter("x.ks_per_s", value=50.0)])
            assert res[0].successful
            assert node.params.ks_per_s == pytest.approx(50.0) != ks0
            # while K_s gives the gain, a Kp change is refused, with the way out
            res = node.set_parameters([Parameter("x.kp_bit_per_m", value=2e7)])
            assert not res[0].successful and "ks_per_s" in res[0].reason
            assert node.params.ks_per_s == pytest.approx(50.0)
        finally:
            node.destroy_node()


def test_invalid_parameter_at_start_up_raises_naming_it():
    with ros_context() as ctx:
        with pytest.raises(ValueError, match="umax_v"):
            AxisDriveNode("y", context=ctx, parameter_overrides=[Parameter("y.umax_v", value=0.0)])
        with pytest.raises(ValueError, match="timing_mode"):
            InterpolatorNode(context=ctx, parameter_overrides=P(timing_mode="fast"))


@pytest.mark.parametrize("mode", ["lockstep", "realtime"])
def test_planned_part_graph_equals_batch(tmp_path, mode):
    """With the planner on (G64 P blends, limits from the preset) the graph's
    samples are still the batch's, sample for sample."""
    from cnc_interp.planner import PlannerConfig
    from cnc_interp.runspec import InterpOptions, ProgramSource, RunSpec

    prog = tmp_path / "part.ngc"
    prog.write_text(PART)
    machine = load_machine("linuxcnc")
    # lockstep with the jerk filter (jmax: a moving average of 2 amax/jmax = 10 ms), realtime without
    lim = machine.limits.replace(jmax_m_s3=(400.0, 400.0)) if mode == "lockstep" else machine.limits
    cfg = PlannerConfig("blend", lim, path_tol_m=1e-4)
    made = RunSpec(ProgramSource.gcode(prog), InterpOptions(ts_rule="fixed", ts_s=1e-3, settle_s=0.05, planner=cfg),
                   machine.blu_m, mode=mode)
    (tmp_path / "run_info.json").write_text(made.to_json())
    machine, nodes, spec, an = run_graph(tmp_path, mode, machine_name="linuxcnc",
                                         run_spec=str(tmp_path / "run_info.json"))
    assert spec == made and spec.options.planner == cfg
    it = spec.interpolator
    assert it.plan is not None and np.count_nonzero(it.plan.pieces.blend) > 0
    assert it.plan.filter_samples == (11 if mode == "lockstep" else 1)
    batch = simulate_interpolated(it, machine)
    s = an.samples
    assert s.complete_prefix() == s.n == batch.k.size
    for i, ax in enumerate("xy"):
        assert np.array_equal(s.sp[:, i], batch.axis(ax).cmd_m)
        assert np.max(np.abs(s.fb[ax][:, 1] - batch.axis(ax).load_m)) <= 1e-12
    ce = run_contour_error(batch)
    assert an.summary.contour_error.max_abs_m == pytest.approx(np.nanmax(np.abs(ce)), rel=1e-9)


@pytest.mark.parametrize("preset", ["paper", "mismatched", "linuxcnc"])
def test_presets_are_read_by_rcl_exactly_as_by_the_core(preset):
    """rcl's own YAML parser (no anchors or aliases) takes every preset, and
    the drive node ends up with the parameters the core reads."""
    from rclpy.context import Context

    from cnc_analysis.model.machine import load_machine, preset_path

    m = load_machine(preset)
    ctx = Context()
    rclpy.init(context=ctx, args=["--ros-args", "--params-file", str(preset_path(preset))])
    try:
        for ax in ("x", "y"):
            node = AxisDriveNode(ax, context=ctx)
            try:
                assert node.params == m.axis(ax)
            finally:
                node.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)


def test_dxf_drawing_graph_equals_batch(tmp_path):
    """The interpolator node reads a DXF with its dxf_* parameters and cuts
    the very program cnc-batch makes of it with the same flags."""
    import argparse

    import ezdxf

    from cnc_analysis.cli.run_args import add_run_arguments, run_spec_from_args
    from cnc_analysis.simulation.batch import simulate_spec

    doc = ezdxf.new("R2010")
    doc.units = ezdxf.units.MM
    msp = doc.modelspace()
    msp.add_lwpolyline([(0, 0), (20, 0), (20, 10), (0, 10)], close=True, dxfattribs={"layer": "CUT"})
    msp.add_circle((6, 5), 2, dxfattribs={"layer": "CUT"})
    msp.add_circle((30, 5), 2, dxfattribs={"layer": "OTHER"})
    path = tmp_path / "part.dxf"
    doc.saveas(path)
    machine, nodes, spec, an = run_graph(
        tmp_path, "lockstep", machine_name="paper", program=str(path), feed_m_s=0.05, ts_rule="fixed", ts_s=0.001,
        settle_s=0.05, dxf_layers="CUT", kerf_m=0.0002, lead_in_m=0.001, lead_shape="arc")
    assert spec.program_source.kind == "dxf" and spec.program_source.dxf_options["layers"] == ["CUT"]
    ap = argparse.ArgumentParser()
    add_run_arguments(ap)
    args = ap.parse_args(["--machine", "paper", "--program", str(path), "--feed", "3000", "--ts-rule", "fixed", "--ts", "1",
                          "--settle", "0.05", "--layers", "CUT", "--kerf", "0.2", "--lead-in", "1", "--lead", "arc"])
    batch = simulate_spec(run_spec_from_args(args, machine.blu_m), machine)
    assert batch.program == spec.program
    s = an.samples
    assert s.complete_prefix() == s.n == batch.k.size
    for i, ax in enumerate("xy"):
        assert np.array_equal(s.sp[:, i], batch.axis(ax).cmd_m)
        assert np.max(np.abs(s.fb[ax][:, 1] - batch.axis(ax).load_m)) <= 1e-12
