"""The ``cnc-sim`` and ``cnc-replay`` commands as installed: the runner is
imported here, inside a guard, so a Ctrl-C during the first fraction of a
second (while numpy and the project load) ends with one line and exit code
130, not a KeyboardInterrupt traceback. This module imports nothing heavy."""

import signal
import sys


def take_stop_signals() -> None:
    """Make SIGINT and SIGTERM stop the command even if it was started with
    them ignored.

    A shell without job control (a script, CI, ``cmd &`` from ``sh -c``)
    starts background commands with SIGINT ignored, and ``nohup`` or a
    supervisor may do the same. CPython then installs no KeyboardInterrupt
    handler. The run's own handler (``runner.execute``) comes only after the
    imports and the program's preparation, about 2 s in, so a Ctrl-C or
    ``kill -INT`` before that was lost and the run went on to its end. An
    ignored SIGINT gets Python's default handler back here (KeyboardInterrupt:
    the one-line "interrupted before the run started", exit code 130), and an
    ignored SIGTERM its default action. Nodes started by the runner then
    inherit the default dispositions too (a handled signal is reset at exec,
    an ignored one is not)."""
    if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    if signal.getsignal(signal.SIGTERM) is signal.SIG_IGN:
        signal.signal(signal.SIGTERM, signal.SIG_DFL)


def _run(prog: str, func: str) -> int:
    take_stop_signals()
    try:
        from cnc_bringup import runner

        return getattr(runner, func)()
    except KeyboardInterrupt:
        print(f"\n{prog}: interrupted before the run started; nothing was written", file=sys.stderr)
        return 130


def sim() -> int:
    return _run("cnc-sim", "main")


def replay() -> int:
    return _run("cnc-replay", "replay_main")
