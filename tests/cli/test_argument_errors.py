"""What argparse itself refuses (an unknown option, a value of the wrong type,
a bad choice, a missing argument) is one line naming the option, exit status
2, as every other refusal: no usage block of 15 lines above it
(:class:`cnc_base.cli.ArgumentParser`)."""

import re
import subprocess
import sys
from pathlib import Path

import pytest

from cliutil import MAINS, assert_one_line, main_of, runner

SRC = Path(__file__).resolve().parents[2] / "src"


def test_every_command_is_in_the_table():
    scripts = set()
    for setup in SRC.glob("*/setup.py"):
        scripts |= set(re.findall(r'"(cnc-[a-z]+) = ', setup.read_text()))
    assert scripts == set(MAINS)


#: what each command needs before argparse looks for unknown options (its positional arguments)
NEEDS = {"cnc-replay": ["bag"], "cnc-analyze": ["bag"], "cnc-compare": ["a", "b"],
         "cnc-preset": ["from-grbl", "dump.txt", "--out", "p.yaml"], "cnc-gcode": ["part.dxf"]}


@pytest.mark.parametrize("cmd", list(MAINS))
def test_an_unknown_option_is_one_line(cmd, capsys):
    argv = [*NEEDS.get(cmd, []), "--no-such-option"]
    line = assert_one_line(runner(capsys)(main_of(cmd), *argv), "unrecognized arguments: --no-such-option")
    assert line.startswith(f"{cmd}: error: ") and f"{cmd} --help" in line


@pytest.mark.parametrize("cmd, argv, says", [
    ("cnc-sim", ["--diameter", "abc"], "argument --diameter: invalid float value: 'abc'"),
    ("cnc-sim", ["--servo-process", "two"], "argument --servo-process: invalid choice: 'two'"),
    ("cnc-sim", ["--live", "x1"], "argument --live: port must be a whole number"),
    ("cnc-batch", ["--feed"], "argument --feed: expected one argument"),
    ("cnc-analyze", [], "the following arguments are required"),
    ("cnc-compare", ["a"], "the following arguments are required"),
])
def test_a_bad_value_is_one_line_naming_the_option(cmd, argv, says, capsys):
    assert_one_line(runner(capsys)(main_of(cmd), *argv), says)


def test_the_installed_command_answers_so_too():
    r = subprocess.run([str(Path(sys.executable).parent / "cnc-batch"), "--diameter", "abc"], capture_output=True,
                       text=True, timeout=60)
    assert r.returncode == 2 and r.stderr.strip().splitlines() == [
        "cnc-batch: error: argument --diameter: invalid float value: 'abc' (cnc-batch --help lists the options)"
    ], r.stderr
