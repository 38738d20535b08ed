"""``cnc-sim --live``: a Foxglove-protocol client (tests/foxglove_client.py)
connects, subscribes to every live channel and receives the run; what it
gets equals the run's own bag and summary.json sample for sample, every
message on a Foxglove-schema channel validates against the schema, and the
bag holds the same messages as the same run without ``--live``."""

import json
import os
import re
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

import jsonschema
import numpy as np
import pytest

from cnc_analysis.io.bags import FB_CUR, FB_DAC, FB_ENC, FB_LOAD, SP_X, SP_Y, read_bag
from cnc_analysis.live import core
from foxglove_client import FoxgloveClient
from rosutil import ros_env, started

pytestmark = [pytest.mark.graph, pytest.mark.ros, pytest.mark.timeout(300)]

ROOT = Path(__file__).resolve().parents[2]
SMALL = ["--diameter", "10", "--feed", "3000", "--ts-rule", "fixed", "--ts", "1", "--settle", "0.05"]
DOMAIN = str(int(os.environ["ROS_DOMAIN_ID"]))
MAGNIFY = 200.0  # the 10 mm circle's radius loss (6 um) x 200 stays well inside its radius
TOPICS = {name: core.live_topic(name) for name in core.LIVE_CHANNELS}


def _sim(out: Path, *extra) -> list[str]:
    return [sys.executable, "-m", "cnc_bringup.runner", "--progress", "off", "--domain-id", DOMAIN, "--no-plots",
            "--out", str(out), *SMALL, *extra]


def _watch(cmd, topics, *, env=None, run_s: float = 120.0, end_s: float = 60.0):
    """Start ``cmd`` (a command serving ``--live 0``), read the ws:// address it
    prints, subscribe to ``topics`` and take messages until the run ends:
    ``(client, returncode, the rest of stdout, stderr)``."""
    with started(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env) as p:
        url = None
        t_end = time.monotonic() + 60
        while url is None and time.monotonic() < t_end:
            line = p.stdout.readline()
            if not line:
                break
            m = re.search(r"live view on (ws://127\.0\.0\.1:\d+)", line)
            url = m.group(1) if m else None
        assert url, p.stderr.read()[-2000:]
        client = FoxgloveClient(url)
        client.wait_for_topics(list(topics))
        client.subscribe(set(topics))
        while not client.closed and p.poll() is None and time.monotonic() < t_end + run_s:
            client.pump(0.5)
        client.pump(1.0)
        client.close()
        rest, err = p.communicate(timeout=end_s)
    return client, p.returncode, rest, err


@pytest.fixture(scope="module")
def live_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("live") / "run"
    with started(_sim(out, "--live", "0", "--live-wait", "15", "--live-magnify", str(MAGNIFY)), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                 text=True, env=ros_env()) as p:
        url, head = None, []
        t_end = time.monotonic() + 60
        while url is None and time.monotonic() < t_end:
            line = p.stdout.readline()
            if not line:
                break
            head.append(line)
            m = re.search(r"live view on (ws://127\.0\.0\.1:\d+)", line)
            url = m.group(1) if m else None
        assert url, "".join(head) + p.stderr.read()[-3000:]
        client = FoxgloveClient(url)
        client.wait_for_topics(TOPICS.values())
        client.subscribe(set(TOPICS.values()))
        t_end = time.monotonic() + 180
        while not client.closed and time.monotonic() < t_end and p.poll() is None:
            client.pump(0.5)
        client.pump(2.0)
        client.close()
        rest, err = p.communicate(timeout=60)
    assert p.returncode == 0, err[-3000:]
    return out, client, "".join(head) + rest


def test_the_runner_prints_the_address_and_the_server_speaks_the_protocol(live_run):
    out, client, stdout = live_run
    assert "live view on ws://127.0.0.1:" in stdout
    assert client.server_info["op"] == "serverInfo"
    chans = {c["topic"]: c for c in client.channels.values()}
    for name in ("path", "scene"):
        assert chans[TOPICS[name]]["schemaName"] == "foxglove.SceneUpdate"
        assert chans[TOPICS[name]]["encoding"] == "json" and chans[TOPICS[name]]["schemaEncoding"] == "jsonschema"
    assert chans[TOPICS["samples"]]["schemaName"] == "cnc.LiveSample"


def test_every_sample_arrives_once_equal_to_the_bag(live_run):
    out, client, _ = live_run
    bag = read_bag(out / "bag")
    s = bag.samples
    summary = json.loads((out / "summary.json").read_text())
    msgs = client.by_topic(TOPICS["samples"])
    ks = [m["k"] for _, m in msgs]
    assert sorted(ks) == list(range(s.n)), "every sample once"
    assert summary["sampling"]["n_samples"] == s.n == len(ks)
    ts_ns = bag.spec.interpolator.ts_ns
    # the bag's own contour error topic, independent of the live path
    ce_bag = _bag_contour_error(out / "bag", ts_ns, s.n)
    schema = core.SAMPLE_SCHEMA
    for t_ns, m in msgs:
        jsonschema.validate(m, schema)
        k = m["k"]
        assert t_ns == k * ts_ns  # the log time is the machine time, as in the bag
        assert (m["x"]["setpoint_m"], m["y"]["setpoint_m"]) == (s.sp[k, SP_X], s.sp[k, SP_Y])
        for ax in "xy":
            fb, a = s.fb[ax][k], m[ax]
            assert (a["encoder_m"], a["table_m"], a["dac_v"], a["current_a"]) == \
                (fb[FB_ENC], fb[FB_LOAD], fb[FB_DAC], fb[FB_CUR])
        assert m["x"]["following_error_um"] == (s.sp[k, SP_X] - s.fb["x"][k, FB_ENC]) * 1e6
        ce = ce_bag[k]
        assert (m["contour_error_um"] is None) if np.isnan(ce) else m["contour_error_um"] == ce * 1e6
        assert m["arrival_late_ms"] is None  # lockstep
    # summary.json's contour error figures cover the same samples
    live_ce = np.array([m["contour_error_um"] for _, m in msgs if m["contour_error_um"] is not None]) * 1e-6
    assert np.max(np.abs(live_ce)) >= summary["contour_error"]["max_abs_m"] * (1 - 1e-12)


def _bag_contour_error(bag_dir: Path, ts_ns: int, n: int) -> np.ndarray:
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    ce = np.full(n, np.nan)
    seen = np.zeros(n, bool)
    with open(bag_dir / "bag.mcap", "rb") as f:
        for _sch, _ch, _m, msg in make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages(
                topics=["/cnc/contour_error"]):
            k = (msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec) // ts_ns
            ce[k] = msg.vector.x
            seen[k] = True
    assert seen.all()
    return ce


def test_foxglove_schema_channels_validate_and_show_the_run(live_run):
    out, client, _ = live_run
    scene_schema = json.loads((ROOT / "src/cnc_analysis/cnc_analysis/live/schemas/SceneUpdate.json").read_text())
    v = jsonschema.Draft7Validator(scene_schema)
    paths = client.by_topic(TOPICS["path"])
    scenes = client.by_topic(TOPICS["scene"])
    assert paths and scenes
    for _, m in paths + scenes:
        v.validate(m)
    # the programmed path: the 10 mm circle (and its lead-in) of this run
    info = json.loads((out / "run_info.json").read_text())
    assert info["program"]["kind"] == "circle"
    pts = np.array([[p["x"], p["y"]] for ln in paths[0][1]["entities"][0]["lines"] for p in ln["points"]])
    prog = read_bag(out / "bag").spec.interpolator.program
    arc = prog.circle()
    assert arc.radius == pytest.approx(0.005)
    r = np.hypot(pts[:, 0] - arc.center[0], pts[:, 1] - arc.center[1])
    assert np.isclose(r, arc.radius, atol=1e-12).sum() >= 180
    # frames: table and setpoint as they were at sample k; trail points MAGNIFY times the radial deviation off
    s = read_bag(out / "bag").samples
    ks = []
    for _t_ns, m in scenes:
        ents = {e["id"]: e for e in m["entities"]}
        k = int(ents["table"]["metadata"][0]["value"])
        ks.append(k)
        pos = ents["table"]["spheres"][0]["pose"]["position"]
        assert (pos["x"], pos["y"]) == (s.fb["x"][k, FB_LOAD], s.fb["y"][k, FB_LOAD])
        sp = ents["setpoint"]["spheres"][0]["pose"]["position"]
        assert (sp["x"], sp["y"]) == (s.sp[k, SP_X], s.sp[k, SP_Y])
        trail = [e for i, e in ents.items() if i.startswith("trail/")]
        if trail and k > 200:  # on the circle, after the lead-in: radius R + M (r_table - R)
            last = trail[0]["lines"][0]["points"][-1]
            r_tab = np.hypot(s.fb["x"][k, FB_LOAD] - arc.center[0], s.fb["y"][k, FB_LOAD] - arc.center[1])
            r_mag = np.hypot(last["x"] - arc.center[0], last["y"] - arc.center[1])
            assert r_mag - arc.radius == pytest.approx(MAGNIFY * (r_tab - arc.radius), rel=1e-6, abs=1e-12)
    assert ks == sorted(ks) and ks[-1] == s.n - 1 and len(ks) >= 2
    # diagnostics and the summary
    diags = client.by_topic(TOPICS["diagnostics"])
    names = set()
    for _, m in diags:
        jsonschema.validate(m, core.DIAGNOSTICS_SCHEMA)
        names |= {st["name"] for st in m["statuses"]}
    assert {"x_drive: x axis drive", "y_drive: y axis drive"} <= names  # the drives' own statuses, as on /diagnostics
    (_, summ), = client.by_topic(TOPICS["summary"])
    jsonschema.validate(summ, core.SUMMARY_SCHEMA)
    on_disk = json.loads((out / "summary.json").read_text())
    assert summ["summary"] == on_disk
    assert summ["complete_samples"] == summ["n_samples"] == s.n and summ["display_dropped_blocks"] == 0
    assert summ["contour_error_max_um"] == on_disk["contour_error"]["max_abs_m"] * 1e6


def test_the_bag_holds_the_same_messages_with_and_without_live(live_run, tmp_path):
    out_live, _, _ = live_run
    out = tmp_path / "plain"
    r = subprocess.run(_sim(out), capture_output=True, text=True, timeout=240, env=ros_env())
    assert r.returncode == 0, r.stderr[-3000:]
    # /clock (a depth-100 volatile subscription) and the drives' 1 Hz /diagnostics depend on timing in
    # any run; every other topic, the samples and the latched ones, must be the same
    counts = [Counter(t for t in _topics(o / "bag") if t not in ("/clock", "/diagnostics")) for o in (out_live, out)]
    assert counts[0] == counts[1] and counts[0]["/cnc/setpoint"] == read_bag(out / "bag").samples.n
    a, b = read_bag(out_live / "bag").samples, read_bag(out / "bag").samples
    assert np.array_equal(a.sp, b.sp) and np.array_equal(a.have, b.have)
    for ax in "xy":
        assert np.array_equal(a.fb[ax], b.fb[ax])


def _topics(bag_dir: Path):
    from mcap.reader import make_reader

    with open(bag_dir / "bag.mcap", "rb") as f:
        for _sch, ch, _m in make_reader(f).iter_messages():
            yield ch.topic


def test_the_layout_is_installed_and_names_the_live_channels():
    share = Path(sys.prefix) / "share/cnc_bringup/foxglove/cnc.json"
    src = ROOT / "src/cnc_bringup/cnc_bringup/foxglove/cnc.json"
    assert share.read_text() == src.read_text()
    layout = json.loads(src.read_text())
    cfg = layout["configById"]
    kinds = Counter(pid.split("!")[0] for pid in cfg)
    assert kinds["3D"] == 1 and kinds["Plot"] >= 5
    assert set(cfg["3D!xy"]["topics"]) == {TOPICS["path"], TOPICS["scene"]}

    def field_ok(path: str) -> bool:  # "/cnc/live/samples.x.following_error_um" against the schema
        topic, _, rest = path.partition(".")
        assert topic == TOPICS["samples"], path
        node = core.SAMPLE_SCHEMA
        for part in rest.split("."):
            node = node["properties"][part]
        return True

    plotted = set()
    for pid, c in cfg.items():
        if pid.startswith("Plot!"):
            for p in c["paths"]:
                assert field_ok(p["value"])
                plotted.add(p["value"].split(".", 1)[1])
            if c.get("xAxisVal") == "custom":
                assert field_ok(c["xAxisPath"]["value"])
    assert {"x.following_error_um", "y.following_error_um", "contour_error_um", "x.dac_v", "x.current_a",
            "radial_deviation_um", "arrival_late_ms"} <= plotted
    # every panel of the mosaic has a config, and every config is in the mosaic
    def leaves(node):
        return [node] if isinstance(node, str) else leaves(node["first"]) + leaves(node["second"])

    assert sorted(leaves(layout["layout"])) == sorted(cfg)


def test_cnc_analyze_live_plays_the_bag_through_the_same_channels(live_run):
    out, _, _ = live_run
    cmd = [sys.executable, "-c", "import sys; from cnc_analysis.cli.offline import analyze_main; "
                                 "sys.exit(analyze_main(sys.argv[1:]))", str(out), "--live", "0", "--live-wait", "10"]
    client, rc, rest, err = _watch(cmd, [TOPICS["samples"], TOPICS["summary"]], run_s=60.0, end_s=30.0)
    assert rc == 0, err[-2000:]
    s = read_bag(out / "bag").samples
    msgs = client.by_topic(TOPICS["samples"])
    assert [m["k"] for _, m in msgs] == list(range(s.n))
    ce_bag = _bag_contour_error(out / "bag", read_bag(out / "bag").spec.interpolator.ts_ns, s.n)
    for _, m in msgs:
        k = m["k"]
        assert (m["x"]["table_m"], m["y"]["dac_v"]) == (s.fb["x"][k, FB_LOAD], s.fb["y"][k, FB_DAC])
        ce = ce_bag[k]
        assert (m["contour_error_um"] is None) if np.isnan(ce) else m["contour_error_um"] == ce * 1e6
    (_, summ), = client.by_topic(TOPICS["summary"])
    assert summ["n_samples"] == s.n and f"played {s.n} samples" in rest


def test_cnc_replay_live_serves_the_replayed_run(live_run, tmp_path):
    out, _, _ = live_run
    cmd = [sys.executable, "-c", "import sys; from cnc_bringup.runner import replay_main; sys.exit(replay_main())",
           str(out), "--progress", "off", "--no-plots", "--domain-id", DOMAIN, "--out", str(tmp_path / "replay"),
           "--kpy-ratio", "1.2", "--live", "0", "--live-wait", "15"]
    client, rc, _, err = _watch(cmd, [TOPICS["samples"]], env=ros_env())
    assert rc == 0, err[-2000:]
    new = read_bag(tmp_path / "replay" / "bag").samples
    msgs = client.by_topic(TOPICS["samples"])
    assert sorted(m["k"] for _, m in msgs) == list(range(new.n))
    for _, m in msgs:  # the replayed drives' feedback (Kpy 1.2 Kpx), not the recorded one
        k = m["k"]
        assert m["y"]["table_m"] == new.fb["y"][k, FB_LOAD] and m["x"]["setpoint_m"] == new.sp[k, SP_X]


def test_realtime_samples_carry_their_arrival_lateness(tmp_path):
    out = tmp_path / "rt"
    cmd = _sim(out, "--mode", "realtime", "--max-late-fraction", "100", "--live", "0", "--live-wait", "15")
    client, rc, _, err = _watch(cmd, [TOPICS["samples"]], env=ros_env())
    assert rc == 0, err[-2000:]
    late = np.array([m["arrival_late_ms"] for _, m in client.by_topic(TOPICS["samples"])])
    n = read_bag(out / "bag").samples.n
    assert late.size == n and np.all(late >= 0) and late.min() == 0.0
    # the same figure from the bag: in realtime mode its log times are the analysis' receive times
    log_ns = read_bag(out / "bag").setpoint_log_ns
    off = log_ns - np.arange(n) * read_bag(out / "bag").spec.interpolator.ts_ns
    ref_ms = (off - np.nanmin(off)) * 1e-6  # the wall clock against the live view's monotonic one: within ms
    assert np.median(np.abs(late - ref_ms)) < 5.0 and abs(late.max() - np.nanmax(ref_ms)) < 0.1 * late.max() + 5.0
