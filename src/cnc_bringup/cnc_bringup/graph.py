"""The node graph of one machine: which nodes run, from which package.

The one list that ``cnc-sim`` / ``cnc-replay`` (:func:`cnc_bringup.runner.node_commands`)
and the launch file (``launch/circle_test.launch.py``) both start from. To add
a node to the graph: its package's ``setup.py`` entry point, and one entry here.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from cnc_interp.program.geometry import AXES


@dataclass(frozen=True)
class GraphNode:
    """One node of the graph.

    ``name`` is the node name (``x_drive``), ``package`` / ``executable`` what
    ``ros2 run`` takes, ``module`` what ``python -m`` runs, ``params`` the
    parameters that make this instance what it is (``axis: x``)."""

    name: str
    package: str
    executable: str
    module: str
    params: dict = field(default_factory=dict)


ANALYSIS = GraphNode("analysis", "cnc_analysis", "analysis", "cnc_analysis.nodes.analysis")
DRIVES = tuple(
    GraphNode(f"{ax}_drive", "cnc_axis_drive", "axis_drive", "cnc_axis_drive.axis_drive_node", {"axis": ax})
    for ax in AXES
)
INTERPOLATOR = GraphNode("interpolator", "cnc_interp", "interpolator", "cnc_interp.node.interpolator_node")
REPLAY = GraphNode("replay", "cnc_analysis", "replay", "cnc_analysis.nodes.replay")


def graph_nodes(replay: bool = False) -> tuple[GraphNode, ...]:
    """The four nodes of a run, in start order (the analysis first, so that it
    records from sample 0); the replay node in the interpolator's place."""
    return (ANALYSIS, *DRIVES, REPLAY if replay else INTERPOLATOR)
