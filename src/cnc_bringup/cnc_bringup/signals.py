"""Signal dispositions of the commands that start a graph (``cnc-sim``,
``cnc-replay``): imports nothing heavy, so the entry points take it first."""

import signal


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
