"""Canned cycles G73, G81-G83, G85-G89 (G80 cancels), as LinuxCNC's
interpreter runs them in the XY plane, for a 2-axis machine: the XY
positioning between the holes is emulated (rapids, as LinuxCNC moves), the
Z motion of the cycle is reported as ignored (the interpreter's one warning
about Z), a dwell P becomes a dwell.

LinuxCNC's modal rules (``convert_cycle``, ``convert_cycle_xy``):

- R (the retract plane) and Z (the bottom) are needed on the first block of
  a cycle; the following blocks in the same cycle mode take the last R and
  Z. L repeats the cycle (default 1, L0 refused); P (G82, G86, G88, G89:
  dwell [s]) and Q (G73, G83: peck depth > 0) likewise on the first block.
- G90: X, Y, R and Z absolute. G91: X and Y are increments, applied on
  every repeat (L holes in a row), R from the initial level, Z from R.
- The initial level is the Z where a series of cycles starts; G98 retracts
  to it (when above R), G99 (LinuxCNC's default) to R.
- Each repeat: a traverse in XY (at the initial Z above R on the first
  repeat, else at the clearance level), then the cycle's Z moves at that
  point (G87 also moves to its I J offset and back).
- G86, G87, G88 need the spindle (the laser) on, as LinuxCNC requires;
  G88 stops the program for the operator (the emulator does not stop: one
  warning). Cutter compensation on, zero feed, R below Z, another plane
  than XY are refused, in one line naming file and line.

G84 (tapping) and G76 (threading) are spindle-synchronised and refused.
"""

from __future__ import annotations

import math

#: the canned cycles run here (x10 G codes); G80 cancels them
CYCLES = frozenset({730, 810, 820, 830, 850, 860, 870, 880, 890})
DWELL_CYCLES = {820: "G82", 860: "G86", 880: "G88", 890: "G89"}
PECK_CYCLES = {730: "G73", 830: "G83"}
#: LinuxCNC's G73 back-off after each peck (G83_RAPID_DELTA: 0.010 inch)
RAPID_DELTA_IN = 0.010


def _name(g: int) -> str:
    return f"G{g / 10:g}"


def run(it, words, axis_words, prev_motion, mtext):
    """One block of canned cycle ``it.motion`` (module docstring)."""
    m = it.motion
    name = _name(m)
    if it.plane != 170:
        raise it.err(
            f"{name} in the {'XZ (G18)' if it.plane == 180 else 'YZ (G19)'} plane: canned cycles drill "
            "along Z here (G17), this XY machine has no other",
            mtext,
        )
    if it.comp.active:
        raise it.err(f"{name}: cannot use canned cycles with cutter radius compensation on", mtext)
    if it.feed <= 0.0:
        raise it.err(f"{name}: cannot feed with zero feed rate (give F first)", mtext)
    first = prev_motion != m
    if "r" in words:
        r_num = words["r"][0]
    elif not first:
        r_num = it.cycle_r
    else:
        raise it.err(f"{name} without R: the first block of a canned cycle needs R (the retract plane)", mtext)
    L = 1
    if "l" in words:
        lv = words["l"][0]
        if lv != round(lv) or lv < 0:
            raise it.err(f"{name}: L (repeats) must be a whole number", words["l"][1])
        if lv == 0:
            raise it.err(f"{name}: cannot do zero repeats of a canned cycle (L0)", words["l"][1])
        L = int(round(lv))
    if first and "z" not in words:
        raise it.err(f"{name} without Z: the first block of a canned cycle needs Z (the hole's bottom)", mtext)
    z_num = words["z"][0] if "z" in words else it.cycle_cc
    p = q = None
    if m in DWELL_CYCLES:
        if first and "p" not in words:
            raise it.err(f"{name} without P: the dwell time [s] is needed on its first block", mtext)
        p = words["p"][0] if "p" in words else it.cycle_p
        if p < 0:
            raise it.err(f"{name}: negative dwell time P", words["p"][1])
    if m in PECK_CYCLES:
        if first and "q" not in words:
            raise it.err(f"{name} without Q: the peck depth is needed on its first block", mtext)
        q = words["q"][0] if "q" in words else it.cycle_q
        if q <= 0:
            raise it.err(f"{name}: the peck depth Q must be > 0", words["q"][1] if "q" in words else mtext)
    ij = None
    if m == 870:
        if first:
            for a in "ijk":
                if a not in words:
                    raise it.err(f"G87 without {a.upper()}: the back-boring offset I, J and K are needed", mtext)
        ij = tuple(words[a][0] if a in words else it.cycle_ijk[n] for n, a in enumerate("ijk"))
        it.cycle_ijk = ij
    if m in (860, 870, 880) and it.spindle == "off":
        raise it.err(f"{name}: spindle (laser) not turning: {name} needs M3 or M4 (as LinuxCNC)", mtext)
    if it.cycle_il is None:
        it.cycle_il = it.pos[2]
    old_cc = it.cycle_il
    x, y = it.pos[0], it.pos[1]
    polar = None
    if it.absolute:
        dx = dy = 0.0
        r, cc = r_num, z_num
        x = axis_words["x"][0] if "x" in axis_words else x
        y = axis_words["y"][0] if "y" in axis_words else y
    else:
        dx = axis_words["x"][0] if "x" in axis_words else 0.0
        dy = axis_words["y"][0] if "y" in axis_words else 0.0
        if "@" in words or "^" in words:  # polar increments, applied about the origin on every repeat
            dx = dy = 0.0
            polar = (words["@"][0] if "@" in words else 0.0, math.radians(words["^"][0]) if "^" in words else 0.0)
        r = r_num + old_cc
        cc = r + z_num
    if r < cc:
        raise it.err(f"{name}: R ({r:g}) is below the hole's bottom Z ({cc:g})", mtext)
    current_cc = it.pos[2]
    it.cycle_used = True
    saved_mode = it.path_mode
    it.path_mode = "G61"  # LinuxCNC runs a cycle in exact path mode
    try:
        if old_cc < r:
            it.emit_line(True, it.pos[0], it.pos[1], r)
            old_cc = current_cc = r
        clear = r if it.retract == "G99" else old_cc
        for rep in range(L):
            x, y = x + dx, y + dy
            if polar is not None:
                if x == 0.0 and y == 0.0:
                    raise it.err(f"{name}: incremental polar motion (@ ^) is indeterminate at the origin", mtext)
                rad, th = math.hypot(x, y) + polar[0], math.atan2(y, x) + polar[1]
                x, y = rad * math.cos(th), rad * math.sin(th)
            if rep == 0 and current_cc > r:
                it.emit_line(True, x, y, current_cc)
                it.emit_line(True, x, y, r)
            else:
                it.emit_line(True, x, y, clear)
                if clear > r:
                    it.emit_line(True, x, y, r)
            _body(it, m, x, y, r, clear, cc, p, q, ij)
    finally:
        it.path_mode = saved_mode
    it.cycle_cc, it.cycle_r = z_num, r_num
    if p is not None:
        it.cycle_p = p
    if q is not None:
        it.cycle_q = q


def _body(it, m, x, y, r, clear, bottom, p, q, ij):
    """The Z part of one hole at (x, y) (no XY motion but G87's offset)."""
    feed = lambda z: it.emit_line(False, x, y, z)  # noqa: E731
    rapid = lambda z: it.emit_line(True, x, y, z)  # noqa: E731
    if m == 810:
        feed(bottom)
        rapid(clear)
    elif m in (820, 860):
        feed(bottom)
        it.emit_dwell(p)
        rapid(clear)
    elif m in (730, 830):
        back = RAPID_DELTA_IN * 25.4 / it.units  # 0.010 inch in program units
        depth = r - q
        n = 0
        while depth > bottom and n < 100000:
            feed(depth)
            rapid(r if m == 830 else depth + back)
            if m == 830:
                rapid(depth + back)
            depth -= q
            n += 1
        feed(bottom)
        rapid(clear)
    elif m == 850:
        feed(bottom)
        feed(r)
        rapid(clear)
    elif m == 870:
        i, j, k = ij
        top = k if it.absolute else bottom + k
        ox, oy = x + i, y + j
        it.emit_line(True, ox, oy, r)
        it.emit_line(True, ox, oy, bottom)
        it.emit_line(True, x, y, bottom)
        feed(top)
        feed(bottom)
        it.emit_line(True, ox, oy, bottom)
        it.emit_line(True, ox, oy, clear)
        it.emit_line(True, x, y, clear)
    elif m == 880:
        feed(bottom)
        it.emit_dwell(p)
        it.warn("G88 stops the program for the operator to retract (a program stop): the emulator does not stop")
    elif m == 890:
        feed(bottom)
        it.emit_dwell(p)
        feed(clear)
