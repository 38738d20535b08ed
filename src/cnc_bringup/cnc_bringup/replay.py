"""``cnc-replay BAG [options]``: see :func:`cnc_bringup.runner.replay_main`."""

import sys

from cnc_bringup.runner import replay_main as main

if __name__ == "__main__":
    sys.exit(main())
