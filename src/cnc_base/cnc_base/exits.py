"""Exit statuses: the one table of what every command and node returns.

Commands (``cnc-sim``, ``cnc-batch``, ``cnc-analyze``, ...):

======  ==================  ===================================================
status  name                meaning
======  ==================  ===================================================
0       ``OK``              done; the outputs are complete
1       ``FAILED``          a node failed or stalled; the run dir says which
2       ``USAGE``           bad input (file, line, option named); nothing ran
3       ``INCOMPLETE``      (``cnc-analyze``) the bag lost samples: a corrupt
                            chunk was skipped, or the run it records had gaps;
                            the analysis of the complete prefix is written
4       ``NOT_KEPT``        a realtime run missed ``--max-late-fraction``
5       ``NO_MOTION``       the run completed but its setpoints did not cut the
                            program (nothing moved): its figures mean nothing
130     ``INTERRUPTED``     Ctrl-C before or after the run; what exists is complete
======  ==================  ===================================================

Nodes (``interpolator``, ``axis_drive``, ``analysis``, ``replay``), as
``ros2 run`` returns them:

======  ==================  ===================================================
0       ``OK``              the run completed, or the node was stopped from
                            outside (Ctrl-C, SIGTERM, its runner died):
                            its summary then says "interrupted"
1       ``FAILED``          an exception in a callback (a traceback in its log)
2       ``USAGE``           refused parameters or parameter file
3       ``INCOMPLETE``      the run did not complete: no drives at the start,
                            samples lost (gaps), or no summary
4       ``STALLED``         (analysis) a node stopped sending or was stopped; the
                            run was ended with a summary of the complete samples
4       ``ENDED_EARLY``     (interpolator, drives) the run ended early because
                            another node stalled or was stopped (the summary's
                            ``stalled`` names it)
6       ``WRITE_FAILED``    (analysis) its bag or summary.json could not be
                            written (a full disk); it ended the run, and the
                            bag keeps its last checkpoint
======  ==================  ===================================================
"""

from __future__ import annotations

OK = 0
FAILED = 1
USAGE = 2
INCOMPLETE = 3
STALLED = 4
ENDED_EARLY = 4
NOT_KEPT = 4
NO_MOTION = 5
WRITE_FAILED = 6
INTERRUPTED = 130
