"""RunSpec: one frozen run description, its JSON round trip and its interpolator."""

import dataclasses
import json

import pytest

from cnc_interp.interpolation.interpolators import Interpolator, sampling_period_ns
from cnc_interp.program.geometry import circle_program
from cnc_interp.rs274.reader import read_program
from cnc_interp.runspec import InterpOptions, ProgramSource, RunSpec


def test_gcode_source_reads_the_file_as_the_batch_does(tmp_path):
    p = tmp_path / "part.ngc"
    p.write_bytes("(Winkel 90\xb0: Latin-1 comment)\nG21 G90\nG1 X10 Y0 F1200\nG3 X0 Y10 R10\nM2\n".encode("latin-1"))
    graph = ProgramSource.gcode(p).build()
    batch = read_program(p)
    assert graph == batch
    assert graph.name == "part.ngc" and graph.source == str(p)


def test_run_spec_json_round_trip_and_one_interpolator():
    spec = RunSpec(ProgramSource.circle(10, 3000), InterpOptions(ts_rule="fixed", ts_s=1e-3), (4e-6, 4e-6))
    assert spec.interpolator is spec.interpolator  # built once
    again = RunSpec.from_json(spec.to_json())
    assert again == spec and again.to_dict() == spec.to_dict()
    assert json.loads(json.dumps(spec.to_dict())) == spec.to_dict()  # plain JSON
    a, b = spec.interpolator, again.interpolator
    assert a.n_samples == b.n_samples and (a.pos == b.pos).all() and (a.path_s == b.path_s).all()
    # the same interpolator as built by hand from the parts: Ts = 1 ms, N = ceil(circumference / (F Ts)) + settle
    prog = circle_program(10, 3000)
    want = Interpolator(prog, sampling_period_ns("fixed", prog, ts_s=1e-3), "exact", blu_m=(4e-6, 4e-6), settle_s=0.1)
    assert (a.pos == want.pos).all() and a.ts_ns == 1_000_000
    d = spec.to_dict()
    with pytest.raises(ValueError, match="samples"):
        RunSpec.from_dict(dict(d, n_samples=d["n_samples"] + 1))
    with pytest.raises(ValueError, match="version"):
        RunSpec.from_dict(dict(d, version=0))
    with pytest.raises(dataclasses.FrozenInstanceError):
        spec.mode = "realtime"


def test_replace_keeps_the_interpolator_unless_the_run_changes():
    spec = RunSpec(ProgramSource.circle(10, 3000), InterpOptions(ts_rule="fixed", ts_s=1e-3), (4e-6, 4e-6))
    it = spec.interpolator
    assert spec.replace(mode="realtime", window=8).interpolator is it
    other = spec.replace(options=InterpOptions(ts_rule="fixed", ts_s=2e-3))
    assert other.interpolator.ts_ns == 2_000_000


def test_bad_fields_are_refused():
    with pytest.raises(ValueError, match="ts_rule|sampling-period rule"):
        InterpOptions(ts_rule="nonesuch")
    with pytest.raises(ValueError, match="scheme"):
        InterpOptions(scheme="nonesuch")
    with pytest.raises(ValueError, match="mode"):
        RunSpec(ProgramSource.circle(), mode="nonesuch")
    with pytest.raises(ValueError, match="window"):
        RunSpec(ProgramSource.circle(), window=0)
    with pytest.raises(ValueError, match="blu_m"):
        RunSpec(ProgramSource.circle(), blu_m=(0.0, 1e-6))
    with pytest.raises(ValueError, match="program kind"):
        ProgramSource("nonesuch")


def test_unreadable_program_names_the_path(tmp_path):
    with pytest.raises(ValueError, match="nonesuch.ngc"):
        ProgramSource.gcode(tmp_path / "nonesuch.ngc")
