"""The ``cnc-sim`` and ``cnc-replay`` commands as installed.

A Ctrl-C in the first fraction of a second, while numpy and the project load,
ends with one line and exit code 130, never a KeyboardInterrupt traceback:

- from this module's first statement until the runner is imported, a SIGINT
  writes the line and ends the process at once (nothing has been written or
  started yet, so there is nothing to clean up). Only modules that are built
  in or already loaded at start-up are imported before that handler is set;
- then SIGINT is Python's KeyboardInterrupt again, and the runner's own
  handling takes over (its "interrupted before the run started" while it
  reads the program, its clean stop of the graph after).

A SIGINT that lands while CPython itself starts (before this file runs) is
Python's, not ours."""

import _signal  # built in: the handler below is set before any file of the project is read
import os
import sys


def _prog() -> str:
    return os.path.basename(sys.argv[0]) if sys.argv and sys.argv[0] else "cnc-sim"


def _interrupted_while_loading(signum, frame) -> None:
    os.write(2, f"\n{_prog()}: interrupted before the run started; nothing was written\n".encode())
    os._exit(130)  # exits.INTERRUPTED, not imported: this runs before any module of the project may be


_signal.signal(_signal.SIGINT, _interrupted_while_loading)


def _run(prog: str, func: str) -> int:
    # the imports run under the handler above: a KeyboardInterrupt raised inside them
    # is not always one (Python turns it into a RuntimeError when it lands in a class
    # body's __set_name__, as numba's have), so none is raised until they are done
    from cnc_bringup.signals import take_stop_signals  # lazy: under the loading handler above

    if func == "replay":  # cnc_bringup.replay.main: the runner's replay_main, its --timing known to the bag checks
        from cnc_bringup import replay  # lazy: under the loading handler above

        main = replay.main
    else:
        from cnc_bringup import runner  # lazy: under the loading handler above

        main = getattr(runner, func)
    take_stop_signals()
    _signal.signal(_signal.SIGINT, _signal.default_int_handler)  # the runner's own handling from here
    try:
        return main()
    except KeyboardInterrupt:
        print(f"\n{prog}: interrupted before the run started; nothing was written", file=sys.stderr)
        return 130  # exits.INTERRUPTED


def sim() -> int:
    return _run("cnc-sim", "main")


def replay() -> int:
    return _run("cnc-replay", "replay")
