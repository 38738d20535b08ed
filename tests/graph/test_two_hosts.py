"""One machine's nodes split over two hosts, with DDS discovery as the only
distributed layer: the drives run in their own Linux network namespace (a
host of their own: own interfaces, addresses and loopback), joined to the
interpolator's and analysis' namespace by a veth pair, as two computers on
one Ethernet segment. ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET with the peer in
ROS_STATIC_PEERS, UDP only (FASTDDS_BUILTIN_TRANSPORTS=UDPv4: no shared
memory between the "hosts"). The samples equal those of the same run on one
host. Needs root (ip netns); skipped otherwise."""

import os
import shutil
import subprocess
import sys
import time

import numpy as np
import pytest

from rosutil import ros_env

pytestmark = [pytest.mark.graph, pytest.mark.ros, pytest.mark.timeout(300)]
TAG = f"{os.getpid() % 100000}"
NS = {"controller": f"cncc{TAG}", "drives": f"cncd{TAG}"}
VETH = {"controller": f"vc{TAG}", "drives": f"vd{TAG}"}
# addresses inside the two namespaces this test makes (nothing outside them sees these)
ADDR = {"controller": "10.213.7.1", "drives": "10.213.7.2"}
PEER = {"controller": "drives", "drives": "controller"}


def sh(*cmd):
    subprocess.run(cmd, check=True, capture_output=True, text=True, timeout=30)


@pytest.fixture(scope="module")
def two_hosts():
    if os.geteuid() != 0 or shutil.which("ip") is None:
        pytest.skip("needs root and iproute2 (ip netns)")
    try:
        for ns in NS.values():
            sh("ip", "netns", "add", ns)
        sh("ip", "link", "add", VETH["controller"], "type", "veth", "peer", "name", VETH["drives"])
        for host, ns in NS.items():
            sh("ip", "link", "set", VETH[host], "netns", ns)
            sh("ip", "-n", ns, "addr", "add", f"{ADDR[host]}/24", "dev", VETH[host])
            sh("ip", "-n", ns, "link", "set", "lo", "up")
            sh("ip", "-n", ns, "link", "set", VETH[host], "up")
            sh("ip", "-n", ns, "route", "add", "224.0.0.0/4", "dev", VETH[host])  # DDS discovery multicast
    except subprocess.CalledProcessError as exc:
        for ns in NS.values():
            subprocess.run(["ip", "netns", "del", ns], capture_output=True)
        pytest.skip(f"cannot make network namespaces here: {exc.stderr.strip()}")
    try:
        yield
    finally:
        for ns in NS.values():
            subprocess.run(["ip", "netns", "del", ns], capture_output=True, timeout=30)


def commands(out, params):
    py = sys.executable
    ra = ["--ros-args", "--params-file", str(params)]
    return {
        "controller": [
            [py, "-m", "cnc_analysis.nodes.analysis", *ra, "-r", "__node:=analysis", "-p", f"out_dir:={out}"],
            [py, "-m", "cnc_interp.node.interpolator_node", *ra, "-r", "__node:=interpolator", "-p", "feed_m_s:=0.05",
             "-p", "circle_diameter_m:=0.006", "-p", "ts_rule:=fixed", "-p", "ts_s:=0.001", "-p", "settle_s:=0.03"],
        ],
        "drives": [[py, "-m", "cnc_axis_drive.axis_drive_node", *ra, "-r", f"__node:={ax}_drive", "-p", f"axis:={ax}"]
                   for ax in "xy"],
    }


def run_graph(out, params, split: bool):
    """The four nodes; with ``split`` the drives on the other 'host'."""
    procs = []
    try:
        for host, cmds in commands(out, params).items():
            if split:
                env = ros_env(ROS_AUTOMATIC_DISCOVERY_RANGE="SUBNET", ROS_STATIC_PEERS=ADDR[PEER[host]],
                              FASTDDS_BUILTIN_TRANSPORTS="UDPv4")
                cmds = [["ip", "netns", "exec", NS[host], *cmd] for cmd in cmds]
            else:
                env = ros_env()
            for cmd in cmds:
                procs.append(subprocess.Popen(cmd, env=env, start_new_session=True, stdout=subprocess.PIPE,
                                              stderr=subprocess.STDOUT, text=True))
        t_end = time.monotonic() + 180
        while any(p.poll() is None for p in procs) and time.monotonic() < t_end:
            time.sleep(0.2)
        logs = []
        for p in procs:
            if p.poll() is None:
                os.killpg(p.pid, 2)
            try:
                logs.append(p.communicate(timeout=20)[0][-2000:])
            except subprocess.TimeoutExpired:  # name it and show its log, not only the timeout
                os.killpg(p.pid, 9)
                logs.append(f"{p.args[3:]}: still running 20 s after SIGINT, killed\n" + p.communicate()[0][-2000:])
        assert all(p.returncode == 0 for p in procs), "\n----\n".join(logs)
    finally:
        for p in procs:
            if p.poll() is None:
                os.killpg(p.pid, 9)


def test_drives_on_another_host_give_the_samples_of_one_host(two_hosts, tmp_path):
    from cnc_analysis.io.bags import read_bag
    from cnc_analysis.model.machine import preset_path

    params = preset_path("mismatched")
    run_graph(tmp_path / "one_host", params, split=False)
    tx0 = int(subprocess.run(["ip", "netns", "exec", NS["drives"], "cat",
                              f"/sys/class/net/{VETH['drives']}/statistics/tx_packets"],
                             capture_output=True, text=True, timeout=10).stdout)
    run_graph(tmp_path / "two_hosts", params, split=True)
    tx1 = int(subprocess.run(["ip", "netns", "exec", NS["drives"], "cat",
                              f"/sys/class/net/{VETH['drives']}/statistics/tx_packets"],
                             capture_output=True, text=True, timeout=10).stdout)
    one, two = read_bag(tmp_path / "one_host" / "bag"), read_bag(tmp_path / "two_hosts" / "bag")
    n = one.samples.n
    assert two.samples.complete_prefix() == n == two.samples.n > 100
    assert np.array_equal(one.samples.sp, two.samples.sp)
    for ax in "xy":
        assert np.array_equal(one.samples.fb[ax], two.samples.fb[ax])
    # the drives' feedback crossed the link: at least one packet per feedback message
    assert tx1 - tx0 >= n
