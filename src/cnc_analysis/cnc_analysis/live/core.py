"""The live view's pure core: what goes to Foxglove, built from plain arrays.

No rclpy and no foxglove-sdk here (:mod:`cnc_analysis.live.server` is the
adapter that serves these messages); everything is JSON that Foxglove's
panels read:

================================ ======================= ===================================================
channel (root namespace)         schema                  content
================================ ======================= ===================================================
``/cnc/live/path``               foxglove.SceneUpdate    the programmed path (cut moves, rapids), once and
                                                         again to every client that subscribes
``/cnc/live/scene``              foxglove.SceneUpdate    about 60 frames per second of wall time: table and
                                                         setpoint as spheres, and the table's path since the
                                                         last frame with its contour error magnified
                                                         (``magnify`` x, default 1000) as a new line piece
``/cnc/live/samples``            cnc.LiveSample          every sample k: setpoints, encoder, table, following
                                                         error, DAC, current per axis, contour error with its
                                                         sign (+ outside), circle's radial deviation and angle,
                                                         realtime arrival lateness
``/cnc/live/diagnostics``        cnc.LiveDiagnostics     the drives' /diagnostics statuses of this machine
``/cnc/live/summary``            cnc.LiveSummary         the end-of-run figures and the whole summary, once
================================ ======================= ===================================================

Every message's log time is the machine time ``k Ts`` of the newest sample
it shows (the path's and the first diagnostics': 0), as in the bag, so the
live view and the bag in Foxglove share one time axis.

The scene is in frame ``cnc``: metres, x and y of the table, z = 0. The
magnified path point of a sample at table position p is ``f + M (p - f)``,
with ``f`` the foot of p on the nearest cutting segment
(:func:`cnc_analysis.metrics.contour.nearest_segment`, the contour error's
rule), so its distance from the drawn path is M times the contour error.
"""

from __future__ import annotations

import math

import numpy as np

from cnc_analysis.metrics.contour import nearest_segment

FRAME_ID = "cnc"
FRAME_RATE_HZ = 60.0  # scene frames per second of wall time
TRAIL_POINTS_PER_FRAME = 32  # at most this many points of the table's path per frame (the frame's last always)
DEFAULT_MAGNIFY = 1000.0
ARC_CHORD_RAD = math.radians(2.0)  # the programmed path's arcs as chords of at most 2 degrees

LIVE_CHANNELS = ("path", "scene", "samples", "diagnostics", "summary")


def live_topic(name: str, namespace: str = "/") -> str:
    """The channel ``name`` (``samples``, ...) of the machine in ``namespace``."""
    ns = "/" + namespace.strip("/")
    return f"{ns.rstrip('/')}/cnc/live/{name}"


def _num(desc: str) -> dict:
    return {"type": "number", "description": desc}


def _num_or_null(desc: str) -> dict:
    return {"type": ["number", "null"], "description": desc}


def _axis_schema(ax: str) -> dict:
    return {
        "type": "object",
        "description": f"{ax} axis",
        "properties": {
            "setpoint_m": _num(f"{ax} setpoint [m]"),
            "encoder_m": _num(f"{ax} encoder position [m]"),
            "table_m": _num(f"{ax} table (load) position [m]"),
            "following_error_um": _num(f"{ax} following error, setpoint - encoder [um]"),
            "dac_v": _num(f"{ax} DAC output held over the sample [V]"),
            "current_a": _num(f"{ax} motor current [A]"),
        },
        "required": ["setpoint_m", "encoder_m", "table_m", "following_error_um", "dac_v", "current_a"],
    }


SAMPLE_SCHEMA = {
    "title": "cnc.LiveSample",
    "description": "one sample k of the run (every sample is sent)",
    "type": "object",
    "properties": {
        "k": {"type": "integer", "description": "sample index"},
        "t_s": _num("machine time k Ts [s]"),
        "x": _axis_schema("x"),
        "y": _axis_schema("y"),
        "contour_error_um": _num_or_null("contour error [um], + outside the part; null on rapids (G0)"),
        "radial_deviation_um": _num_or_null("circle programs: |table - centre| - R [um]; else null"),
        "angle_deg": _num_or_null("circle programs: angle of the table around the centre [deg]; else null"),
        "arrival_late_ms": _num_or_null(
            "realtime mode: how much later than the earliest sample (relative to k Ts) this sample's setpoint "
            "reached the analysis [ms]; null in lockstep"
        ),
    },
    "required": ["k", "t_s", "x", "y", "contour_error_um", "radial_deviation_um", "angle_deg", "arrival_late_ms"],
}

DIAGNOSTICS_SCHEMA = {
    "title": "cnc.LiveDiagnostics",
    "description": "the statuses of this machine's drives, as they came on /diagnostics",
    "type": "object",
    "properties": {
        "t_s": _num("machine time of the newest sample when they came [s]"),
        "statuses": {
            "type": "array",
            "items": {
                "type": "object",
                "properties": {
                    "level": {"type": "integer", "description": "0 OK, 1 WARN, 2 ERROR, 3 STALE"},
                    "name": {"type": "string"},
                    "message": {"type": "string"},
                    "hardware_id": {"type": "string"},
                    "values": {"type": "object", "additionalProperties": {"type": "string"}},
                },
                "required": ["level", "name", "message", "hardware_id", "values"],
            },
        },
    },
    "required": ["t_s", "statuses"],
}

SUMMARY_SCHEMA = {
    "title": "cnc.LiveSummary",
    "description": "the end of the run",
    "type": "object",
    "properties": {
        "interrupted": {"type": "boolean"},
        "n_samples": {"type": "integer"},
        "complete_samples": {"type": "integer"},
        "gaps": {"type": "integer"},
        "contour_error_max_um": _num_or_null("largest |contour error| [um]"),
        "contour_error_rms_um": _num_or_null("RMS contour error [um]"),
        "display_dropped_blocks": {
            "type": "integer",
            "description": "blocks of samples the live view could not keep up with (never the bag's)",
        },
        "summary": {"type": ["object", "null"], "description": "summary.json"},
    },
    "required": [
        "interrupted",
        "n_samples",
        "complete_samples",
        "gaps",
        "contour_error_max_um",
        "contour_error_rms_um",
        "display_dropped_blocks",
        "summary",
    ],
}


# ------------------------------------------------------------ scene primitives
def _time(t_ns: int) -> dict:
    sec, nsec = divmod(int(t_ns), 1_000_000_000)
    return {"sec": sec, "nsec": nsec}


_POSE0 = {"position": {"x": 0.0, "y": 0.0, "z": 0.0}, "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}}


def _color(r: float, g: float, b: float, a: float = 1.0) -> dict:
    return {"r": r, "g": g, "b": b, "a": a}


def _points(xy) -> list[dict]:
    return [{"x": float(x), "y": float(y), "z": 0.0} for x, y in xy]


def line_primitive(xy, color: dict, thickness_px: float = 2.0, line_type: int = 0) -> dict:
    """A foxglove.LinePrimitive in the XY plane (0 strip, 2 list), thickness in screen pixels."""
    return {
        "type": line_type,
        "pose": _POSE0,
        "thickness": thickness_px,
        "scale_invariant": True,
        "points": _points(xy),
        "color": color,
        "colors": [],
        "indices": [],
    }


def sphere_primitive(x: float, y: float, size_m: float, color: dict) -> dict:
    return {
        "pose": {"position": {"x": float(x), "y": float(y), "z": 0.0}, "orientation": _POSE0["orientation"]},
        "size": {"x": size_m, "y": size_m, "z": size_m},
        "color": color,
    }


def scene_entity(eid: str, t_ns: int, *, lines=(), spheres=(), metadata: dict | None = None) -> dict:
    """A foxglove.SceneEntity in frame :data:`FRAME_ID` that stays until replaced (lifetime 0)."""
    return {
        "timestamp": _time(t_ns),
        "frame_id": FRAME_ID,
        "id": eid,
        "lifetime": {"sec": 0, "nsec": 0},
        "frame_locked": False,
        "metadata": [{"key": str(k), "value": str(v)} for k, v in (metadata or {}).items()],
        "arrows": [],
        "cubes": [],
        "spheres": list(spheres),
        "cylinders": [],
        "lines": list(lines),
        "triangles": [],
        "texts": [],
        "models": [],
    }


def scene_update(entities, deletions=()) -> dict:
    return {"deletions": list(deletions), "entities": list(entities)}


# ------------------------------------------------------------ the programmed path
def segment_points(seg, chord_rad: float = ARC_CHORD_RAD) -> np.ndarray:
    """(n, 2) points along one segment: a line's two ends, an arc's chords of at most ``chord_rad``."""
    if hasattr(seg, "radius"):
        n = max(2, int(math.ceil(abs(seg.sweep) / chord_rad)) + 1)
        return np.asarray(seg.point_at(np.linspace(0.0, seg.length, n)), dtype=float).reshape(-1, 2)
    return np.array([seg.start, seg.end], dtype=float)


def path_pieces(program) -> tuple[np.ndarray, np.ndarray]:
    """``(cut, rapid)``: the program's cutting and rapid moves as LINE_LIST
    point pairs, (2m, 2) arrays."""
    cut: list = []
    rapid: list = []
    for seg in program.segments:
        p = segment_points(seg)
        pairs = np.repeat(p, 2, axis=0)[1:-1]  # 0-1, 1-2, ... as pairs
        (rapid if getattr(seg, "rapid", False) else cut).append(pairs)
    empty = np.zeros((0, 2))
    return (np.concatenate(cut) if cut else empty), (np.concatenate(rapid) if rapid else empty)


def path_update(program, name: str = "") -> dict:
    """The programmed path as one foxglove.SceneUpdate (entity ``program``)."""
    cut, rapid = path_pieces(program)
    lines = [line_primitive(cut, _color(0.6, 0.6, 0.6), 1.5, line_type=2)]
    if rapid.size:
        lines.append(line_primitive(rapid, _color(0.3, 0.5, 1.0, 0.6), 1.0, line_type=2))
    return scene_update(
        [scene_entity("program", 0, lines=lines, metadata={"program": name, "segments": len(program.segments)})]
    )


def magnified_points(
    program, pts: np.ndarray, hint: np.ndarray, path_s: np.ndarray, lag_m: float, magnify: float
) -> np.ndarray:
    """``f + M (p - f)`` for each table point p (N, 2), f its foot on the
    nearest cutting segment; on a rapid (no segment) the point itself."""

    pts = np.asarray(pts, dtype=float).reshape(-1, 2)
    which, _e = nearest_segment(program, pts, hint, path_s=path_s, lag_m=lag_m)
    out = pts.copy()
    for j in np.flatnonzero(which >= 0):
        seg = program.segments[int(which[j])]
        p = pts[j]
        if hasattr(seg, "radius"):
            c = np.asarray(seg.center, dtype=float)
            r = float(np.hypot(*(p - c)))
            if r == 0.0:
                continue
            foot = c + (p - c) * (seg.radius / r)
            if not seg.full_circle:  # beyond the arc's ends: the nearer end point, as the distance rule
                ang = math.atan2(p[1] - c[1], p[0] - c[0])
                rel = ((ang - seg.start_angle) * seg.direction_sign) % (2 * math.pi)
                if rel > abs(seg.sweep):
                    ends = np.array([seg.start, seg.end], dtype=float)
                    foot = ends[int(np.argmin(np.hypot(*(ends - p).T)))]
        else:
            a = np.asarray(seg.start, dtype=float)
            d = np.asarray(seg.end, dtype=float) - a
            L2 = float(d @ d)
            u = 0.0 if L2 == 0.0 else min(1.0, max(0.0, float((p - a) @ d) / L2))
            foot = a + u * d
        out[j] = foot + magnify * (p - foot)
    return out


# ------------------------------------------------------------ per-sample messages
def _j(v: float) -> str:
    """A float as JSON (NaN -> null); repr round-trips exactly."""
    return "null" if v != v else repr(v)


def sample_messages(k0: int, ts_ns: int, sp, enc, table, dac, cur, ce, circle=None, late_ms=None) -> list[str]:
    """One JSON text per sample k0 .. k0 + n - 1 (:data:`SAMPLE_SCHEMA`).
    ``sp``, ``enc``, ``table``, ``dac``, ``cur``: (n, 2) columns x, y [m, m,
    m, V, A]; ``ce``: (n,) contour error [m]; ``circle``: ``(cx, cy, R)`` of
    a circle program or None; ``late_ms``: (n,) or None."""
    sp, enc, table = np.asarray(sp, float), np.asarray(enc, float), np.asarray(table, float)
    fe_um = (sp - enc) * 1e6
    ce_um = np.asarray(ce, float) * 1e6
    n = sp.shape[0]
    if circle is not None:
        cx, cy, r = circle
        rad_um = (np.hypot(table[:, 0] - cx, table[:, 1] - cy) - r) * 1e6
        ang = np.degrees(np.arctan2(table[:, 1] - cy, table[:, 0] - cx))
    else:
        rad_um = ang = np.full(n, np.nan)
    late = np.full(n, np.nan) if late_ms is None else np.asarray(late_ms, float)
    cols = [
        x.tolist()
        for x in (
            sp[:, 0],
            enc[:, 0],
            table[:, 0],
            fe_um[:, 0],
            dac[:, 0],
            cur[:, 0],
            sp[:, 1],
            enc[:, 1],
            table[:, 1],
            fe_um[:, 1],
            dac[:, 1],
            cur[:, 1],
            ce_um,
            rad_um,
            ang,
            late,
        )
    ]
    out = []
    for i, row in enumerate(zip(*cols)):
        k = k0 + i
        ax = []
        for a, o in (("x", 0), ("y", 6)):
            ax.append(
                f'"{a}":{{"setpoint_m":{_j(row[o])},"encoder_m":{_j(row[o + 1])},"table_m":{_j(row[o + 2])},'
                f'"following_error_um":{_j(row[o + 3])},"dac_v":{_j(row[o + 4])},"current_a":{_j(row[o + 5])}}}'
            )
        out.append(
            f'{{"k":{k},"t_s":{_j(k * ts_ns * 1e-9)},{ax[0]},{ax[1]},"contour_error_um":{_j(row[12])},'
            f'"radial_deviation_um":{_j(row[13])},"angle_deg":{_j(row[14])},"arrival_late_ms":{_j(row[15])}}}'
        )
    return out


def scene_frame(k: int, ts_ns: int, setpoint, table, trail, trail_id: int) -> dict:
    """The scene of sample k: table (orange) and setpoint (green) as spheres,
    and ``trail`` ((m, 2) magnified points since the last frame, this one's
    last) as the new piece ``trail/<trail_id>`` of the magnified path."""
    t_ns = k * ts_ns
    meta = {"k": k}
    ents = [
        scene_entity(
            "table", t_ns, spheres=[sphere_primitive(table[0], table[1], 0.0008, _color(1.0, 0.5, 0.0))], metadata=meta
        ),
        scene_entity(
            "setpoint",
            t_ns,
            spheres=[sphere_primitive(setpoint[0], setpoint[1], 0.0005, _color(0.1, 0.8, 0.2))],
            metadata=meta,
        ),
    ]
    if len(trail) >= 2:
        ents.append(
            scene_entity(
                f"trail/{trail_id}", t_ns, lines=[line_primitive(trail, _color(1.0, 0.2, 0.2), 2.0)], metadata=meta
            )
        )
    return scene_update(ents)


class FrameStride:
    """Which samples get a scene frame: about ``rate_hz`` of them per second of
    wall time. The samples come in blocks (bursts), so the stride in samples
    is the measured sample rate over ``rate_hz`` (samples seen / wall time
    since the first block), and the frames of a block are the samples of it
    whose k is a multiple of the stride, plus the run's last sample. Pure: the
    caller passes the time."""

    def __init__(self, rate_hz: float = FRAME_RATE_HZ):
        if not rate_hz > 0:
            raise ValueError(f"frame rate must be > 0 [Hz], got {rate_hz}")
        self.rate_hz = float(rate_hz)
        self.t0_s: float | None = None
        self.seen = 0

    def frames(self, now_s: float, lo: int, hi: int, last: bool = False) -> np.ndarray:
        """The frame samples of block ``lo .. hi - 1`` arriving at ``now_s``."""
        if self.t0_s is None:
            self.t0_s = now_s
        self.seen += hi - lo
        dt = now_s - self.t0_s
        stride = max(1, int(self.seen / dt / self.rate_hz)) if dt > 0.05 else max(1, hi - lo)
        ks = np.arange(-(-lo // stride) * stride, hi, stride, dtype=np.int64)
        if last and (not ks.size or ks[-1] != hi - 1):
            ks = np.append(ks, hi - 1)
        return ks


def trail_indices(lo: int, hi: int, per_frame: int = TRAIL_POINTS_PER_FRAME) -> np.ndarray:
    """Samples lo .. hi (inclusive: ``lo`` is the previous frame's sample,
    which joins the pieces) down to at most ``per_frame`` + 1, ``hi`` last."""
    if hi <= lo:
        return np.array([hi], dtype=np.int64)
    n = hi - lo + 1
    if n <= per_frame + 1:
        return np.arange(lo, hi + 1, dtype=np.int64)
    return np.unique(np.linspace(lo, hi, per_frame + 1).round().astype(np.int64))


def arrival_lateness_ms(k: np.ndarray, recv_ns: np.ndarray, ts_ns: int, base_ns: int | None) -> tuple[np.ndarray, int]:
    """``(late_ms, base_ns)``: each setpoint's receive time minus ``k Ts``,
    relative to the smallest such offset seen so far (``base_ns``; the run's
    first samples set it): 0 for a sample that arrived as early as the
    earliest one did."""
    off = np.asarray(recv_ns, dtype=np.int64) - np.asarray(k, dtype=np.int64) * int(ts_ns)
    b = int(off.min()) if off.size else 0
    base = b if base_ns is None else min(base_ns, b)
    return (off - base) * 1e-6, base


def summary_message(summary: dict | None, n: int, complete: int, dropped: int, interrupted: bool) -> dict:
    ce = (summary or {}).get("contour_error") or {}
    g = (summary or {}).get("graph") or {}

    def um(v):
        return None if v is None or v != v else float(v) * 1e6

    return {
        "interrupted": bool(interrupted),
        "n_samples": int(n),
        "complete_samples": int(complete),
        "gaps": int(g.get("gaps", (summary or {}).get("gaps", 0)) or 0),
        "contour_error_max_um": um(ce.get("max_abs_m")),
        "contour_error_rms_um": um(ce.get("rms_m")),
        "display_dropped_blocks": int(dropped),
        "summary": summary,
    }


def diagnostics_message(t_ns: int, statuses) -> dict:
    """``statuses``: diagnostic_msgs/DiagnosticStatus objects (or anything with
    level, name, message, hardware_id, values of key/value)."""
    out = []
    for st in statuses:
        lvl = st.level
        lvl = int.from_bytes(lvl, "little") if isinstance(lvl, (bytes, bytearray)) else int(lvl)
        out.append(
            {
                "level": lvl,
                "name": str(st.name),
                "message": str(st.message),
                "hardware_id": str(st.hardware_id),
                "values": {str(kv.key): str(kv.value) for kv in st.values},
            }
        )
    return {"t_s": int(t_ns) * 1e-9, "statuses": out}
