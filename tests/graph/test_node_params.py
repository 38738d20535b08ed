"""Node parameters as ROS 2 tools set them: statically typed doubles (a
whole number stays a double), a whole preset loads into either drive, the
drive refuses to guess its axis, nodes take another name, and a late joiner
on the setpoints that asks for the live samples is not told of lost ones."""

import subprocess
import sys
import time

import pytest

rclpy = pytest.importorskip("rclpy")

from rcl_interfaces.msg import ParameterType  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.parameter_client import AsyncParameterClient  # noqa: E402

from cnc_analysis.model.machine import load_machine, preset_path  # noqa: E402
from cnc_analysis.nodes.analysis import AnalysisNode  # noqa: E402
from cnc_axis_drive.axis_drive_node import AxisDriveNode  # noqa: E402
from cnc_interp.node.interpolator_node import InterpolatorNode, shop_units  # noqa: E402
from cnc_ros import contract as c  # noqa: E402
from cnc_ros.main import make_executor  # noqa: E402
from rosutil import ros_context, ros_env, spin_until, started  # noqa: E402

pytestmark = [pytest.mark.graph, pytest.mark.ros, pytest.mark.timeout(120)]


def call(ex, future, timeout_s=20.0):
    assert spin_until(ex, future.done, timeout_s), "the parameter service did not answer"
    return future.result()


@pytest.fixture(params=["bare", "on the paper preset"])
def drive_and_client(request):
    """An x drive, started without parameters or on the paper preset
    (``--params-file``), and a client calling its parameter services, as
    ``ros2 param`` does."""
    ctx = rclpy.context.Context()
    args = [] if request.param == "bare" else ["--ros-args", "--params-file", str(preset_path("paper"))]
    rclpy.init(context=ctx, args=args)
    try:
        yield from _drive_and_client(ctx)
    finally:
        rclpy.try_shutdown(context=ctx)


def _drive_and_client(ctx):
    drive = AxisDriveNode("x", context=ctx)
    probe = rclpy.create_node("param_probe", context=ctx)
    client = AsyncParameterClient(probe, drive.get_fully_qualified_name())
    ex = make_executor(ctx)
    ex.add_node(drive)
    ex.add_node(probe)
    try:
        assert spin_until(ex, lambda: client.services_are_ready(), 20)
        yield drive, client, ex
    finally:
        for n in (drive, probe):
            ex.remove_node(n)
            n.destroy_node()


def test_a_whole_number_set_on_a_double_stays_a_double(drive_and_client):
    drive, client, ex = drive_and_client
    # `ros2 param set /x_drive x.umax_v 10`: YAML makes 10 an integer
    res = call(ex, client.set_parameters([Parameter("x.umax_v", value=10)])).results[0]
    assert res.successful, res.reason
    p = drive.get_parameter("x.umax_v")
    assert p.type_ == Parameter.Type.DOUBLE and p.value == 10.0 and isinstance(drive.params.umax_v, float)
    res = call(ex, client.set_parameters([Parameter("x.umax_v", value=12)])).results[0]
    assert res.successful and drive.params.umax_v == 12.0
    # `ros2 param set /x_drive x.backlash_m 1e-5`: YAML 1.1 reads 1e-5 (no point) as a string
    res = call(ex, client.set_parameters([Parameter("x.backlash_m", value="1e-5")])).results[0]
    assert res.successful, res.reason
    assert drive.get_parameter("x.backlash_m").type_ == Parameter.Type.DOUBLE and drive.params.backlash_m == 1e-5
    # another type is refused, and the parameter keeps its type and value
    res = call(ex, client.set_parameters([Parameter("x.umax_v", value="high")])).results[0]
    assert not res.successful and "type" in res.reason.lower()
    assert drive.get_parameter("x.umax_v").type_ == Parameter.Type.DOUBLE and drive.params.umax_v == 12.0
    d = call(ex, client.describe_parameters(["x.umax_v"])).descriptors[0]
    assert d.type == ParameterType.PARAMETER_DOUBLE and not d.dynamic_typing and "[V]" in d.description


@pytest.mark.parametrize("preset", ["paper", "mismatched"])
def test_ros2_param_load_of_a_preset_succeeds_on_either_drive(drive_and_client, preset):
    drive, client, ex = drive_and_client
    # `ros2 param load /x_drive <preset>`: every entry of the /** section, the y axis' too
    import yaml

    results = call(ex, client.load_parameter_file(str(preset_path(preset)), use_wildcard=True)).results
    failed = [r.reason for r in results if not r.successful]
    def leaves(d):  # a parameter file's nested mapping -> its parameter count (limits.x.vmax_m_s is one)
        return sum(leaves(v) if isinstance(v, dict) else 1 for v in d.values())

    sections = yaml.safe_load(preset_path(preset).read_text())["/**"]["ros__parameters"]
    assert "limits" in sections  # motion limits too, which only the planner reads
    assert len(results) == leaves(sections) and not failed, failed
    assert drive.params == load_machine(preset).x  # the x section took effect; the y section is ignored


def test_a_preset_with_whole_numbers_starts_a_drive(tmp_path):
    f = tmp_path / "ints.yaml"
    f.write_text("/**:\n  ros__parameters:\n    x:\n      umax_v: 8\n      ka: 9\n")
    ctx = rclpy.context.Context()
    rclpy.init(context=ctx, args=["--ros-args", "--params-file", str(f), "-p", "x.ks_per_s:=100"])
    try:
        node = AxisDriveNode("x", context=ctx)
        try:
            assert node.params.umax_v == 8.0 and node.params.ka == 9.0
            assert node.params.ks_per_s == pytest.approx(100.0)
            assert node.get_parameter("x.ka").type_ == Parameter.Type.DOUBLE
        finally:
            node.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)


def test_the_drive_refuses_to_guess_its_axis():
    with ros_context() as ctx:
        with pytest.raises(ValueError, match="axis is required"):
            AxisDriveNode(context=ctx)
    r = subprocess.run([sys.executable, "-m", "cnc_axis_drive.axis_drive_node", "--ros-args",
                        "--params-file", str(preset_path("paper"))],
                       capture_output=True, text=True, timeout=60, env=ros_env())
    assert r.returncode == 2 and "axis is required" in r.stderr and "Traceback" not in r.stderr


def test_nodes_take_another_name(tmp_path):
    with ros_context() as ctx:
        nodes = [AnalysisNode(context=ctx, node_name="cell_analysis",
                              parameter_overrides=[Parameter("out_dir", value=str(tmp_path / "r"))]),
                 AxisDriveNode("y", context=ctx, node_name="gantry_y"),
                 InterpolatorNode(context=ctx, node_name="cnc_controller")]
        try:
            assert [n.get_name() for n in nodes] == ["cell_analysis", "gantry_y", "cnc_controller"]
        finally:
            for n in nodes:
                n.destroy_node()


def test_interpolator_parameters_are_si_and_give_the_shop_units_back():
    with ros_context() as ctx:
        node = InterpolatorNode(context=ctx, parameter_overrides=[
            Parameter("feed_m_s", value=3000.0 / 60000.0), Parameter("circle_diameter_m", value=0.0123),
            Parameter("ts_rule", value="fixed"), Parameter("ts_s", value=1)])  # a whole number for a double
        try:
            prog = node.spec.program_source
            assert prog.feed_mm_min == 3000.0 and prog.diameter_mm == 12.3
            assert node.ts_ns == 1_000_000_000
        finally:
            node.destroy_node()
    for typed in (2000.0, 1234.5678, 333.3, 10.0, 7777.77):
        assert shop_units(typed / 60000.0, 60000.0) == typed
        assert shop_units(typed * 1e-3, 1e3) == typed


LATE_PUB = """
import sys, time, rclpy
from sensor_msgs.msg import JointState
from cnc_ros import contract as c
rclpy.init()
n = rclpy.create_node("late_pub")
pub = n.create_publisher(JointState, c.TOPIC_SETPOINT, c.data_qos(8))  # as the interpolator, a small window
m = JointState()
k, t_end = 0, time.monotonic() + float(sys.argv[1])
while time.monotonic() < t_end:
    m.header.stamp.sec = k
    pub.publish(m)
    k += 1
    time.sleep(0.002)
"""


@pytest.mark.parametrize("durability,lost_expected", [("volatile", False), ("offered", True)])
def test_a_late_joiner_on_the_setpoints_is_told_of_no_lost_message(durability, lost_expected):
    """``ros2 topic echo`` joining a running graph asks for the offered
    reliability and durability; on the transient-local KEEP_LAST setpoint
    writer it is then told of the samples already out of the writer's history
    as lost ("A message was lost"; the second case shows that the check can
    fail). With ``--qos-durability volatile``, as docs/ros.md says, it gets
    the live samples and is told of nothing."""
    from rclpy.event_handler import SubscriptionEventCallbacks
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState

    # the publisher runs until it is stopped (its whole process group) as the block ends (at most 120 s)
    with started([sys.executable, "-c", LATE_PUB, "120"], env=ros_env()):
        with ros_context() as ctx:
            node = rclpy.create_node("late_echo", context=ctx)
            ex = make_executor(ctx)
            ex.add_node(node)
            try:
                assert spin_until(ex, lambda: node.count_publishers(c.TOPIC_SETPOINT) == 1, 20)
                time.sleep(1.0)  # the writer's history is full and overflowing now
                offered = node.get_publishers_info_by_topic(c.TOPIC_SETPOINT)[0].qos_profile
                assert DurabilityPolicy(offered.durability) == DurabilityPolicy.TRANSIENT_LOCAL
                asked = DurabilityPolicy.VOLATILE if durability == "volatile" else DurabilityPolicy(offered.durability)
                echo_qos = QoSProfile(depth=10, reliability=ReliabilityPolicy(offered.reliability), durability=asked)
                lost, got = [], []
                node.create_subscription(
                    JointState, c.TOPIC_SETPOINT, lambda msg: got.append(msg.header.stamp.sec), echo_qos,
                    event_callbacks=SubscriptionEventCallbacks(message_lost=lambda i: lost.append(i.total_count)))
                # a report of lost samples comes as the reader matches: once it holds live samples
                # (and, where one is expected, the report), the count says it all
                assert spin_until(ex, lambda: len(got) > 100 and (bool(lost) or not lost_expected), 30), (len(got), lost)
                assert bool(lost) == lost_expected, lost
            finally:
                ex.remove_node(node)
                node.destroy_node()


def test_ros2_param_load_of_an_imported_preset_succeeds(drive_and_client, tmp_path):
    """A preset of cnc-preset (docs/presets.md) carries the controller's
    machine.* entries; the drive declares them, so the whole file loads."""
    import yaml

    from cnc_analysis.cli.preset import main as preset_main

    ini = tmp_path / "m.ini"
    ini.write_text("[EMCMOT]\nSERVO_PERIOD = 500000\n[TRAJ]\nCOORDINATES = X Y Z\nLINEAR_UNITS = inch\n"
                   "[RS274NGC]\nSUBROUTINE_PATH = subs:more\nPARAMETER_FILE = m.var\n[EMCIO]\nTOOL_TABLE = m.tbl\n"
                   "[AXIS_X]\nMAX_VELOCITY = 2\nMAX_ACCELERATION = 20\n[AXIS_Y]\nMAX_VELOCITY = 2\nMAX_ACCELERATION = 20\n")
    out = tmp_path / "m.yaml"
    assert preset_main(["from-linuxcnc", str(ini), "--out", str(out)]) == 0
    drive, client, ex = drive_and_client
    results = call(ex, client.load_parameter_file(str(out), use_wildcard=True)).results
    failed = [r.reason for r in results if not r.successful]
    sections = yaml.safe_load(out.read_text())["/**"]["ros__parameters"]
    assert {"servo_period_s", "tool_table", "subroutine_path", "parameter_file"} <= set(sections["machine"])
    assert not failed, failed
    assert drive.params == load_machine(out).x
