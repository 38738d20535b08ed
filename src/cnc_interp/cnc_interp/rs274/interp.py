"""The RS274NGC interpreter (LinuxCNC dialect) for a 2-axis XY machine.

It executes blocks as LinuxCNC's interpreter does, in LinuxCNC's order within
a block (O-word, comments, feed mode, F, S, T, M6/M61, M3/M4/M5, coolant,
overrides, user M codes, G4 dwell, plane, units, cutter compensation, tool
length, coordinate system, path control, distance modes, G10/G28/G30/G92,
motion with G53, stop), keeps positions like LinuxCNC in *program
coordinates* of the current units, and turns every motion into machine
coordinates the way LinuxCNC's canonical layer does::

    machine = R(theta) (program + g92) + g5x        (then x units -> mm)

with the G54..G59.3 offset ``g5x``, its XY rotation ``theta`` (G10 L2 R) and
the G92 offset ``g92``. The result is a list of :class:`Line`/:class:`Arc`
segments in metres (machine coordinates) and the dwells.

Cutter (kerf) compensation lives in :mod:`.comp`; the file structure (O-word
matching) in :mod:`.source`; values and expressions in :mod:`.lexer`.
"""

from __future__ import annotations

import math
from pathlib import Path

from cnc_interp.program.geometry import MM, MM_PER_MIN, Arc, Dwell, Line
from cnc_interp.program.textfile import read_text
from cnc_interp.rs274 import cycles, spiral, splines
from cnc_interp.rs274 import params as P
from cnc_interp.rs274.block import Block, check_block, read_block
from cnc_interp.rs274.codes import (
    ARCS,
    COORD_CODE,
    COORD_INDEX,
    M_END,
    M_LASER,
    M_NOTE,
    M_PAUSE,
    STRAIGHT,
    USES_AXIS_WORDS,
    G,
    g_text,
)
from cnc_interp.rs274.comp import Compensator
from cnc_interp.rs274.errors import GCodeError
from cnc_interp.rs274.lexer import EvalError, OWord, ParamRef, ev
from cnc_interp.rs274.source import NgcFile, read_source

INCH_MM = 25.4
#: Moves shorter than this [m] are dropped (far below any BLU).
ZERO_LENGTH_M = 1e-9
#: LinuxCNC's arc tolerances (interp_internal.hh), in mm and inch
SPIRAL_ABS_TOL = {1.0: 2 * 0.01 * math.sqrt(2), INCH_MM: 2 * 0.001 * math.sqrt(2)}
SPIRAL_REL_TOL = 0.001
RADIUS_TOL = {1.0: 0.00005 * INCH_MM, INCH_MM: 0.00005}
TINY = 1e-12
#: memory of one segment (a Line with its tuples, measured with tracemalloc)
SEGMENT_BYTES = 320


class _Frame:
    """A call frame: where to return, the caller's #1-#30, the named locals."""

    __slots__ = ("file", "ret", "saved", "locals", "name", "repeats", "call_line")

    def __init__(self, file, ret, saved, name, call_line=0):
        self.file, self.ret, self.saved, self.name, self.call_line = file, ret, saved, name, call_line
        self.locals: dict = {}
        self.repeats: dict = {}


class Interpreter:
    """Executes files of blocks and collects segments (see the module doc).

    Options (all in the user's units): ``rapid_feed_mm_min``; ``max_feed_mm_min``
    (a programmed feed above it is clamped, one warning); ``min_feed_mm_min``
    (a feed below it is refused); ``start_mm`` (machine position at the start);
    ``native_units`` ("mm" or "inch": the machine units in which LinuxCNC keeps
    #5161-#5390 and the tool table; LinuxCNC's standalone ``rs274`` uses inch);
    ``tool_table`` ({tool: diameter in native units}); ``kerf_mm`` (a kerf
    width used by G41/G42 when neither D nor a tool table gives one);
    ``defines`` ({name: value} named parameters such as ``_hal[...]``);
    ``subroutine_path`` (directories searched for ``<name>.ngc`` after the
    program's own directory); ``block_delete`` (skip ``/`` blocks);
    ``max_blocks`` (executed blocks before the run is refused as endless);
    ``max_segments`` (segments before the program is refused for its memory).
    """

    def __init__(
        self,
        src: str,
        *,
        rapid_feed_mm_min=10000.0,
        max_feed_mm_min=None,
        min_feed_mm_min=1.0,
        start_mm=(0.0, 0.0),
        native_units="mm",
        tool_table=None,
        kerf_mm=None,
        defines=None,
        subroutine_path=(),
        block_delete=False,
        max_blocks=10_000_000,
        max_segments=5_000_000,
        program_dir=None,
        parameters=None,
    ):
        self.src = src
        self.rapid_feed = float(rapid_feed_mm_min)
        self.max_feed = None if max_feed_mm_min is None else float(max_feed_mm_min)
        self.min_feed = float(min_feed_mm_min)
        if native_units not in ("mm", "inch"):
            raise ValueError(f"native_units must be 'mm' or 'inch', got {native_units!r}")
        self.native = INCH_MM if native_units == "inch" else 1.0
        self.tool_table = dict(tool_table or {})
        self.kerf_mm = kerf_mm
        self.sub_path = [Path(p) for p in subroutine_path]
        self.program_dir = Path(program_dir) if program_dir else None
        self.block_delete = bool(block_delete)
        self.max_blocks = int(max_blocks)
        self.max_segments = int(max_segments)
        self.notes: dict = {}
        self.segments: list = []
        self.dwells: list = []
        self.files: dict = {}
        # numbered and named parameters
        self.num: dict = {}
        self.globals: dict = {}
        for k, v in (defines or {}).items():
            self.globals[normalise_name(k)] = float(v)
        self.frames: list = []
        self.value = 0.0
        self.value_returned = 0.0
        # modal state (program coordinates, current units)
        self.units = 1.0  # mm per program unit
        self.pos = [float(start_mm[0]), float(start_mm[1]), 0.0]
        self.g5x = [0.0, 0.0, 0.0]
        self.rot_deg = 0.0
        self.g92 = [0.0, 0.0, 0.0]
        self.coord_system = 1
        self.plane = G.G17
        self.absolute = True
        self.ijk_absolute = False
        self.motion: int | None = None
        self.feed = 0.0
        self.feed_mm = 0.0
        self.speed = 0.0
        self.spindle = "off"
        self.path_mode = "G64"
        self.path_tol = 0.0  # current units
        self.naive_tol = 0.0
        self.tool = 0
        self.selected_tool = 0
        self.line_no = 0
        self.cur_file: NgcFile | None = None
        self.num.update({int(k): float(v) for k, v in (parameters or {}).items()})  # a parameter file's
        self.coord_system = int(self.num.get(P.COORD_SYSTEM, 1.0)) or 1
        self.num[P.COORD_SYSTEM] = float(self.coord_system)
        self.comp = Compensator(self)
        self.ended: tuple[NgcFile, int] | None = None  # (file, index) of the program end
        self.nurbs = None  # an open G5.2 ... G5.3 block (rs274/splines.py)
        self.splines: list = []  # (first segment, end segment, control points) of each spline
        self.spirals: list = []  # (first segment, end segment, centre, ccw, turns) of each spiral arc
        # canned cycles (rs274/cycles.py): retract mode, initial level, the modal R, Z, P, Q, I J K
        self.retract = "G99"
        self.cycle_il = None
        self.cycle_r = self.cycle_cc = self.cycle_p = self.cycle_q = 0.0
        self.cycle_ijk = (0.0, 0.0, 0.0)
        self.cycle_used = False
        if parameters:  # a parameter file's work offsets (and G92, when its flag is set) apply from the start
            self._select_coord_system(self.coord_system)
            if self.num.get(P.G92_FLAG, 0.0):
                self._change_offsets(g92=[self.native_to_units(self.num.get(P.G92_BASE + i, 0.0)) for i in range(3)])

    # ---------------------------------------------------------------- messages

    def warn(self, message: str, line_no: int | None = None, path: str | None = None):
        n = self.line_no if line_no is None else line_no
        f = path or (self.cur_file.path if self.cur_file else self.src)
        self.notes.setdefault(message, []).append((f, n))

    def err(self, message: str, word: str = "", line_no: int | None = None) -> GCodeError:
        n = self.line_no if line_no is None else line_no
        f = self.cur_file.path if self.cur_file else self.src
        return GCodeError(f, n, message, word)

    def warning_texts(self) -> tuple:
        out = []
        for msg, where in self.notes.items():
            f, n = where[0]
            more = ""
            seen = {where[0]}
            rest = []
            for w in where[1:]:
                if w not in seen:
                    seen.add(w)
                    rest.append(w)
            where = [where[0]] + rest
            if len(where) > 1:
                lines = [str(m) for _, m in where[1:8]]
                more = (
                    f" (also line{'s' if len(where) > 2 else ''} {', '.join(lines)}{', ...' if len(where) > 8 else ''})"
                )
            out.append(f"{f}:{n}: {msg}{more}")
        return tuple(out)

    # -------------------------------------------------------------- parameters

    def _index(self, ref: ParamRef) -> int:
        v = ev(ref.index, self)
        k = round(v)
        if abs(v - k) > 1e-4 or not 1 <= k < P.MAX_PARAMETERS:
            raise self.err(f"parameter number #{v:g} out of range (1..{P.MAX_PARAMETERS - 1})", f"#{v:g}")
        return int(k)

    def param(self, ref: ParamRef) -> float:
        if ref.name is None:
            k = self._index(ref)
            if P.POSITION_BASE <= k < P.POSITION_BASE + 3:
                return self.pos[k - P.POSITION_BASE]
            return self.num.get(k, 0.0)
        name = ref.name
        v = self._named(name)
        if v is None:
            hint = ""
            if name.startswith("_hal[") or name.startswith("_ini["):
                hint = f": give it with --define '{name}=VALUE'"
            raise self.err(f"named parameter #<{name}> not defined{hint}", f"#<{name}>")
        return v

    def _named(self, name: str):
        if name.startswith("_"):
            if name in self.globals:
                return self.globals[name]
            f = PREDEFINED.get(name)
            return None if f is None else float(f(self))
        scope = self.frames[-1].locals if self.frames else self.globals_local
        return scope.get(name)

    def exists(self, ref: ParamRef) -> float:
        assert ref.name is not None, "exists[] takes a named parameter (the lexer refuses others)"
        return 0.0 if self._named(ref.name) is None else 1.0

    def set_param(self, ref: ParamRef, value: float):
        if ref.name is None:
            k = self._index(ref)
            if k in READ_ONLY_NUM or P.POSITION_BASE <= k < P.POSITION_BASE + 9:
                raise self.err(f"parameter #{k} is read-only", f"#{k}")
            self.num[k] = value
            return
        name = ref.name
        if name.startswith("_"):
            if name in PREDEFINED and name not in self.globals:
                raise self.err(f"#<{name}> is a read-only predefined parameter", f"#<{name}>")
            self.globals[name] = value
        else:
            (self.frames[-1].locals if self.frames else self.globals_local)[name] = value

    globals_local: dict  # named locals at call level 0 (set in run)

    # ----------------------------------------------------- coordinate systems

    def native_to_units(self, v: float) -> float:
        return v * self.native / self.units

    def units_to_native(self, v: float) -> float:
        return v * self.units / self.native

    def from_prog(self, x: float, y: float) -> tuple[float, float]:
        """Program coordinates (current units) -> machine [mm]."""
        x += self.g92[0]
        y += self.g92[1]
        if self.rot_deg:
            t = math.radians(self.rot_deg)
            c, s = math.cos(t), math.sin(t)
            x, y = x * c - y * s, x * s + y * c
        return ((x + self.g5x[0]) * self.units, (y + self.g5x[1]) * self.units)

    def to_prog(self, xm: float, ym: float) -> tuple[float, float]:
        """Machine [mm] -> program coordinates (current units)."""
        x = xm / self.units - self.g5x[0]
        y = ym / self.units - self.g5x[1]
        if self.rot_deg:
            t = math.radians(self.rot_deg)
            c, s = math.cos(t), math.sin(t)
            x, y = x * c + y * s, -x * s + y * c
        return (x - self.g92[0], y - self.g92[1])

    def _change_offsets(self, g5x=None, rot=None, g92=None):
        """Change offsets keeping the machine position (LinuxCNC updates the
        program position the same way)."""
        xm, ym = self.from_prog(self.pos[0], self.pos[1])
        zm = self.pos[2] + self.g5x[2] + self.g92[2]
        if g5x is not None:
            self.g5x = list(g5x)
        if rot is not None:
            self.rot_deg = rot
        if g92 is not None:
            self.g92 = list(g92)
        self.pos[0], self.pos[1] = self.to_prog(xm, ym)
        self.pos[2] = zm - self.g5x[2] - self.g92[2]

    def _select_coord_system(self, k: int):
        base = P.coord_base(k)
        self.coord_system = k
        self.num[P.COORD_SYSTEM] = float(k)
        g5x = [self.native_to_units(self.num.get(base + i, 0.0)) for i in range(3)]
        self._change_offsets(g5x=g5x, rot=self.num.get(base + 9, 0.0))

    # ------------------------------------------------------------------- run

    def load(self, path: str, text: str) -> NgcFile:
        f = read_source(text, path)
        self.files[path] = f
        return f

    def run(self, main: NgcFile):
        self.main = main
        self.globals_local = {}
        self.main_repeats = {}
        self.cur_file = main
        k = main.first
        executed = 0
        f = main
        while True:
            if k >= f.stop:
                if self.frames:
                    fr = self.frames[-1]
                    raise GCodeError(f.path, fr.call_line, f"the subroutine o{fr.name} has no endsub")
                break
            blk = f.blocks[k]
            if blk is None:
                k += 1
                continue
            executed += 1
            if executed > self.max_blocks:
                raise GCodeError(
                    f.path,
                    k + 1,
                    f"more than {self.max_blocks:,} blocks executed: an endless loop? (the run is refused)",
                )
            self.line_no = k + 1
            self.cur_file = f
            if blk.delete and self.block_delete:
                k += 1
                continue
            if blk.oword is not None:
                res = self.oword(f, k, blk.oword)
                if res is None:
                    k += 1
                else:
                    f, k = res
                    self.cur_file = f
                continue
            try:
                end = self.block(blk)
            except EvalError as exc:
                raise self.err(str(exc)) from None
            if end:
                self.ended = (f, k)
                break
            k += 1
        self.comp.flush()
        splines.check_open_at_end(self)

    # ---------------------------------------------------------------- O-words

    def _cond(self, ow: OWord) -> float:
        try:
            return ev(ow.args[0], self)
        except EvalError as exc:
            raise self.err(str(exc), f"o{ow.label} {ow.keyword}") from None

    def oword(self, f: NgcFile, k: int, ow: OWord):
        """Execute an O-word at index ``k``; None to go on with k + 1, else
        the (file, index) to go to."""
        kw = ow.keyword
        j = f.jumps.get(k, ())  # () for a program number or a call (not read for them)
        if kw == "":
            return None  # program number
        if kw == "sub":
            return f, j[1] + 1  # definitions are skipped when reached
        if kw in ("endsub", "return"):
            if not self.frames:
                if kw == "endsub":
                    return None
                raise self.err("'return' outside a subroutine call", f"o{ow.label} return")
            if ow.args:
                self.value = self._cond(ow)
                self.value_returned = 1.0
            fr = self.frames.pop()
            for i, v in enumerate(fr.saved):
                self.num[i + 1] = v
            return fr.ret
        if kw == "call":
            return self.call(f, k, ow)
        if kw == "if":
            _, nxt, endif = j
            if self._cond(ow):
                return None
            return self._next_branch(f, nxt, endif)
        if kw == "elseif":
            # reached after a taken branch: leave the if
            return f, j[2] + 1
        if kw == "else":
            return f, j[2] + 1
        if kw == "endif":
            return None
        if kw == "while" and j[0] == "while":
            return None if self._cond(ow) else (f, j[1] + 1)
        if kw == "endwhile":
            return f, j[1]
        if kw == "do":
            return None
        if kw == "while":  # closing a do loop
            return (f, j[1] + 1) if self._cond(ow) else None
        if kw == "repeat":
            n = self._cond(ow)
            reps = self.frames[-1].repeats if self.frames else self.main_repeats
            count = int(round(n))
            if count <= 0:
                return f, j[1] + 1
            reps[k] = count
            return None
        if kw == "endrepeat":
            reps = self.frames[-1].repeats if self.frames else self.main_repeats
            start = j[1]
            left = reps.get(start, 1) - 1
            if left > 0:
                reps[start] = left
                return f, start + 1
            reps.pop(start, None)
            return None
        if kw in ("break", "continue"):
            start = j[1]
            sk = f.jumps[start]
            kind = sk[0]
            end = sk[1]
            if kw == "break":
                if kind == "repeat":
                    (self.frames[-1].repeats if self.frames else self.main_repeats).pop(start, None)
                return f, end + 1
            if kind == "while":
                return f, start
            return f, end  # do: evaluate the closing while; repeat: count down at endrepeat
        raise self.err(f"unknown O-word statement {kw!r}", f"o{ow.label}")

    main_repeats: dict = {}

    def _next_branch(self, f: NgcFile, k: int, endif: int):
        while k != endif:
            blk = f.blocks[k]
            ow = blk.oword
            self.line_no = k + 1
            if ow.keyword == "else":
                return f, k + 1
            if self._cond(ow):
                return f, k + 1
            k = f.jumps[k][1]
        return f, endif + 1

    def call(self, f: NgcFile, k: int, ow: OWord):
        if len(self.frames) >= P.MAX_CALL_LEVELS:
            raise self.err(f"subroutine calls nested more than {P.MAX_CALL_LEVELS} levels deep", f"o{ow.label} call")
        if len(ow.args) > P.SUB_PARAMS:
            raise self.err(f"more than {P.SUB_PARAMS} arguments in a call", f"o{ow.label} call")
        try:
            args = [ev(a, self) for a in ow.args]
        except EvalError as exc:
            raise self.err(str(exc), f"o{ow.label} call") from None
        target = self.find_sub(f, ow.label)
        if target is None:
            raise self.err(
                f"unknown subroutine o{ow.label}: not in this file, and no file {ow.label.strip('<>')}.ngc "
                "beside the program or on the subroutine path",
                f"o{ow.label} call",
            )
        tf, (start, _end) = target
        saved = [self.num.get(i, 0.0) for i in range(1, P.SUB_PARAMS + 1)]
        for i in range(P.SUB_PARAMS):
            self.num[i + 1] = args[i] if i < len(args) else 0.0
        self.value_returned = 0.0
        self.frames.append(_Frame(tf, (f, k + 1), saved, ow.label, k + 1))
        return tf, start + 1

    def find_sub(self, f: NgcFile, label: str):
        for cand in (f, self.main):
            if label in cand.subs:
                return cand, cand.subs[label]
        name = label.strip("<>")
        dirs = [self.program_dir] if self.program_dir else []
        dirs += self.sub_path
        for d in dirs:
            for fn in (f"{name}.ngc", f"{name}.NGC"):
                p = d / fn
                key = str(p)
                if key in self.files:
                    nf = self.files[key]
                elif p.is_file():
                    nf = self.load(key, read_text(p, what="G-code file", error=GCodeError))
                else:
                    continue
                if label in nf.subs:
                    return nf, nf.subs[label]
                raise GCodeError(key, 0, f"the file defines no 'o{label} sub'")
        return None

    # ----------------------------------------------------------------- blocks

    def block(self, blk) -> bool:
        """Read, check and execute one block (LinuxCNC's ``read_line``,
        ``check_items``, ``execute_block``); True if it ends the program."""
        b = read_block(self, blk)
        if b is None:
            return False
        check_block(b, self.motion, self.err, nurbs_open=self.nurbs is not None)
        return self.execute(b)

    def execute(self, b: Block) -> bool:
        """Execute a checked block in LinuxCNC's order (``convert_*`` of
        rs274ngc's execute_block; the numbers are its steps): F, S, T and tool
        change, laser (spindle) and other M codes, dwell, the modes, the
        offsets (G10, G28, G30, G92, G52), motion, stop. True if the block
        ends the program (M2, M30)."""
        self._feed_speed_tool(b)
        self._m_codes(b)
        if b.nonmodal == G.G4:
            self._dwell(b)
        self._modes(b)
        self._offsets(b)
        self._motion(b)
        # -- 26: stop
        return "stop" in b.ms and b.ms["stop"][0] in M_END

    def _feed_speed_tool(self, b: Block):
        """Steps 3..8: feed mode, F, S, T, M6/M61."""
        words, ms = b.words, b.ms
        # feed mode: only G94 gets here (G93/G95 are refused)
        if "f" in words:
            fv, ft = words["f"]
            if fv < 0:
                raise self.err("negative feed (F word)", ft)
            self.feed = fv
            # LinuxCNC's canonical layer converts the feed when it is set
            # (before this block's G20/G21): the mm/min stay if only the units change
            self.feed_mm = fv * self.units
        if "s" in words:
            sv, stt = words["s"]
            if sv < 0:
                raise self.err("negative spindle speed / laser power (S word)", stt)
            self.speed = sv
        if "t" in words:
            tv, tt = words["t"]
            if tv < 0 or abs(tv - round(tv)) > 1e-4:
                raise self.err("T word must be a tool number >= 0", tt)
            self.selected_tool = int(round(tv))
            if self.tool_table and self.selected_tool and self.selected_tool not in self.tool_table:
                raise self.err(f"tool {self.selected_tool} is not in the tool table", tt)
        if "$" in words:
            self.warn("spindle select ($ word) ignored (one laser)")
        if "tool" in ms:
            m, text = ms["tool"]
            if m == 6:
                self.tool = self.selected_tool
            else:  # M61 Q
                if "q" not in words:
                    raise self.err("M61 needs a Q word (the tool number)", text)
                self.tool = int(round(words["q"][0]))
            self.num[P.TOOL_NUMBER] = float(self.tool)
            self.num[P.TOOL_DIAMETER] = float(self.tool_table.get(self.tool, 0.0))  # machine units, as rs274
            self.warn("tool change (T, M6, M61) ignored: a laser has one beam (the tool sets only the G41/G42 kerf)")

    def _m_codes(self, b: Block):
        """Steps 9..13: M3/M4/M5 (the laser), coolant, overrides, I/O, user M codes, pauses."""
        ms = b.ms
        if "spindle" in ms:
            self.spindle = M_LASER[ms["spindle"][0]]
        for grp in ("coolant", "override", "io", "state", "spindle-orient"):
            if grp in ms:
                self.warn(M_NOTE[ms[grp][0]])
        if "user" in ms:
            self.warn(f"user M code {ms['user'][1].upper()} ignored (no external M1xx program is run)")
        if "stop" in ms and ms["stop"][0] in M_PAUSE:
            self.warn(M_NOTE[ms["stop"][0]])

    def _dwell(self, b: Block):
        """Step 14: G4 P seconds."""
        words = b.words
        if "p" not in words:
            raise self.err("G4 dwell needs a P word (seconds)", b.text("non-modal"))
        secs = words["p"][0]
        if secs < 0:
            raise self.err("negative dwell time", words["p"][1])
        self.comp.dwell(secs)

    def _modes(self, b: Block):
        """Steps 15..22: plane, units, cutter compensation, tool length,
        coordinate system, path control, distance modes."""
        groups, words = b.groups, b.words
        if "plane" in groups:
            self.plane = groups["plane"][0]
        if "units" in groups:
            self._set_units(INCH_MM if groups["units"][0] == G.G20 else 1.0, groups["units"][1])
        if "cutter comp" in groups:
            g, text = groups["cutter comp"]
            self.comp.select(g, text, words)
        elif "d" in words:
            raise self.err("D word with no G41/G42 to use it", words["d"][1])
        if "tool length" in groups:
            self.warn("tool length offsets (G43/G49) ignored: Z is not emulated")
        if "coord system" in groups:
            g, text = groups["coord system"]
            if self.comp.active:
                raise self.err("cannot change the coordinate system with cutter radius compensation on", text)
            self._select_coord_system(COORD_INDEX[g])
        if "path control" in groups:
            g, text = groups["path control"]
            if g == G.G64:
                p = words["p"][0] if "p" in words else 0.0
                q = words["q"][0] if "q" in words else p
                if p < 0 or q < 0:
                    raise self.err("G64 P and Q must be >= 0", text)
                self.path_mode, self.path_tol, self.naive_tol = "G64", p, q
            else:
                self.path_mode = "G61" if g == G.G61 else "G61.1"
        if "distance" in groups:
            self.absolute = groups["distance"][0] == G.G90
        if "ijk" in groups:
            self.ijk_absolute = groups["ijk"][0] == G.G90_1

    def _set_units(self, new: float, text: str):
        """G20/G21: positions, offsets and tolerances follow into the new units."""
        if new == self.units:
            return
        if self.comp.active:
            raise self.err("cannot change units with cutter radius compensation on", text)
        r = self.units / new
        self.pos = [v * r for v in self.pos]
        self.g5x = [v * r for v in self.g5x]
        self.g92 = [v * r for v in self.g92]
        self.path_tol *= r
        self.naive_tol *= r
        self.units = new

    def _offsets(self, b: Block):
        """Step 24: G10, G28/G30 (and .1), G92 (and .1-.3), G52."""
        words, axis_words, nonmodal = b.words, b.axis_words, b.nonmodal
        if "@" in words or "^" in words:
            self._polar(words, axis_words)
        if nonmodal in USES_AXIS_WORDS and b.motion is not None and axis_words:
            raise self.err("two G codes that both use axis words in one block", b.motion[1])
        if nonmodal is None:
            return
        text = b.text("non-modal")
        if nonmodal == G.G10:
            self._g10(words, text)
        elif nonmodal in (G.G28, G.G30):
            self._g28(nonmodal, axis_words, text)
        elif nonmodal in (G.G28_1, G.G30_1):
            base = P.G28_BASE if nonmodal == G.G28_1 else P.G30_BASE
            xm, ym = self.from_prog(self.pos[0], self.pos[1])
            self.num[base] = xm / self.native
            self.num[base + 1] = ym / self.native
        elif nonmodal == G.G92:
            self._g92(axis_words, text)
        elif nonmodal == G.G52:
            self._g52(axis_words, text)
        elif nonmodal in (G.G92_1, G.G92_2, G.G92_3):
            self._g92_reset(nonmodal)

    def _motion(self, b: Block):
        """Step 25: the motion mode, then a move if the block has axis words
        (or a full circle with only I/J); words only a motion uses are refused
        without one."""
        words, axis_words, nonmodal, motion = b.words, b.axis_words, b.nonmodal, b.motion
        prev_motion = self.motion
        if "retract" in b.groups:
            self.retract = "G98" if b.code("retract") == G.G98 else "G99"
        if motion is not None:
            self.motion = None if motion[0] == G.G80 else motion[0]
            if motion[0] == G.G5_3:  # G5.3: the NURBS is cut now (rs274/splines.py)
                splines.g53_close(self, motion[1])
                self.motion = None
        g53 = nonmodal == G.G53
        if (motion is not None or axis_words) and self.motion not in cycles.CYCLES:
            self.cycle_il = None  # a series of cycles ends with any other motion (LinuxCNC's cycle_il_flag)
        if self.motion in cycles.CYCLES and (axis_words or motion is not None) and nonmodal not in USES_AXIS_WORDS:
            cycles.run(
                self, words, axis_words, prev_motion, motion[1] if motion else next(iter(axis_words.values()))[1]
            )
        elif axis_words and nonmodal not in USES_AXIS_WORDS:
            if self.motion is None:
                raise self.err(
                    "axis words without a G code that uses them (no G0/G1/G2/G3 in effect)",
                    next(iter(axis_words.values()))[1],
                )
            self.move(words, axis_words, motion[1] if motion else next(iter(axis_words.values()))[1], g53)
        elif self.motion == G.G5_2 and not axis_words and (motion is not None or "p" in words or "l" in words):
            splines.g52_point(self, words, None, motion[1] if motion else "", axis=False)  # G5.2 P L
        elif motion is not None and self.motion in ARCS and not axis_words and ("i" in words or "j" in words):
            # a full circle with only I/J (end point = start point)
            self.move(words, {}, motion[1], g53)
        else:
            if motion is not None and self.motion in ARCS and "r" in words:
                raise self.err(
                    f"{g_text(self.motion)} R arc without X or Y: an R arc cannot be a full circle; use I/J",
                    words["r"][1],
                )
            for a in "ijkr":
                if a in words and not (nonmodal == G.G10 and a == "r"):
                    raise self.err(f"{a.upper()} word with no G2/G3 motion to use it", words[a][1])
            if g53:
                raise self.err("G53 without axis words", b.text("non-modal"))

    # -------------------------------------------------------- G10, G28, G92

    def _polar(self, words, axis_words):
        """``@`` radius and ``^`` angle [deg] about the program origin; in G91
        they add to the current point's radius and angle (as LinuxCNC)."""
        if "x" in words or "y" in words:
            raise self.err("polar coordinates (@ ^) together with X or Y", (words.get("@") or words["^"])[1])
        cx, cy = self.pos[0], self.pos[1]
        r0, a0 = math.hypot(cx, cy), math.atan2(cy, cx)
        if self.absolute:
            r = words["@"][0] if "@" in words else r0
            a = math.radians(words["^"][0]) if "^" in words else a0
        else:
            r = r0 + (words["@"][0] if "@" in words else 0.0)
            a = a0 + (math.radians(words["^"][0]) if "^" in words else 0.0)
        text = (words.get("@") or words["^"])[1]
        # as absolute X/Y words (the distance mode was applied here)
        x, y = r * math.cos(a), r * math.sin(a)
        if not self.absolute:
            x, y = x - cx, y - cy
        axis_words["x"] = (x, text)
        axis_words["y"] = (y, text)

    def _g10(self, words, text):
        if "l" not in words:
            raise self.err("G10 needs an L word (L2 or L20 for work offsets)", text)
        L = round(words["l"][0])
        if L in (1, 10, 11):
            self.warn("G10 L1/L10/L11 (tool table) ignored")
            return
        if L not in (2, 20):
            raise self.err(f"G10 L{L} is not supported (L2, L20)", words["l"][1])
        if "p" not in words:
            raise self.err(f"G10 L{L} needs a P word (coordinate system 0-9)", text)
        p = round(words["p"][0])
        if not 0 <= p <= 9 or abs(words["p"][0] - p) > 1e-4:
            raise self.err("G10 P must be 0 (the current system) or 1-9 (G54-G59.3)", words["p"][1])
        k = self.coord_system if p == 0 else p
        base = P.coord_base(k)
        for i, a in enumerate("xyz"):
            if a not in words:
                continue
            v = words[a][0]
            if L == 2:
                off = v
            else:
                # L20: the current position becomes v in that system
                cur = (
                    self.pos[i]
                    + self.g92[i]
                    + (self.g5x[i] if k == self.coord_system else self.native_to_units(self.num.get(base + i, 0.0)))
                )
                if k != self.coord_system:
                    cur = self.pos[i] + self.g92[i] + self.g5x[i]
                off = cur - v - self.g92[i]
            self.num[base + i] = self.units_to_native(off)
        if "r" in words:
            self.num[base + 9] = words["r"][0]
        if k == self.coord_system:
            self._select_coord_system(k)

    def _g28(self, g, axis_words, text):
        base = P.G28_BASE if g == G.G28 else P.G30_BASE
        # intermediate point (program coordinates, current distance mode)
        tgt = list(self.pos)
        for i, a in enumerate("xyz"):
            if a in axis_words:
                v = axis_words[a][0]
                tgt[i] = v if self.absolute else self.pos[i] + v
        if self.comp.active:
            raise self.err("G28/G30 with cutter radius compensation on", text)
        self.rapid_to(tgt[0], tgt[1], tgt[2])
        home = [self.native_to_units(self.num.get(base + i, 0.0)) * self.units for i in range(3)]  # mm
        hx, hy = self.to_prog(home[0], home[1])
        end = list(self.pos)
        if not axis_words:
            end[0], end[1] = hx, hy
        else:
            if "x" in axis_words:
                end[0] = hx
            if "y" in axis_words:
                end[1] = hy
        self.rapid_to(end[0], end[1], end[2])

    def _g92(self, axis_words, text):
        if self.comp.active:
            raise self.err("cannot change axis offsets with cutter radius compensation on", text)
        if not axis_words:
            raise self.err("G92 needs at least one axis word", text)
        g92 = list(self.g92)
        for i, a in enumerate("xyz"):
            if a in axis_words:
                g92[i] = self.pos[i] + self.g92[i] - axis_words[a][0]
        self._change_offsets(g92=g92)
        for i in range(3):
            self.num[P.G92_BASE + i] = self.units_to_native(self.g92[i])
        self.num[P.G92_FLAG] = 1.0

    def _g52(self, axis_words, text):
        """G52: a local offset, kept in LinuxCNC's G92 offset (axis offset = the value)."""
        if self.comp.active:
            raise self.err("cannot change axis offsets with cutter radius compensation on", text)
        g92 = list(self.g92)
        for i, a in enumerate("xyz"):
            if a in axis_words:
                g92[i] = axis_words[a][0]
        self._change_offsets(g92=g92)
        for i in range(3):
            self.num[P.G92_BASE + i] = self.units_to_native(self.g92[i])
        self.num[P.G92_FLAG] = 1.0

    def _g92_reset(self, g):
        if g in (G.G92_1, G.G92_2):
            self._change_offsets(g92=[0.0, 0.0, 0.0])
            if g == G.G92_1:
                for i in range(9):
                    self.num[P.G92_BASE + i] = 0.0
            self.num[P.G92_FLAG] = 0.0
        else:  # G92.3: restore from the parameters
            self._change_offsets(g92=[self.native_to_units(self.num.get(P.G92_BASE + i, 0.0)) for i in range(3)])
            self.num[P.G92_FLAG] = 1.0

    # ---------------------------------------------------------------- motion

    def move(self, words, axis_words, mtext, g53):
        tgt = list(self.pos)
        if g53:
            if not self.absolute:
                raise self.err("G53 with incremental distance mode (G91)", mtext)
            if self.motion not in STRAIGHT:
                raise self.err("G53 only with G0 or G1", mtext)
            if self.comp.active:
                raise self.err("G53 with cutter radius compensation on", mtext)
            xm, ym = self.from_prog(self.pos[0], self.pos[1])
            if "x" in axis_words:
                xm = axis_words["x"][0] * self.units
            if "y" in axis_words:
                ym = axis_words["y"][0] * self.units
            tgt[0], tgt[1] = self.to_prog(xm, ym)
            if "z" in axis_words:
                tgt[2] = axis_words["z"][0] - self.g5x[2] - self.g92[2]
        else:
            # with compensation on, missing and incremental axes start from
            # the programmed point, not the tool's (LinuxCNC find_ends)
            base = self.comp.prog if self.comp.on else self.pos
            tgt = list(base)
            for i, a in enumerate("xyz"):
                if a in axis_words:
                    v = axis_words[a][0]
                    tgt[i] = v if self.absolute else base[i] + v
        m = self.motion
        if m in STRAIGHT:
            for a in "ijkr":
                if a in words:
                    raise self.err(f"{a.upper()} word with {g_text(m)} (only G2/G3 use it)", words[a][1])
            if m == G.G1:
                self.check_feed(mtext)
            self.comp.straight(m == 0, tgt, mtext)
            return
        if m in ARCS:
            if self.plane != G.G17:
                raise self.err(
                    f"{g_text(m)} arcs in the {'XZ (G18)' if self.plane == G.G18 else 'YZ (G19)'} plane are "
                    "not possible on an XY machine",
                    mtext,
                )
            self.check_feed(mtext)
            self.comp.arc(m == G.G3, tgt, words, mtext)
            return
        if m in (G.G5, G.G5_1):
            splines.g5(self, words, tgt, mtext)
            return
        if m == G.G5_2:
            splines.g52_point(self, words, tgt, mtext, axis=True)
            return
        raise self.err(f"motion mode {g_text(m)} is not supported", mtext)

    def check_feed(self, mtext):
        if self.feed <= 0.0:
            raise self.err(
                f"cannot do {g_text(self.motion)} with zero feed rate: give F before the first cutting move", mtext
            )
        f = self.feed_mm
        if f < self.min_feed:
            raise self.err(
                f"feed {f:.3g} mm/min is below the smallest feed this emulator runs ({self.min_feed:g} mm/min)", mtext
            )

    def feed_m_s(self) -> float:
        f = self.feed_mm
        if self.max_feed is not None and f > self.max_feed:
            self.warn(f"feed above the machine's maximum {self.max_feed:g} mm/min: clamped to it, as a controller does")
            f = self.max_feed
        return f * MM_PER_MIN

    def _cut_state(self) -> dict:
        key = (self.speed, self.spindle, self.path_mode, self.path_tol, self.naive_tol, self.units)
        if key != self._cut_key:
            u = self.units * MM
            self._cut_key = key
            self._cut = dict(
                power=self.speed,
                laser_mode=self.spindle,
                path_mode=self.path_mode,
                path_tol_m=self.path_tol * u,
                naive_tol_m=self.naive_tol * u,
            )
        return self._cut

    _cut_key: tuple | None = None
    _cut: dict = {}

    def note_z(self, z_new):
        if z_new != self.pos[2]:
            self.warn("Z motion ignored (a 2-axis XY machine: focus/torch height is not emulated)")

    # canonical motion, program coordinates in current units ----------------

    def _append(self, seg):
        if len(self.segments) >= self.max_segments:
            raise self.err(
                f"the program makes more than {self.max_segments:,} segments (about "
                f"{self.max_segments * SEGMENT_BYTES / 1e9:.1f} GB): refused; split the program"
            )
        self.segments.append(seg)

    def _last_end(self, x, y):
        if self.segments:
            return self.segments[-1].end
        xm, ym = self.from_prog(x, y)
        return (xm * MM, ym * MM)

    def rapid_to(self, x, y, z):
        """STRAIGHT_TRAVERSE (no compensation)."""
        self.emit_line(True, x, y, z)

    def emit_line(self, rapid, x, y, z, line_no=None, feed=None, state=None):
        self.note_z(z)
        start = self._last_end(self.pos[0], self.pos[1])
        xm, ym = self.from_prog(x, y)
        end = (xm * MM, ym * MM)
        self.pos = [x, y, z]
        if math.hypot(end[0] - start[0], end[1] - start[1]) <= ZERO_LENGTH_M:
            return
        if rapid:
            feed = self.rapid_feed * MM_PER_MIN
        elif feed is None:
            feed = self.feed_m_s()
        self._append(
            Line(
                start,
                end,
                feed,
                rapid=rapid,
                line_no=self.line_no if line_no is None else line_no,
                **(state or self._cut_state()),
            )
        )

    def emit_arc(self, ccw, x, y, z, cx, cy, turns, line_no=None, feed=None, state=None):
        """ARC_FEED in XY: end (x, y), centre (cx, cy) in program coordinates;
        ``turns`` >= 1 as LinuxCNC counts them (full circles + the partial arc)."""
        if z != self.pos[2]:
            self.warn("helix: the Z part of a G2/G3 is ignored, the XY arc is cut")
        start = self._last_end(self.pos[0], self.pos[1])
        xm, ym = self.from_prog(x, y)
        cxm, cym = self.from_prog(cx, cy)
        end = (xm * MM, ym * MM)
        c = (cxm * MM, cym * MM)
        self.pos = [x, y, z]
        n = self.line_no if line_no is None else line_no
        feed = self.feed_m_s() if feed is None else feed
        st = state or self._cut_state()
        same = math.hypot(end[0] - start[0], end[1] - start[1]) <= ZERO_LENGTH_M
        full = turns if same else turns - 1
        r0 = math.hypot(start[0] - c[0], start[1] - c[1])
        if not same and abs(math.hypot(end[0] - c[0], end[1] - c[1]) - r0) > ZERO_LENGTH_M:
            # a LinuxCNC spiral: the radius linear in the angle (rs274/spiral.py)
            spiral.emit_spiral(self, start, end, c, ccw, turns, n, feed, st)
            self.warn(
                "arc end point off its circle (within LinuxCNC's tolerance): cut as LinuxCNC does, a "
                "spiral (radius linear in the angle)"
            )
            return
        for _ in range(full):
            self._append(Arc(start, start, c, ccw, feed, full_circle=True, line_no=n, **st))
        if same:
            return
        self._append(Arc(start, end, c, ccw, feed, line_no=n, **st))

    def emit_dwell(self, secs):
        self.dwells.append(Dwell(len(self.segments) - 1, float(secs), self.line_no))

    # arc geometry as LinuxCNC computes it ---------------------------------

    def arc_center(self, ccw, sx, sy, ex, ey, words, mtext):
        """Centre and turn count of a G2/G3 from (sx, sy) to (ex, ey) in
        program coordinates (LinuxCNC's arc_data_ijk / arc_data_r)."""
        g = "G3" if ccw else "G2"
        turns = 1
        if "p" in words:
            pv, pt = words["p"]
            turns = round(pv)
            if turns < 1 or abs(pv - turns) > 1e-4:
                raise self.err(f"{g} P (number of turns) must be a whole number >= 1", pt)
        if "k" in words:
            raise self.err(f"{g}: K word given for an arc in the XY plane (G17)", words["k"][1])
        has_ij = "i" in words or "j" in words
        rtol = RADIUS_TOL[self.units]
        if "r" in words:
            if has_ij:
                # LinuxCNC: both R and I/J is an error
                raise self.err(f"{g}: give either I/J or R, not both", words["r"][1])
            rv, rt = words["r"]
            if ex == sx and ey == sy:
                raise self.err(f"{g}: an R arc cannot be a full circle (end point equals start point); use I/J", rt)
            ar = abs(rv)
            mx, my = (ex + sx) / 2.0, (ey + sy) / 2.0
            half = math.hypot(mx - ex, my - ey)
            if half - ar > rtol:
                raise self.err(f"{g}: radius R{rv:g} is too small to reach the end point (chord {2 * half:.6g})", rt)
            if ar == 0.0 or half / ar > 1 - TINY:
                half = ar
            if (not ccw and rv > 0) or (ccw and rv < 0):
                theta = math.atan2(ey - sy, ex - sx) - math.pi / 2
            else:
                theta = math.atan2(ey - sy, ex - sx) + math.pi / 2
            t2 = math.asin(half / ar) if ar > 0 else 0.0
            off = ar * math.cos(t2)
            return mx + off * math.cos(theta), my + off * math.sin(theta), turns
        if not has_ij:
            raise self.err(f"{g} needs I/J (centre) or R (radius)", mtext)
        iv = words["i"][0] if "i" in words else None
        jv = words["j"][0] if "j" in words else None
        if self.ijk_absolute:
            if iv is None or jv is None:
                missing = "I" if iv is None else "J"
                raise self.err(f"{g}: {missing} word missing in absolute centre arc (G90.1 needs both I and J)", mtext)
            cx, cy = iv, jv
        else:
            cx = sx + (iv or 0.0)
            cy = sy + (jv or 0.0)
        r1 = math.hypot(cx - sx, cy - sy)
        r2 = math.hypot(cx - ex, cy - ey)
        ijw = words["i"][1] if "i" in words else words["j"][1]
        if r1 < rtol or r2 < rtol:
            raise self.err(f"{g}: zero-radius arc (the centre is on the start or end point)", ijw)
        abs_err = abs(r1 - r2)
        rel_err = abs_err / max(r1, r2)
        atol = SPIRAL_ABS_TOL[self.units]
        if abs_err > atol * 100.0 or (rel_err > SPIRAL_REL_TOL and abs_err > atol):
            endw = words["x"][1] if "x" in words else (words["y"][1] if "y" in words else mtext)
            u = "mm" if self.units == 1.0 else "inch"
            raise self.err(
                f"{g}: radius to the end point differs from the radius to the start point by "
                f"{abs_err:.4g} {u} ({100 * rel_err:.3g} %; LinuxCNC allows {atol:.4g} {u} or "
                f"{100 * SPIRAL_REL_TOL:g} %)",
                endw,
            )
        return cx, cy, turns


def normalise_name(name: str) -> str:
    """A parameter name as LinuxCNC keys it: lower case, no spaces, without
    ``#<`` ``>``."""
    n = "".join(str(name).split()).lower()
    if n.startswith("#<") and n.endswith(">"):
        n = n[2:-1]
    return n


READ_ONLY_NUM: set[int] = set()

PREDEFINED = {
    "_vmajor": lambda s: 2.0,
    "_vminor": lambda s: 9.0,
    "_line": lambda s: s.line_no,
    "_motion_mode": lambda s: -1.0 if s.motion is None else s.motion,
    "_plane": lambda s: s.plane,
    "_ccomp": lambda s: s.comp.gcode,
    "_metric": lambda s: 1.0 if s.units == 1.0 else 0.0,
    "_imperial": lambda s: 1.0 if s.units != 1.0 else 0.0,
    "_absolute": lambda s: 1.0 if s.absolute else 0.0,
    "_incremental": lambda s: 0.0 if s.absolute else 1.0,
    "_inverse_time": lambda s: 0.0,
    "_units_per_minute": lambda s: 1.0,
    "_units_per_rev": lambda s: 0.0,
    "_coord_system": lambda s: COORD_CODE[s.coord_system],
    "_tool_offset": lambda s: 0.0,
    "_retract_r_plane": lambda s: 0.0,
    "_retract_old_z": lambda s: 1.0,
    "_spindle_rpm_mode": lambda s: 1.0,
    "_spindle_css_mode": lambda s: 0.0,
    "_ijk_absolute_mode": lambda s: 1.0 if s.ijk_absolute else 0.0,
    "_lathe_diameter_mode": lambda s: 0.0,
    "_lathe_radius_mode": lambda s: 1.0,
    "_spindle_on": lambda s: 0.0 if s.spindle == "off" else 1.0,
    "_spindle_cw": lambda s: 1.0 if s.spindle == "M3" else 0.0,
    "_mist": lambda s: 0.0,
    "_flood": lambda s: 0.0,
    "_speed_override": lambda s: 1.0,
    "_feed_override": lambda s: 1.0,
    "_adaptive_feed": lambda s: 0.0,
    "_feed_hold": lambda s: 0.0,
    "_feed": lambda s: s.feed,
    "_rpm": lambda s: s.speed,
    "_x": lambda s: s.pos[0],
    "_y": lambda s: s.pos[1],
    "_z": lambda s: s.pos[2],
    "_a": lambda s: 0.0,
    "_b": lambda s: 0.0,
    "_c": lambda s: 0.0,
    "_u": lambda s: 0.0,
    "_v": lambda s: 0.0,
    "_w": lambda s: 0.0,
    "_abs_x": lambda s: s.from_prog(s.pos[0], s.pos[1])[0] / s.units,
    "_abs_y": lambda s: s.from_prog(s.pos[0], s.pos[1])[1] / s.units,
    "_abs_z": lambda s: s.pos[2] + s.g5x[2] + s.g92[2],
    "_current_tool": lambda s: s.tool,
    "_current_pocket": lambda s: s.tool,
    "_selected_tool": lambda s: s.selected_tool,
    "_selected_pocket": lambda s: s.selected_tool,
    "_value": lambda s: s.value,
    "_value_returned": lambda s: s.value_returned,
    "_call_level": lambda s: len(s.frames),
    "_remap_level": lambda s: 0.0,
    "_task": lambda s: 0.0,
}

__all__ = ["Interpreter", "normalise_name", "INCH_MM", "ZERO_LENGTH_M"]
