"""The ``servo`` process: the servo path (the interpolator, or the replay
node, and both axis drives) as three ROS nodes in one process.

``ros2 run cnc_bringup servo --node interpolator --ros-args ... --node x_drive --ros-args ... --node y_drive --ros-args ...``

This is how a CNC controller runs its servo loop: LinuxCNC's servo thread
calls motion, the PID loops and the encoder and DAC drivers one after the
other in one thread each period, and ros2_control's controller manager reads
the hardware, updates the controllers and writes the hardware in one loop.
Here each sample k is computed by the interpolator, published on
``/cnc/setpoint``, and handed straight to both drives, which step and publish
``/cnc/<axis>/feedback`` in the same thread (in realtime mode the
interpolator's servo thread, at SCHED_FIFO). The setpoint does not cross the
middleware on its way to the drives, which takes out the receptions that
made the servo path miss the paper's Ts (docs/performance.md): a message that
wakes a process alone costs 120-130 us of CPU.

To the rest of the graph nothing changes: the same three node names
(``ros2 node list``), the same topics, parameters (``ros2 param set
/x_drive ...``), diagnostics and latency reports; the samples equal the batch
simulation's bit for bit, as with one process per node. Each ``--node NAME``
group is that node's own command line (``--ros-args``: its parameter file,
parameters, remappings), read by that node alone
(``use_global_arguments=False``). NAME is ``interpolator`` or ``replay`` (the
source, first) and ``x_drive``, ``y_drive``.

``cnc-sim`` and ``cnc-replay`` start the graph so (``--servo-process one``,
the default); ``per-node`` starts one process per node.
"""

from __future__ import annotations

import sys

from cnc_axis_drive.axis_drive_node import AxisDriveNode, axis_from_argv
from cnc_base import exits
from cnc_bringup.graph import DRIVES, INTERPOLATOR, REPLAY
from cnc_interp.node.interpolator_node import InterpolatorNode
from cnc_ros.main import run_nodes

SOURCES = (INTERPOLATOR.name, REPLAY.name)
DRIVE_NAMES = tuple(d.name for d in DRIVES)


def split_groups(argv: list[str]) -> dict[str, list[str]]:
    """``--node NAME args...`` groups, by NAME, in order (ValueError naming
    what is wrong: an unknown or repeated node, arguments before the first
    ``--node``, a missing source or drive)."""
    groups: dict[str, list[str]] = {}
    current: list[str] | None = None
    it = iter(argv)
    for a in it:
        if a == "--node":
            name = next(it, None)
            if name not in (*SOURCES, *DRIVE_NAMES):
                raise ValueError(f"--node: expected one of {', '.join((*SOURCES, *DRIVE_NAMES))}, got {name!r}")
            if name in groups:
                raise ValueError(f"--node {name} given twice")
            current = groups[name] = []
        elif current is None:
            raise ValueError(f"{a!r}: every argument belongs to a --node group (--node NAME --ros-args ...)")
        else:
            current.append(a)
    sources = [n for n in groups if n in SOURCES]
    if len(sources) != 1:
        raise ValueError(f"exactly one source node expected ({' or '.join(SOURCES)}), got {len(sources)}")
    missing = [n for n in DRIVE_NAMES if n not in groups]
    if missing:
        raise ValueError(f"--node {missing[0]} missing: the servo path composes both drives")
    return groups


def build(groups: dict[str, list[str]]):
    """The three nodes, wired: the source hands each sample to the drives,
    each drive gives the other its encoder (cross-coupling)."""
    source_class: type[InterpolatorNode] = InterpolatorNode
    if REPLAY.name in groups:
        from cnc_analysis.nodes.replay import ReplayNode  # lazy: the bag reader loads only for a replay

        source_class = ReplayNode

    def own(name: str) -> dict:
        return {"cli_args": ["--ros-args", *_ros_args(groups[name])], "use_global_arguments": False}

    source_name = next(n for n in groups if n in SOURCES)
    drives = [AxisDriveNode(axis_from_argv(groups[n]), composed=True, **own(n)) for n in DRIVE_NAMES]
    drives[0].couple_with(drives[1])
    drives[1].couple_with(drives[0])
    source = source_class(**own(source_name))
    source.compose(drives)
    return [source, *drives]


def _ros_args(args: list[str]) -> list[str]:
    """A group's arguments without its own leading ``--ros-args`` (added once)."""
    return [a for a in args if a != "--ros-args"]


def main(args=None) -> int:
    argv = list(sys.argv[1:] if args is None else args)
    try:
        groups = split_groups(argv)
    except ValueError as exc:
        print(f"servo: error: {exc}", file=sys.stderr)
        return exits.USAGE
    return run_nodes(lambda: build(groups), "servo", [sys.argv[0]])


if __name__ == "__main__":
    sys.exit(main())
