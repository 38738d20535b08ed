"""Running a command's main in the test process, and the one-line refusal
every command gives bad input."""

from __future__ import annotations

import importlib
from dataclasses import dataclass

#: the user's commands (console scripts cnc-*) -> the main that takes argv; cnc-sim's and
#: cnc-replay's console scripts (cnc_bringup.entry) call these with sys.argv
MAINS = {
    "cnc-sim": "cnc_bringup.runner:main",
    "cnc-replay": "cnc_bringup.replay:main",
    "cnc-batch": "cnc_analysis.cli.batch:batch_main",
    "cnc-study": "cnc_analysis.cli.study:main",
    "cnc-analyze": "cnc_analysis.cli.offline:analyze_main",
    "cnc-compare": "cnc_analysis.cli.offline:compare_main",
    "cnc-advise": "cnc_analysis.cli.advise:main",
    "cnc-preset": "cnc_analysis.cli.preset:main",
    "cnc-gcode": "cnc_interp.drawing.options:gcode_main",
}


def main_of(cmd: str):
    """The main of command ``cmd`` (a key of :data:`MAINS`)."""
    mod, name = MAINS[cmd].split(":")
    return getattr(importlib.import_module(mod), name)


@dataclass
class Ran:
    returncode: int
    stdout: str
    stderr: str


def runner(capsys):
    """``go(main, *argv)``: a command's main in this process, as a :class:`Ran`
    (argparse's own refusals end in ``SystemExit``, as the process would)."""
    def go(main, *argv):
        try:
            rc = main([str(a) for a in argv])
        except SystemExit as exc:
            rc = exc.code
        out = capsys.readouterr()
        return Ran(rc, out.out, out.err)
    return go


def assert_one_line(r: Ran, *needles, returncode: int = 2) -> str:
    """Exit status 2 (bad input), exactly one line on stderr, no traceback, and
    each of ``needles`` in that line; the line."""
    assert r.returncode == returncode, (r.stdout[-1500:], r.stderr[-1500:])
    err = r.stderr.strip().splitlines()
    assert len(err) == 1 and "Traceback" not in r.stderr, r.stderr
    for n in needles:
        assert n in err[0], err[0]
    return err[0]
