"""G-code reader: the RS274 subset a 2-axis laser cutter needs, to a :class:`Program`.

Supported (see ``docs/gcode.md`` for the user's view):

- motion: ``G0`` (rapid, becomes ``Line(rapid=True)`` at ``rapid_feed_mm_min``),
  ``G1``, ``G2`` (CW) and ``G3`` (CCW) with ``I``/``J`` centre offsets or ``R``
  (``R > 0``: the short way, sweep <= 180 deg; ``R < 0``: the long way);
  full circles with ``I``/``J`` and the end point equal to the start point;
- modes: ``G17`` (``G18``/``G19`` are refused), ``G20``/``G21`` (inch/mm),
  ``G90``/``G91`` (absolute/incremental X, Y), ``G90.1``/``G91.1`` (absolute/
  incremental arc centre, default ``G91.1``), ``G94``; ``F`` modal, in
  mm/min or inch/min;
- ignored with a warning: ``M`` codes other than ``M2``/``M30`` (program end),
  ``S`` and ``T`` words, ``Z`` words (a 2-axis machine), ``G4`` dwell,
  ``G54``..``G59`` work offsets (taken as zero), ``G64`` blending, lines after
  program end, block delete ``/``;
- syntax: comments ``( )`` and ``;``, ``N`` words, ``*nn`` checksums, ``%``
  tape delimiters, spaces anywhere, lower case.

An arc whose end point is not on the circle through its start point about its
centre is an error when ``|r_end - r_start| > max(arc_tol_mm, arc_rel_tol *
r_start)``; within the tolerance the centre is moved onto the perpendicular
bisector of the chord (nearest point to the programmed centre), so start and
end lie exactly on the stored circle. Everything else outside the subset is
an error. Errors are :class:`GCodeError` with the file, the line number and
the offending word: ``part.ngc:12: G2 arc end point is 0.05 mm off the
circle (word 'X10.05')``.

Units: the program's numbers are mm (or inch, G20); the :class:`Program`
holds metres and metres per second (``MM``, ``MM_PER_MIN``).
"""

from __future__ import annotations

import math
import re
import warnings
from dataclasses import dataclass, field
from pathlib import Path

from . import textfile
from .geometry import MM, MM_PER_MIN, Arc, Line, Program

INCH_MM = 25.4
#: Moves shorter than this [m] are dropped (far below any BLU).
ZERO_LENGTH_M = 1e-9

_WORD_RE = re.compile(r"([A-Z])([+-]?(?:\d+\.?\d*|\.\d+))")
_CHECKSUM_RE = re.compile(r"\*\d+$")

# G codes by modal group (values as read, rounded to one decimal)
_MOTION = {0.0, 1.0, 2.0, 3.0, 80.0}
_PLANE = {17.0, 18.0, 19.0}
_UNITS = {20.0, 21.0}
_DISTANCE = {90.0, 91.0}
_ARC_DISTANCE = {90.1, 91.1}
_SILENT = {40.0, 49.0, 61.0, 61.1, 94.0}  # states the emulator is in anyway
_WORK_OFFSETS = {54.0, 55.0, 56.0, 57.0, 58.0, 59.0, 59.1, 59.2, 59.3}
_REFUSED = {
    18.0: "only the XY plane (G17) is supported",
    19.0: "only the XY plane (G17) is supported",
    41.0: "cutter radius compensation is not supported (the emulator follows the programmed path)",
    42.0: "cutter radius compensation is not supported (the emulator follows the programmed path)",
    93.0: "inverse-time feed is not supported; use G94 (units per minute)",
    95.0: "feed per revolution is not supported; use G94 (units per minute)",
    28.0: "return to a home position is not supported (the home position is unknown)",
    30.0: "return to a home position is not supported (the home position is unknown)",
    53.0: "machine coordinates (G53) are not supported",
    92.0: "coordinate system offsets (G92) are not supported",
}
_M_END = {2.0, 30.0}


class GCodeError(ValueError):
    """A G-code program outside the supported subset or inconsistent.

    ``str(err)`` is ``"<file>:<line>: <message> (word '<word>')"``; the parts
    are kept as ``source``, ``line_no`` (1-based, 0 = the whole file) and
    ``word`` ('' if none).
    """

    def __init__(self, source: str, line_no: int, message: str, word: str = ""):
        self.source, self.line_no, self.word, self.message = source, int(line_no), word, message
        where = f"{source}:{line_no}" if line_no else source
        super().__init__(f"{where}: {message}" + (f" (word '{word}')" if word else ""))


class GCodeWarning(UserWarning):
    """Something in a G-code program was accepted but ignored."""


@dataclass(frozen=True)
class ParsedProgram:
    """A parsed program with what was ignored on the way.

    ``warnings`` holds one message per kind of ignored item,
    ``"<file>:<first line>: <message>"`` plus the other lines where it occurred.
    ``end_line`` is the line of ``M2``/``M30`` or the closing ``%`` (None if
    the file just ends).
    """

    program: Program
    warnings: tuple[str, ...] = ()
    end_line: int | None = None


@dataclass
class _Word:
    letter: str
    value: float
    text: str  # as written (spaces removed), for messages


@dataclass
class _State:
    """Modal state of the interpreter (one explicit object, no globals)."""

    pos_mm: tuple[float, float]
    unit_mm: float = 1.0  # mm per program unit: 1 (G21) or 25.4 (G20)
    absolute: bool = True  # G90
    arc_absolute: bool = False  # G90.1; default G91.1
    motion: float | None = None  # 0, 1, 2, 3 or None (none yet / G80)
    feed_mm_min: float | None = None
    last_end_m: tuple[float, float] | None = None
    segments: list = field(default_factory=list)


def _strip_comments(raw: str, src: str, n: int) -> str:
    """Code part of a line: ``( )`` comments removed, ``;`` ends the line."""
    out = []
    depth_at = -1
    for i, ch in enumerate(raw):
        if depth_at >= 0:
            if ch == ")":
                depth_at = -1
            elif ch == "(":
                raise GCodeError(src, n, "nested comment: '(' inside a comment", raw[max(depth_at, i - 15) : i + 1].strip())
            continue
        if ch == "(":
            depth_at = i
        elif ch == ")":
            raise GCodeError(src, n, "')' without an opening '('", ")")
        elif ch == ";":
            break
        else:
            out.append(ch)
    if depth_at >= 0:
        raise GCodeError(src, n, "unclosed comment: '(' without ')'", raw[depth_at:].strip()[:20])
    return "".join(out)


def _tokenize(code: str, src: str, n: int) -> list[_Word]:
    """Words of one block (whitespace already irrelevant, as in RS274)."""
    s = "".join(code.split()).upper()
    s = _CHECKSUM_RE.sub("", s)  # '*nn' checksum (RepRap style): tolerated
    words = []
    i = 0
    while i < len(s):
        m = _WORD_RE.match(s, i)
        if m is None:
            ch = s[i]
            if ch in "#[" or (ch.isalpha() and s[i + 1:i + 2] in ("#", "[")):
                raise GCodeError(src, n, "parameters and expressions are not supported", s[i : i + 12])
            if ch.isalpha():
                tail = re.match(r"[A-Z][^A-Z]*", s[i:]).group(0)
                raise GCodeError(src, n, f"word '{ch}' has no valid number", tail)
            raise GCodeError(src, n, f"unexpected character {ch!r}", s[max(0, i - 6) : i + 1])
        words.append(_Word(m.group(1), float(m.group(2)), m.group(0)))
        i = m.end()
    return words


class _Reader:
    def __init__(self, src, default_feed_mm_min, rapid_feed_mm_min, arc_tol_mm, arc_rel_tol, start_mm):
        self.src = src
        for name, v in (("rapid_feed_mm_min", rapid_feed_mm_min), ("arc_tol_mm", arc_tol_mm)):
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be a positive finite number, got {v!r}")
        if not (math.isfinite(arc_rel_tol) and arc_rel_tol >= 0):
            raise ValueError(f"arc_rel_tol must be >= 0, got {arc_rel_tol!r}")
        if default_feed_mm_min is not None and not (math.isfinite(default_feed_mm_min) and default_feed_mm_min > 0):
            raise ValueError(f"default_feed_mm_min must be > 0 [mm/min] or None, got {default_feed_mm_min!r}")
        self.default_feed = default_feed_mm_min
        self.rapid_feed = float(rapid_feed_mm_min)
        self.arc_tol_mm = float(arc_tol_mm)
        self.arc_rel_tol = float(arc_rel_tol)
        self.st = _State(pos_mm=(float(start_mm[0]), float(start_mm[1])))
        self.notes: dict[str, list[int]] = {}

    # -- bookkeeping

    def warn(self, n: int, message: str):
        self.notes.setdefault(message, []).append(n)

    def err(self, n, message, word=""):
        return GCodeError(self.src, n, message, word)

    def warning_texts(self) -> tuple[str, ...]:
        out = []
        for msg, lines in self.notes.items():
            more = f" (also line{'s' if len(lines) > 2 else ''} {', '.join(map(str, lines[1:8]))}{', ...' if len(lines) > 8 else ''})" if len(lines) > 1 else ""
            out.append(f"{self.src}:{lines[0]}: {msg}{more}")
        return tuple(out)

    # -- one block

    def block(self, n: int, words: list[_Word]) -> bool:
        """Execute one block; True if it ends the program (M2/M30)."""
        st = self.st
        gcodes: list[_Word] = []
        axis: dict[str, _Word] = {}
        ends = False
        for w in words:
            L = w.letter
            if L == "G":
                gcodes.append(w)
            elif L == "M":
                if round(w.value, 1) in _M_END:
                    ends = True
                else:
                    self.warn(n, f"{w.text} ignored (M codes other than M2/M30 are not emulated)")
            elif L in "ST":
                self.warn(n, f"{L} word ignored ({'spindle/laser power' if L == 'S' else 'tool'} is not emulated)")
            elif L == "N":
                pass
            elif L in "XYZIJKRFP":
                if L in axis:
                    raise self.err(n, f"word {L} given twice in one block", w.text)
                axis[L] = w
            elif L in "ABCUVW":
                raise self.err(n, f"axis {L} is not supported (a 2-axis XY machine)", w.text)
            else:
                raise self.err(n, f"unsupported word {L}", w.text)

        # G codes: one per modal group
        groups: dict[str, _Word] = {}
        dwell = blend = False
        for w in gcodes:
            g = round(w.value, 1)
            if g in _REFUSED:
                raise self.err(n, f"G{g:g}: {_REFUSED[g]}", w.text)
            grp = next((k for k, s in (("motion", _MOTION), ("plane", _PLANE), ("units", _UNITS), ("distance", _DISTANCE),
                                        ("arc distance", _ARC_DISTANCE)) if g in s), None)
            if grp is None:
                if g == 4.0:
                    dwell = True
                    self.warn(n, "G4 dwell ignored (the emulator has no dwell)")
                elif g == 64.0:
                    blend = True
                    self.warn(n, "G64 ignored (the interpolator runs every block to its end point, no blending)")
                elif g in _WORK_OFFSETS:
                    self.warn(n, f"{w.text} ignored (work offsets are taken as zero)")
                elif g not in _SILENT:
                    raise self.err(n, f"unsupported G code G{g:g}", w.text)
                continue
            if grp in groups:
                raise self.err(n, f"two {grp} codes in one block ({groups[grp].text} and {w.text})", w.text)
            groups[grp] = w

        if "P" in axis and not (dwell or blend):
            raise self.err(n, "P word without G4 or G64", axis["P"].text)
        axis.pop("P", None)
        if dwell and any(k in axis for k in "XYIJR"):
            raise self.err(n, "G4 dwell with axis or arc words", gcodes[0].text)

        # order of execution (RS274NGC): feed, units, distance modes, motion
        if "units" in groups:
            st.unit_mm = INCH_MM if round(groups["units"].value, 1) == 20.0 else 1.0
        if "F" in axis:
            f = axis.pop("F")
            if not f.value > 0:
                raise self.err(n, "feed F must be > 0", f.text)
            st.feed_mm_min = f.value * st.unit_mm
        if "distance" in groups:
            st.absolute = round(groups["distance"].value, 1) == 90.0
        if "arc distance" in groups:
            st.arc_absolute = round(groups["arc distance"].value, 1) == 90.1
        if "motion" in groups:
            g = round(groups["motion"].value, 1)
            st.motion = None if g == 80.0 else g
        if "Z" in axis:
            z = axis.pop("Z")
            self.warn(n, f"Z words ignored (a 2-axis XY machine), e.g. '{z.text}'")
        if not axis:
            return ends
        self.motion(n, axis, groups.get("motion"))
        return ends

    def _target(self, axis) -> tuple[float, float]:
        st = self.st
        x, y = st.pos_mm
        u = st.unit_mm
        if st.absolute:
            x = axis["X"].value * u if "X" in axis else x
            y = axis["Y"].value * u if "Y" in axis else y
        else:
            x += axis["X"].value * u if "X" in axis else 0.0
            y += axis["Y"].value * u if "Y" in axis else 0.0
        return x, y

    def _feed(self, n, word_text) -> float:
        st = self.st
        if st.feed_mm_min is None:
            if self.default_feed is None:
                raise self.err(n, "no feed rate: give F before the first cutting move (or a default feed)", word_text)
            st.feed_mm_min = float(self.default_feed)
            self.warn(n, f"no F before the first cutting move: using the default feed {self.default_feed:g} mm/min")
        return st.feed_mm_min

    def motion(self, n, axis: dict, gword: _Word | None):
        st = self.st
        mtext = gword.text if gword is not None else next(iter(axis.values())).text
        if st.motion is None:
            raise self.err(n, "coordinates without an active motion mode (G0, G1, G2 or G3)", mtext)
        arcish = [k for k in "IJKR" if k in axis]
        if st.motion in (0.0, 1.0) and arcish:
            raise self.err(n, f"{arcish[0]} word is only used with G2/G3", axis[arcish[0]].text)
        start_mm = st.pos_mm
        end_mm = self._target(axis)
        start_m = st.last_end_m if st.last_end_m is not None else (start_mm[0] * MM, start_mm[1] * MM)
        end_m = (end_mm[0] * MM, end_mm[1] * MM)
        gname = f"G{st.motion:g}"
        if st.motion in (0.0, 1.0):
            st.pos_mm = end_mm
            if math.hypot(end_m[0] - start_m[0], end_m[1] - start_m[1]) <= ZERO_LENGTH_M:
                return
            rapid = st.motion == 0.0
            feed = self.rapid_feed if rapid else self._feed(n, mtext)
            self._append(Line(start_m, end_m, feed * MM_PER_MIN, rapid=rapid, line_no=n))
            return
        self._arc(n, axis, st.motion == 3.0, gname, mtext, start_mm, end_mm, start_m, end_m)

    def _append(self, seg):
        self.st.segments.append(seg)
        self.st.last_end_m = seg.end

    def _arc(self, n, axis, ccw, gname, mtext, start_mm, end_mm, start_m, end_m):
        st = self.st
        u = st.unit_mm
        if "K" in axis:
            raise self.err(n, f"{gname}: K word given for an arc in the XY plane (G17)", axis["K"].text)
        has_ij = "I" in axis or "J" in axis
        if has_ij and "R" in axis:
            raise self.err(n, f"{gname}: give either I/J or R, not both", axis["R"].text)
        if not has_ij and "R" not in axis:
            raise self.err(n, f"{gname} needs I/J (centre) or R (radius)", mtext)
        x0, y0 = start_mm
        x1, y1 = end_mm
        chord = math.hypot(x1 - x0, y1 - y0)
        same = chord * MM <= ZERO_LENGTH_M
        end_word = axis["X"].text if "X" in axis else (axis["Y"].text if "Y" in axis else mtext)
        if "R" in axis:
            rw = axis["R"]
            r = abs(rw.value) * u
            if r * MM <= ZERO_LENGTH_M:
                raise self.err(n, f"{gname}: arc radius must be > 0", rw.text)
            if same:
                raise self.err(n, f"{gname}: an R arc cannot be a full circle (end point equals start point); use I/J", rw.text)
            half = 0.5 * chord
            tol = max(self.arc_tol_mm, self.arc_rel_tol * r)
            if half > r + tol:
                raise self.err(
                    n, f"{gname} arc end point is {chord - 2 * r:.4g} mm further away than the diameter {2 * r:.4g} mm", rw.text)
            h = math.sqrt(max(r * r - half * half, 0.0))
            # unit chord direction and its left normal; G3 with R > 0 has the
            # centre on the left of the chord, G2 on the right; R < 0 flips
            dx, dy = (x1 - x0) / chord, (y1 - y0) / chord
            side = (1.0 if ccw else -1.0) * (1.0 if rw.value > 0 else -1.0)
            cx = 0.5 * (x0 + x1) - side * h * dy
            cy = 0.5 * (y0 + y1) + side * h * dx
        else:
            if st.arc_absolute:
                missing = [k for k in "IJ" if k not in axis]
                if missing:
                    raise self.err(n, f"{gname} in G90.1 (absolute centre) needs both I and J; {missing[0]} is missing", mtext)
                cx, cy = axis["I"].value * u, axis["J"].value * u
            else:
                cx = x0 + (axis["I"].value * u if "I" in axis else 0.0)
                cy = y0 + (axis["J"].value * u if "J" in axis else 0.0)
            ij_word = axis["I"].text if "I" in axis else axis["J"].text
            r0 = math.hypot(x0 - cx, y0 - cy)
            if r0 * MM <= ZERO_LENGTH_M:
                raise self.err(n, f"{gname}: arc centre equals the start point (radius 0)", ij_word)
            if not same:
                r1 = math.hypot(x1 - cx, y1 - cy)
                off = abs(r1 - r0)
                if off > max(self.arc_tol_mm, self.arc_rel_tol * r0):
                    raise self.err(n, f"{gname} arc end point is {off:.4g} mm off the circle (radius {r0:.4g} mm)", end_word)
                if off > 0.0:
                    # centre onto the perpendicular bisector of the chord
                    mx, my = 0.5 * (x0 + x1), 0.5 * (y0 + y1)
                    dx, dy = (x1 - x0) / chord, (y1 - y0) / chord
                    along = (cx - mx) * dx + (cy - my) * dy
                    cx, cy = cx - along * dx, cy - along * dy
        st.pos_mm = end_mm
        feed = self._feed(n, mtext)
        c_m = (cx * MM, cy * MM)
        if same:
            seg = Arc(start_m, start_m, c_m, ccw, feed * MM_PER_MIN, full_circle=True, line_no=n)
        else:
            seg = Arc(start_m, end_m, c_m, ccw, feed * MM_PER_MIN, line_no=n)
        self._append(seg)


def parse_gcode(
    text: str,
    name: str = "<string>",
    *,
    default_feed_mm_min: float | None = None,
    rapid_feed_mm_min: float = 10000.0,
    arc_tol_mm: float = 0.002,
    arc_rel_tol: float = 1e-4,
    start_mm: tuple[float, float] = (0.0, 0.0),
    source: str = "",
) -> ParsedProgram:
    """Parse G-code ``text`` into a :class:`ParsedProgram` (no warnings issued).

    Parameters
    ----------
    text : str
        The program.
    name : str
        ``Program.name`` (the file name); also used in messages when
        ``source`` is empty.
    default_feed_mm_min : float or None
        Feed [mm/min] for cutting moves before the first ``F``; None makes a
        cutting move without a feed an error.
    rapid_feed_mm_min : float
        Feed [mm/min] of ``G0`` moves (default 10000, the paper's Fmax).
    arc_tol_mm, arc_rel_tol : float
        An arc's end point may be off its circle by ``max(arc_tol_mm [mm],
        arc_rel_tol * radius)``.
    start_mm : (float, float)
        Machine position [mm] when the program starts.
    source : str
        ``Program.source`` (the file path), used in messages.

    Raises
    ------
    GCodeError
        On anything outside the subset, naming ``name``, the line and the word.
    """
    src = source or name
    rd = _Reader(src, default_feed_mm_min, rapid_feed_mm_min, arc_tol_mm, arc_rel_tol, start_mm)
    end_line = None
    percent_open = False
    seen_content = False
    lines = text.splitlines()
    for n, raw in enumerate(lines, start=1):
        stripped = raw.strip()
        if stripped.startswith("%"):
            if percent_open or seen_content:
                end_line = n
                break
            percent_open = True
            continue
        code = _strip_comments(raw, src, n)
        if code.lstrip().startswith("/"):
            rd.warn(n, "block delete '/' ignored: the block is executed (block delete switch off)")
            code = code.lstrip()[1:]
        if not code.strip():
            continue
        seen_content = True
        if rd.block(n, _tokenize(code, src, n)):
            end_line = n
            break
    if end_line is not None:
        after = [i for i in range(end_line + 1, len(lines) + 1) if _has_code(lines[i - 1])]
        if after:
            rd.warn(after[0], f"{len(after)} line{'s' if len(after) > 1 else ''} after the program end (line {end_line}) ignored")
    if not rd.st.segments:
        raise GCodeError(src, 0, "program has no motion (no G0/G1/G2/G3 move that goes anywhere)")
    prog = Program(tuple(rd.st.segments), name=name, source=source)
    return ParsedProgram(prog, rd.warning_texts(), end_line)


def _has_code(raw: str) -> bool:
    s = raw.strip()
    if not s:
        return False
    s = re.sub(r"\([^)]*\)", "", s).split(";", 1)[0].strip()
    return bool(s) and s != "%"


def _emit(parsed: ParsedProgram) -> Program:
    for w in parsed.warnings:
        warnings.warn(w, GCodeWarning, stacklevel=3)
    return parsed.program


def parse_program(text: str, name: str = "<string>", default_feed_mm_min: float | None = None, **options) -> Program:
    """Parse G-code ``text`` to a :class:`Program`; ignored items are issued
    as :class:`GCodeWarning`. Options as :func:`parse_gcode`."""
    return _emit(parse_gcode(text, name, default_feed_mm_min=default_feed_mm_min, **options))


def read_text(path: str | Path) -> str:
    """A G-code file's text: UTF-8, or Latin-1 for comments in an 8-bit code page."""
    return textfile.read_text(path, what="G-code file", error=GCodeError)


def read_gcode(path: str | Path, default_feed_mm_min: float | None = None, **options) -> ParsedProgram:
    """Read a G-code file to a :class:`ParsedProgram` (``Program.source`` is
    the path, ``Program.name`` the file name). Options as :func:`parse_gcode`."""
    return parse_gcode(read_text(path), Path(path).name, default_feed_mm_min=default_feed_mm_min, source=str(path),
                       **options)


def read_program(path: str | Path, default_feed_mm_min: float | None = None, **options) -> Program:
    """Read a G-code file to a :class:`Program`; ignored items are issued as
    :class:`GCodeWarning`. Options as :func:`parse_gcode`."""
    return _emit(read_gcode(path, default_feed_mm_min, **options))


__all__ = [
    "GCodeError",
    "GCodeWarning",
    "ParsedProgram",
    "parse_gcode",
    "parse_program",
    "read_gcode",
    "read_program",
]
