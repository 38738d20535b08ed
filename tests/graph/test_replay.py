"""Bag replay: the recorded setpoints into drives with other parameters."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from rosutil import processes_mentioning, ros_env

pytestmark = [pytest.mark.graph, pytest.mark.ros, pytest.mark.timeout(240)]
DOMAIN = str(int(os.environ["ROS_DOMAIN_ID"]))
SMALL = ["--diameter", "20", "--feed", "2000", "--ts-rule", "fixed", "--ts", "1", "--settle", "0.05"]


def run(module, *args, timeout=180):
    return subprocess.run([sys.executable, "-m", module, "--progress", "off", "--domain-id", DOMAIN, "--no-plots", *args],
                          capture_output=True, text=True, timeout=timeout, env=ros_env())


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    out = tmp_path_factory.mktemp("replay") / "original"
    r = run("cnc_bringup.runner", "--out", str(out), "--machine", "mismatched", *SMALL)
    assert r.returncode == 0, r.stderr[-3000:]
    return out


def test_replay_with_unchanged_parameters_reproduces_the_feedback(recorded, tmp_path):
    from cnc_analysis.io.bags import read_bag

    out = tmp_path / "same"
    r = run("cnc_bringup.replay", str(recorded), "--out", str(out))
    assert r.returncode == 0, r.stderr[-3000:]
    a, b = read_bag(recorded / "bag"), read_bag(out / "bag")
    assert b.info["replayed_from"].endswith("bag")
    assert a.samples.complete_prefix() == b.samples.complete_prefix() == a.samples.n
    assert np.array_equal(a.samples.sp, b.samples.sp)
    for ax in "xy":
        assert np.array_equal(a.samples.fb[ax], b.samples.fb[ax])
    assert processes_mentioning(str(out)) == []


def test_replay_with_kpy_raised_follows_the_closed_form(recorded, tmp_path):
    from cnc_analysis.metrics.predict import mismatch_ellipse_m

    out = tmp_path / "kpy15"
    r = run("cnc_bringup.replay", str(recorded), "--out", str(out), "--kpy-ratio", "1.5")
    assert r.returncode == 0, r.stderr[-3000:]
    before = json.loads((recorded / "summary.json").read_text())
    after = json.loads((out / "summary.json").read_text())
    feed = 2000e-3 / 60
    ks_b = [before["axes"][a]["ks_per_s"] for a in "xy"]
    ks_a = [after["axes"][a]["ks_per_s"] for a in "xy"]
    assert ks_a[1] == pytest.approx(1.5 * ks_b[1], rel=1e-9) and ks_a[0] == pytest.approx(ks_b[0], rel=1e-9)
    # the closed form says: the 45-degree ellipse goes from (F/2)|1/Ksx - 1/Ksy| to about nothing
    e_b, e_a = before["circle"]["ellipse_amplitude_m"], after["circle"]["ellipse_amplitude_m"]
    assert e_b == pytest.approx(mismatch_ellipse_m(feed, *ks_b), rel=0.05)
    assert mismatch_ellipse_m(feed, *ks_a) < 0.01 * e_b
    assert e_a < 0.1 * e_b
    # and the Y following error shrinks by the gain ratio
    assert after["axes"]["y"]["steady_following_error_at_feed_m"] == pytest.approx(
        before["axes"]["y"]["steady_following_error_at_feed_m"] / 1.5, rel=1e-9)


def test_replay_refuses_what_is_not_a_bag(tmp_path):
    r = run("cnc_bringup.replay", str(tmp_path), "--out", str(tmp_path / "x"), timeout=60)
    assert r.returncode == 2 and str(tmp_path) in r.stderr and "not a rosbag2 bag" in r.stderr
