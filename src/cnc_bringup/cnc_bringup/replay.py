"""``cnc-replay BAG [options]``: see :func:`cnc_bringup.runner.replay_main`.

:func:`main` runs it with its ``--timing`` known to the bag checks
(:data:`cnc_analysis.io.bags.REPLAY_TIMING`), so a bag that cannot be
replayed in that timing (``original``: stamps that go backwards) is refused
where the bag is read, before any node starts."""

import sys

from cnc_analysis.io.bags import REPLAY_TIMING
from cnc_bringup.runner import replay_main


def timing_option(argv: list[str]) -> str | None:
    """The value of ``--timing`` in ``argv`` as argparse takes it (the last
    one; ``--timing X``, ``--timing=X`` or an unambiguous prefix, ``--timi``
    on: ``--tim`` is also ``--timeout``'s); None when not given."""
    value = None
    it = iter(argv)
    for tok in it:
        if tok == "--":
            break
        name, eq, rest = tok.partition("=")
        if len(name) >= len("--timi") and "--timing".startswith(name):
            value = rest if eq else next(it, None)
    return value


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    token = REPLAY_TIMING.set(timing_option(argv))
    try:
        return replay_main(argv)
    finally:
        REPLAY_TIMING.reset(token)


if __name__ == "__main__":
    sys.exit(main())
