"""The live view's pure core (cnc_analysis.live.core) and its options:
every message it builds validates against its JSON schema (the Foxglove
ones as the npm package @foxglove/schemas 2.1.0 publishes them), the
magnified path is M times the contour error away from the programmed path,
the scene's frame rate, and the one-line refusals of bad ports."""

import json
import math
import socket
import subprocess
import sys
from pathlib import Path

import jsonschema
import numpy as np
import pytest

from cnc_analysis.live import core
from cnc_analysis.live.server import check_port
from cnc_interp.program.geometry import Line, Program, circle_program

ROOT = Path(__file__).resolve().parents[2]
SCHEMAS = ROOT / "src/cnc_analysis/cnc_analysis/live/schemas"


def scene_schema():
    return json.loads((SCHEMAS / "SceneUpdate.json").read_text())


def validate(msg, schema):
    jsonschema.Draft7Validator(schema).validate(msg)


def test_vendored_scene_update_schema_is_foxglove_s():
    s = scene_schema()
    assert s["title"] == "foxglove.SceneUpdate"
    ent = s["properties"]["entities"]["items"]
    assert ent["title"] == "foxglove.SceneEntity"
    assert ent["properties"]["lines"]["items"]["title"] == "foxglove.LinePrimitive"
    jsonschema.Draft7Validator.check_schema(s)
    for sch in (core.SAMPLE_SCHEMA, core.DIAGNOSTICS_SCHEMA, core.SUMMARY_SCHEMA):
        jsonschema.Draft7Validator.check_schema(sch)


def test_the_scene_messages_validate_and_a_broken_one_does_not():
    prog = circle_program(44.0, 2000.0, ccw=True)
    upd = core.path_update(prog, "circle")
    validate(upd, scene_schema())
    fr = core.scene_frame(7, 1_000_000, (0.02, 0.0), (0.0199, 0.0001), np.array([[0.0, 0.0], [1e-3, 0.0]]), 3)
    validate(fr, scene_schema())
    assert [e["id"] for e in fr["entities"]] == ["table", "setpoint", "trail/3"]
    assert fr["entities"][0]["timestamp"] == {"sec": 0, "nsec": 7_000_000}
    bad = json.loads(json.dumps(fr))
    del bad["entities"][0]["spheres"][0]["color"]
    with pytest.raises(jsonschema.ValidationError):
        validate(bad, scene_schema())


def test_the_programmed_path_lies_on_the_program():
    prog = circle_program(44.0, 2000.0, ccw=True)
    cut, rapid = core.path_pieces(prog)
    arc = prog.circle()
    on_arc = np.abs(np.hypot(cut[:, 0] - arc.center[0], cut[:, 1] - arc.center[1]) - arc.radius) < 1e-12
    # every point is on the circle or on the (straight) lead-in
    lead = [s for s in prog.segments if isinstance(s, Line)]
    on_lead = np.zeros(len(cut), bool)
    for s in lead:
        on_lead |= np.abs(s.distance(cut)) < 1e-12
    assert (on_arc | on_lead).all()
    # chords of at most 2 degrees on the circle
    assert on_arc.sum() >= 2 * 180


def test_sample_messages_round_trip_every_value_and_validate():
    rng = np.random.default_rng(1)
    n = 50
    sp, enc, tab, dac, cur = (rng.normal(size=(n, 2)) * 1e-2 for _ in range(5))
    ce = rng.normal(size=n) * 1e-6
    ce[3] = np.nan  # a rapid
    texts = core.sample_messages(100, 377_000, sp, enc, tab, dac, cur, ce, circle=(0.0, 0.0, 0.022))
    assert len(texts) == n
    for i, t in enumerate(texts):
        m = json.loads(t)  # strict JSON: no NaN
        validate(m, core.SAMPLE_SCHEMA)
        assert m["k"] == 100 + i and m["t_s"] == (100 + i) * 377_000 * 1e-9
        for j, ax in enumerate("xy"):
            a = m[ax]
            assert (a["setpoint_m"], a["encoder_m"], a["table_m"], a["dac_v"], a["current_a"]) == \
                (sp[i, j], enc[i, j], tab[i, j], dac[i, j], cur[i, j])
            assert a["following_error_um"] == (sp[i, j] - enc[i, j]) * 1e6
        if i == 3:
            assert m["contour_error_um"] is None
        else:
            assert m["contour_error_um"] == ce[i] * 1e6
        assert m["radial_deviation_um"] == pytest.approx((math.hypot(*tab[i]) - 0.022) * 1e6, abs=1e-9)
        assert m["arrival_late_ms"] is None
    with pytest.raises(jsonschema.ValidationError):
        validate({**json.loads(texts[0]), "k": "zero"}, core.SAMPLE_SCHEMA)


def test_magnified_points_are_m_times_the_contour_error_off_the_path():
    prog = circle_program(44.0, 2000.0, ccw=True)
    arc = prog.circle()
    i_arc = prog.segments.index(arc)
    ang = np.linspace(0.1, 6.0, 20)
    e = np.linspace(-5e-6, 5e-6, 20)
    c = np.asarray(arc.center)
    pts = c + (arc.radius + e)[:, None] * np.column_stack([np.cos(ang), np.sin(ang)])
    s_on = (ang - arc.start_angle) % (2 * np.pi) * arc.radius + sum(s.length for s in prog.segments[:i_arc])
    out = core.magnified_points(prog, pts, np.full(20, i_arc), s_on, 1e-3, 1000.0)
    r = np.hypot(*(out - c).T)
    assert np.allclose(r - arc.radius, 1000.0 * e, atol=1e-12)
    d_ang = (np.arctan2(out[:, 1] - c[1], out[:, 0] - c[0]) - ang + np.pi) % (2 * np.pi) - np.pi
    assert np.allclose(d_ang, 0.0, atol=1e-12)  # radially, not along the path
    # a line: the point is pushed out along the normal
    line = Program([Line((0.0, 0.0), (0.1, 0.0), 0.03)])
    p = np.array([[0.05, 2e-6], [0.02, -1e-6]])
    out = core.magnified_points(line, p, np.zeros(2, np.int64), np.array([0.05, 0.02]), 1e-3, 500.0)
    assert np.allclose(out, [[0.05, 1e-3], [0.02, -5e-4]], atol=1e-15)


def test_frame_stride_gives_about_sixty_frames_per_second_of_wall_time():
    fs = core.FrameStride(60.0)
    rate, block, n = 3000.0, 64, 30_000  # samples per second of wall time, block size
    frames = []
    for lo in range(0, n, block):
        hi = min(n, lo + block)
        frames += fs.frames(hi / rate, lo, hi, last=hi == n).tolist()
    wall = n / rate
    assert 0.8 * 60 * wall <= len(frames) <= 1.25 * 60 * wall
    assert frames == sorted(set(frames)) and frames[-1] == n - 1


def test_trail_indices():
    assert core.trail_indices(10, 14).tolist() == [10, 11, 12, 13, 14]
    t = core.trail_indices(0, 1000, 32)
    assert t[0] == 0 and t[-1] == 1000 and len(t) <= 33
    assert core.trail_indices(5, 5).tolist() == [5]


def test_arrival_lateness_is_relative_to_the_earliest_sample():
    k = np.arange(5)
    recv = 1_000_000_000 + k * 1_000_000 + np.array([0, 0, 3_000_000, 0, 500_000])
    late, base = core.arrival_lateness_ms(k, recv, 1_000_000, None)
    assert late.tolist() == [0.0, 0.0, 3.0, 0.0, 0.5]
    late2, base2 = core.arrival_lateness_ms(np.array([5]), np.array([1_000_000_000 + 5_000_000 - 1_000_000]),
                                            1_000_000, base)
    assert base2 == base - 1_000_000 and late2.tolist() == [0.0]


def test_check_port_refuses_a_port_in_use_and_out_of_range_in_one_line():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen(1)
        busy = s.getsockname()[1]
        with pytest.raises(ValueError, match=r"^--live: cannot listen on 127\.0\.0\.1:\d+"):
            check_port(busy)
    with pytest.raises(ValueError, match="--live: port must be within 0..65535, got 70000"):
        check_port(70000)
    assert 0 < check_port(0) < 65536


@pytest.mark.parametrize("bad, says", [(["--live", "70000"], "--live: port must be within 0..65535, got 70000"),
                                       (["--live", "x1"], "argument --live: port must be a whole number"),
                                       (["--live", "0", "--live-wait", "99"], "--live-wait must be within 0..15")])
def test_cnc_sim_refuses_bad_live_options_in_one_line(bad, says, tmp_path, capsys):
    from cliutil import assert_one_line, runner
    from cnc_bringup.runner import main

    assert_one_line(runner(capsys)(main, "--progress", "off", "--out", tmp_path / "o", *bad), says)
    assert not (tmp_path / "o").exists()


@pytest.mark.slow
def test_cnc_sim_refuses_a_port_in_use(tmp_path):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen(1)
        r = subprocess.run([sys.executable, "-m", "cnc_bringup.runner", "--progress", "off", "--out",
                            str(tmp_path / "o"), "--live", str(s.getsockname()[1])],
                           capture_output=True, text=True, timeout=120)
    assert r.returncode == 2
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("cnc-sim: error: --live: cannot listen on 127.0.0.1:"), r.stderr
