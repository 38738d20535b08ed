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

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from cnc_bringup.launch_support import machine_params_file, out_dir
from cnc_ros.contract import valid_namespace

ARGS = {
    "machine": ("paper", "preset name (paper, mismatched) or path to a machine parameter file"),
    "out_dir": (None, "run output directory (new): bag/ and summary.json"),
    "feed_mm_min": ("2000.0", "feed F [mm/min]"),
    "circle_diameter_mm": ("44.0", "test circle diameter [mm]"),
    "timing_mode": ("lockstep", "lockstep or realtime"),
    "namespace": ("/", "ROS namespace of the whole machine (its topics under /<namespace>/cnc/...)"),
}


def _nodes(context):
    arg = lambda name: LaunchConfiguration(name).perform(context)  # noqa: E731
    params = machine_params_file(arg("machine"))  # ValueError: the launch fails, naming the file
    out = out_dir(arg("out_dir"))
    ns = valid_namespace(arg("namespace"))  # the topics are relative: the namespace moves the whole machine
    return [
        Node(package="cnc_analysis", executable="analysis", name="analysis", namespace=ns, output="screen",
             parameters=[params, {"out_dir": out}]),
        Node(package="cnc_axis_drive", executable="axis_drive", name="x_drive", namespace=ns, output="screen",
             parameters=[params, {"axis": "x"}]),
        Node(package="cnc_axis_drive", executable="axis_drive", name="y_drive", namespace=ns, output="screen",
             parameters=[params, {"axis": "y"}]),
        Node(package="cnc_interp", executable="interpolator", name="interpolator", namespace=ns, output="screen",
             # launch arguments in the CNC's units (mm/min, mm), node parameters in SI (REP 103)
             parameters=[params, {"feed_m_s": float(arg("feed_mm_min")) / 60_000.0,
                                  "circle_diameter_m": float(arg("circle_diameter_mm")) * 1e-3,
                                  "timing_mode": arg("timing_mode")}]),
    ]


def generate_launch_description():
    decl = [DeclareLaunchArgument(name, **({"default_value": d} if d is not None else {}), description=desc)
            for name, (d, desc) in ARGS.items()]
    return LaunchDescription(decl + [OpaqueFunction(function=_nodes)])
