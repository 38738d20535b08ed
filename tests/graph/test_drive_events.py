"""A drive that logs a warning (DAC saturated) and later an
error (following-error alarm) must not die on rclpy's "Logger severity cannot
be changed between calls"; the graph run completes like the batch run."""

import json
import os
import subprocess
import sys

import pytest
import yaml

from batchref import batch_of
from rosutil import ros_env

pytestmark = [pytest.mark.graph, pytest.mark.ros, pytest.mark.timeout(240)]

SMALL = ["--diameter", "10", "--feed", "3000", "--ts-rule", "fixed", "--ts", "1", "--settle", "0.05"]


def weak_machine(tmp_path):
    """The paper preset with umax_v 0.5 V and ferror_limit_m 2 mm (the issue's reproduction)."""
    from cnc_analysis.model.machine import preset_path

    doc = yaml.safe_load(preset_path("paper").read_text())
    for ax in ("x", "y"):
        doc["/**"]["ros__parameters"][ax].update(umax_v=0.5, ferror_limit_m=0.002)
    p = tmp_path / "weak.yaml"
    p.write_text(yaml.safe_dump(doc))
    return p


def test_saturation_warning_then_fault_error_keeps_the_drive_alive(tmp_path):
    machine = weak_machine(tmp_path)
    out = tmp_path / "graph"
    r = subprocess.run([sys.executable, "-m", "cnc_bringup.runner", "--progress", "off",
                        "--domain-id", str(int(os.environ["ROS_DOMAIN_ID"])), "--machine", str(machine), *SMALL,
                        "--out", str(out), "--no-plots"], capture_output=True, text=True, timeout=200, env=ros_env())
    assert r.returncode == 0, r.stderr[-3000:]
    logs = "".join(p.read_text(errors="replace") for p in (out / "logs").glob("*.log"))
    assert "Logger severity cannot be changed" not in logs
    assert "DAC saturated" in logs and "following error" in logs  # both severities were logged
    _, sb = batch_of(out, str(machine))  # the batch run of the same spec on the same machine file
    faults = {ax: sb["axes"][ax]["fault_sample"] for ax in ("x", "y")}
    assert any(f is not None for f in faults.values())  # the reproduction does trip the alarm
    assert all(sb["axes"][ax]["saturated_samples"] > 0 for ax in ("x", "y"))
    sg = json.loads((out / "summary.json").read_text())
    assert sg["interrupted"] is False and sg["gaps"] == 0
    assert {ax: sg["axes"][ax]["fault_sample"] for ax in ("x", "y")} == faults  # graph == batch
