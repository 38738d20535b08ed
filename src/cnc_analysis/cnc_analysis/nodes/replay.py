"""The ``replay`` node: the setpoints of a recorded bag, published as the
interpolator would, into axis drives started with other parameters.

"What would this recorded program have done with Kpy = 1.5 Kpx?": start the
drives with the new parameters and this node in place of the interpolator
(``cnc-replay`` does it all). It republishes the bag's ``/cnc/run_info``
(marked as a replay) and its ``/cnc/setpoint`` samples, sample for sample,
with the interpolator's flow control. Timing modes: ``lockstep`` (default),
``realtime`` (sample k at k Ts) and ``original`` (each sample at the moment
it was recorded, relative to the first).
"""

from __future__ import annotations

import sys
from dataclasses import dataclass

import numpy as np
from rcl_interfaces.msg import ParameterDescriptor

from cnc_analysis.io.bags import SP_VX, SP_VY, SP_X, SP_Y, check_replayable, read_bag
from cnc_base.timing import ORIGINAL, REPLAY_MODES, check_mode
from cnc_interp.node.interpolator_node import InterpolatorNode
from cnc_interp.runspec import RunSpec
from cnc_ros.main import run_node


@dataclass(frozen=True)
class RecordedSetpoints:
    """The interpolator's interface (``sample(k)``) over recorded arrays."""

    ts_ns: int
    pos: np.ndarray
    vel: np.ndarray

    @property
    def n_samples(self) -> int:
        return int(self.pos.shape[0])

    def sample(self, k: int):
        return self.pos[k], self.vel[k]


def recorded_source(bag_path: str, mode: str, window: int) -> tuple[RunSpec, RecordedSetpoints, np.ndarray]:
    """``(run spec, setpoints, due times [s])`` of a recorded bag: the
    recorded spec with this replay's timing mode and window."""
    bag = read_bag(bag_path)
    check_replayable(bag, bag_path, mode)
    s = bag.samples
    spec = bag.spec.replace(mode=mode, window=int(window), replayed_from=str(bag_path))
    src = RecordedSetpoints(
        spec.interpolator.ts_ns,
        np.ascontiguousarray(s.sp[:, [SP_X, SP_Y]]),
        np.ascontiguousarray(s.sp[:, [SP_VX, SP_VY]]),
    )
    due = (bag.setpoint_log_ns - bag.setpoint_log_ns[0]) * 1e-9
    return spec, src, due


class ReplayNode(InterpolatorNode):
    NODE_NAME = "replay"
    MODES = REPLAY_MODES

    def _make_source(self, g):
        self.declare_parameter(
            "replay_bag",
            "",
            ParameterDescriptor(description="the bag directory whose setpoints are replayed", read_only=True),
        )
        path = self.get_parameter("replay_bag").value
        if not path:
            raise ValueError("parameter replay_bag is required (a bag directory recorded by this project)")
        mode, window = g("timing_mode"), int(g("window"))
        check_mode(mode, self.MODES, "parameter timing_mode")
        if window < 1:
            raise ValueError(f"parameter window must be >= 1 [samples], got {window}")
        spec, src, due = recorded_source(path, mode, window)
        if mode == ORIGINAL:
            self.due_times_s = due
        self.get_logger().info(f"replaying {src.n_samples} setpoints of {path}")
        return spec, src


def main(args=None) -> int:
    return run_node(ReplayNode, "replay", args)


if __name__ == "__main__":
    sys.exit(main())
