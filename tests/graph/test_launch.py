"""The launch file: a preset name or a path for ``machine``, a missing file
refused before any node starts. With launch/launch_ros importable the launch
description itself runs; without them (the PyPI wheels have no launch) the
paths it resolves and the nodes it names are checked."""

import ast
import os
import sys
from pathlib import Path

import pytest

from cnc_bringup.launch_support import machine_params_file, out_dir

pytestmark = [pytest.mark.graph, pytest.mark.ros, pytest.mark.timeout(180)]
ROOT = Path(__file__).resolve().parents[2]
LAUNCH = ROOT / "src" / "cnc_bringup" / "launch" / "circle_test.launch.py"


def test_preset_names_resolve_to_the_installed_presets():
    from cnc_analysis.model.machine import load_machine

    for name in ("paper", "mismatched"):
        p = Path(machine_params_file(name))
        assert p.is_absolute() and p.is_file() and p.name == f"{name}_machine.yaml"
        assert load_machine(p).name == name
    # the preset's file name, as the old default, means the same preset
    assert machine_params_file("paper_machine.yaml") == machine_params_file("paper")


def test_an_absolute_path_is_taken_as_it_is(tmp_path):
    mine = tmp_path / "my_machine.yaml"
    mine.write_text(Path(machine_params_file("mismatched")).read_text())
    assert machine_params_file(str(mine)) == str(mine.resolve())


@pytest.mark.parametrize("value", ["/nonexistent/dir/cell4.yaml", "nonesuch", ""])
def test_a_missing_machine_is_refused_naming_it(value):
    with pytest.raises(ValueError) as ei:
        machine_params_file(value)
    msg = str(ei.value)
    assert "machine" in msg and (value in msg if value else "empty" in msg)


def test_an_existing_run_is_not_overwritten(tmp_path):
    assert out_dir(str(tmp_path / "new")) == str((tmp_path / "new").resolve())
    (tmp_path / "old").mkdir()
    (tmp_path / "old" / "summary.json").write_text("{}")
    with pytest.raises(ValueError, match="already holds a run"):
        out_dir(str(tmp_path / "old"))


def _node_calls(tree):
    """The launch file's Node(...) calls: one, over graph_nodes() (the runner's list)."""
    for n in ast.walk(tree):
        if isinstance(n, ast.Call) and getattr(n.func, "id", None) == "Node":
            yield {k.arg: ast.unparse(k.value) for k in n.keywords}


def test_launch_file_starts_the_four_installed_nodes_after_resolving(monkeypatch):
    from ament_index_python.packages import get_package_prefix, get_package_share_directory

    monkeypatch.setenv("AMENT_PREFIX_PATH", sys.prefix)
    installed = Path(get_package_share_directory("cnc_bringup")) / "launch" / LAUNCH.name
    assert installed.read_text() == LAUNCH.read_text()
    from cnc_bringup.graph import graph_nodes

    tree = ast.parse(LAUNCH.read_text())
    calls = list(_node_calls(tree))
    # one Node(...) per entry of the graph's node list, as cnc-sim starts them
    assert len(calls) == 1 and calls[0]["package"] == "n.package" and calls[0]["name"] == "n.name", calls
    assert "for n in graph_nodes()" in LAUNCH.read_text()
    nodes = graph_nodes()
    assert sorted(n.name for n in nodes) == ["analysis", "interpolator", "x_drive", "y_drive"]
    for n in nodes:
        exe = Path(get_package_prefix(n.package)) / "lib" / n.package / n.executable
        assert exe.is_file() and os.access(exe, os.X_OK), exe
    # the nodes are built in the function that resolves the machine first (so a bad one fails the launch)
    fn = next(f for f in ast.walk(tree) if isinstance(f, ast.FunctionDef) and f.name == "_nodes")
    calls = [getattr(c.func, "id", None) for c in ast.walk(fn) if isinstance(c, ast.Call)]
    assert {"machine_params_file", "out_dir", "valid_namespace", "graph_nodes", "Node"} <= set(calls)
    assert all(c["namespace"] == "ns" for c in _node_calls(tree))  # the launch argument, checked by valid_namespace


def _launch(args, timeout_s=150.0):
    """Run the launch description as ``ros2 launch`` does; its return code."""
    import importlib.util

    from launch import LaunchService

    spec = importlib.util.spec_from_file_location("circle_test_launch", LAUNCH)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    ls = LaunchService(argv=[f"{k}:={v}" for k, v in args.items()])
    ls.include_launch_description(mod.generate_launch_description())
    return ls.run()


def test_launch_runs_the_graph_on_a_preset(tmp_path, monkeypatch):
    pytest.importorskip("launch")
    pytest.importorskip("launch_ros")
    monkeypatch.setenv("AMENT_PREFIX_PATH", sys.prefix)
    out = tmp_path / "run"
    assert _launch({"machine": "mismatched", "out_dir": out, "circle_diameter_mm": 6.0, "feed_mm_min": 3000.0}) == 0
    import json

    s = json.loads((out / "summary.json").read_text())
    assert s["machine"]["name"] == "mismatched"


def test_launch_fails_on_a_missing_machine_file(tmp_path, monkeypatch, capsys):
    pytest.importorskip("launch")
    pytest.importorskip("launch_ros")
    monkeypatch.setenv("AMENT_PREFIX_PATH", sys.prefix)
    rc = _launch({"machine": "/nonexistent/cell4.yaml", "out_dir": tmp_path / "run"})
    assert rc != 0
    assert not (tmp_path / "run").exists()
