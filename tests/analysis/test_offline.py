"""cnc-analyze and cnc-compare on one small recorded run: the offline summary
equals the live one, refusals, an interrupted bag, and comparisons with the
run itself and with a point cloud of its own table positions."""

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

# the first test also carries the module's recorded run (about 30 s on a quiet machine, 2-3 times
# that at load 13 on 2 cores) and its plots: bounded, with room for a loaded machine
pytestmark = [pytest.mark.graph, pytest.mark.ros, pytest.mark.timeout(360)]

WALL_CLOCK = {"wall_s", "max_late_s", "late_samples"}


@pytest.fixture(scope="module")
def run(small_run):
    return small_run


@pytest.fixture(scope="module")
def live(run):
    return json.loads((run / "summary.json").read_text())


def flatten(d, where=""):
    """{dotted key: leaf value} of a nested summary."""
    out = {}
    if isinstance(d, dict):
        for k, v in d.items():
            out.update(flatten(v, f"{where}.{k}" if where else k))
    elif isinstance(d, list):
        for i, v in enumerate(d):
            out.update(flatten(v, f"{where}[{i}]"))
    else:
        out[where] = d
    return out


def assert_same_summary(got: dict, want: dict):
    g, w = flatten(got), flatten(want)
    assert set(g) == set(w)
    for key, v in w.items():
        if key.rsplit(".", 1)[-1] in WALL_CLOCK:
            continue
        if isinstance(v, (int, float)) and not isinstance(v, bool):
            assert math.isclose(g[key], v, rel_tol=1e-12, abs_tol=0.0), key
        else:
            assert g[key] == v, key


def circle_points(run):
    from cnc_analysis.io.bags import result_from_bag
    from cnc_analysis.metrics.summary import circle_samples

    result, _ = result_from_bag(run / "bag")
    pts, arc, _ = circle_samples(result)
    return pts, arc


def test_analyze_gives_the_live_summary(run, live, tmp_path, capsys):
    from cnc_analysis.cli.offline import analyze_main
    from cnc_analysis.metrics.run_summary import RunSummary
    from cnc_analysis.metrics.summary import format_summary

    out = tmp_path / "analysed"
    assert analyze_main([str(run), "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert format_summary(RunSummary.from_dict(live)) in text  # the live table, figure for figure
    n = live["sampling"]["n_samples"]
    assert f"complete samples {n} of {n}" in text and "duplicates 0" in text
    assert "agrees with the summary recorded in the bag" in text and "INCOMPLETE" not in text
    assert_same_summary(json.loads((out / "summary.json").read_text()), live)
    assert live["gaps"] == 0 and live["circle"]["circular_deviation_m"] > 0
    # plots and the report, with the summary's G in it
    assert {p.name for p in (out / "plots").iterdir()} >= {"polar.png", "polar.svg", "trajectory.png", "axes.svg"}
    assert f"{live['circle']['circular_deviation_m'] * 1e6:.3f}" in (out / "report.html").read_text()


@pytest.mark.parametrize("which", ["bag", "bag/bag.mcap"])
def test_analyze_takes_the_bag_directory_or_its_mcap(run, live, which):
    from cnc_analysis.cli.offline import analyze_bag

    assert_same_summary(analyze_bag(run / which).summary.to_dict(), live)


@pytest.mark.parametrize("tool", ["analyze", "compare"])
def test_out_refuses_an_existing_directory_and_leaves_it(run, tmp_path, capsys, tool):
    from cnc_analysis.cli.offline import analyze_main, compare_main

    out = tmp_path / "exists"
    out.mkdir()
    (out / "keep.txt").write_text("mine")
    (out / "summary.json").write_text("{}")
    argv = [str(run), "--out", str(out)] if tool == "analyze" else [str(run), str(run), "--out", str(out)]
    rc = (analyze_main if tool == "analyze" else compare_main)(argv)
    assert rc != 0
    assert str(out) in capsys.readouterr().err
    assert sorted(p.name for p in out.iterdir()) == ["keep.txt", "summary.json"]
    assert (out / "keep.txt").read_text() == "mine" and (out / "summary.json").read_text() == "{}"


def test_a_path_that_is_not_a_bag_is_named(tmp_path, capsys):
    from cnc_analysis.cli.offline import analyze_main

    empty = tmp_path / "not_a_bag"
    empty.mkdir()
    text = tmp_path / "notes.txt"
    text.write_text("hello\n")
    for p in (empty, text, tmp_path / "missing"):
        assert analyze_main([str(p)]) == 2
        err = capsys.readouterr().err
        assert err.startswith("cnc-analyze: error:") and str(p) in err
    # the module entry point exits non-zero too
    r = subprocess.run([sys.executable, "-m", "cnc_analysis.cli.offline", "analyze", str(empty)],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and str(empty) in r.stderr and "Traceback" not in r.stderr


def test_an_interrupted_bag_is_analysed_over_its_complete_prefix(run, tmp_path, capsys):
    """A copy of the bag cut as a Ctrl-C would leave it: no program end, no
    summary, Y feedback stopping 20 samples before the others."""
    from rosbags.highlevel import AnyReader

    from cnc_analysis.cli.offline import analyze_main
    from cnc_analysis.io.bags import BagRecorder, read_bag, result_from_samples, typestore
    from cnc_analysis.metrics.summary import summarize

    info = json.loads((run / "run_info.json").read_text())
    ts, n = info["ts_ns"], info["n_samples"]
    keep = {"/cnc/setpoint": 300, "/cnc/x/feedback": 300, "/cnc/y/feedback": 280}
    cut = tmp_path / "cut"
    rec = BagRecorder(cut)
    with AnyReader([run / "bag"], default_typestore=typestore()) as reader:
        for conn, t, raw in reader.messages(connections=reader.connections):
            if conn.topic in ("/cnc/program_end", "/cnc/summary"):
                continue
            if conn.topic in keep or conn.topic == "/cnc/contour_error":
                st = reader.deserialize(raw, conn.msgtype).header.stamp
                if (st.sec * 10**9 + st.nanosec) // ts >= keep.get(conn.topic, 280):
                    continue
            rec.write(conn.topic, t, raw)
    rec.close()

    out = tmp_path / "analysed"
    assert analyze_main([str(cut), "--out", str(out), "--no-plots"]) == 0
    text = capsys.readouterr().out
    assert "INCOMPLETE" in text and f"280 of {n}" in text
    s = json.loads((out / "summary.json").read_text())
    assert s["interrupted"] is True and s["received"] == 280 and s["graph"]["complete_samples"] == 280
    assert s["graph"]["received"] == {t.lstrip("/"): v for t, v in keep.items()}  # contract names and s["graph"]["program_end"] is None
    # gaps among the samples sent (up to the highest one recorded, 300), as the live node counts them
    assert s["gaps"] == sum(max(keep.values()) - v for v in keep.values())
    # the figures are those of the first 280 samples of the full recording
    full = read_bag(run / "bag")
    want = summarize(result_from_samples(full.spec, full.machine, full.samples, 280, full.fault_samples))
    want = json.loads(json.dumps(want.to_dict(), default=list))
    assert s["sampling"]["n_samples"] == 280 and s["contour_error"]["samples"] == 280
    assert_same_summary({k: s[k] for k in want}, want)


def test_compare_a_run_with_itself_gives_zero_differences(run, tmp_path, capsys):
    from cnc_analysis.cli.offline import compare_main

    out = tmp_path / "cmp"
    assert compare_main([str(run), str(run / "bag"), "--out", str(out)]) == 0
    capsys.readouterr()
    c = json.loads((out / "comparison.json").read_text())
    for key, row in c["figures"].items():
        assert row["a"] is not None and row["b_minus_a"] == 0.0, key
    assert c["profile_difference"]["rms_m"] == 0.0 and c["profile_difference"]["common_bins"] > 300
    assert (out / "radial_comparison.png").stat().st_size > 10_000
    assert (out / "radial_comparison.svg").read_text().lstrip().startswith("<?xml")


@pytest.mark.parametrize("fmt", ["csv", "igs"])
def test_compare_with_a_cloud_of_its_own_table_positions(run, live, tmp_path, capsys, fmt):
    from cnc_analysis.cli.offline import compare_main
    from cnc_analysis.io.measured import write_csv_points, write_iges_points

    pts, _ = circle_points(run)
    cloud = tmp_path / f"table.{fmt}"
    (write_csv_points if fmt == "csv" else write_iges_points)(cloud, pts * 1e3)
    out = tmp_path / "cmp"
    # nominal diameter taken from the run's programmed circle; the same with --diameter 10
    assert compare_main([str(run), str(cloud), "--out", str(out), "--labels", "sim,cmm"]) == 0
    text = capsys.readouterr().out
    assert "nominal D 10 mm (from sim)" in text
    c = json.loads((out / "comparison.json").read_text())
    assert compare_main([str(cloud), str(run), "--diameter", "10"]) == 0
    assert "nominal D 10 mm," in capsys.readouterr().out
    f, lc = c["figures"], live["circle"]
    assert abs(f["circular_deviation_m"]["b"] - lc["circular_deviation_m"]) < 1e-9
    assert abs(f["lsc_radius_m"]["b"] - lc["lsc_radius_m"]) < 1e-9
    assert abs(f["radius_loss_m"]["b"] - lc["radius_loss_m"]) < 1e-9
    assert f["n_points"]["b"] == lc["n_points"] == len(pts)
    assert f["contour_error_rms_m"]["b"] is None and f["contour_error_rms_m"]["a"] == live["contour_error"]["rms_m"]
    assert c["inputs"]["b"]["kind"] == "measured" and c["profile_difference"]["max_abs_m"] < 1e-9


def test_compare_names_a_bad_cloud_file(run, tmp_path, capsys):
    from cnc_analysis.cli.offline import compare_main

    bad = tmp_path / "bad.csv"
    bad.write_text("x,y\n1,2\n3,oops\n")
    assert compare_main([str(run), str(bad)]) == 2
    assert f"{bad}:3:" in capsys.readouterr().err


def _independent_fit(p):
    """Geometric least-squares circle by plain Gauss-Newton from the centroid."""
    c = p.mean(axis=0)
    for _ in range(50):
        d = np.hypot(*(p - c).T)
        r = d.mean()
        J = np.column_stack([-(p[:, 0] - c[0]) / d, -(p[:, 1] - c[1]) / d, -np.ones(len(p))])
        step, *_ = np.linalg.lstsq(J, -(d - r), rcond=None)
        c = c + step[:2]
    return c


def test_comparison_plot_data_are_the_radial_deviations(run, tmp_path):
    from cnc_analysis.cli.offline import draw_radial_comparison, side_from_points, side_from_run
    from cnc_analysis.io.measured import write_csv_points

    pts, arc = circle_points(run)
    # a cloud that differs: the run's points pushed out by 3 um plus a 2 um lobe at 3 theta
    th0 = np.arctan2(pts[:, 1] - arc.center[1], pts[:, 0] - arc.center[0])
    bump = 3e-6 + 2e-6 * np.cos(3 * th0)
    cloud_pts = pts + np.column_stack([np.cos(th0), np.sin(th0)]) * bump[:, None]
    hole = (np.degrees(th0) % 360 > 150) & (np.degrees(th0) % 360 < 200)  # an arc the probe missed
    cloud_pts = cloud_pts[~hole]
    cloud = tmp_path / "cloud.csv"
    write_csv_points(cloud, cloud_pts * 1e3)
    a = side_from_run(run, "sim")
    b = side_from_points(cloud, "cmm", 10.0)
    pd = draw_radial_comparison(a, b, tmp_path / "plot")
    assert set(pd.paths) == {"png", "svg"} and all(Path(p).is_file() for p in pd.paths.values())
    means = {}
    for label, p in (("sim", pts), ("cmm", np.loadtxt(cloud, delimiter=",", skiprows=1) * 1e-3)):
        c = _independent_fit(p)
        th = np.degrees(np.arctan2(p[:, 1] - c[1], p[:, 0] - c[0])) % 360
        dr_um = (np.hypot(*(p - c).T) - arc.radius) * 1e6
        o = np.argsort(th)
        s = pd.series[label]
        ok = np.isfinite(s["theta_deg"])
        assert ok.sum() == len(p)
        # two least-squares fits of an arc with a hole agree on the centre to
        # a few 1e-12 m (the cost is flat to double precision there)
        assert np.allclose(s["theta_deg"][ok], th[o], rtol=0, atol=1e-6)
        assert np.allclose(s["dr_um"][ok], dr_um[o], rtol=0, atol=1e-5)  # 1e-11 m
        # the skipped start transient (about 49 degrees) stays empty: no line bridges it
        t_ok = s["theta_deg"][ok]
        spans = np.diff(np.concatenate([t_ok, [t_ok[0] + 360.0]]))
        assert spans.max() > 30.0
        steps = np.diff(s["theta_deg"])  # NaN where the line is broken
        assert np.nanmax(steps) < 30.0
        assert (~ok).sum() == (1 if label == "cmm" else 0)  # the missed arc is a break in the line
        idx = (th // 1.0).astype(int)
        means[label] = {i: dr_um[idx == i].mean() for i in np.unique(idx)}
    common = sorted(set(means["sim"]) & set(means["cmm"]))
    d = pd.series["difference"]
    assert np.allclose(d["theta_deg"], np.array(common) + 0.5)
    assert np.allclose(d["dr_um"], [means["cmm"][i] - means["sim"][i] for i in common], rtol=0, atol=1e-5)
