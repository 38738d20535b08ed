"""The ``cnc-sim`` and ``cnc-replay`` commands as installed: the runner is
imported here, inside a guard, so a Ctrl-C during the first fraction of a
second (while numpy and the project load) ends with one line and exit code
130, not a KeyboardInterrupt traceback. This module imports nothing heavy."""

import sys

from cnc_base import exits
from cnc_bringup.signals import take_stop_signals


def _run(prog: str, func: str) -> int:
    take_stop_signals()
    try:
        if func == "replay":  # cnc_bringup.replay.main: the runner's replay_main, its --timing known to the bag checks
            from cnc_bringup import replay  # lazy: the guard above (a Ctrl-C during the imports ends in one line)

            return replay.main()
        from cnc_bringup import runner  # lazy: the guard above (a Ctrl-C during the imports ends in one line)

        return getattr(runner, func)()
    except KeyboardInterrupt:
        print(f"\n{prog}: interrupted before the run started; nothing was written", file=sys.stderr)
        return exits.INTERRUPTED


def sim() -> int:
    return _run("cnc-sim", "main")


def replay() -> int:
    return _run("cnc-replay", "replay")
