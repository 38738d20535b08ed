"""Cutter (kerf) radius compensation G40/G41/G42/G41.1/G42.1, and the path
from the interpreter to the segments.

Without compensation every move goes straight to the interpreter's canonical
output (:meth:`Interpreter.emit_line`, :meth:`Interpreter.emit_arc`).
"""

from __future__ import annotations

import math


class Compensator:
    """The motion path of the interpreter (see the module doc)."""

    def __init__(self, interp):
        self.it = interp
        self.side = 0  # 0 off, +1 left (G41), -1 right (G42)
        self.radius = 0.0  # current units
        self.gcode = 400.0

    @property
    def active(self) -> bool:
        return self.side != 0

    def select(self, g: int, text: str, words: dict):
        it = self.it
        if g == 400:
            self.side = 0
            self.gcode = 400.0
            return
        raise it.err("cutter radius compensation (G41/G42) is not supported yet", text)

    def dwell(self, secs: float):
        self.it.emit_dwell(secs)

    def straight(self, rapid: bool, tgt, mtext):
        self.it.emit_line(rapid, tgt[0], tgt[1], tgt[2])

    def arc(self, ccw: bool, tgt, words, mtext):
        it = self.it
        sx, sy = it.pos[0], it.pos[1]
        cx, cy, turns = it.arc_center(ccw, sx, sy, tgt[0], tgt[1], words, mtext)
        it.emit_arc(ccw, tgt[0], tgt[1], tgt[2], cx, cy, turns)

    def flush(self):
        pass


__all__ = ["Compensator"]
