"""LinuxCNC tool tables (``T1 P1 D0.125 Z+0.511 ;comment``): the diameters
G41/G42 compensate by (half of D), in the machine's native units."""

from __future__ import annotations

import math
import re
from pathlib import Path

from cnc_base.files import InputFileError, read_input_bytes
from cnc_interp.rs274.errors import GCodeError

_WORD_RE = re.compile(r"([A-Za-z])\s*([+-]?(?:\d+\.?\d*|\.\d+))")


def read_tool_table(path: str | Path) -> dict[int, float]:
    """``{tool number: diameter}`` of a LinuxCNC tool table file."""
    try:
        text = read_input_bytes(path, "tool table").decode("utf-8", errors="replace")
    except InputFileError as exc:
        raise GCodeError(str(path), 0, exc.reason) from None
    table: dict[int, float] = {}
    for n, raw in enumerate(text.splitlines(), start=1):
        code = raw.split(";", 1)[0].strip()
        if not code:
            continue
        words = {m.group(1).upper(): float(m.group(2)) for m in _WORD_RE.finditer(code)}
        if "T" not in words:
            raise GCodeError(str(path), n, "tool table line without a T word", code[:20])
        d = words.get("D", 0.0)
        if not (math.isfinite(d) and d >= 0):
            raise GCodeError(str(path), n, "tool diameter D must be >= 0", code[:20])
        table[int(words["T"])] = d
    return table
