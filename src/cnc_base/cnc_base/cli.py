"""The commands' argument parser: a refused option is one line.

argparse prints its whole usage block before the line that names the bad
option (15 lines for ``cnc-sim``); every command of this project answers bad
input with one line that names it and exit status 2 (:mod:`cnc_base.exits`),
so :class:`ArgumentParser` prints that line alone and points to ``--help``::

    cnc-sim: error: argument --diameter: invalid float value: 'abc' (cnc-sim --help lists the options)
"""

from __future__ import annotations

import argparse
from typing import NoReturn

from cnc_base import exits


class ArgumentParser(argparse.ArgumentParser):
    """:class:`argparse.ArgumentParser` whose refusals are one line and exit
    with :data:`cnc_base.exits.USAGE`; everything else is argparse's."""

    def error(self, message: str) -> NoReturn:
        self.exit(exits.USAGE, f"{self.prog}: error: {message} ({self.prog} --help lists the options)\n")
