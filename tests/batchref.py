"""The batch simulation of a graph run, the reference its samples must equal:
the run's own spec (run_info.json) on the machine preset it was asked for
(or its machine.yaml, the parameter file the drives read), simulated in this
process."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from cnc_analysis.metrics.summary import summarize
from cnc_analysis.model.machine import load_machine
from cnc_analysis.simulation.batch import simulate_spec
from cnc_base.jsonfmt import json_default
from cnc_interp.runspec import RunSpec


def batch_of(run_dir: Path, machine: str | None = None):
    """``(SimResult, summary dict)`` of the batch run of the graph run in
    ``run_dir``; the dict as cnc-batch writes summary.json. ``machine``: the
    preset the run was asked for (default: the run's own machine.yaml)."""
    spec = RunSpec.from_json((Path(run_dir) / "run_info.json").read_text())
    result = simulate_spec(spec, load_machine(machine or Path(run_dir) / "machine.yaml"))
    summary = json.loads(json.dumps(summarize(result).to_dict(), default=json_default))
    return result, summary


def assert_samples_equal_batch(samples, result) -> None:
    """The bag's samples (``read_bag(...).samples``) are the batch run's: the
    setpoints bit for bit, the feedback to the graph == batch tolerances."""
    assert samples.complete_prefix() == samples.n == result.k.size
    for i, ax in enumerate("xy"):
        b = result.axis(ax)
        assert np.array_equal(samples.sp[:, i], b.cmd_m)
        assert np.max(np.abs(samples.fb[ax][:, 0] - b.enc_m)) <= 1e-12
        assert np.max(np.abs(samples.fb[ax][:, 1] - b.load_m)) <= 1e-12
        assert np.max(np.abs(samples.fb[ax][:, 2] - b.vel_m_s)) <= 1e-12
        assert np.max(np.abs(samples.fb[ax][:, 3] - b.current_a)) <= 1e-9
        assert np.max(np.abs(samples.fb[ax][:, 4] - b.dac_v)) <= 1e-12
