"""G-code reader: RS274NGC as LinuxCNC reads it, to a :class:`Program`.

The dialect is LinuxCNC's (its G-code reference, O-codes, parameters and
expressions), checked against LinuxCNC's own interpreter ``rs274`` (see
``tests/interp/test_rs274_oracle.py`` and ``docs/gcode.md`` for the table of every
code, what LinuxCNC does and what this emulator does). The interpreter is the
package :mod:`cnc_interp.rs274`; this module is its entry point:

- :func:`read_program` / :func:`parse_program`: a file / text to a
  :class:`Program`, ignored items issued as :class:`GCodeWarning`;
- :func:`read_gcode` / :func:`parse_gcode`: the same, returning a
  :class:`ParsedProgram` with the warnings as text (nothing issued);
- :func:`read_text`: a file's text (UTF-8, or Latin-1 for 8-bit comments).

A 2-axis laser cutter differs from LinuxCNC's 9-axis machine model: Z is
ignored with one warning (a helix becomes its XY arc), motion of A/B/C/U/V/W,
arcs in G18/G19 and G33 threading are refused; M3/M4/M5 with S are kept as
laser power on each segment; T/M6, coolant, I/O and other M codes are
ignored with one warning each.

Errors are :class:`GCodeError` with the file, the line and the offending
word: ``part.ngc:12: G2: radius to the end point differs ... (word 'X10.5')``.

Units: the program's numbers are mm (or inch, G20); the :class:`Program`
holds metres and metres per second (``MM``, ``MM_PER_MIN``).
"""

from __future__ import annotations

import gc
import math
import warnings
from dataclasses import dataclass
from pathlib import Path

from cnc_base.checks import positive_number
from cnc_interp.program import textfile
from cnc_interp.program.geometry import Program
from cnc_interp.rs274.errors import GCodeError, GCodeWarning
from cnc_interp.rs274.interp import Interpreter, normalise_name
from cnc_interp.rs274.tools import read_tool_table
from cnc_interp.rs274.varfile import read_parameter_file

#: executed blocks before a program is refused as an endless loop (about
#: 10 minutes of reading at 16,000 blocks/s)
MAX_BLOCKS = 10_000_000
#: segments before a program is refused for its memory (about 1.6 GB)
MAX_SEGMENTS = 5_000_000


@dataclass(frozen=True)
class ParsedProgram:
    """A parsed program with what was ignored on the way.

    ``warnings`` holds one message per kind of ignored item,
    ``"<file>:<first line>: <message>"`` plus the other lines where it occurred.
    ``end_line`` is the line of ``M2``/``M30`` or the closing ``%`` (None if
    the file just ends). ``splines``: per G5/G5.1/G5.2 spline ``(first
    segment, end segment, control points)``, the segments it was cut into;
    ``spirals``: per spiral arc (rs274/spiral.py) ``(first segment, end
    segment, centre [m], ccw, turns)``.
    """

    program: Program
    warnings: tuple[str, ...] = ()
    end_line: int | None = None
    splines: tuple = ()
    spirals: tuple = ()


def parse_gcode(
    text: str,
    name: str = "<string>",
    *,
    rapid_feed_mm_min: float = 10000.0,
    max_feed_mm_min: float | None = None,
    min_feed_mm_min: float = 1.0,
    start_mm: tuple[float, float] = (0.0, 0.0),
    source: str = "",
    defines: dict | None = None,
    tool_table: str | Path | dict | None = None,
    kerf_mm: float | None = None,
    native_units: str = "mm",
    subroutine_path=(),
    block_delete: bool = False,
    max_blocks: int = MAX_BLOCKS,
    max_segments: int = MAX_SEGMENTS,
    parameters: str | Path | dict | None = None,
) -> ParsedProgram:
    """Parse G-code ``text`` into a :class:`ParsedProgram` (no warnings issued).

    Parameters
    ----------
    text : str
        The program.
    name : str
        ``Program.name`` (the file name); also used in messages when
        ``source`` is empty.
    rapid_feed_mm_min : float
        Feed [mm/min] of ``G0`` moves (default 10000, the paper's Fmax).
    max_feed_mm_min : float or None
        The machine's maximum feed [mm/min]: a programmed feed above it is
        clamped to it with one warning, as a controller does (None: no clamp).
    min_feed_mm_min : float
        A cutting move slower than this [mm/min] is refused (default 1).
    start_mm : (float, float)
        Machine position [mm] when the program starts.
    source : str
        ``Program.source`` (the file path), used in messages; its directory is
        searched first for subroutine files ``<name>.ngc``.
    defines : dict
        Named parameters set before the program runs, ``{"_hal[plasmac.cut-feed-rate]": 2000}``
        (names as LinuxCNC keys them: case and spaces do not matter).
    tool_table : path, dict or None
        LinuxCNC tool table (file, or ``{tool: diameter}``) for G41/G42 by tool
        number, in ``native_units``.
    kerf_mm : float or None
        Kerf width [mm] that G41/G42 use when neither a D word nor the tool
        table gives one (compensation by half of it).
    native_units : "mm" or "inch"
        The machine's units, in which LinuxCNC keeps #5161-#5390 (G28/G30
        positions, work offsets) and the tool table. LinuxCNC's standalone
        ``rs274`` uses inch.
    subroutine_path : sequence of paths
        Directories searched for ``<name>.ngc`` after the program's own.
    block_delete : bool
        Skip blocks starting with ``/`` (LinuxCNC's block delete switch on).
    max_blocks : int
        Executed blocks after which the program is refused (an endless loop).
    max_segments : int
        Segments after which the program is refused (its memory).
    parameters : path, dict or None
        LinuxCNC parameter file (``NUMBER VALUE`` lines) or ``{number: value}``:
        the numbered parameters at the start (offsets, G28/G30), native units.

    Returns
    -------
    ParsedProgram
        The program (lines, arcs and dwells in machine coordinates [m, m/s]),
        the warnings (one per kind of ignored item), the line of the program
        end, and the splines and spiral arcs it was cut into.

    Raises
    ------
    GCodeError
        On anything LinuxCNC refuses or this machine cannot do, naming the
        file, the line and the word; also a tool table or parameter file that
        cannot be read, and a program with no motion or with rapid moves only.
    ValueError
        A feed option that is not a positive number [mm/min], a ``kerf_mm``
        below 0 or not finite, or a ``defines`` value that is not a finite
        number.
    """
    src = source or name
    rapid = positive_number("rapid_feed_mm_min", rapid_feed_mm_min, unit="mm/min")
    fmax = None if max_feed_mm_min is None else positive_number("max_feed_mm_min", max_feed_mm_min, unit="mm/min")
    fmin = positive_number("min_feed_mm_min", min_feed_mm_min, unit="mm/min")
    if kerf_mm is not None and not (math.isfinite(kerf_mm) and kerf_mm >= 0):
        raise ValueError(f"kerf_mm must be a finite number >= 0, got {kerf_mm!r}")
    table = read_tool_table(tool_table) if isinstance(tool_table, (str, Path)) else dict(tool_table or {})

    params = read_parameter_file(parameters) if isinstance(parameters, (str, Path)) else dict(parameters or {})
    defs = {}
    for k, v in (defines or {}).items():
        fv = float(v)
        if not math.isfinite(fv):
            raise ValueError(f"--define {k}: the value must be a finite number, got {v!r}")
        defs[normalise_name(k)] = fv
    it = Interpreter(
        src,
        rapid_feed_mm_min=rapid,
        max_feed_mm_min=fmax,
        min_feed_mm_min=fmin,
        start_mm=start_mm,
        native_units=native_units,
        tool_table=table,
        kerf_mm=kerf_mm,
        defines=defs,
        subroutine_path=subroutine_path,
        block_delete=block_delete,
        max_blocks=max_blocks,
        max_segments=max_segments,
        parameters=params,
        program_dir=Path(source).parent if source else None,
    )
    # the blocks and segments are many small long-lived objects without
    # cycles: the cyclic garbage collector would rescan them again and again
    # (time growing faster than the program); it is off while reading
    was_enabled = gc.isenabled()
    gc.disable()
    try:
        main = it.load(src, text)
        it.run(main)
    finally:
        if was_enabled:
            gc.enable()
    end_line = None
    if it.ended is not None and it.ended[0] is main:
        end_line = it.ended[1] + 1
        _after_end(it, main, it.ended[1] + 1)
    elif main.percent_end is not None:
        end_line = main.percent_end + 1
        _after_end(it, main, main.percent_end + 1)
    elif it.ended is None:
        it.warn(
            "the program ends without M2/M30 or a closing '%' (LinuxCNC refuses this; read to the end here)",
            line_no=len(main.blocks),
            path=src,
        )
    segs = it.segments
    if not segs:
        raise GCodeError(src, 0, "program has no motion (no G0/G1/G2/G3 move that goes anywhere in XY)")
    if all(getattr(s, "rapid", False) for s in segs):
        what = " (canned cycles position in XY by rapids only)" if it.cycle_used else ""
        raise GCodeError(src, 0, f"program has only rapid G0 moves{what}, no cutting move (G1/G2/G3): nothing to cut")
    prog = Program(tuple(segs), name=name, source=source, dwells=tuple(it.dwells))
    return ParsedProgram(prog, it.warning_texts(), end_line, tuple(it.splines), tuple(it.spirals))


def _after_end(it, main, k0):
    after = [k + 1 for k in range(k0, len(main.blocks)) if main.blocks[k] is not None]
    if after:
        it.warn(
            f"{len(after)} line{'s' if len(after) > 1 else ''} after the program end (line {k0}) ignored",
            line_no=after[0],
            path=main.path,
        )


def _emit(parsed: ParsedProgram) -> Program:
    for w in parsed.warnings:
        warnings.warn(w, GCodeWarning, stacklevel=3)
    return parsed.program


def parse_program(text: str, name: str = "<string>", **options) -> Program:
    """Parse G-code in LinuxCNC's dialect to the program's path.

    Parameters
    ----------
    text : str
        The program, as a file holds it.
    name : str
        The program's name in messages (``file:line: ...``) and reports.
    **options
        As :func:`parse_gcode`: ``tool_table``, ``defines``,
        ``subroutine_path``, ``max_feed_mm_min``, ``kerf_mm``, ...

    Returns
    -------
    Program
        Lines, arcs and dwells in machine coordinates [m, m/s].

    Raises
    ------
    GCodeError
        One line naming the file, line and word LinuxCNC would refuse, or
        that a 2-axis laser cutter cannot run.
    ValueError
        An option out of range, as :func:`parse_gcode`.

    Notes
    -----
    What is read and ignored (Z, tool changes, coolant) is issued as
    :class:`GCodeWarning`, one per kind, with its line.
    """
    return _emit(parse_gcode(text, name, **options))


def read_text(path: str | Path) -> str:
    """A G-code file's text: UTF-8, or Latin-1 for comments in an 8-bit code page."""
    return textfile.read_text(path, what="G-code file", error=GCodeError)


def read_gcode(path: str | Path, **options) -> ParsedProgram:
    """Read a G-code file to a :class:`ParsedProgram` (``Program.source`` is
    the path, ``Program.name`` the file name); no warnings are issued.

    Parameters
    ----------
    path : str or Path
        The file; UTF-8, or Latin-1 for comments in an 8-bit code page.
    **options
        As :func:`parse_gcode` (all but ``source``, which is the path).

    Returns
    -------
    ParsedProgram
        As :func:`parse_gcode`.

    Raises
    ------
    GCodeError
        The file cannot be read, or a block is refused (file, line, word).
    ValueError
        An option out of range, as :func:`parse_gcode`.
    """
    return parse_gcode(read_text(path), Path(path).name, source=str(path), **options)


def read_program(path: str | Path, **options) -> Program:
    """Read a G-code file to a :class:`Program` (:func:`parse_program` of its
    text; ``Program.source`` is the path, ``Program.name`` the file name).

    Parameters
    ----------
    path : str or Path
        The file; UTF-8, or Latin-1 for comments in an 8-bit code page.
    **options
        As :func:`parse_gcode` (all but ``source``, which is the path).

    Returns
    -------
    Program
        Lines, arcs and dwells in machine coordinates [m, m/s]; what was read
        and ignored is issued as :class:`GCodeWarning`.

    Raises
    ------
    GCodeError
        The file cannot be read, or a block is refused (file, line, word).
    ValueError
        An option out of range, as :func:`parse_gcode`.
    """
    return _emit(read_gcode(path, **options))


def parse_defines(items) -> dict:
    """``["NAME=VALUE", ...]`` (the ``--define`` options) to a dict; a bad
    item raises ValueError naming it."""
    out = {}
    for item in items or ():
        name, sep, value = str(item).partition("=")
        if not sep or not name.strip():
            raise ValueError(
                f"--define {item!r}: expected NAME=VALUE, e.g. --define '_hal[plasmac.cut-feed-rate]=2000'"
            )
        try:
            v = float(value)
        except ValueError:
            raise ValueError(f"--define {item!r}: the value {value!r} is not a number") from None
        if not math.isfinite(v):
            raise ValueError(f"--define {item!r}: the value must be a finite number")
        out[normalise_name(name)] = v
    return out


__all__ = [
    "GCodeError",
    "GCodeWarning",
    "ParsedProgram",
    "parse_defines",
    "parse_gcode",
    "parse_program",
    "read_gcode",
    "read_program",
    "read_text",
]
