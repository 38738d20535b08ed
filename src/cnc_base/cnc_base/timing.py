"""How a run's samples are paced: the timing modes and the lockstep window.

The one home of these names; the run spec (:mod:`cnc_interp.runspec`), the
nodes, the command lines and the topic contract (:mod:`cnc_ros.contract`,
which re-exports them) all take them from here.

- ``lockstep``: as fast as the graph allows; the interpolator keeps at most
  ``window`` samples ahead of the slowest acknowledgement, so nothing is
  dropped, and publishes ``/clock``.
- ``realtime``: sample k falls due at t0 + k Ts on the wall clock; lateness is
  measured and reported.
- ``original``: a replay at the instants the bag recorded.
- ``batch``: no graph; a batch simulation written as a bag (``cnc-batch --bag``).
"""

from __future__ import annotations

LOCKSTEP = "lockstep"
REALTIME = "realtime"
ORIGINAL = "original"
BATCH = "batch"

GRAPH_MODES = (LOCKSTEP, REALTIME)  # the interpolator node's
REPLAY_MODES = (*GRAPH_MODES, ORIGINAL)  # cnc-replay's and the replay node's
MODES = (*REPLAY_MODES, BATCH)  # every run spec's

DEFAULT_WINDOW = 256  # samples; measured: 64 leaves the graph latency-bound at the paper's Ts


def check_mode(mode: str, allowed=MODES, what: str = "timing mode") -> str:
    """``mode`` if it is one of ``allowed``, else a ValueError naming them."""
    if mode not in allowed:
        raise ValueError(f"{what} must be one of {', '.join(allowed)}, got {mode!r}")
    return mode
