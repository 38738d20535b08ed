"""The node graph of the paper's circle test, for a ROS 2 install with the
launch tools (apt ROS 2 Jazzy + colcon)::

    ros2 launch cnc_bringup circle_test.launch.py out_dir:=/tmp/run1 machine:=mismatched
    ros2 launch cnc_bringup circle_test.launch.py out_dir:=/tmp/run2 machine:=/abs/path/my_machine.yaml
    ros2 launch cnc_bringup circle_test.launch.py out_dir:=/tmp/run3 namespace:=cell1

``machine`` is a preset name (paper, mismatched) or a path to a parameter
file; a file that does not exist stops the launch before any node starts
(exit code 1, the file named). ``cnc-sim`` does the same as separate
processes and also prints the summary, picks a free ROS_DOMAIN_ID and never
overwrites an output directory; here ``out_dir`` must be new too.
"""

from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from cnc_base.timing import GRAPH_MODES, LOCKSTEP
from cnc_base.units import M_S_TO_MM_MIN, M_TO_MM
from cnc_bringup.graph import ANALYSIS, INTERPOLATOR, graph_nodes
from cnc_bringup.launch_support import machine_params_file, out_dir
from cnc_ros.contract import valid_namespace
from launch import LaunchDescription

ARGS = {
    "machine": ("paper", "preset name (paper, mismatched) or path to a machine parameter file"),
    "out_dir": (None, "run output directory (new): bag/ and summary.json"),
    "feed_mm_min": ("2000.0", "feed F [mm/min]"),
    "circle_diameter_mm": ("44.0", "test circle diameter [mm]"),
    "timing_mode": (LOCKSTEP, " or ".join(GRAPH_MODES)),
    "namespace": ("/", "ROS namespace of the whole machine (its topics under /<namespace>/cnc/...)"),
}


def _nodes(context):
    arg = lambda name: LaunchConfiguration(name).perform(context)  # noqa: E731
    params = machine_params_file(arg("machine"))  # ValueError: the launch fails, naming the file
    out = out_dir(arg("out_dir"))
    ns = valid_namespace(arg("namespace"))  # the topics are relative: the namespace moves the whole machine
    per_node = {  # launch arguments in the CNC's units (mm/min, mm), node parameters in SI (REP 103)
        ANALYSIS.name: {"out_dir": out},
        INTERPOLATOR.name: {
            "feed_m_s": float(arg("feed_mm_min")) / M_S_TO_MM_MIN,
            "circle_diameter_m": float(arg("circle_diameter_mm")) / M_TO_MM,
            "timing_mode": arg("timing_mode"),
        },
    }
    return [
        Node(
            package=n.package,
            executable=n.executable,
            name=n.name,
            namespace=ns,
            output="screen",
            parameters=[params, {**n.params, **per_node.get(n.name, {})}],
        )
        for n in graph_nodes()
    ]


def generate_launch_description():
    decl = [
        DeclareLaunchArgument(name, **({"default_value": d} if d is not None else {}), description=desc)
        for name, (d, desc) in ARGS.items()
    ]
    return LaunchDescription(decl + [OpaqueFunction(function=_nodes)])
