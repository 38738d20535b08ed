"""Path geometry of a 2-axis part program: G1 lines and G2/G3 arcs.

Everything here is SI (metres, metres per second, radians). Conversions from
the user's units (mm, mm/min) happen at the interface, in
:func:`circle_program` and in the G-code reader.

A :class:`Program` is a list of segments, each carrying its own feed. Each
segment knows its length, the point at a path parameter ``s`` (arc length from
its start), and the signed perpendicular distance of any point from itself,
which is what the contour error is made of.

Cutting state per segment (set by the G-code reader, defaults for programs
built in code such as :func:`circle_program`; read by the planner):

- ``power``: the ``S`` word in effect (laser power, in the program's S units);
- ``laser_mode``: ``"off"`` (no ``M3``/``M4`` in effect, or ``M5``), ``"M3"``
  (constant power) or ``"M4"`` (dynamic power, scaled with speed as in GRBL's
  laser mode); :attr:`laser_on` is ``laser_mode != "off"``;
- ``path_mode``: ``"G64"`` (blending), ``"G61"`` (exact path) or ``"G61.1"``
  (exact stop); :attr:`exact_stop` is true for the two ``G61`` modes;
- ``path_tol_m``: the ``G64 P`` blending tolerance [m] (0: none given, the
  planner blends as fast as it can);
- ``naive_tol_m``: the ``G64 Q`` naive-CAM tolerance [m] (LinuxCNC takes
  ``Q = P`` when only ``P`` is given);
- ``Line.spiral_closure``: formerly the short radial step that ended a
  LinuxCNC "spiral" arc; the G-code reader now cuts such an arc as the
  spiral itself (biarcs, ``cnc_interp/rs274/spiral.py``) and sets it no more.

Dwells (``G4 P``) are :class:`Dwell` entries of :attr:`Program.dwells`: the
machine stands still ``duration_s`` after segment ``after_segment`` (-1: before
the first segment).

Sign convention of distances (the ballbar convention): for an arc, positive is
outside the circle (``r - R``). For a line, positive is to the right of the
direction of travel, which is the outside of a counter-clockwise contour; the
program flips it for clockwise contours (see :meth:`Program.outside_sign`) so
that "positive = outside" holds along a whole closed part.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from cnc_base.axes import AXES  # noqa: F401  (re-exported: the program's axes)
from cnc_base.checks import positive_number
from cnc_interp.program.table import outside_sign as table_outside_sign
from cnc_interp.program.table import segment_table

MM = 1e-3  # m per mm
MM_PER_MIN = 1e-3 / 60.0  # m/s per mm/min


def _finite_point(name: str, p) -> tuple[float, float]:
    x, y = float(p[0]), float(p[1])
    if not (math.isfinite(x) and math.isfinite(y)):
        raise ValueError(f"{name} must be a finite point [m], got {p!r}")
    return (x, y)


LASER_MODES = ("off", "M3", "M4")
PATH_MODES = ("G64", "G61", "G61.1")


def _check_cut_state(seg) -> None:
    if seg.laser_mode not in LASER_MODES:
        raise ValueError(f"laser_mode must be one of {LASER_MODES}, got {seg.laser_mode!r}")
    if seg.path_mode not in PATH_MODES:
        raise ValueError(f"path_mode must be one of {PATH_MODES}, got {seg.path_mode!r}")
    for name in ("power", "path_tol_m", "naive_tol_m"):
        v = getattr(seg, name)
        if not (math.isfinite(v) and v >= 0.0):
            raise ValueError(f"{name} must be a finite number >= 0, got {v!r}")


class _CutState:
    """Properties shared by :class:`Line` and :class:`Arc`."""

    laser_mode: str
    path_mode: str

    @property
    def laser_on(self) -> bool:
        return self.laser_mode != "off"

    @property
    def exact_stop(self) -> bool:
        """True in G61 (exact path) and G61.1 (exact stop): no blending."""
        return self.path_mode != "G64"


@dataclass(frozen=True)
class Line(_CutState):
    """Straight segment (G0/G1) from ``start`` to ``end`` [m] at ``feed_m_s``."""

    start: tuple[float, float]
    end: tuple[float, float]
    feed_m_s: float
    rapid: bool = False
    line_no: int = 0
    power: float = 0.0
    laser_mode: str = "off"
    path_mode: str = "G64"
    path_tol_m: float = 0.0
    naive_tol_m: float = 0.0
    spiral_closure: bool = False
    continues: bool = False  # continues the previous segment's programmed move (a spline's or spiral's biarcs)

    def __post_init__(self):
        object.__setattr__(self, "start", _finite_point("line start", self.start))
        object.__setattr__(self, "end", _finite_point("line end", self.end))
        object.__setattr__(self, "feed_m_s", positive_number("feed", self.feed_m_s, unit="m/s"))
        _check_cut_state(self)

    @property
    def length(self) -> float:
        return math.hypot(self.end[0] - self.start[0], self.end[1] - self.start[1])

    @property
    def direction(self) -> np.ndarray:
        d = np.subtract(self.end, self.start)
        n = np.hypot(d[0], d[1])
        return d / n if n > 0 else np.array([1.0, 0.0])

    def point_at(self, s) -> np.ndarray:
        """Points at arc length ``s`` [m] from the start; shape (..., 2)."""
        s = np.asarray(s, dtype=float)
        return np.asarray(self.start) + s[..., None] * self.direction

    def tangent_at(self, s) -> np.ndarray:
        s = np.asarray(s, dtype=float)
        return np.broadcast_to(self.direction, s.shape + (2,)).copy()

    def signed_distance(self, pts) -> np.ndarray:
        """Perpendicular distance [m] of ``pts`` (N, 2) from the infinite line,
        positive to the right of the direction of travel."""
        p = np.asarray(pts, dtype=float)
        d = self.direction
        rel = p - np.asarray(self.start)
        return rel[..., 0] * d[1] - rel[..., 1] * d[0]

    def distance(self, pts) -> np.ndarray:
        """Signed distance to the *segment* (end points included): the
        perpendicular distance where the foot lies on the segment, else the
        distance to the nearer end point with the side's sign."""
        p = np.asarray(pts, dtype=float)
        d = self.direction
        rel = p - np.asarray(self.start)
        along = rel[..., 0] * d[0] + rel[..., 1] * d[1]
        perp = rel[..., 0] * d[1] - rel[..., 1] * d[0]
        L = self.length
        over = np.where(along < 0, along, np.where(along > L, along - L, 0.0))
        sign = np.where(perp >= 0, 1.0, -1.0)
        return np.where(over == 0.0, perp, sign * np.hypot(perp, over))


@dataclass(frozen=True)
class Arc(_CutState):
    """Circular arc (G2 = clockwise, G3 = counter-clockwise) about ``center``.

    ``sweep`` is the signed angle travelled [rad], positive counter-clockwise;
    a full circle has ``|sweep| = 2 pi`` and ``end == start``.
    """

    start: tuple[float, float]
    end: tuple[float, float]
    center: tuple[float, float]
    ccw: bool
    feed_m_s: float
    full_circle: bool = False
    line_no: int = 0
    power: float = 0.0
    laser_mode: str = "off"
    path_mode: str = "G64"
    path_tol_m: float = 0.0
    naive_tol_m: float = 0.0
    continues: bool = False  # continues the previous segment's programmed move (a spline's or spiral's biarcs)
    radius: float = field(init=False)
    start_angle: float = field(init=False)
    sweep: float = field(init=False)

    def __post_init__(self):
        s = _finite_point("arc start", self.start)
        e = _finite_point("arc end", self.end)
        c = _finite_point("arc centre", self.center)
        object.__setattr__(self, "start", s)
        object.__setattr__(self, "end", e)
        object.__setattr__(self, "center", c)
        object.__setattr__(self, "feed_m_s", positive_number("feed", self.feed_m_s, unit="m/s"))
        _check_cut_state(self)
        r = math.hypot(s[0] - c[0], s[1] - c[1])
        if r <= 0.0:
            raise ValueError("arc radius must be > 0 [m]: the centre equals the start point")
        a0 = math.atan2(s[1] - c[1], s[0] - c[0])
        a1 = math.atan2(e[1] - c[1], e[0] - c[0])
        if self.full_circle:
            sweep = 2 * math.pi
        else:
            sweep = (a1 - a0) % (2 * math.pi) if self.ccw else (a0 - a1) % (2 * math.pi)
            if sweep == 0.0:
                sweep = 2 * math.pi  # start == end: a full circle (RS274 convention)
        object.__setattr__(self, "radius", r)
        object.__setattr__(self, "start_angle", a0)
        object.__setattr__(self, "sweep", sweep if self.ccw else -sweep)

    @property
    def direction_sign(self) -> float:
        return 1.0 if self.ccw else -1.0

    @property
    def length(self) -> float:
        return abs(self.sweep) * self.radius

    def angle_at(self, s) -> np.ndarray:
        return self.start_angle + self.direction_sign * np.asarray(s, dtype=float) / self.radius

    def point_at(self, s) -> np.ndarray:
        a = self.angle_at(s)
        c = np.asarray(self.center)
        return c + self.radius * np.stack([np.cos(a), np.sin(a)], axis=-1)

    def tangent_at(self, s) -> np.ndarray:
        a = self.angle_at(s)
        sg = self.direction_sign
        return np.stack([-sg * np.sin(a), sg * np.cos(a)], axis=-1)

    def signed_distance(self, pts) -> np.ndarray:
        """Radial distance [m] from the full circle, positive outside."""
        p = np.asarray(pts, dtype=float)
        return np.hypot(p[..., 0] - self.center[0], p[..., 1] - self.center[1]) - self.radius

    def distance(self, pts) -> np.ndarray:
        """Signed distance to the arc itself: radial where the point's angle
        lies within the sweep, else the distance to the nearer end point
        (signed by the side of the circle)."""
        p = np.asarray(pts, dtype=float)
        radial = self.signed_distance(p)
        if self.full_circle or abs(abs(self.sweep) - 2 * math.pi) < 1e-12:
            return radial
        ang = np.arctan2(p[..., 1] - self.center[1], p[..., 0] - self.center[0])
        rel = ((ang - self.start_angle) * self.direction_sign) % (2 * math.pi)
        inside = rel <= abs(self.sweep)
        d0 = np.hypot(p[..., 0] - self.start[0], p[..., 1] - self.start[1])
        d1 = np.hypot(p[..., 0] - self.end[0], p[..., 1] - self.end[1])
        sign = np.where(radial >= 0, 1.0, -1.0)
        return np.where(inside, radial, sign * np.minimum(d0, d1))


Segment = Line | Arc


@dataclass(frozen=True)
class Dwell:
    """A dwell (``G4 P``): stand still ``duration_s`` [s] after segment
    ``after_segment`` (index into :attr:`Program.segments`; -1 = before the
    first segment)."""

    after_segment: int
    duration_s: float
    line_no: int = 0

    def __post_init__(self):
        if not (math.isfinite(self.duration_s) and self.duration_s >= 0.0):
            raise ValueError(f"dwell duration must be a finite number >= 0 [s], got {self.duration_s!r}")


@dataclass(frozen=True)
class Program:
    """An ordered list of segments, each starting where the previous ended,
    and the dwells between them."""

    segments: tuple
    name: str = "program"
    source: str = ""
    dwells: tuple = ()

    def __post_init__(self):
        object.__setattr__(self, "dwells", tuple(self.dwells))
        for d in self.dwells:
            if not -1 <= d.after_segment < len(self.segments):
                raise ValueError(
                    f"program {self.name!r}: dwell after segment {d.after_segment} of {len(self.segments)}"
                )
        segs = tuple(self.segments)
        if not segs:
            raise ValueError(f"program {self.name!r} has no motion segments")
        for i in range(1, len(segs)):
            a, b = segs[i - 1].end, segs[i].start
            if math.hypot(a[0] - b[0], a[1] - b[1]) > 1e-9:
                raise ValueError(f"program {self.name!r}: segment {i} starts at {b} but segment {i - 1} ends at {a}")
        object.__setattr__(self, "segments", segs)

    @property
    def start(self) -> tuple[float, float]:
        return self.segments[0].start

    @property
    def length(self) -> float:
        return sum(s.length for s in self.segments)

    @property
    def is_single_circle(self) -> bool:
        """True when the cutting moves are one full circle (a circle test)."""
        cuts = [s for s in self.segments if not getattr(s, "rapid", False)]
        arcs = [s for s in cuts if isinstance(s, Arc)]
        return (
            len(arcs) == 1
            and abs(abs(arcs[0].sweep) - 2 * math.pi) < 1e-9
            and all(isinstance(s, Arc) or s.length < arcs[0].radius for s in cuts)
        )

    def circle(self) -> Arc | None:
        """The largest full-circle arc of the program, if any (for circle tests)."""
        full = [s for s in self.segments if isinstance(s, Arc) and abs(abs(s.sweep) - 2 * math.pi) < 1e-9]
        return max(full, key=lambda a: a.radius) if full else None

    def circle_pair(self) -> tuple[Arc, Arc] | None:
        """``(ccw, cw)``: two full circles of the same centre and radius run in
        opposite directions (an ISO 230-4 pair), or None."""
        full = [s for s in self.segments if isinstance(s, Arc) and abs(abs(s.sweep) - 2 * math.pi) < 1e-9]
        for i, a in enumerate(full):
            for b in full[i + 1 :]:
                same = (
                    math.hypot(a.center[0] - b.center[0], a.center[1] - b.center[1]) < 1e-9
                    and abs(a.radius - b.radius) < 1e-9
                )
                if same and a.ccw != b.ccw:
                    return (a, b) if a.ccw else (b, a)
        return None

    @cached_property
    def table(self):
        """The segments as numpy columns (:class:`cnc_interp.program.table.SegmentTable`),
        built once per program."""
        return segment_table(self.segments)

    def outside_sign(self) -> float:
        """+1 if the cutting path turns counter-clockwise overall (positive
        signed area of its moves, each sampled at 16 points), else -1:
        multiplies line distances so that positive contour error means
        outside the part for lines and arcs alike
        (:func:`cnc_interp.program.table.outside_sign`)."""
        return table_outside_sign(self.table)


def circle_program(
    diameter_mm: float = 44.0,
    feed_mm_min: float = 2000.0,
    ccw: bool = True,
    center_mm: tuple[float, float] = (0.0, 0.0),
    start_angle_deg: float = 0.0,
) -> Program:
    """A full circle test (the paper's part: 44 mm at 2000 mm/min).

    Starts and ends at ``start_angle_deg`` on the circle, measured
    counter-clockwise from +X; the machine is assumed at rest there.
    """
    d = float(diameter_mm)
    if not math.isfinite(d) or d <= 0:
        raise ValueError(f"circle diameter must be > 0 [mm], got {diameter_mm!r}")
    r = 0.5 * d * MM
    cx, cy = center_mm[0] * MM, center_mm[1] * MM
    a = math.radians(start_angle_deg)
    p0 = (cx + r * math.cos(a), cy + r * math.sin(a))
    arc = Arc(p0, p0, (cx, cy), ccw, positive_number("feed", feed_mm_min, unit="mm/min") * MM_PER_MIN, full_circle=True)
    name = f"circle D{d:g} F{feed_mm_min:g} {'CCW' if ccw else 'CW'}"
    return Program((arc,), name=name)
