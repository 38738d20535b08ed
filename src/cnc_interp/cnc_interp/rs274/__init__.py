"""RS274NGC in LinuxCNC's dialect for a 2-axis XY machine.

:mod:`.lexer` (lines, values, expressions), :mod:`.source` (a file and its
O-word structure), :mod:`.params` (parameter numbers), :mod:`.interp` (the
interpreter and its canonical output), :mod:`.comp` (cutter compensation),
:mod:`.tools` (tool tables). The public entry points are in
:mod:`cnc_interp.rs274.reader`.
"""

from cnc_interp.rs274.errors import GCodeError, GCodeWarning

__all__ = ["GCodeError", "GCodeWarning"]
