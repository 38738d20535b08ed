"""run_info: what the graph's nodes rebuild their interpolator from."""

import pytest

from cnc_interp.gcode import read_program
from cnc_interp.runspec import build_program, circle_spec, gcode_spec, interpolator_from_run_info, make_run_info


def test_gcode_spec_reads_the_file_as_the_batch_does(tmp_path):
    p = tmp_path / "part.ngc"
    p.write_bytes("(Winkel 90\xb0: Latin-1 comment)\nG21 G90\nG1 X10 Y0 F1200\nG3 X0 Y10 R10\nM2\n".encode("latin-1"))
    graph = build_program(gcode_spec(p))
    batch = read_program(p)
    assert graph == batch
    assert graph.name == "part.ngc" and graph.source == str(p)


def test_run_info_round_trip():
    info, interp = make_run_info(circle_spec(10, 3000), blu_m=(4e-6, 4e-6), ts_rule="fixed", ts_s=1e-3)
    again = interpolator_from_run_info(info)
    assert info["n_samples"] == interp.n_samples == again.n_samples
    assert (again.pos == interp.pos).all() and (again.path_s == interp.path_s).all()
    with pytest.raises(ValueError, match="samples"):
        interpolator_from_run_info(dict(info, n_samples=info["n_samples"] + 1))
    with pytest.raises(ValueError, match="version"):
        interpolator_from_run_info(dict(info, version=0))


def test_unreadable_program_names_the_path(tmp_path):
    with pytest.raises(ValueError, match="nonesuch.ngc"):
        gcode_spec(tmp_path / "nonesuch.ngc")
