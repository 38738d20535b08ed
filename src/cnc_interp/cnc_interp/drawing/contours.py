"""From loose drawing edges to the cut: chaining, nesting, direction, order,
start point, kerf offset and lead-in/lead-out (what a laser cutter's
software does with a DXF). Lengths in mm.

1. **Chaining.** End points closer than ``join_tol_mm`` are one node
   (clusters of the pairs found on a grid of that cell size). Edges meeting two at a node form a
   chain; a chain that returns to its first node is a closed contour. The
   nodes are the clusters' mean points and each edge is snapped onto them
   (an arc's centre moves onto the perpendicular bisector of its new chord,
   so both ends stay on its circle). Chains that do not close, or that meet
   a third edge at a node, are *open* and skipped with a warning naming
   their entities.
2. **Nesting.** A contour's depth is the number of contours containing it
   (shapely, on a polygon of the contour within 1 um of its arcs).
   Even depth: an outer contour (a part); odd: a hole. Contours that cross
   themselves or each other are refused.
3. **Direction.** Outer contours run counter-clockwise and holes clockwise
   (``outer_ccw``; ``False`` swaps both), from the exact signed area
   ``sum (x0 y1 - x1 y0) / 2 + sum r^2 (phi - sin phi) / 2`` over lines and
   arcs. With the defaults the part's material is on the left of travel and
   the scrap on the right, always.
4. **Kerf.** ``kerf_mm / 2`` offset towards the scrap (see :mod:`.offset`),
   or (``kerf_by='g41'``) left to the controller: the contours stay as
   drawn and the G-code compensates them with G41.1/G42.1 (the G-code
   reader's cutter compensation, LinuxCNC's algorithm); the same path.
5. **Order.** Greedy nearest start point from where the head is (X0 Y0 at
   first), among the contours whose inner contours are all cut: every hole
   and inner part is cut before the contour around it (a part that drops
   out of the sheet is never cut into afterwards).
6. **Start point.** ``start_at='midpoint'``: the midpoint of the edge
   nearest to the head (the contour is split there; a lead there enters
   along a smooth part of the contour); ``'vertex'``: the nearest end point
   of an edge. A full circle starts at its point nearest to the head. With
   leads, the nearest such point where the leads fit whole (of the 24
   nearest; step 7).
7. **Leads.** From the scrap side: ``lead='line'``, a straight lead-in of
   ``lead_in_mm`` perpendicular to the contour; ``lead='arc'``, a quarter
   arc of that radius tangent to the contour at the start. The lead-out
   mirrors it at the end. A lead that would cut into the part's material
   (closer than ``MATERIAL_MARGIN_MM`` inside it, e.g. in a hole smaller
   than the lead) is halved until it fits, or dropped, with a warning.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import reduce
from typing import Any

import numpy as np

from cnc_interp.curves.edges import TWO_PI, Edge, arc_from_tangent
from cnc_interp.drawing.offset import OffsetError, offset_closed

#: start points tried for a contour whose leads do not fit at the nearest one
MAX_START_TRIES = 24
#: a lead may come this close [mm] to the part before it counts as cutting into it
MATERIAL_MARGIN_MM = 0.005


class ContourError(ValueError):
    """A drawing whose contours cannot be cut (one line)."""


@dataclass(frozen=True)
class CutOptions:
    """How contours are made and cut (module doc). Lengths in mm."""

    join_tol_mm: float = 0.01
    outer_ccw: bool = True
    start_at: str = "midpoint"
    lead: str = "line"
    lead_in_mm: float = 0.0
    lead_out_mm: float = 0.0
    kerf_mm: float = 0.0
    kerf_by: str = "drawing"

    def __post_init__(self):
        for name in ("join_tol_mm", "lead_in_mm", "lead_out_mm", "kerf_mm"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise ContourError(f"{_OPTION_NAMES[name]} must be >= 0 [mm], got {v!r}")
        for name in ("lead_in_mm", "lead_out_mm"):  # 1e-300 divided by zero, 1e9 mm ran for minutes
            v = getattr(self, name)
            if v and not 1e-6 <= v <= 1e6:
                raise ContourError(f"{_OPTION_NAMES[name]} must be 0 (none) or between 1e-06 and 1e+06 [mm], got {v:g}")
        if not self.join_tol_mm > 0:
            raise ContourError(f"--join-tol must be > 0 [mm], got {self.join_tol_mm!r}")
        if self.start_at not in ("midpoint", "vertex"):
            raise ContourError(f"--start-at must be midpoint or vertex, got {self.start_at!r}")
        if self.lead not in ("line", "arc"):
            raise ContourError(f"--lead must be line or arc, got {self.lead!r}")
        if self.kerf_by not in ("drawing", "g41"):
            raise ContourError(f"--kerf-by must be drawing or g41, got {self.kerf_by!r}")
        r = 0.5 * self.kerf_mm
        if (
            self.kerf_by == "g41"
            and r > 0
            and not (self.lead == "arc" and self.lead_in_mm > r and (self.lead_out_mm == 0 or self.lead_out_mm > r))
        ):
            # a perpendicular entry leaves the kerf radius uncut where the contour closes
            raise ContourError(
                f"--kerf-by g41 needs an arc lead-in (--lead arc) of radius above half the kerf "
                f"(--lead-in > {r:g} mm, and --lead-out 0 or > {r:g} mm): the G41/G42 entry move "
                f"must be tangent to the contour and longer than the compensation radius"
            )


_OPTION_NAMES = {
    "join_tol_mm": "--join-tol",
    "lead_in_mm": "--lead-in",
    "lead_out_mm": "--lead-out",
    "kerf_mm": "--kerf",
}


@dataclass
class Contour:
    """A closed chain of edges (head to tail), with its nesting."""

    edges: list
    depth: int = 0
    inner: set = field(default_factory=set)  # indices of contours inside this one
    polygon: Any = None  # a shapely Polygon once nest() ran (shapely ships no type hints)

    @property
    def refs(self) -> str:
        seen = []
        for e in self.edges:
            if e.ref not in seen:
                seen.append(e.ref)
        return ", ".join(seen[:3]) + (f" and {len(seen) - 3} more" if len(seen) > 3 else "")

    @property
    def is_hole(self) -> bool:
        return self.depth % 2 == 1

    @property
    def area(self) -> float:
        return sum(e.area_term() for e in self.edges)


@dataclass(frozen=True)
class Cut:
    """One contour as it is cut: lead-in, contour, lead-out."""

    lead_in: tuple
    edges: tuple
    lead_out: tuple
    ref: str
    is_hole: bool
    contour: int = -1  # index of the contour (as nested) it cuts

    @property
    def start(self) -> tuple[float, float]:
        return (self.lead_in or self.edges)[0].start

    @property
    def all_edges(self) -> tuple:
        return self.lead_in + self.edges + self.lead_out


# ----------------------------------------------------------------- 1. chaining


def _close_pairs(pts: np.ndarray, tol: float):
    """Index pairs (i < j) of points at most ``tol`` apart (a grid of cells
    of side ``tol``: each point against its own and the 8 neighbouring cells)."""
    cells: dict[tuple[int, int], list[int]] = {}
    keys = np.floor(pts / tol).astype(np.int64)
    for i, (cx, cy) in enumerate(keys):
        cells.setdefault((int(cx), int(cy)), []).append(i)
    for i, (cx, cy) in enumerate(keys):
        for dx in (-1, 0, 1):
            for dy in (-1, 0, 1):
                for j in cells.get((int(cx) + dx, int(cy) + dy), ()):
                    if j > i and math.hypot(pts[i, 0] - pts[j, 0], pts[i, 1] - pts[j, 1]) <= tol:
                        yield i, j


def _nodes(edges, tol: float):
    """Node index of each edge's start and end, and the nodes' mean points."""
    pts = np.array([p for e in edges for p in (e.start, e.end)], dtype=float)
    parent = list(range(len(pts)))

    def find(i):
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    for i, j in _close_pairs(pts, tol):
        ri, rj = find(i), find(j)
        if ri != rj:
            parent[max(ri, rj)] = min(ri, rj)
    roots = [find(i) for i in range(len(pts))]
    ids = {r: k for k, r in enumerate(dict.fromkeys(roots))}
    node = np.array([ids[r] for r in roots])
    mean = np.zeros((len(ids), 2))
    np.add.at(mean, node, pts)
    mean /= np.bincount(node)[:, None]
    return node.reshape(-1, 2), mean


def _snap(e: Edge, p, q) -> Edge:
    """``e`` with its ends moved to ``p`` and ``q`` (arcs: module doc 1)."""
    p, q = (float(p[0]), float(p[1])), (float(q[0]), float(q[1]))
    if p == e.start and q == e.end:
        return e
    if not e.is_arc:
        return Edge(p, q, None, 0.0, e.ref)
    c = e.arc_center
    if e.is_full_circle:
        return Edge(p, p, (c[0] + p[0] - e.start[0], c[1] + p[1] - e.start[1]), e.sweep_rad, e.ref)
    m = (0.5 * (p[0] + q[0]), 0.5 * (p[1] + q[1]))
    ch = math.hypot(q[0] - p[0], q[1] - p[1])
    u = ((q[0] - p[0]) / ch, (q[1] - p[1]) / ch)
    along = (c[0] - m[0]) * u[0] + (c[1] - m[1]) * u[1]
    c = (c[0] - along * u[0], c[1] - along * u[1])
    a0 = math.atan2(p[1] - c[1], p[0] - c[0])
    a1 = math.atan2(q[1] - c[1], q[0] - c[0])
    sw = (a1 - a0) % TWO_PI if e.sweep_rad > 0 else -((a0 - a1) % TWO_PI)
    return Edge(p, q, c, sw, e.ref)


def chain(edges, join_tol_mm: float, src: str = "drawing"):
    """``(closed, open, max_gap_mm)``: closed contours (lists of edges, each
    starting where the previous ended, the last ending at the first's
    start) and open chains, from edges in any order and direction. An arc
    whose two ends join into one point (its chord within the join
    tolerance) is refused: it would have no chord to rebuild it on."""
    edges = list(edges)
    node, mean = _nodes(edges, join_tol_mm)
    edges, node, dropped = _drop_degenerate(edges, node, join_tol_mm)
    gap = 0.0
    for i, e in enumerate(edges):
        for k, p in enumerate((e.start, e.end)):
            gap = max(gap, math.hypot(p[0] - mean[node[i, k], 0], p[1] - mean[node[i, k], 1]))
    inc: dict[int, list] = {}
    for i in range(len(edges)):
        for k in (0, 1):
            inc.setdefault(int(node[i, k]), []).append((i, k))
    used = [False] * len(edges)

    def oriented(i, forward):
        e = edges[i]
        a, b = (node[i, 0], node[i, 1]) if forward else (node[i, 1], node[i, 0])
        e = e if forward else e.reversed()
        if a == b and e.is_arc and not e.is_full_circle:
            chord = math.hypot(e.end[0] - e.start[0], e.end[1] - e.start[1])
            raise ContourError(
                f"{src}: {e.ref or 'an arc'}: both ends of the arc (chord {chord:.4g} mm) join into "
                f"one point at the join tolerance {join_tol_mm:g} mm; lower --join-tol"
            )
        return _snap(e, mean[a], mean[b]), int(a), int(b)

    def walk(i, forward):
        """Oriented edges from edge i onward, and whether it closed."""
        out = []
        e, a, b = oriented(i, forward)
        first = a
        used[i] = True
        out.append(e)
        cur, cur_end = i, (1 if forward else 0)
        while True:
            if b == first and len(inc[b]) == 2:
                return out, True
            if len(inc[b]) != 2:
                return out, False
            ((j, kj),) = [x for x in inc[b] if x != (cur, cur_end)]
            if used[j]:
                return out, False
            e, a, b = oriented(j, kj == 0)
            used[j] = True
            out.append(e)
            cur, cur_end = j, (1 if kj == 0 else 0)

    closed, open_ = [], []
    for i in range(len(edges)):
        if used[i]:
            continue
        fwd, ok = walk(i, True)
        if ok:
            closed.append(fwd)
            continue
        # extend backwards from the first edge's start
        back = []
        a = int(node[i, 0])
        if len(inc[a]) == 2:
            ((j, kj),) = [x for x in inc[a] if x != (i, 0)]
            if not used[j]:
                back, _ = walk(j, kj == 0)
        open_.append([e.reversed() for e in reversed(back)] + fwd)
    return closed, open_, gap, dropped


@dataclass
class Dropped:
    """Edges :func:`chain` left out: ``duplicates`` (the edge's entity, the
    entity it repeats), ``vanished`` (an entity every edge of which joined
    into one point: its name, its edge count, its longest edge [mm])."""

    duplicates: list = field(default_factory=list)
    vanished: list = field(default_factory=list)


def _drop_degenerate(edges: list, node: np.ndarray, tol: float) -> tuple[list, np.ndarray, Dropped]:
    """Edges without the lines whose two ends join into one node (shorter
    than the join tolerance: nothing to cut at this tolerance) and without
    an edge that repeats one of another entity (two identical circles, a
    line drawn twice: the same nodes, the same centre and turn). An entity
    that loses every edge to the first rule is named in ``vanished``."""
    out = Dropped()
    keep: list[int] = []
    seen: dict[tuple, str] = {}
    short: dict[str, list[float]] = {}
    total: dict[str, int] = {}
    for i, e in enumerate(edges):
        a, b = int(node[i, 0]), int(node[i, 1])
        total[e.ref] = total.get(e.ref, 0) + 1
        if not e.is_arc and a == b:
            short.setdefault(e.ref, []).append(e.length)
            continue
        key: tuple
        if e.is_arc:  # the same arc drawn either way round: key it from its lower node
            c = e.arc_center
            turn = e.sweep_rad if a <= b else -e.sweep_rad
            key = ("arc", min(a, b), max(a, b), round(c[0] / tol), round(c[1] / tol), turn > 0, e.is_full_circle)
        else:
            key = ("line", min(a, b), max(a, b))
        first = seen.get(key)
        if first is not None and first != e.ref:
            out.duplicates.append((e.ref, first))
            continue
        seen.setdefault(key, e.ref)
        keep.append(i)
    out.vanished = [(ref, len(ls), max(ls)) for ref, ls in short.items() if len(ls) == total[ref]]
    return [edges[i] for i in keep], node[keep] if keep else node[:0], out


# ----------------------------------------------------------------- 2. nesting


def _polygon(edges):
    from shapely.geometry import Polygon  # lazy: shapely loads only when this is used

    pts = np.concatenate([e.polyline()[:-1] for e in edges])
    return Polygon(pts)


def _check_simple(c: Contour, src: str):
    from shapely.validation import explain_validity  # lazy: shapely loads only when this is used

    poly = c.polygon
    if not poly.is_valid and poly.buffer(0).area <= 1e-12:  # a polyline back along itself: invalid, but no crossing
        raise ContourError(f"{src}: contour of {c.refs} encloses no area (its edges run back along themselves)")
    if not poly.is_valid:
        why = explain_validity(poly)
        at = why[why.find("[") + 1 : why.find("]")].split() if "[" in why else []
        where = f" at ({float(at[0]):.4g}, {float(at[1]):.4g}) mm" if len(at) == 2 else ""
        raise ContourError(f"{src}: contour of {c.refs} crosses itself{where}")
    if abs(c.area) <= 1e-12:
        raise ContourError(f"{src}: contour of {c.refs} encloses no area")


def nest(closed, src: str = "drawing") -> list[Contour]:
    """Contours with their depth and inner contours (module doc 2)."""
    cs = [Contour(list(edges)) for edges in closed]
    for c in cs:
        try:
            c.polygon = _polygon(c.edges)
        except ValueError:  # shapely: "A linearring requires at least 4 coordinates"
            raise ContourError(
                f"{src}: contour of {c.refs} encloses no area (its {len(c.edges)} edges run back along themselves)"
            ) from None
        _check_simple(c, src)
    from shapely.strtree import STRtree  # lazy: shapely loads only when this is used

    tree = STRtree([c.polygon for c in cs])
    for i, c in enumerate(cs):
        for j in tree.query(c.polygon):
            j = int(j)
            if j == i:
                continue
            o = cs[j]
            if o.polygon.contains(c.polygon):
                c.depth += 1
                o.inner.add(i)
            elif not c.polygon.contains(o.polygon) and c.polygon.boundary.intersects(o.polygon.boundary) and i < j:
                p = c.polygon.boundary.intersection(o.polygon.boundary).representative_point()
                raise ContourError(f"{src}: contours of {c.refs} and of {o.refs} cross at ({p.x:.4g}, {p.y:.4g}) mm")
    # only the direct parent's inner list matters for the order, but any superset is fine
    return cs


def orient(cs: list[Contour], outer_ccw: bool = True) -> None:
    """Outer contours CCW and holes CW (or the other way round), in place."""
    for c in cs:
        want_ccw = outer_ccw != c.is_hole
        if (c.area > 0) != want_ccw:
            c.edges = [e.reversed() for e in reversed(c.edges)]


def scrap_on_right(c: Contour | None, outer_ccw: bool = True) -> bool:
    """With the contour oriented by :func:`orient`: is the scrap on the right
    of travel? (Outer CCW: the part is inside, on the left.)"""
    return outer_ccw


# ----------------------------------------------------------------- 5./6. order and start


def _rotate_to(edges, u_edge: int, u: float):
    """The closed chain started at fraction ``u`` of edge ``u_edge``."""
    e = edges[u_edge]
    if e.is_full_circle:
        a = e.start_angle + u * e.sweep_rad
        r = e.radius
        p = (e.center[0] + r * math.cos(a), e.center[1] + r * math.sin(a))
        return [Edge(p, p, e.center, e.sweep_rad, e.ref)]
    if u <= 0.0:
        return edges[u_edge:] + edges[:u_edge]
    a, b = e.split(u)
    return [b] + edges[u_edge + 1 :] + edges[:u_edge] + [a]


def start_candidates(edges, start_at: str, head) -> list:
    """``[(distance, edge index, fraction)]`` of the contour's possible start
    points, nearest to ``head`` first (module doc 6)."""
    out = []
    for i, e in enumerate(edges):
        if e.is_full_circle:
            c = e.center
            ang = math.atan2(head[1] - c[1], head[0] - c[0]) if (head[0], head[1]) != tuple(c) else e.start_angle
            u = ((ang - e.start_angle) / e.sweep_rad) % 1.0
        else:
            u = 0.5 if start_at == "midpoint" else 0.0
        p = e.point(u)
        out.append((math.hypot(p[0] - head[0], p[1] - head[1]), i, u))
    out.sort(key=lambda cd: (round(cd[0], 12), cd[1]))
    return out


def order(cs: list[Contour], start_at: str, head=(0.0, 0.0), accept=None):
    """``[(contour index, edges started at the chosen point)]`` in cutting
    order (module doc 5, 6). ``accept(i, edges)``: whether a start suits
    contour i (its leads fit); the nearest start that does is taken, else
    the nearest."""
    done: set[int] = set()
    out = []
    while len(done) < len(cs):
        best = None
        for i, c in enumerate(cs):
            if i in done or not c.inner <= done:
                continue
            cands = start_candidates(c.edges, start_at, head)
            if best is None or cands[0][0] < best[0] - 1e-12:
                best = (cands[0][0], i, cands)
        assert best is not None, "some uncut contour has all its inner contours cut (nesting is acyclic)"
        _, i, cands = best
        edges = None
        if accept is not None:
            for _, k, u in cands[:MAX_START_TRIES]:
                trial = _rotate_to(cs[i].edges, k, u)
                if accept(i, trial):
                    edges = trial
                    break
        if edges is None:
            edges = _rotate_to(cs[i].edges, cands[0][1], cands[0][2])
        out.append((i, edges))
        done.add(i)
        head = edges[-1].end
    return out


# ----------------------------------------------------------------- 7. leads


def lead_edges(p, t, length: float, kind: str, scrap_right: bool, into: bool, ref: str) -> list[Edge]:
    """A lead of ``length`` [mm] ending (``into``) or starting at ``p`` with
    the contour's tangent ``t`` there, on the scrap side (module doc 7)."""
    if length <= 0:
        return []
    n = (t[1], -t[0]) if scrap_right else (-t[1], t[0])
    far = (p[0] + length * n[0], p[1] + length * n[1])
    if kind == "line":
        return [Edge(far, tuple(p), None, 0.0, ref)] if into else [Edge(tuple(p), far, None, 0.0, ref)]
    c = far
    if into:
        q = (c[0] - length * t[0], c[1] - length * t[1])
        return [arc_from_tangent(p, (-t[0], -t[1]), q, ref).reversed()]
    q = (c[0] + length * t[0], c[1] + length * t[1])
    return [arc_from_tangent(p, t, q, ref)]


def _leads_fit(lead: list[Edge], material) -> bool:
    from shapely.geometry import LineString  # lazy: shapely loads only when this is used

    if not lead:
        return True
    pts = np.concatenate([e.polyline() for e in lead])
    line = LineString(pts)
    return not material.intersects(line) or line.intersection(material).length <= 1e-6


def make_cuts(cs: list[Contour], opts: CutOptions, src: str = "drawing") -> tuple[list[Cut], list[str]]:
    """The contours in cutting order with their leads, and the warnings."""

    # nested, non-crossing contours: the material is the XOR of their areas
    import shapely

    material = reduce(lambda a, b: a.symmetric_difference(b), [c.polygon for c in cs]).buffer(-MATERIAL_MARGIN_MM)
    shapely.prepare(material)
    warn = []
    cuts = []
    right = scrap_on_right(None, opts.outer_ccw)

    def full_leads_fit(i, edges):
        p0 = edges[0].start
        ref = cs[i].edges[0].ref
        return all(
            _leads_fit(lead_edges(p0, t, length, opts.lead, right, into, ref), material)
            for length, into, t in (
                (opts.lead_in_mm, True, edges[0].tangent(0.0)),
                (opts.lead_out_mm, False, edges[-1].tangent(1.0)),
            )
        )

    leads_wanted = opts.lead_in_mm > 0 or opts.lead_out_mm > 0
    for i, edges in order(cs, opts.start_at, accept=full_leads_fit if leads_wanted else None):
        c = cs[i]
        p0 = edges[0].start
        t0 = edges[0].tangent(0.0)
        t1 = edges[-1].tangent(1.0)
        leads = []
        for name, length, into, t in (
            ("lead-in", opts.lead_in_mm, True, t0),
            ("lead-out", opts.lead_out_mm, False, t1),
        ):
            L = length
            lead = lead_edges(p0, t, L, opts.lead, right, into, c.edges[0].ref)
            while lead and not _leads_fit(lead, material) and L > 0.05 * length:
                L *= 0.5
                lead = lead_edges(p0, t, L, opts.lead, right, into, c.edges[0].ref)
            if lead and not _leads_fit(lead, material):
                lead = []
                warn.append(f"{src}: contour of {c.refs}: no {name} fits on its scrap side; cut without one")
            elif L < length:
                warn.append(f"{src}: contour of {c.refs}: {name} shortened to {L:.3g} mm to stay off the part")
            leads.append(tuple(lead))
        cuts.append(Cut(leads[0], tuple(edges), leads[1], c.refs, c.is_hole, i))
    return cuts, warn


def contours_of(edges, opts: CutOptions, src: str = "drawing") -> tuple[list[Cut], list[str]]:
    """Steps 1-7 of the module doc: loose edges to the cuts, in order."""
    closed, open_, gap, dropped = chain(edges, opts.join_tol_mm, src)
    warn = []
    for ref, first in dropped.duplicates[:5]:
        warn.append(f"{src}: dropped {ref}: it repeats {first} (the same edge drawn twice)")
    if len(dropped.duplicates) > 5:
        warn.append(f"{src}: dropped {len(dropped.duplicates) - 5} more edges that repeat others")
    if dropped.vanished:
        ref, n, longest = dropped.vanished[0]
        more = f" (and {len(dropped.vanished) - 1} more entities)" if len(dropped.vanished) > 1 else ""
        why = (
            f"{src}: {ref} joins into one point: its {n} edge{'s are' if n > 1 else ' is'} shorter than the join "
            f"tolerance (the longest {longest:.3g} mm, --join-tol {opts.join_tol_mm:g} mm){more}"
        )
        if not closed:
            raise ContourError(f"{why}; lower --join-tol or draw it larger")
        warn.append(f"{why}; skipped")
    if open_:

        def describe(ch):
            refs = list(dict.fromkeys(e.ref for e in ch))
            s, t = ch[0].start, ch[-1].end
            return (
                f"{', '.join(refs[:3])}{' ...' if len(refs) > 3 else ''} "
                f"(ends at ({s[0]:.4g}, {s[1]:.4g}) and ({t[0]:.4g}, {t[1]:.4g}) mm)"
            )

        if not closed:
            raise ContourError(
                f"{src}: no closed contour: {len(open_)} open contour{'s' if len(open_) > 1 else ''}, "
                f"e.g. {describe(open_[0])}; close it in the drawing or raise --join-tol "
                f"(now {opts.join_tol_mm:g} mm)"
            )
        warn.append(
            f"{src}: skipped {len(open_)} open contour{'s' if len(open_) > 1 else ''}: "
            + "; ".join(describe(ch) for ch in open_[:5])
            + (" ..." if len(open_) > 5 else "")
        )
    cs = nest(closed, src)
    orient(cs, opts.outer_ccw)
    drawn = [list(c.edges) for c in cs]
    right = scrap_on_right(None, opts.outer_ccw)
    if opts.kerf_mm > 0:
        offset_contours(cs, 0.5 * opts.kerf_mm, right, src)
    cuts, w = make_cuts(cs, opts, src)
    if opts.kerf_mm > 0 and opts.kerf_by == "g41":
        cuts = [drawn_cut(cut, drawn[cut.contour], 0.5 * opts.kerf_mm, right) for cut in cuts]
    return cuts, warn + w


def _fraction_on(e: Edge, p) -> float:
    """The fraction of ``e`` at its point nearest to ``p``."""
    if not e.is_arc:
        d = (e.end[0] - e.start[0], e.end[1] - e.start[1])
        u = ((p[0] - e.start[0]) * d[0] + (p[1] - e.start[1]) * d[1]) / (d[0] * d[0] + d[1] * d[1])
        return min(max(u, 0.0), 1.0)
    c = e.arc_center
    ang = math.atan2(p[1] - c[1], p[0] - c[0])
    s = 1.0 if e.sweep_rad > 0 else -1.0
    return min(((ang - e.start_angle) * s) % TWO_PI / abs(e.sweep_rad), 1.0)


def drawn_cut(cut: Cut, drawn: list[Edge], r: float, scrap_right: bool) -> Cut:
    """For ``--kerf-by g41``: the cut of the contour as drawn that a
    controller's cutter compensation by ``r`` turns into ``cut`` (a cut of
    the offset contour, whose order, start point and leads were chosen as
    for ``--kerf-by drawing``).

    Every point ``p'`` of the offset contour is ``p + r n`` of a point ``p``
    of the drawing (``n`` the unit normal towards the scrap at ``p'``; on a
    corner's round ``p`` is the corner), so the drawn contour starts at
    ``p = p' - r n``, with an arc lead-in (the compensation's entry move)
    tangent to the offset contour's start tangent there: the entry arc ends
    on ``p'`` and, at a corner, the compensation's own round about it
    continues as the offset contour's does. The lead-out likewise."""
    p1 = cut.edges[0].start
    t0 = cut.edges[0].tangent(0.0)
    t1 = cut.edges[-1].tangent(1.0)
    n = (t0[1], -t0[0]) if scrap_right else (-t0[1], t0[0])
    p = (p1[0] - r * n[0], p1[1] - r * n[1])
    k = min(range(len(drawn)), key=lambda j: float(drawn[j].distance([p])[0]))
    u = _fraction_on(drawn[k], p)
    if not drawn[k].is_full_circle and u >= 1.0 - 1e-12:
        k, u = (k + 1) % len(drawn), 0.0
    edges = _rotate_to(drawn, k, 0.0 if u <= 1e-12 else u)
    start = edges[0].start
    ref = drawn[0].ref
    lead_in = lead_edges(start, t0, cut.lead_in[0].radius if cut.lead_in else 0.0, "arc", scrap_right, True, ref)
    lead_out = lead_edges(start, t1, cut.lead_out[0].radius if cut.lead_out else 0.0, "arc", scrap_right, False, ref)
    return Cut(tuple(lead_in), tuple(edges), tuple(lead_out), cut.ref, cut.is_hole, cut.contour)


def offset_contours(cs, d: float, scrap_right: bool, src: str = "drawing") -> None:
    """Offset every contour (:class:`cnc_interp.drawing.contours.Contour`, oriented)
    by ``d`` towards its scrap side, in place; refuse a result that crosses
    itself or another contour."""
    try:
        for c in cs:
            c.edges = offset_closed(c.edges, d, scrap_right, src)
    except OffsetError as exc:
        raise ContourError(str(exc)) from None
    for c in cs:
        c.polygon = _polygon(c.edges)
        try:
            _check_simple(c, src)
        except ContourError:
            raise ContourError(
                f"{src}: contour of {c.refs} crosses itself after the kerf offset of {d:.4g} mm "
                f"(a feature narrower than the kerf)"
            ) from None
    for i, c in enumerate(cs):
        for j in range(i + 1, len(cs)):
            o = cs[j]
            if c.polygon.boundary.intersects(o.polygon.boundary):
                raise ContourError(
                    f"{src}: contours of {c.refs} and of {o.refs} touch after the kerf offset of {d:.4g} mm"
                )
