"""Cutter (kerf) radius compensation G40/G41/G42/G41.1/G42.1 as LinuxCNC
computes it, and the path from the interpreter to the segments.

Without compensation every move goes straight to the interpreter's canonical
output (:meth:`Interpreter.emit_line`, :meth:`Interpreter.emit_arc`).

With compensation (tool radius ``r``: half the tool table diameter D of the
tool in use or of tool ``D`` (G41/G42), or ``D/2`` itself (G41.1/G42.1), or
half the ``kerf_mm`` option), LinuxCNC's algorithm (interp_convert.cc,
interp_queue.cc) is followed step by step, in program coordinates:

- the *entry move* (first move after G41/G42) ends at the programmed end
  point offset by ``r`` perpendicular to the move, to the left (G41) or the
  right (G42); an entry arc ends offset radially and is re-centred so it stays
  an arc through the tool's start point;
- every later move is offset by ``r``. At a *convex* corner (the tool outside
  the corner) an arc of radius ``r`` about the programmed corner joins the two
  offset moves; at a *concave* corner the previous move's end is pulled back
  to the intersection of the two offset paths (line-line, arc-line, line-arc,
  arc-arc), which is why the previous move is held in a queue until the next
  move is known; a corner within 0.05 rad of straight needs neither;
- G40 flushes the queue; the next move starts from the offset point and goes
  to its programmed end (it must be a straight move).

Errors are LinuxCNC's: an entry move not longer than ``r``, a tool that does
not fit into an arc or a concave corner (gouging).
"""

from __future__ import annotations

import math

from cnc_interp.rs274.codes import G, g_text
from cnc_interp.rs274.params import TOOL_NUMBER  # noqa: F401  (documented: #5400 is the tool in use)

#: LinuxCNC's angle below which a corner counts as straight [rad]
TOLERANCE_CONCAVE_CORNER = 0.05
TOLERANCE_EQUAL = 1e-6
LEFT, RIGHT = 1, -1
PI2 = math.pi / 2


def find_turn(x1, y1, cx, cy, turn, x2, y2) -> float:
    """Signed angle [rad] an arc of ``turn`` turns sweeps from (x1, y1) to (x2, y2)."""
    if turn == 0:
        return 0.0
    a = math.atan2(y1 - cy, x1 - cx)
    b = math.atan2(y2 - cy, x2 - cx)
    if turn > 0:
        if b <= a:
            b += 2 * math.pi
        return (b - a) + (turn - 1) * 2 * math.pi
    if a <= b:
        a += 2 * math.pi
    return (b - a) + (turn + 1) * 2 * math.pi


def tool_inside_arc(side, turn) -> bool:
    return (side == LEFT and turn > 0) or (side == RIGHT and turn < 0)


class _Q:
    """A queued move: kind 'T' (traverse), 'F' (feed), 'A' (arc) or 'D'
    (dwell), its end (program coordinates), and what it is cut with."""

    __slots__ = ("kind", "x", "y", "z", "dx", "dy", "cx", "cy", "turn", "orig", "line_no", "feed", "state", "secs")

    def __init__(
        self,
        kind,
        x=0.0,
        y=0.0,
        z=0.0,
        dx=0.0,
        dy=0.0,
        cx=0.0,
        cy=0.0,
        turn=0,
        orig=0.0,
        line_no=0,
        feed=0.0,
        state=None,
        secs=0.0,
    ):
        self.kind, self.x, self.y, self.z, self.dx, self.dy = kind, x, y, z, dx, dy
        self.cx, self.cy, self.turn, self.orig, self.line_no = cx, cy, turn, orig, line_no
        self.feed, self.state, self.secs = feed, state, secs


class Compensator:
    """The motion path of the interpreter (see the module doc)."""

    def __init__(self, interp):
        self.it = interp
        self.side = 0  # 0 off, LEFT (G41), RIGHT (G42)
        self.radius = 0.0  # current units
        self.gcode = 400.0
        self.firstmove = True
        self.arc_not_allowed = False
        self.prog = [0.0, 0.0, 0.0]  # programmed point (current = it.pos, the tool's)
        self.queue: list = []
        self.endpoint = (0.0, 0.0)
        self.endpoint_valid = False

    @property
    def active(self) -> bool:
        return self.side != 0

    @property
    def on(self) -> bool:
        """Compensating: a side and a radius > 0 (LinuxCNC ignores radius 0)."""
        return self.side != 0 and self.radius > 0.0

    # --------------------------------------------------------------- G40-G42

    def select(self, g: int, text: str, words: dict):
        it = self.it
        if g == G.G40:
            if self.on:
                self.move_endpoint_and_flush(it.pos[0], it.pos[1])
                self.dequeue()
                it.pos = list(self.prog)
                self.arc_not_allowed = True
            self.side = 0
            self.gcode = float(G.G40)
            self.firstmove = True
            return
        if self.side:
            raise it.err("cannot turn cutter radius compensation on when it is already on", text)
        if it.plane != G.G17:
            raise it.err("cutter radius compensation only in the XY plane (G17) on this machine", text)
        side = LEFT if g in (G.G41, G.G41_1) else RIGHT
        if g in (G.G41_1, G.G42_1):
            if "d" not in words:
                raise it.err(f"{g_text(g)} needs a D word (the diameter)", text)
            radius = words["d"][0] / 2.0
        else:
            if "d" in words:
                dv, dt = words["d"]
                tool = round(dv)
                if abs(dv - tool) > 1e-4:
                    raise it.err(f"{g_text(g)} requires the D word to be a whole number (a tool number)", dt)
                if tool < 0:
                    raise it.err("negative D word (tool number)", dt)
                if tool != 0 and tool not in it.tool_table:
                    raise it.err(f"tool {tool} (the D word) is not in the tool table (--tool-table)", dt)
            else:
                tool = it.tool
            diameter = it.tool_table.get(tool) if tool else None
            if diameter is not None:
                radius = diameter * it.native / it.units / 2.0
            elif it.kerf_mm is not None:
                radius = it.kerf_mm / it.units / 2.0
            else:
                radius = 0.0
                it.warn("G41/G42 without a tool diameter (no D, tool table or --kerf): compensation radius 0")
        if radius < 0.0:
            radius = -radius
            side = -side
        self.radius = radius
        self.side = side
        self.gcode = float(g)
        self.firstmove = True
        self.prog = list(it.pos)

    # ---------------------------------------------------------------- queue

    def _state(self):
        it = self.it
        return it.feed_m_s(), it._cut_state()

    def _enqueue(self, kind, x, y, z, **kw):
        feed, state = self._state() if kind != "D" else (0.0, None)
        self.queue.append(_Q(kind, x, y, z, line_no=self.it.line_no, feed=feed, state=state, **kw))

    def dequeue(self):
        it = self.it
        self.endpoint_valid = False
        pos = list(it.pos)
        for q in self.queue:
            if q.kind == "D":
                it.emit_dwell(q.secs)
            elif q.kind == "A":
                it.emit_arc(
                    q.turn > 0, q.x, q.y, q.z, q.cx, q.cy, abs(q.turn), line_no=q.line_no, feed=q.feed, state=q.state
                )
            else:
                it.emit_line(q.kind == "T", q.x, q.y, q.z, line_no=q.line_no, feed=q.feed, state=q.state)
        self.queue.clear()
        it.pos = pos

    def set_endpoint(self, x, y):
        self.endpoint = (x, y)
        self.endpoint_valid = True

    def move_endpoint_and_flush(self, x, y):
        it = self.it
        if not self.queue:
            return
        for q in self.queue:
            if q.kind == "A":
                r1 = math.hypot(q.x - q.cx, q.y - q.cy)
                l1 = q.orig
                r2 = math.hypot(x - q.cx, y - q.cy)
                l2 = find_turn(self.endpoint[0], self.endpoint[1], q.cx, q.cy, q.turn, x, y)
                if abs(r1 - r2) > 0.01:
                    raise it.err("cutter compensation generated an invalid arc (mismatched radii)")
                if l1 and self.endpoint_valid and abs(l2) > abs(l1) + 0.001:
                    raise it.err("arc move in a concave corner cannot be reached by the tool without gouging")
                q.x, q.y = x, y
            elif q.kind in ("T", "F"):
                dot = q.dx * (x - self.endpoint[0]) + q.dy * (y - self.endpoint[1])
                if self.endpoint_valid and dot < 0:
                    what = "straight traverse" if q.kind == "T" else "straight feed"
                    raise it.err(f"{what} in a concave corner cannot be reached by the tool without gouging")
                q.x, q.y = x, y
        self.dequeue()
        self.set_endpoint(x, y)

    # ---------------------------------------------------------------- moves

    def dwell(self, secs: float):
        if self.queue:
            self.queue.append(_Q("D", secs=secs))
        else:
            self.it.emit_dwell(secs)

    def flush(self):
        """At the program end (LinuxCNC: M2/M30 flush the queue)."""
        if self.queue:
            self.move_endpoint_and_flush(self.it.pos[0], self.it.pos[1])
            self.dequeue()

    def straight(self, rapid: bool, tgt, mtext):
        it = self.it
        self.arc_not_allowed = False
        if not self.on:
            it.emit_line(rapid, tgt[0], tgt[1], tgt[2])
            return
        if self.firstmove:
            self._straight1(rapid, tgt)
        else:
            self._straight2(rapid, tgt)

    def _straight1(self, rapid, tgt):
        it = self.it
        px, py, pz = tgt
        cx, cy = it.pos[0], it.pos[1]
        r = self.radius
        if math.hypot(px - cx, py - cy) <= r:
            raise it.err("length of cutter compensation entry move is not greater than the tool radius")
        alpha = math.atan2(py - cy, px - cx) + (PI2 if self.side == LEFT else -PI2)
        ex, ey = px + r * math.cos(alpha), py + r * math.sin(alpha)
        self.set_endpoint(cx, cy)
        self._enqueue("T" if rapid else "F", ex, ey, pz, dx=math.cos(alpha), dy=math.sin(alpha))
        self.firstmove = False
        it.pos = [ex, ey, pz]
        self.prog = [px, py, pz]

    def _straight2(self, rapid, tgt):
        it = self.it
        px, py, pz = tgt
        cx, cy, cz = it.pos
        opx, opy, opz = self.prog
        small = TOLERANCE_CONCAVE_CORNER
        if py == opy and px == opx:  # no XY motion
            self._enqueue("T" if rapid else "F", cx, cy, pz, dx=0.0, dy=0.0)
            it.pos = [cx, cy, pz]
            self.prog = [px, py, pz]
            return
        side, r = self.side, self.radius
        theta = math.atan2(cy - opy, cx - opx)
        alpha = math.atan2(py - opy, px - opx)
        if side == LEFT:
            if theta < alpha:
                theta += 2 * math.pi
            beta = (theta - alpha) - PI2
            gamma = PI2
        else:
            if alpha < theta:
                alpha += 2 * math.pi
            beta = (alpha - theta) - PI2
            gamma = -PI2
        ex, ey = px + r * math.cos(alpha + gamma), py + r * math.sin(alpha + gamma)
        mx, my = opx + r * math.cos(alpha + gamma), opy + r * math.sin(alpha + gamma)
        front = self.queue[0] if self.queue else None
        if beta < -small or beta > math.pi + small:
            concave = True
        elif (
            beta > math.pi - small
            and front is not None
            and front.kind == "A"
            and ((side == RIGHT and front.turn > 0) or (side == LEFT and front.turn < 0))
        ):
            concave = True  # LinuxCNC's "h" shape
        else:
            concave = False
        if not concave and beta > small:  # convex: an arc about the corner
            self.move_endpoint_and_flush(cx, cy)
            if not rapid:
                self._enqueue("A", mx, my, cz, cx=opx, cy=opy, turn=(-1 if side == LEFT else 1), orig=0.0)
            else:
                self._enqueue("T", mx, my, cz)
            self.dequeue()
            self.set_endpoint(mx, my)
        elif concave:
            if front is None or front.kind != "A":  # line -> line
                halfcorner = (beta + math.pi) / 2.0
                if halfcorner == 0.0:
                    raise it.err("zero degree inside corner is invalid for cutter compensation")
                retreat = r / math.tan(halfcorner)
                mx = cx + retreat * math.cos(theta + gamma)
                my = cy + retreat * math.sin(theta + gamma)
                self.move_endpoint_and_flush(mx, my)
            else:  # arc -> line
                prev = front
                oldrad = math.hypot(prev.cy - prev.y, prev.cx - prev.x)
                base_dir = math.atan2(py - opy, px - opx)
                th = base_dir + PI2 if prev.turn > 0 else base_dir - PI2
                phi = math.atan2(prev.cy - opy, prev.cx - opx)
                inside = tool_inside_arc(side, prev.turn)
                oldrad_uncomp = oldrad + r if inside else oldrad - r
                d = oldrad_uncomp * math.cos(th - phi)
                if inside:
                    lv = (d - r) / oldrad
                    self._check_l(
                        lv, "arc to straight motion makes a corner the compensated tool can't fit in without gouging"
                    )
                    ang = (-math.acos(lv) if prev.turn > 0 else math.acos(lv)) + th + math.pi
                else:
                    lv = (d + r) / oldrad
                    self._check_l(
                        lv, "arc to straight motion makes a corner the compensated tool can't fit in without gouging"
                    )
                    ang = (math.acos(lv) if prev.turn > 0 else -math.acos(lv)) + th + math.pi
                mx = prev.cx + oldrad * math.cos(ang)
                my = prev.cy + oldrad * math.sin(ang)
                self.move_endpoint_and_flush(mx, my)
        else:  # straight on (colinear, or tangent arc -> line)
            self.dequeue()
            self.set_endpoint(cx, cy)
        self._enqueue("T" if rapid else "F", ex, ey, pz, dx=px - opx, dy=py - opy)
        it.pos = [ex, ey, pz]
        self.prog = [px, py, pz]

    def _check_l(self, lv, message):
        if lv > 1.0 or lv < -1.0:
            raise self.it.err(message)

    def arc(self, ccw: bool, tgt, words, mtext):
        it = self.it
        if self.arc_not_allowed:
            raise it.err("the move just after G40 (compensation off) must be straight, not an arc", mtext)
        if not self.on:
            sx, sy = it.pos[0], it.pos[1]
            cx, cy, turns = it.arc_center(ccw, sx, sy, tgt[0], tgt[1], words, mtext)
            it.emit_arc(ccw, tgt[0], tgt[1], tgt[2], cx, cy, turns)
            return
        if self.firstmove:
            self._arc1(ccw, tgt, words, mtext)
        else:
            self._arc2(ccw, tgt, words, mtext)

    def _arc_data(self, ccw, sx, sy, ex, ey, words, mtext):
        """LinuxCNC's arc_data_comp_*: the arc's centre and signed turns, with
        the check that the tool fits inside it."""
        it = self.it
        cx, cy, n = it.arc_center(ccw, sx, sy, ex, ey, words, mtext)
        turn = n if ccw else -n
        if "r" in words:
            rad = abs(words["r"][0])
        else:
            rad = math.hypot(cx - sx, cy - sy)
        inside = (self.side == LEFT and ccw) or (self.side == RIGHT and not ccw)
        if rad <= self.radius and inside:
            raise it.err("tool radius not less than arc radius with cutter radius compensation", mtext)
        return cx, cy, turn

    def _arc1(self, ccw, tgt, words, mtext):
        it = self.it
        ex, ey, ez = tgt
        cx, cy, cz = it.pos
        r = self.radius
        if math.hypot(ex - cx, ey - cy) <= r:
            raise it.err("radius of cutter compensation entry arc is not greater than the tool radius", mtext)
        ccx, ccy, turn = self._arc_data(ccw, cx, cy, ex, ey, words, mtext)
        if tool_inside_arc(self.side, turn):
            gamma = math.atan2(ccy - ey, ccx - ex)
        else:
            gamma = math.atan2(ey - ccy, ex - ccx)
        self.firstmove = False
        self.prog = [ex, ey, ez]
        ex += r * math.cos(gamma)
        ey += r * math.sin(gamma)
        b_len = math.hypot(cy - ey, cx - ex) / 2.0
        ab_ang = math.atan2(ccy - ey, ccx - ex)
        a_ang = math.atan2(cy - ey, cx - ex) - ab_ang
        if abs(math.cos(a_ang)) < TOLERANCE_EQUAL:
            raise it.err("tool radius not less than arc radius with cutter radius compensation", mtext)
        c_len = b_len / math.cos(a_ang)
        ncx, ncy = ex + c_len * math.cos(ab_ang), ey + c_len * math.sin(ab_ang)
        self._enqueue("A", ex, ey, ez, cx=ncx, cy=ncy, turn=turn, orig=find_turn(cx, cy, ncx, ncy, turn, ex, ey))
        it.pos = [ex, ey, ez]

    def _arc2(self, ccw, tgt, words, mtext):
        it = self.it
        ex, ey, ez = tgt
        opx, opy, opz = self.prog
        cx, cy, cz = it.pos
        side, r = self.side, self.radius
        small = TOLERANCE_CONCAVE_CORNER
        ccx, ccy, turn = self._arc_data(ccw, opx, opy, ex, ey, words, mtext)
        arc_radius = math.hypot(ccx - ex, ccy - ey)
        theta = math.atan2(cy - opy, cx - opx)
        theta = theta - PI2 if side == LEFT else theta + PI2
        delta = math.atan2(ccy - opy, ccx - opx)
        alpha = delta - PI2 if ccw else delta + PI2
        beta = theta - alpha if side == LEFT else alpha - theta
        if beta > 1.5 * math.pi:
            beta -= 2 * math.pi
        elif beta < -PI2:
            beta += 2 * math.pi
        if (side == LEFT and ccw) or (side == RIGHT and not ccw):
            gamma = math.atan2(ccy - ey, ccx - ex)
            if arc_radius <= r:
                raise it.err("tool radius not less than arc radius with cutter radius compensation", mtext)
        else:
            gamma = math.atan2(ey - ccy, ex - ccx)
            delta = delta + math.pi
        nex, ney = ex + r * math.cos(gamma), ey + r * math.sin(gamma)
        front = self.queue[0] if self.queue else None
        if beta < -small or beta > math.pi + small or (abs(beta - math.pi) < small and not tool_inside_arc(side, turn)):
            # concave
            if front is None or front.kind != "A":  # line -> arc
                cyy = arc_radius * math.sin(beta - PI2)
                if tool_inside_arc(side, turn):
                    dist = arc_radius - r
                    lv = (cyy + r) / dist
                    self._check_l(lv, "arc move in a concave corner cannot be reached by the tool without gouging")
                    ang = theta + math.asin(lv) if turn > 0 else theta - math.asin(lv)
                else:
                    dist = arc_radius + r
                    lv = (cyy - r) / dist
                    self._check_l(lv, "arc move in a concave corner cannot be reached by the tool without gouging")
                    ang = theta + math.pi - math.asin(lv) if turn > 0 else theta + math.pi + math.asin(lv)
                mx, my = ccx + dist * math.cos(ang), ccy + dist * math.sin(ang)
                self.move_endpoint_and_flush(mx, my)
            else:  # arc -> arc
                prev = front
                oldrad = math.hypot(prev.cy - prev.y, prev.cx - prev.x)
                newrad = arc_radius - r if tool_inside_arc(side, turn) else arc_radius + r
                arc_cc = math.hypot(prev.cy - ccy, prev.cx - ccx)
                if oldrad == 0 or arc_cc == 0:
                    raise it.err("arc to arc motion is invalid because the arcs have the same centre", mtext)
                a = (oldrad**2 + arc_cc**2 - newrad**2) / (2 * oldrad * arc_cc)
                self._check_l(a, "arc to arc motion makes a corner the compensated tool can't fit in without gouging")
                pullback = math.acos(a)
                cc_dir = math.atan2(ccy - prev.cy, ccx - prev.cx)
                if tool_inside_arc(side, prev.turn):
                    d = cc_dir + pullback if turn > 0 else cc_dir - pullback
                else:
                    d = cc_dir - pullback if turn > 0 else cc_dir + pullback
                mx, my = prev.cx + oldrad * math.cos(d), prev.cy + oldrad * math.sin(d)
                self.move_endpoint_and_flush(mx, my)
            self._enqueue(
                "A", nex, ney, ez, cx=ccx, cy=ccy, turn=turn, orig=find_turn(opx, opy, ccx, ccy, turn, ex, ey)
            )
        elif beta > small:  # convex: two arcs
            mx, my = opx + r * math.cos(delta), opy + r * math.sin(delta)
            self.dequeue()
            self._enqueue("A", mx, my, cz, cx=opx, cy=opy, turn=(-1 if side == LEFT else 1), orig=0.0)
            self.dequeue()
            self.set_endpoint(mx, my)
            self._enqueue(
                "A", nex, ney, ez, cx=ccx, cy=ccy, turn=turn, orig=find_turn(opx, opy, ccx, ccy, turn, ex, ey)
            )
        else:  # convex, one arc
            self.dequeue()
            self.set_endpoint(cx, cy)
            self._enqueue(
                "A", nex, ney, ez, cx=ccx, cy=ccy, turn=turn, orig=find_turn(opx, opy, ccx, ccy, turn, ex, ey)
            )
        self.prog = [ex, ey, ez]
        it.pos = [nex, ney, ez]


__all__ = ["Compensator", "find_turn"]
