"""The end of a run as the interpolator and the drives see it: the analysis'
summary on ``/cnc/summary``."""

from __future__ import annotations

import json
from typing import TYPE_CHECKING, Any

from cnc_base import exits
from cnc_ros import contract as c


class EndsWithTheRun:
    """Mixin of a node with ``exit_on_end``: the run's summary ends it, with
    exit status 0, or :data:`cnc_base.exits.ENDED_EARLY` when the summary says
    the run was interrupted (its ``stalled`` names the node that stopped).
    Another run's summary is ignored (and counted by the node's ``_ignore``)."""

    # provided by the node (an rclpy Node with this project's run attributes)
    run_id: str
    exit_on_end: bool
    exit_code: int
    done: bool
    if TYPE_CHECKING:  # for the type checker only: the node's own methods, never shadowed at run time

        def _ignore(self, topic: str) -> None: ...

        def get_logger(self) -> Any: ...

    def _on_summary(self, msg) -> None:
        d = json.loads(msg.data)
        if not c.of_run(d.get("graph") or {}, self.run_id):
            return self._ignore(c.TOPIC_SUMMARY)
        if self.exit_on_end:
            if d.get("interrupted"):
                self.exit_code = exits.ENDED_EARLY
                self.get_logger().warning("the run ended early (see its summary); exiting")
            self.done = True
