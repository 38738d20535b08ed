"""LinuxCNC's standalone interpreter ``rs274`` as an oracle.

``rs274 -g -t TOOLS FILE`` prints the canonical machining calls of a program,
one per line (``STRAIGHT_TRAVERSE(x, y, z, a, b, c)``, ``STRAIGHT_FEED(...)``,
``ARC_FEED(end1, end2, centre1, centre2, rotation, end3, a, b, c)``,
``DWELL(s)``, ``SET_FEED_RATE(f)``, ``USE_LENGTH_UNITS(...)``,
``SET_G5X_OFFSET(i, x, y, z, ...)``, ``SET_G92_OFFSET(x, y, z, ...)``,
``SET_XY_ROTATION(deg)``, ``SELECT_PLANE(...)``) with 4 decimals, in program
coordinates of the current units. The canonical layer turns them into machine
coordinates as LinuxCNC's does: ``R(theta) (p + g92) + g5x``, each offset in
the units it was set in. On an error rs274 prints the message and the line's
text, and exits 1.

:func:`oracle_moves` gives the motion as machine-coordinate millimetre
"moves", in the form :func:`our_moves` gives for a :class:`Program`:
``("T", x, y)`` rapid, ``("F", x, y, feed_mm_min)`` line,
``("A", x, y, cx, cy, ccw, feed_mm_min)`` arc, ``("D", seconds, n_moves_before)``.
rs274's ARC_FEED with |rotation| = n > 1 is expanded into n - 1 full circles
and the partial arc, as the emulator represents it; the emulator's spiral
(an arc on the start circle and its radial step, ``Line.spiral_closure``) is
merged back into one arc to the programmed end point, as LinuxCNC's. Moves without XY motion are dropped on both
sides (Z is not emulated).
"""

from __future__ import annotations

import contextlib
import fcntl
import math
import re
import shutil
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

RS274 = shutil.which("rs274")
NCFILES = Path("/usr/share/linuxcnc/ncfiles")
INCH = 25.4
_CALL_RE = re.compile(r"^\s*\d+\s+N[.\d]*\s+([A-Z_0-9]+)\((.*)\)\s*$")
#: rs274 prints 4 decimals: half a unit of the last digit for the point and
#: each of the two offsets it is added to
PRINT_TOL = 1.5e-4


@dataclass
class OracleRun:
    ok: bool
    moves: list
    message: str  # the error message (rs274's), '' if ok
    line_text: str  # the text of the line rs274 refused
    xy_only: bool  # no A/B/C/U/V/W motion and no arcs outside the XY plane
    inch: bool  # any move in inch units (for the tolerance)


@contextlib.contextmanager
def _one_rs274_at_a_time():
    """rs274 runs one at a time on this host: two at once (two pytest-xdist
    workers with different tool tables) were seen to give one of them the
    other's tools ("Requested tool 4 not found in the tool table" for
    comp311.ngc, whose table has tool 4), as LinuxCNC keeps the tool data
    in a shared place. A file lock in the temporary directory serialises them."""
    with open(Path(tempfile.gettempdir()) / "cnc-tests-rs274.lock", "w") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


def run_rs274(path: Path, tool_table: Path | None = None, cwd: Path | None = None, timeout_s: float = 20.0,
              extra=()) -> OracleRun:
    """Run ``rs274`` on ``path`` and parse its canonical output."""
    cmd = [RS274, "-g", *extra]
    if tool_table is not None:
        cmd += ["-t", str(tool_table)]
    cmd.append(str(Path(path).name if cwd else path))
    for _attempt in range(2):
        with _one_rs274_at_a_time():
            p = subprocess.run(cmd, stdin=subprocess.DEVNULL, capture_output=True, text=True, errors="replace",
                               cwd=cwd, timeout=timeout_s)
        # rs274 always names what it refuses; a failure that prints nothing (seen once
        # on a machine at load 12) is the process, not the program: run it once more
        said = [ln for ln in p.stderr.splitlines() if ln.strip() and ln.strip() != "executing"]
        if p.returncode == 0 or (p.returncode > 0 and said):
            break
    out = p.stdout.splitlines() + p.stderr.splitlines()
    calls = []
    other = []
    for line in out:
        m = _CALL_RE.match(line)
        if m:
            calls.append((m.group(1), m.group(2)))
        elif line.strip() and line.strip() != "executing":
            other.append(line)
    moves, xy_only, inch = _moves(calls)
    ok = p.returncode == 0
    message = other[-2].strip() if (not ok and len(other) >= 2) else (other[-1].strip() if not ok and other else "")
    line_text = other[-1].strip() if not ok and other else ""
    return OracleRun(ok, moves, message, line_text, xy_only, inch)


def _nums(args: str) -> list:
    out = []
    for a in args.split(","):
        a = a.strip()
        try:
            out.append(float(a))
        except ValueError:
            out.append(a)
    return out


def _moves(calls):
    u = 1.0
    g5x = [0.0, 0.0]
    g92 = [0.0, 0.0]
    rot = 0.0
    feed = 0.0
    plane = "XY"
    cur = None  # machine mm
    moves = []
    xy_only = True
    inch = False

    def machine(x, y):
        x, y = x * u + g92[0], y * u + g92[1]
        if rot:
            t = math.radians(rot)
            x, y = x * math.cos(t) - y * math.sin(t), x * math.sin(t) + y * math.cos(t)
        return x + g5x[0], y + g5x[1]

    for name, args in calls:
        a = _nums(args)
        if name == "USE_LENGTH_UNITS":
            u = INCH if "INCH" in args else 1.0
        elif name == "SET_G5X_OFFSET":
            g5x = [a[1] * u, a[2] * u]
        elif name == "SET_G92_OFFSET":
            g92 = [a[0] * u, a[1] * u]
        elif name == "SET_XY_ROTATION":
            rot = a[0]
        elif name == "SET_FEED_RATE":
            feed = a[0] * u
        elif name == "SELECT_PLANE":
            plane = args.replace("CANON_PLANE_", "")
        elif name in ("STRAIGHT_TRAVERSE", "STRAIGHT_FEED", "ARC_FEED"):
            if u != 1.0:
                inch = True
            extra = a[3:] if name != "ARC_FEED" else a[6:]
            if any(isinstance(v, float) and v != 0.0 for v in extra):
                xy_only = False
            if name == "ARC_FEED" and plane != "XY":
                xy_only = False
                continue
            x, y = machine(a[0], a[1])
            if cur is None:
                cur = (0.0, 0.0)  # the machine starts at its origin
            if name == "ARC_FEED":
                cx, cy = machine(a[2], a[3])
                n = int(a[4])
                moves.extend(_expand_arc(cur, (x, y), (cx, cy), n, feed))
                cur = (x, y)
                continue
            if math.hypot(x - cur[0], y - cur[1]) <= 1e-6:
                cur = (x, y)
                continue
            moves.append(("T", x, y) if name == "STRAIGHT_TRAVERSE" else ("F", x, y, feed))
            cur = (x, y)
        elif name == "NURBS_FEED":  # rs274 prints only the number of control points (G5, G5.1, G5.2)
            moves.append(("S", int(a[0])))
            cur = (math.nan, math.nan)  # its end point is not printed
        elif name == "DWELL":
            moves.append(("D", a[0]))
    return moves, xy_only, inch


def _expand_arc(start, end, c, rot, feed):
    ccw = rot > 0
    n = abs(rot)
    same = math.hypot(end[0] - start[0], end[1] - start[1]) <= 1e-6
    out = []
    full = n if same else n - 1
    for _ in range(full):
        out.append(("A", start[0], start[1], c[0], c[1], ccw, feed))
    if same:
        return out
    out.append(("A", end[0], end[1], c[0], c[1], ccw, feed))
    return out


def our_moves(program, splines=(), spirals=()) -> list:
    """A :class:`Program` as oracle moves (mm, mm/min; dwells in order);
    ``splines`` (``ParsedProgram.splines``): the segments of each spline
    become one ``("S", control points)``, as rs274 prints a NURBS_FEED;
    ``spirals`` (``ParsedProgram.spirals``): the biarcs of each spiral arc
    become the one ARC_FEED rs274 prints (its end point, centre and turns)."""
    from cnc_interp.program.geometry import Arc

    dw = {}
    for d in program.dwells:
        dw.setdefault(d.after_segment, []).append(d.duration_s)
    out = [("D", s) for s in dw.get(-1, [])]
    spline_at = {first: (end, n) for first, end, n in splines}
    spiral_at = {first: (end, c, ccw, turns) for first, end, c, ccw, turns in spirals}
    skip_to = -1
    for i, s in enumerate(program.segments):
        if i < skip_to:
            out.extend(("D", t) for t in dw.get(i, []))
            continue
        if i in spiral_at:
            skip_to, c, ccw, turns = spiral_at[i]
            st, en = program.segments[i].start, program.segments[skip_to - 1].end
            out.extend(_expand_arc((st[0] * 1e3, st[1] * 1e3), (en[0] * 1e3, en[1] * 1e3),
                                   (c[0] * 1e3, c[1] * 1e3), turns if ccw else -turns, s.feed_m_s * 60e3))
            out.extend(("D", t) for t in dw.get(i, []))
            continue
        if i in spline_at:
            skip_to, n = spline_at[i]
            e = program.segments[skip_to - 1].end
            out.append(("S", n, e[0] * 1e3, e[1] * 1e3))
            out.extend(("D", t) for t in dw.get(i, []))
            continue
        x, y = s.end[0] * 1e3, s.end[1] * 1e3
        f = s.feed_m_s * 60e3
        if getattr(s, "spiral_closure", False):
            # LinuxCNC's spiral arc is this emulator's arc + radial step: one ARC_FEED
            out[-1] = out[-1][:1] + (x, y) + out[-1][3:]
        elif isinstance(s, Arc):
            out.append(("A", x, y, s.center[0] * 1e3, s.center[1] * 1e3, s.ccw, f))
        elif s.rapid:
            out.append(("T", x, y))
        else:
            out.append(("F", x, y, f))
        out.extend(("D", t) for t in dw.get(i, []))
    return out


def compare_moves(ours: list, theirs: list, tol_mm: float, feed_rel: float = 1e-9) -> str:
    """'' when the two agree (points and centres to ``tol_mm``, feeds to
    ``feed_rel``, dwells exactly to rs274's 4 decimals), else the first
    difference in words. A spline (``"S"``): rs274 prints no end point, but
    a move of Z alone after it (STRAIGHT_* at the spline's end) shows it:
    such a move, where this reader has none, must be at our spline's end."""
    theirs = _drop_z_moves_after_splines(ours, theirs, tol_mm)
    if len(ours) != len(theirs):
        k = next((i for i, (a, b) in enumerate(zip(ours, theirs)) if a[0] != b[0]), min(len(ours), len(theirs)))
        return (f"{len(ours)} moves here, {len(theirs)} in rs274; first difference at move {k}: "
                f"{ours[k] if k < len(ours) else None} vs {theirs[k] if k < len(theirs) else None}")
    for i, (a, b) in enumerate(zip(ours, theirs)):
        if a[0] != b[0]:
            return f"move {i}: {a} here, {b} in rs274"
        if a[0] == "S":
            if a[1] != b[1]:
                return f"move {i}: a spline of {a[1]} control points here, {b[1]} in rs274"
            continue
        if a[0] == "D":
            if abs(a[1] - b[1]) > 5e-5:
                return f"move {i}: dwell {a[1]} s here, {b[1]} s in rs274"
            continue
        pts_a = a[1:3] + (a[3:5] if a[0] == "A" else ())
        pts_b = b[1:3] + (b[3:5] if b[0] == "A" else ())
        d = max(abs(p - q) for p, q in zip(pts_a, pts_b))
        if d > tol_mm:
            return f"move {i}: {a} here, {b} in rs274 ({d:.3g} mm apart)"
        if a[0] == "A" and a[5] != b[5]:
            return f"move {i}: arc direction differs: {a} vs {b}"
        if a[0] in ("F", "A"):
            fa, fb = a[-1], b[-1]
            # rs274 prints the feed with 4 decimals of the program's unit
            if abs(fa - fb) > 5e-5 * INCH + feed_rel * abs(fb):
                return f"move {i}: feed {fa} mm/min here, {fb} in rs274"
    return ""


def _drop_z_moves_after_splines(ours, theirs, tol_mm):
    out, j = [], 0
    for i, a in enumerate(ours):
        if j >= len(theirs):
            break
        out.append(theirs[j])
        j += 1
        if a[0] == "S" and out[-1][0] == "S" and j < len(theirs) and theirs[j][0] in "TF":
            nxt = theirs[j]
            at_end = max(abs(nxt[1] - a[2]), abs(nxt[2] - a[3])) <= tol_mm
            ours_too = i + 1 < len(ours) and ours[i + 1][0] in "TF" and \
                max(abs(ours[i + 1][1] - a[2]), abs(ours[i + 1][2] - a[3])) <= tol_mm
            if at_end and not ours_too:
                j += 1  # rs274's move of Z alone, at the spline's end point (checked)
    return out + list(theirs[j:])
