"""``cnc-sim``: the project's main job. Starts the node graph (analysis, the
two axis drives, the interpolator) as separate processes, as a launch file
would, waits for the end of the program, stops every process cleanly and
prints the summary.

Default with no arguments: the paper's 44 mm circle at F = 2000 mm/min on the
paper's machine, Ts by the paper's rule, lockstep timing. The output
directory (``--out DIR``, default ``runs/<date>-<time>-<machine>``) must not
exist; it receives the bag (``bag/``), ``summary.json``, the effective machine
parameter file, the run's node logs and, unless ``--no-plots``, the plots and
the HTML report.

Each run uses its own ROS_DOMAIN_ID (unless ``--domain-id``) and keeps
discovery on this host. A node that fails ends the run with a non-zero exit
and says which node failed. Ctrl-C stops every node; the bag is closed and
holds every sample recorded so far.
"""

from __future__ import annotations

import argparse
import datetime as _dt
import json
import os
import random
import signal
import subprocess
import sys
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from cnc_analysis.cli.option_checks import check_number, check_run_options
from cnc_analysis.cli.run_args import (
    add_run_arguments,
    check_window,
    cross_coupling_from_args,
    machine_from_args,
    print_warnings,
    run_spec_from_args,
    with_kpy_ratio,
)
from cnc_analysis.io.bags import check_replayable, read_bag, result_from_bag
from cnc_analysis.io.outdir import check_out_dir, make_new_dir
from cnc_analysis.live.cli import HOST as LIVE_HOST
from cnc_analysis.live.cli import add_live_arguments, check_live_arguments, live_node_parameters
from cnc_analysis.metrics.run_summary import RunSummary, StallReport
from cnc_analysis.metrics.stability import check_cross_coupling, check_machine
from cnc_analysis.metrics.summary import format_summary
from cnc_analysis.model.machine import AXES, Machine, load_machine
from cnc_analysis.presentation.progress import is_enabled as progress_enabled
from cnc_analysis.presentation.progress import progress
from cnc_axis_drive.params import CrossCouplingParams
from cnc_base import exits
from cnc_base.cli import ArgumentParser
from cnc_base.files import add_input_limit_argument, guard_stdout, write_atomic
from cnc_base.timing import GRAPH_MODES, LOCKSTEP, REALTIME, REPLAY_MODES
from cnc_bringup.domain import free_domain
from cnc_bringup.graph import ANALYSIS, DRIVES, INTERPOLATOR, REPLAY, graph_nodes
from cnc_interp.node.realtime import DEFAULT_MAX_LATE_FRACTION, realtime_verdict
from cnc_interp.runspec import RunSpec
from cnc_ros import contract as c
from cnc_ros import rt
from cnc_ros.parent_watch import PARENT_ENV

ONE, PER_NODE = "one", "per-node"  # --servo-process
SERVO = "servo"  # the composed process' name (its log: logs/servo.log)
NODE_ORDER = ("analysis", "x_drive", "y_drive", "interpolator")


def machine_yaml(m: Machine, cross_coupling=None) -> str:
    """The machine as a ROS 2 parameter file (the preset form)."""
    body = {"machine": {"name": m.name, "fmax_mm_min": m.fmax_mm_min}}
    if cross_coupling is not None:
        body["cross_coupling"] = {"kcc": cross_coupling.kcc, "max_correction_m": cross_coupling.max_correction_m}
    for ax in AXES:
        body[ax] = m.axis(ax).to_dict()
    head = f"# effective machine of this run (from {m.source or 'built-in defaults'})\n"
    return head + yaml.safe_dump({"/**": {"ros__parameters": body}}, sort_keys=False)


@dataclass
class Proc:
    name: str
    popen: subprocess.Popen
    log: Path
    log_file: Any = field(repr=False, default=None)

    def tail(self, n: int = 15) -> str:
        try:
            lines = self.log.read_text(errors="replace").splitlines()
        except OSError:
            return ""
        return "\n".join("    " + ln for ln in lines[-n:])


def node_commands(
    run_dir: Path,
    params_file: Path,
    spec: RunSpec,
    replay_bag: Path | None = None,
    namespace: str = "/",
    analysis_extra=(),
    rt_priority: int = 0,
    servo_process: str = PER_NODE,
) -> dict[str, list[str]]:
    """The processes of a run, in the ROS ``namespace`` of the machine: the
    analysis and, with ``servo_process`` "one", the servo path composed in
    one process (``servo``: the interpolator, or the replay node, and both
    drives; :mod:`cnc_bringup.servo`), with "per-node" one process per node.
    The interpolator reads the run spec from ``run_dir/run_info.json``. Every
    node gets the run's queue depth (:func:`cnc_ros.contract.queue_depth`);
    the servo path its real-time priority (wall-clock modes; 0: off)."""
    ra = [
        "--ros-args",
        "--params-file",
        str(params_file),
        "-p",
        f"{c.PARAM_RUN_ID}:={spec.run_id}",
        "-r",
        f"__ns:={namespace}",
    ]
    it = spec.interpolator
    depth = c.queue_depth(spec.mode, spec.window, it.ts_ns, it.n_samples)
    window = ["-p", f"window:={spec.window}", "-p", f"{c.PARAM_DEPTH}:={depth}"]
    servo = ["-p", f"{c.PARAM_RT_PRIORITY}:={rt_priority if spec.mode != LOCKSTEP else 0}"]
    per_node = {
        ANALYSIS.name: ["-p", f"out_dir:={run_dir}", *window, *analysis_extra],
        REPLAY.name: ["-p", f"replay_bag:={replay_bag}", "-p", f"timing_mode:={spec.mode}", *window, *servo],
        INTERPOLATOR.name: ["-p", f"run_spec:={run_dir / 'run_info.json'}", "-p", f"{c.PARAM_DEPTH}:={depth}", *servo],
    }
    cmds = {}
    groups = []  # servo_process "one": the servo path's nodes, each with its own arguments
    for n in graph_nodes(replay=replay_bag is not None):
        own = [a for k, v in n.params.items() for a in ("-p", f"{k}:={v}")]
        args = [*ra, "-r", f"__node:={n.name}", *own, *per_node.get(n.name, [*window, *servo])]
        if servo_process == ONE and n is not ANALYSIS:
            groups += ["--node", n.name, *args]
            continue
        key = INTERPOLATOR.name if n is REPLAY else n.name  # the runner's name for the program's source
        cmds[key] = [sys.executable, "-m", n.module, *args]
    if groups:
        cmds[SERVO] = [sys.executable, "-m", "cnc_bringup.servo", *groups]
    return cmds


def _process(name: str) -> str:
    """A process of the run as the user knows it: ``node x_drive``, or the
    composed one with the nodes it holds."""
    if name == SERVO:
        return f"the servo process ({INTERPOLATOR.name}, {', '.join(d.name for d in DRIVES)})"
    return f"node {name}"


def servo_process_of(args) -> str:
    """``--servo-process``: "one" (the default) or "per-node"."""
    return getattr(args, "servo_process", ONE)


def add_servo_process_argument(ap) -> None:
    """``--servo-process one|per-node`` (cnc-sim, cnc-replay)."""
    ap.add_argument(
        "--servo-process",
        choices=(ONE, PER_NODE),
        default=ONE,
        help="one (default): the servo path (the interpolator and both drives) as three nodes in one process, "
        "each sample computed, published and stepped by both drives in one thread, as LinuxCNC's servo thread "
        "and ros2_control's controller manager run it; per-node: a process per node, the setpoint crossing the "
        "middleware to each drive (the drives may then run on another host). Same nodes, topics, parameters and "
        "samples either way",
    )


def stop_all(procs: list[Proc], grace_s: float = 5.0) -> None:
    """SIGINT to each process group, then SIGKILL what is left after ``grace_s``."""
    for p in procs:
        if p.popen.poll() is None:
            try:
                os.killpg(p.popen.pid, signal.SIGINT)
                os.killpg(p.popen.pid, signal.SIGCONT)  # a stopped node (SIGSTOP) must see it too
            except ProcessLookupError:
                pass
    deadline = time.monotonic() + grace_s
    for p in procs:
        left = max(0.0, deadline - time.monotonic())
        try:
            p.popen.wait(timeout=left)
        except subprocess.TimeoutExpired:
            try:
                os.killpg(p.popen.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            p.popen.wait()
    # (no sweep of the groups after this: once a leader is reaped its group id
    # may be reused; the nodes start no processes of their own)
    for p in procs:
        if p.log_file:
            p.log_file.close()


class Progress:
    """Samples acknowledged by the analysis, as a bar on a terminal."""

    def __init__(self, total: int, enabled: bool, run_id: str = "", namespace: str = "/"):
        self.total = total
        self.run_id = run_id
        self.bar = None
        self.ctx = self.node = self.executor = None
        if not enabled:
            return
        try:
            # rclpy only for the bar: the runner itself starts processes and imports no rclpy
            import rclpy
            from rclpy.context import Context  # lazy: rclpy loads only when this is used
            from rclpy.executors import SingleThreadedExecutor  # lazy: rclpy loads only when this is used
            from std_msgs.msg import UInt64  # lazy: the ROS messages loads only when this is used

            self.ctx = Context()
            rclpy.init(context=self.ctx)
            self.node = rclpy.create_node(
                "cnc_sim_progress",
                context=self.ctx,
                enable_rosout=False,
                start_parameter_services=False,
                namespace=namespace,
            )
            self.done = 0
            self.node.create_subscription(UInt64, c.TOPIC_ANALYSIS_ACK, self._on_ack, c.ack_qos())
            self.executor = SingleThreadedExecutor(context=self.ctx)
            self.executor.add_node(self.node)
            self.bar = progress(total=total, unit="sample", desc="cnc-sim", enabled=True)
        except Exception:  # noqa: BLE001 - a progress bar must never fail a run
            self.close()

    def _on_ack(self, msg):
        k = c.ack_sample(msg.data, self.run_id)
        if k is None:
            return  # another run's
        k += 1
        if self.bar is not None and k > self.done:
            self.bar.update(k - self.done)
            self.done = k

    def poll(self, timeout_s: float) -> None:
        if self.executor is None:
            time.sleep(timeout_s)
        else:
            self.executor.spin_once(timeout_sec=timeout_s)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None
        if self.executor is not None:
            self.executor.shutdown()
            self.executor = None
        if self.node is not None:
            self.node.destroy_node()
            self.node = None
        if self.ctx is not None:
            import rclpy  # as above: only for the bar

            rclpy.try_shutdown(context=self.ctx)
            self.ctx = None


def parse_args(argv=None):
    ap = ArgumentParser(prog="cnc-sim", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    add_input_limit_argument(ap)
    add_run_arguments(ap)
    ap.add_argument("--mode", choices=GRAPH_MODES, default=LOCKSTEP, help="timing mode (default lockstep)")
    ap.add_argument(
        "--window", type=int, default=c.DEFAULT_WINDOW, help=f"lockstep window [samples] (default {c.DEFAULT_WINDOW})"
    )
    ap.add_argument(
        "--max-late-fraction",
        type=float,
        default=DEFAULT_MAX_LATE_FRACTION * 100,
        metavar="PERCENT",
        help="realtime: fail the run (exit code 4) when more than this percentage of the samples were "
        "published more than one Ts after they fell due "
        f"(default {DEFAULT_MAX_LATE_FRACTION * 100:g} %%)",
    )
    add_rt_argument(ap)
    ap.add_argument("--out", type=Path, default=None, help="output directory (must not exist)")
    ap.add_argument("--domain-id", type=int, default=None, help="ROS_DOMAIN_ID (default: a random one per run)")
    ap.add_argument(
        "--namespace",
        default="/",
        metavar="NAME",
        help="ROS namespace of the whole machine (its topics become /NAME/cnc/...); several machines "
        "in their own namespaces share one domain (--domain-id)",
    )
    ap.add_argument(
        "--timeout", type=float, default=None, help="give up after this many seconds (default 120 + 20 x machine time)"
    )
    ap.add_argument("--no-plots", action="store_true", help="do not write plots and the HTML report")
    ap.add_argument(
        "--progress", choices=("auto", "on", "off"), default="auto", help="progress bar (auto: on a terminal)"
    )
    add_live_arguments(ap)
    add_servo_process_argument(ap)
    return ap.parse_args(argv)


def add_rt_argument(ap) -> None:
    """``--rt-priority N|on|off`` (cnc-sim, cnc-replay)."""
    ap.add_argument(
        "--rt-priority",
        default="on",
        metavar="N|on|off",
        help="wall-clock timing (realtime, original): run the servo path (the interpolator's publisher and "
        f"the two drives) at SCHED_FIFO priority N (1..99; on = {rt.DEFAULT_PRIORITY}) with memory locked, "
        "as LinuxCNC's servo thread; off: normal scheduling. Where the system does not allow it (not root, "
        "no RLIMIT_RTPRIO) the run says so and goes on without it (default on)",
    )


def rt_priority_of(args) -> int:
    """The ``--rt-priority`` as a number (0: off); ValueError names the option."""
    return rt.parse_priority(getattr(args, "rt_priority", "off"))


def prepare(args):
    """Everything that can be checked before a process starts: the options
    (in the user's units), the machine, the run spec (made here, once) and
    the cross-coupling."""
    check_run_options(args)
    rt_priority_of(args)  # a bad --rt-priority before anything is built
    machine = machine_from_args(args)
    check_window(args.window)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        spec = run_spec_from_args(args, machine.blu_m, machine, mode=args.mode, window=args.window)
        spec.interpolator  # noqa: B018  (built now: G-code warnings and errors before any process starts)
    print_warnings(caught, "cnc-sim")
    if not 0.0 <= getattr(args, "max_late_fraction", 0.0) <= 100.0:
        raise ValueError(f"--max-late-fraction must be within 0..100 [%], got {args.max_late_fraction:g}")
    cc = cross_coupling_from_args(args, machine)
    check_stable(machine, spec.interpolator.ts_ns, cc)
    return machine, spec, cc


@guard_stdout("cnc-sim")
def main(argv=None) -> int:
    args = parse_args(argv)
    try:
        return _main(args)
    except KeyboardInterrupt:  # before the nodes start (the run's own handler takes over then)
        print("\ncnc-sim: interrupted before the run started", file=sys.stderr)
        return exits.INTERRUPTED


def _main(args) -> int:
    try:
        if args.out is not None:
            check_out_dir(args.out)  # before any work
        machine, spec, cc = prepare(args)
    except ValueError as exc:
        print(f"cnc-sim: error: {exc}", file=sys.stderr)
        return exits.USAGE
    return execute(args, machine, spec, cc)


def check_stable(machine: Machine, ts_ns: int, cc, prog: str = "cnc-sim") -> None:
    """Refuse (ValueError) unstable loops, print a warning for badly damped ones."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_machine(machine, ts_ns)
    for w in caught:
        print(f"{prog}: warning: {w.message}", file=sys.stderr)
    if cc is not None:
        check_cross_coupling(machine, ts_ns, cc)


def check_domain_id(domain_id) -> None:
    """``--domain-id``: None (pick a free one) or a ROS domain id 0..232."""
    if domain_id is not None and not 0 <= domain_id <= 232:
        raise ValueError(f"--domain-id must be within 0..232, got {domain_id}")


def execute(args, machine: Machine, spec: RunSpec, cc, replay_bag: Path | None = None, prog: str = "cnc-sim") -> int:
    """Start the graph for a prepared run, wait for its end, stop it, report."""
    try:
        check_domain_id(args.domain_id)
        try:
            namespace = c.valid_namespace(getattr(args, "namespace", "/"))
        except ValueError as exc:
            raise ValueError(f"--namespace: {exc}") from None
        live_port = check_live_arguments(args)
        rt_priority = rt_priority_of(args)
        stamp = _dt.datetime.now().strftime("%Y%m%d-%H%M%S")
        run_dir = args.out or Path("runs") / f"{stamp}-{machine.name}"
        run_dir = make_new_dir(run_dir).resolve()
    except ValueError as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return exits.USAGE
    (run_dir / "logs").mkdir()
    params_file = run_dir / "machine.yaml"
    write_atomic(params_file, machine_yaml(machine, cc), "machine file")
    spec = spec.replace(run_id=c.new_run_id())  # every message of this run carries it
    write_atomic(run_dir / "run_info.json", spec.to_json(indent=2), "run spec")
    it = spec.interpolator

    env = dict(os.environ)
    if args.domain_id is not None:
        env["ROS_DOMAIN_ID"] = str(args.domain_id)
    else:
        env["ROS_DOMAIN_ID"] = str(free_domain(rng=random.Random(os.getpid() ^ time.time_ns())))
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env["PYTHONUNBUFFERED"] = "1"
    env[PARENT_ENV] = str(os.getpid())  # each node ends when this runner dies (even by kill -9)
    machine_s = it.n_samples * it.ts_s
    timeout = args.timeout if args.timeout is not None else 120.0 + 20.0 * machine_s
    what = f"replay of {replay_bag}" if replay_bag else spec.program.name
    print(
        f"{prog}: {what} on {machine.name}, {it.n_samples} samples "
        f"({machine_s:.3f} s of machine time, Ts = {it.ts_ns / 1e3:.3f} us), {spec.mode}, "
        f"ROS_DOMAIN_ID={env['ROS_DOMAIN_ID']}, output {run_dir}",
        flush=True,
    )
    servo_process = servo_process_of(args)
    if spec.mode != LOCKSTEP:
        refused = rt.probe(rt_priority)
        who = (
            "the servo path (the interpolator and both drives in one thread of one process)"
            if servo_process == ONE
            else "the interpolator's publisher and the drives"
        )
        if not refused:
            print(f"{prog}: real-time scheduling: {who} at SCHED_FIFO {rt_priority}, memory locked", flush=True)
        elif not rt_priority:
            print(f"{prog}: real-time scheduling: {refused}: every node at normal priority", flush=True)
        else:
            print(f"{prog}: real-time scheduling: {refused}; the run goes on at normal priority", flush=True)
    if live_port is not None:
        print(
            f"{prog}: live view on ws://{LIVE_HOST}:{live_port} (in Foxglove: Open connection > Foxglove "
            f"WebSocket; layout share/cnc_bringup/foxglove/cnc.json)",
            flush=True,
        )

    procs: list[Proc] = []
    interrupted = False

    def on_sigint(signum, frame):
        nonlocal interrupted
        interrupted = signum

    old = signal.signal(signal.SIGINT, on_sigint)
    old_term = signal.signal(signal.SIGTERM, on_sigint)
    os.environ["ROS_DOMAIN_ID"] = env["ROS_DOMAIN_ID"]
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    show = progress_enabled(None if args.progress == "auto" else args.progress == "on")
    bar = Progress(it.n_samples, show, spec.run_id, namespace)
    code = 0
    t0 = time.monotonic()
    try:
        for name, cmd in node_commands(
            run_dir,
            params_file,
            spec,
            replay_bag,
            namespace,
            live_node_parameters(args, live_port),
            rt_priority,
            servo_process,
        ).items():
            log = run_dir / "logs" / f"{name}.log"
            fh = open(log, "w")
            popen = subprocess.Popen(
                cmd, stdout=fh, stderr=subprocess.STDOUT, env=env, start_new_session=True, stdin=subprocess.DEVNULL
            )
            procs.append(Proc(name, popen, log, fh))
        by_name = {p.name: p for p in procs}
        failed = None
        watch = StopWatch(limit_s=STALL_TIMEOUT_S)
        while True:
            if interrupted:
                break
            rc = by_name["analysis"].popen.poll()
            if rc is not None:
                break
            failed = next((p for p in procs if p.popen.poll() not in (None, 0)), None)
            if failed is not None:
                break
            stopped = watch.stopped_too_long(procs)
            if stopped is not None:
                print(
                    f"{prog}: error: {_process(stopped.name)} has been stopped (SIGSTOP, state T) for more than "
                    f"{watch.limit_s:g} s; ending the run",
                    file=sys.stderr,
                )
                code = 1
                break
            if time.monotonic() - t0 > timeout:
                running = ", ".join(p.name for p in procs if p.popen.poll() is None)
                print(
                    f"{prog}: error: the run did not finish within {timeout:.0f} s (still running: {running}; "
                    f"see {run_dir / 'logs'}); stopping it",
                    file=sys.stderr,
                )
                code = 1
                break
            bar.poll(0.1)
        if interrupted:
            print(f"\n{prog}: interrupted; stopping every node", file=sys.stderr)
            stop_all(procs, grace_s=10.0)
            _report_partial(run_dir)
            return 128 + int(interrupted)  # 130 after Ctrl-C, 143 after SIGTERM
        if failed is not None:
            if failed.popen.returncode == exits.ENDED_EARLY:  # the analysis ended the run: its code says why
                _wait_for(by_name["analysis"].popen, 5.0)
            stop_all(procs)
            if by_name["analysis"].popen.returncode == exits.WRITE_FAILED:
                print(f"{prog}: error: {_write_failed(run_dir)}", file=sys.stderr)
                return 1
            print(
                f"{prog}: error: {_process(failed.name)} failed (exit code {failed.popen.returncode}); "
                f"last lines of {failed.log}:\n{failed.tail()}",
                file=sys.stderr,
            )
            return 1
        if code:
            stop_all(procs)
            return code
        rc = by_name["analysis"].popen.returncode
        # the others leave by themselves once they see the summary
        deadline = time.monotonic() + 5.0
        while time.monotonic() < deadline and any(p.popen.poll() is None for p in procs):
            time.sleep(0.05)
        stop_all(procs)
        bad = [p for p in procs if p.name != "analysis" and p.popen.returncode not in (0, -signal.SIGINT, 130)]
        wall = time.monotonic() - t0
    finally:
        bar.close()
        signal.signal(signal.SIGINT, old)
        signal.signal(signal.SIGTERM, old_term)
        if procs and any(p.popen.poll() is None for p in procs):
            stop_all(procs)
    summary_path = run_dir / "summary.json"
    stalled = _stalled(summary_path) if rc == exits.STALLED else None
    if stalled and not stalled.timeout_s:  # a node that was stopped and said so (the interpolator)
        print(
            f"{prog}: error: node {stalled.node} was stopped after sample {stalled.stalled_at_sample - 1}; the run "
            f"was ended (summary of the complete samples in {summary_path}, see {run_dir / 'logs'})",
            file=sys.stderr,
        )
        return 1
    if stalled:
        print(
            f"{prog}: error: node {stalled.node} stalled: nothing past sample {stalled.stalled_at_sample} "
            f"from it for {stalled.timeout_s:g} s while the others were at {stalled.others_at_sample}; "
            f"the run was ended (summary of the complete samples in {summary_path}, see {run_dir / 'logs'})",
            file=sys.stderr,
        )
        return 1
    if rc == exits.WRITE_FAILED:
        print(f"{prog}: error: {_write_failed(run_dir)}", file=sys.stderr)
        return 1
    if rc != 0 or not summary_path.exists():
        a = by_name["analysis"]
        print(
            f"{prog}: error: node analysis failed (exit code {rc}); last lines of {a.log}:\n{a.tail()}", file=sys.stderr
        )
        return 1
    summary = RunSummary.from_dict(json.loads(summary_path.read_text()))
    print()
    print(format_summary(summary))
    end = (summary.graph.program_end if summary.graph is not None else None) or {}
    stream = end.get("wall_s")
    if stream:
        print(
            f"\n{it.n_samples} samples, {machine_s:.3f} s of machine time streamed in {stream:.2f} s "
            f"(real-time factor {machine_s / stream:.2f}); {wall:.2f} s with start-up and shut-down"
        )
    else:
        print(f"\n{it.n_samples} samples, {machine_s:.3f} s of machine time in {wall:.2f} s of wall time")
    if not args.no_plots:
        try:
            _artifacts(run_dir, summary)
        except KeyboardInterrupt:
            print(
                f"\n{prog}: interrupted while writing the plots and report; the bag and summary.json are complete "
                f"(cnc-analyze {run_dir} --out NEW_DIR writes them again)",
                file=sys.stderr,
            )
            return exits.INTERRUPTED
    print(f"output: {run_dir}")
    if bad:
        for p in bad:
            print(
                f"{prog}: warning: {_process(p.name)} exited with code {p.popen.returncode}:\n{p.tail()}",
                file=sys.stderr,
            )
    if spec.mode == REALTIME and getattr(args, "max_late_fraction", None) is not None:
        lat = summary.graph.latency if summary.graph is not None else None
        why = realtime_verdict(None if lat is None else lat.to_dict(), args.max_late_fraction / 100.0)
        if why is not None:
            print(f"{prog}: error: realtime run not kept: {why} (--max-late-fraction)", file=sys.stderr)
            return exits.NOT_KEPT
    return 0


STALL_TIMEOUT_S = 5.0  # the analysis' stall_timeout_s, and how long a node may stay stopped (SIGSTOP)


def _stalled(summary_path: Path) -> StallReport | None:
    try:
        s = RunSummary.from_dict(json.loads(summary_path.read_text()))
    except (OSError, ValueError):
        return None
    return s.graph.stalled if s.graph is not None else None


class StopWatch:
    """Nodes stopped (SIGSTOP: state T in /proc/<pid>/stat) for longer than ``limit_s``."""

    def __init__(self, limit_s: float):
        self.limit_s = limit_s
        self.since: dict[int, float] = {}

    def stopped_too_long(self, procs) -> Proc | None:
        now = time.monotonic()
        for p in procs:
            try:
                with open(f"/proc/{p.popen.pid}/stat") as f:
                    state = f.read().rsplit(")", 1)[1].split()[0]
            except (OSError, IndexError):
                state = "?"
            if state in ("T", "t"):
                t = self.since.setdefault(p.popen.pid, now)
                if now - t > self.limit_s:
                    return p
            else:
                self.since.pop(p.popen.pid, None)
        return None


def _artifacts(run_dir: Path, summary: RunSummary) -> None:
    try:
        from cnc_analysis.presentation.report import write_run_artifacts  # matplotlib only when plots are drawn
    except ImportError:
        return
    result, _ = result_from_bag(run_dir / "bag")
    paths = write_run_artifacts(result, summary, run_dir)
    rep = paths.get("report") if isinstance(paths, dict) else None
    if rep:
        print(f"report: {rep}")


def _wait_for(popen, timeout_s: float) -> None:
    """Until ``popen`` has exited, at most ``timeout_s``."""
    try:
        popen.wait(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        pass


def _write_failed(run_dir: Path) -> str:
    """The one line for a run the analysis could not record (exit code
    WRITE_FAILED: a full disk; its own line may not have reached its log, on the
    same disk): what is free, what the bag kept (cut back to its last checkpoint
    by the recorder, cnc_analysis.io.bags.BagWriteError) and whether summary.json
    is there."""
    try:
        st = os.statvfs(run_dir)
        free = f"{st.f_bavail * st.f_frsize // 1024:,} kB free now"
    except OSError:
        free = "its free space unknown"
    bag = run_dir / "bag"
    try:
        kept = f"the bag {bag} keeps {read_bag(bag).samples.complete_prefix():,} complete samples"
    except (ValueError, OSError):
        kept = f"the bag {bag} holds no complete sample"
    summary = "summary.json is complete" if (run_dir / "summary.json").exists() else "summary.json was not written"
    return (
        f"the analysis could not write into {run_dir} (a full disk or a write error, {free}; its own line is in "
        f"logs/analysis.log if it fitted) and ended the run; {kept} (cnc-analyze {bag} --out NEW_DIR reads it), "
        f"{summary}"
    )


def _report_partial(run_dir: Path) -> None:
    bag = run_dir / "bag"
    if bag.is_dir():
        try:
            b = read_bag(bag)
            n = b.samples.complete_prefix()
            print(f"cnc-sim: the bag {bag} holds {n} complete samples of {b.samples.n}", file=sys.stderr)
        except ValueError as exc:
            print(f"cnc-sim: the bag {bag} holds no complete sample yet ({exc})", file=sys.stderr)
    else:
        print(f"cnc-sim: no bag was written to {bag} (stopped before the recording started)", file=sys.stderr)


@guard_stdout("cnc-replay")
def replay_main(argv=None) -> int:
    """``cnc-replay``: the setpoints of a recorded bag into drives with other
    parameters; a new bag, summary and report, as cnc-sim writes them."""
    ap = ArgumentParser(prog="cnc-replay", description=replay_main.__doc__)
    add_input_limit_argument(ap)
    ap.add_argument("bag", type=Path, help="a bag directory (or a run directory holding bag/) recorded by this project")
    ap.add_argument(
        "--machine", default=None, help="machine preset or parameter file (default: the recorded drives' parameters)"
    )
    ap.add_argument("--kpy-ratio", type=float, default=None, help="set Kpy = ratio * Kpx")
    ap.add_argument("--kcc", type=float, default=None, help="cross-coupling gain (default: as recorded)")
    ap.add_argument(
        "--timing",
        choices=REPLAY_MODES,
        default=LOCKSTEP,
        help="lockstep (default), realtime (k Ts) or original (as recorded)",
    )
    ap.add_argument("--window", type=int, default=c.DEFAULT_WINDOW, help="lockstep window [samples]")
    add_rt_argument(ap)
    ap.add_argument("--out", type=Path, default=None, help="output directory (must not exist)")
    ap.add_argument("--domain-id", type=int, default=None)
    ap.add_argument("--timeout", type=float, default=None)
    ap.add_argument("--no-plots", action="store_true")
    ap.add_argument("--progress", choices=("auto", "on", "off"), default="auto")
    add_live_arguments(ap)
    add_servo_process_argument(ap)
    args = ap.parse_args(argv)
    try:
        check_run_options(args)  # --kpy-ratio, --kcc, --timeout, --window in the units typed, before any work
        if args.out is not None:
            check_out_dir(args.out)  # before any work
        bag_path = args.bag / "bag" if (args.bag / "bag" / "metadata.yaml").is_file() else args.bag
        bag = read_bag(bag_path)
        check_replayable(bag, bag_path)  # before a graph starts
        machine = load_machine(args.machine) if args.machine else bag.machine
        machine = with_kpy_ratio(machine, args.kpy_ratio)
        if args.kcc is not None:
            cc = CrossCouplingParams(kcc=args.kcc, delay_samples=1) if args.kcc else None
        else:
            rec = bag.cross_coupling or {}
            cc = (
                CrossCouplingParams(kcc=rec["kcc"], delay_samples=1, max_correction_m=rec["max_correction_m"])
                if rec.get("kcc")
                else None
            )
        check_window(args.window)
        check_number("--timeout", args.timeout, "s", 0.0, False)
        spec = bag.spec.replace(mode=args.timing, window=args.window, replayed_from=str(bag_path.resolve()))
        check_stable(machine, spec.interpolator.ts_ns, cc, "cnc-replay")
    except ValueError as exc:
        print(f"cnc-replay: error: {exc}", file=sys.stderr)
        return exits.USAGE
    return execute(args, machine, spec, cc, replay_bag=bag_path.resolve(), prog="cnc-replay")


if __name__ == "__main__":  # python -m cnc_bringup.runner (the installed commands go through entry.py)
    from cnc_bringup.signals import take_stop_signals

    take_stop_signals()
    sys.exit(main())
