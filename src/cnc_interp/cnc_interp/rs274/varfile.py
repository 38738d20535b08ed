"""LinuxCNC parameter files (``[RS274NGC]PARAMETER_FILE``, e.g. ``sim.var``):
one ``NUMBER VALUE`` a line, the numbered parameters the interpreter starts
with (G28/G30 positions, G92 and work offsets, in machine units)."""

from __future__ import annotations

import math
from pathlib import Path

from cnc_interp.rs274.errors import GCodeError
from cnc_interp.rs274.params import MAX_PARAMETERS


def read_parameter_file(path: str | Path) -> dict[int, float]:
    """``{parameter number: value}`` of a LinuxCNC parameter file."""
    try:
        text = Path(path).read_text(encoding="utf-8", errors="replace")
    except OSError as exc:
        raise GCodeError(str(path), 0, f"cannot read the parameter file: {exc.strerror or exc}") from None
    out: dict[int, float] = {}
    for n, raw in enumerate(text.splitlines(), start=1):
        words = raw.split()
        if not words or words[0].startswith(("#", ";")):
            continue
        try:
            k, v = int(words[0]), float(words[1])
        except (ValueError, IndexError):
            raise GCodeError(str(path), n, "a parameter file line is NUMBER VALUE", raw.strip()[:20]) from None
        if not 1 <= k < MAX_PARAMETERS or not math.isfinite(v):
            raise GCodeError(
                str(path), n, f"parameter number must be 1..{MAX_PARAMETERS - 1} with a finite value", raw.strip()[:20]
            )
        out[k] = v
    return out
