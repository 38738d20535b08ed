"""The install layout ``ros2 run`` relies on, resolved the way ros2run does:
ament_index_python's get_package_prefix, then ``<prefix>/lib/<pkg>/<exe>``."""

import os
import signal
import subprocess
import sys
import time
import xml.etree.ElementTree as ET
from importlib import metadata
from pathlib import Path

import pytest

from rosutil import ros_context, ros_env, started

PACKAGES = ("cnc_interp", "cnc_axis_drive", "cnc_analysis", "cnc_bringup")
pytestmark = [pytest.mark.graph, pytest.mark.ros, pytest.mark.timeout(120)]


@pytest.fixture(autouse=True)
def ament_prefix(monkeypatch):
    # the README's set-up: the venv is the install prefix
    monkeypatch.setenv("AMENT_PREFIX_PATH", sys.prefix)


def executable(pkg: str, exe: str) -> Path:
    """What `ros2 run pkg exe` would run (ros2run.api.get_executable_path)."""
    from ament_index_python.packages import get_package_prefix

    path = Path(get_package_prefix(pkg)) / "lib" / pkg / exe
    assert path.is_file(), f"{path} missing"
    assert os.access(path, os.X_OK), f"{path} is not executable"
    return path


@pytest.mark.parametrize("pkg", PACKAGES)
def test_package_is_indexed_with_its_executables(pkg):
    from ament_index_python.packages import get_package_share_directory

    share = Path(get_package_share_directory(pkg))
    assert ET.parse(share / "package.xml").getroot().findtext("name") == pkg
    eps = [ep.name for ep in metadata.distribution(pkg).entry_points if ep.group == "console_scripts"]
    assert eps, f"{pkg} declares no executables"
    for exe in eps:
        executable(pkg, exe)


def test_presets_are_installed_in_share():
    from ament_index_python.packages import get_package_share_directory

    cfg = Path(get_package_share_directory("cnc_analysis")) / "presets"
    assert {"paper_machine.yaml", "mismatched_machine.yaml"} <= {p.name for p in cfg.iterdir()}


def test_ros2_run_axis_drive_starts_joins_the_graph_and_stops_on_sigint():
    from ament_index_python.packages import get_package_share_directory

    exe = executable("cnc_axis_drive", "axis_drive")
    preset = Path(get_package_share_directory("cnc_analysis")) / "presets" / "paper_machine.yaml"
    cmd = [str(exe), "--ros-args", "-p", "axis:=x", "--params-file", str(preset)]
    with started(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=ros_env()) as p:
        with ros_context() as ctx:
            import rclpy

            node = rclpy.create_node("layout_probe", context=ctx)
            try:
                t_end = time.monotonic() + 30
                seen = False
                while time.monotonic() < t_end and not seen and p.poll() is None:
                    seen = "x_drive" in node.get_node_names()
                    time.sleep(0.1)
            finally:
                node.destroy_node()
        assert seen, "x_drive never appeared in the graph"
        os.killpg(p.pid, signal.SIGINT)
        out, _ = p.communicate(timeout=20)
        assert p.returncode in (0, 130), out
        assert "K_s = 104.792 1/s" in out


def test_ros2_run_refuses_a_bad_parameter(tmp_path):
    exe = executable("cnc_axis_drive", "axis_drive")
    bad = tmp_path / "bad.yaml"
    bad.write_text("/**:\n  ros__parameters:\n    y:\n      j_kg_m2: -0.1\n")
    r = subprocess.run([str(exe), "--ros-args", "-p", "axis:=y", "--params-file", str(bad)],
                       capture_output=True, text=True, timeout=60, env=ros_env())
    assert r.returncode == 2
    assert "j_kg_m2" in r.stderr and "kg m^2" in r.stderr


def test_ros2_run_servo_composes_three_nodes_in_one_process(tmp_path):
    # the by-hand command of docs/ros.md: each node's own --ros-args after --node NAME
    from ament_index_python.packages import get_package_share_directory

    exe = executable("cnc_bringup", "servo")
    preset = str(Path(get_package_share_directory("cnc_analysis")) / "presets" / "paper_machine.yaml")
    cmd = [str(exe),
           "--node", "interpolator", "--ros-args", "--params-file", preset, "-p", "timing_mode:=realtime",
           "-p", "start_timeout_s:=60.0",
           "--node", "x_drive", "--ros-args", "--params-file", preset, "-p", "axis:=x", "-r", "__node:=x_drive",
           "--node", "y_drive", "--ros-args", "--params-file", preset, "-p", "axis:=y", "-r", "__node:=y_drive"]
    with started(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=ros_env()) as p:
        with ros_context() as ctx:
            import rclpy

            node = rclpy.create_node("layout_probe", context=ctx)
            try:
                want = {"interpolator", "x_drive", "y_drive"}
                t_end = time.monotonic() + 30
                names: set = set()
                while time.monotonic() < t_end and not want <= names and p.poll() is None:
                    names = set(node.get_node_names())
                    time.sleep(0.1)
                # the drive's parameters are its own (the y drive took axis:=y, not the x drive's)
                axis = None
                if want <= names:
                    from rcl_interfaces.srv import GetParameters
                    from rclpy.executors import SingleThreadedExecutor

                    cli = node.create_client(GetParameters, "/y_drive/get_parameters")
                    ex = SingleThreadedExecutor(context=ctx)
                    ex.add_node(node)
                    fut = cli.call_async(GetParameters.Request(names=["axis"]))
                    ex.spin_until_future_complete(fut, timeout_sec=20)
                    if fut.done():  # `-p axis:=y` is YAML 1.1's true; the node reads it as y
                        v = fut.result().values[0]
                        axis = v.string_value or ("y" if v.bool_value else "")
                    ex.remove_node(node)
                    ex.shutdown()
            finally:
                node.destroy_node()
        assert want <= names, f"nodes seen: {sorted(names)}"
        assert axis == "y"
        os.killpg(p.pid, signal.SIGINT)
        out, _ = p.communicate(timeout=20)
        assert p.returncode in (0, 130), out
        assert "x drive: K_s = 104.792 1/s" in out and "y drive: K_s = 104.792 1/s" in out


@pytest.mark.parametrize("argv, says", [
    (["--ros-args"], "every argument belongs to a --node group"),
    (["--node", "z_drive"], "--node: expected one of"),
    (["--node", "x_drive", "--node", "y_drive"], "exactly one source node"),
    (["--node", "interpolator", "--node", "x_drive"], "--node y_drive missing"),
    (["--node", "interpolator", "--node", "x_drive", "--node", "x_drive"], "--node x_drive given twice"),
])
def test_servo_refuses_bad_node_groups_in_one_line(argv, says, capsys):
    from cliutil import assert_one_line, runner
    from cnc_bringup.servo import main

    line = assert_one_line(runner(capsys)(main, *argv), says)  # before rclpy starts: safe in this process
    assert line.startswith("servo: error:")


def test_the_installed_servo_refuses_bad_node_groups_in_one_line():
    r = subprocess.run([str(executable("cnc_bringup", "servo")), "--node", "z_drive"], capture_output=True, text=True,
                       timeout=60, env=ros_env())
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("servo: error: --node: expected one of"), r.stderr
