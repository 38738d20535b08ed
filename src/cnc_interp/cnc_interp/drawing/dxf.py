"""DXF reader: a drawing's entities to :class:`~cnc_interp.curves.edges.Edge` lines
and arcs in mm, read with ezdxf.

Entities (model space, on the selected layers):

- ``LINE``, ``ARC``, ``CIRCLE``: as drawn (arcs and circles in their object
  coordinate system: an extrusion of ``(0, 0, -1)`` mirrors them, so a
  counter-clockwise DXF arc runs clockwise in the plan view);
- ``LWPOLYLINE`` and 2D/3D ``POLYLINE``: their straight and bulge segments
  (ezdxf's own decomposition; a bulge ``b`` is an arc of sweep ``4 atan b``);
  repeated vertices are dropped;
- ``ELLIPSE`` and ``SPLINE``: biarcs within ``tol_mm`` of ezdxf's own
  evaluation of the curve (:mod:`cnc_interp.curves.biarcs`);
- ``INSERT``: the block's entities with the insert's transform (position,
  rotation, scale, also mirrored or non-uniform: a circle scaled unevenly
  becomes an ellipse), nested inserts too; block entities on layer ``0`` take
  the insert's layer.

Everything else (``TEXT``, ``HATCH``, ``POINT``, ``DIMENSION``, ...) and
curves not in the XY plane are skipped with one warning listing them. Z is
dropped. Units: ``$INSUNITS`` (unitless drawings are taken as mm, with a
warning), or the caller's override. Errors (:class:`DxfError`) are one line
naming the file and, where there is one, the entity's type, handle and layer.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cnc_base.files import InputFileError, check_input
from cnc_interp.curves.edges import TWO_PI, Edge
from cnc_interp.curves.fit import curve_edges

#: Entities shorter than this [mm] are zero-length (1 nm, as the G-code reader's moves).
ZERO_LENGTH_MM = 1e-6

#: ``--dxf-units`` names and their $INSUNITS codes
UNIT_CODES = {"inch": 1, "in": 1, "ft": 2, "mm": 4, "cm": 5, "m": 6, "um": 13, "micron": 13, "dm": 14, "mil": 9}


class DxfError(ValueError):
    """A drawing that cannot be cut; ``str(err)`` is one line naming the file
    and the entity (type, handle, layer) where there is one."""


@dataclass(frozen=True)
class DrawingEdges:
    """What a drawing gave: its edges [mm], the warnings, and its units."""

    edges: tuple[Edge, ...]
    warnings: tuple[str, ...]
    unit_name: str
    mm_per_unit: float


def entity_ref(e, layer: str | None = None, parent: str = "") -> str:
    """``"LINE #1F (layer CUT)"``; entities of a block name their insert."""
    h = e.dxf.get("handle", None)
    lay = layer if layer is not None else e.dxf.get("layer", "0")
    name = f"{e.dxftype()} #{h}" if h else e.dxftype()
    return f"{name} in {parent}" if parent else f"{name} (layer {lay})"


class _Reader:
    def __init__(self, src: str, mm: float, tol_mm: float, layers):
        self.src, self.mm, self.tol = src, mm, tol_mm
        self.layers = None if not layers else {x.upper() for x in layers}
        self.edges: list[Edge] = []
        self.skipped: list[str] = []
        self.zero: list[str] = []

    def err(self, ref: str, msg: str) -> DxfError:
        return DxfError(f"{self.src}: {ref}: {msg}")

    def xy(self, v) -> tuple[float, float]:
        return (float(v[0]) * self.mm, float(v[1]) * self.mm)

    def wanted(self, layer: str) -> bool:
        return self.layers is None or layer.upper() in self.layers

    # -- dispatch

    def entity(self, e, layer: str, ref: str, depth: int = 0):
        t = e.dxftype()
        if not self.wanted(layer):
            return
        if t == "LINE":
            self.line(e, ref, entity=True)
        elif t in ("ARC", "CIRCLE"):
            self.arc(e, ref, entity=True)
        elif t == "LWPOLYLINE" or (t == "POLYLINE" and (e.is_2d_polyline or e.is_3d_polyline)):
            self.polyline(e, ref)
        elif t == "ELLIPSE":
            self.ellipse(e, ref)
        elif t == "SPLINE":
            self.spline(e, ref)
        elif t == "INSERT":
            if depth > 16:
                raise self.err(ref, "blocks nested more than 16 deep (a block that inserts itself?)")
            try:
                children = list(e.virtual_entities())
            except Exception as exc:  # ezdxf refuses transforms it cannot apply
                self.skipped.append(f"{ref} (cannot explode: {exc})")
                return
            name = e.dxf.get("name", "?")
            for c in children:
                clayer = c.dxf.get("layer", "0")
                clayer = layer if clayer == "0" else clayer
                cref = entity_ref(c, clayer, parent=f"block {name} of {ref}")
                self.entity(c, clayer, cref, depth + 1)
        else:
            self.skipped.append(ref)

    # -- entities

    def planar(self, e, ref) -> int | None:
        """+1 / -1 for an extrusion along +Z / -Z; None (skipped) otherwise."""
        ex = e.dxf.get("extrusion", (0.0, 0.0, 1.0))
        if abs(ex[0]) > 1e-9 or abs(ex[1]) > 1e-9:
            self.skipped.append(f"{ref} (not in the XY plane)")
            return None
        return 1 if ex[2] > 0 else -1

    def line(self, e, ref, entity: bool):
        p, q = self.xy(e.dxf.start), self.xy(e.dxf.end)
        if math.hypot(q[0] - p[0], q[1] - p[1]) <= ZERO_LENGTH_MM:
            if entity:
                self.zero.append(f"{ref} at ({p[0]:.4g}, {p[1]:.4g}) mm")
            return
        self.edges.append(Edge(p, q, None, 0.0, ref))

    def arc(self, e, ref, entity: bool):
        side = self.planar(e, ref)
        if side is None:
            return
        ocs = e.ocs()
        c0 = e.dxf.center
        r = float(e.dxf.radius)
        if e.dxftype() == "CIRCLE":
            a0, sweep = 0.0, TWO_PI
        else:
            a0 = math.radians(e.dxf.start_angle)
            sweep = math.radians((e.dxf.end_angle - e.dxf.start_angle) % 360.0)
        c = self.xy(ocs.to_wcs(c0))
        if abs(r) * self.mm * max(sweep, 0.0) <= ZERO_LENGTH_MM or r * self.mm <= ZERO_LENGTH_MM:
            if entity:
                self.zero.append(
                    f"{ref} at ({c[0]:.4g}, {c[1]:.4g}) mm (radius {r * self.mm:.4g} mm, "
                    f"sweep {math.degrees(sweep):.4g} deg)"
                )
            return
        ps = self.xy(ocs.to_wcs((c0[0] + r * math.cos(a0), c0[1] + r * math.sin(a0), c0[2])))
        if sweep >= TWO_PI:
            self.edges.append(Edge(ps, ps, c, side * TWO_PI, ref))
            return
        a1 = a0 + sweep
        pe = self.xy(ocs.to_wcs((c0[0] + r * math.cos(a1), c0[1] + r * math.sin(a1), c0[2])))
        self.edges.append(Edge(ps, pe, c, side * sweep, ref))

    def polyline(self, e, ref):
        n0 = len(self.edges)
        for v in e.virtual_entities():
            if v.dxftype() == "LINE":
                self.line(v, ref, entity=False)
            elif v.dxftype() == "ARC":
                self.arc(v, ref, entity=False)
        if len(self.edges) == n0:
            self.zero.append(ref)

    def _curve(self, ref, point, deriv, breaks, span):
        pts = point(np.array([breaks[0], breaks[-1]]))
        n0 = len(self.edges)
        tol = self.tol
        pts_mm = lambda ts: point(np.asarray(ts, dtype=float)) * self.mm  # noqa: E731
        self.edges.extend(curve_edges(pts_mm, deriv, breaks, span, tol, ref))  # the G5.x splines' fitter too
        if len(self.edges) == n0:
            p = pts[0] * self.mm
            self.zero.append(f"{ref} at ({p[0]:.4g}, {p[1]:.4g}) mm")

    def ellipse(self, e, ref):
        ce = e.construction_tool()
        ex = ce.extrusion
        if abs(ex[0]) > 1e-9 or abs(ex[1]) > 1e-9:
            self.skipped.append(f"{ref} (not in the XY plane)")
            return
        c = np.array(ce.center)[:2]
        M = np.array(ce.major_axis)[:2]
        m = np.array(ce.minor_axis)[:2]
        t0, t1 = float(ce.start_param), float(ce.end_param)
        if t1 <= t0:
            t1 += TWO_PI
        if min(np.hypot(*M), np.hypot(*m)) * self.mm <= ZERO_LENGTH_MM:
            self.zero.append(f"{ref} at ({c[0] * self.mm:.4g}, {c[1] * self.mm:.4g}) mm")
            return
        quarter = 0.5 * math.pi
        breaks = [t0] + [k * quarter for k in range(math.floor(t0 / quarter) + 1, math.ceil(t1 / quarter))] + [t1]

        def point(ts):
            ts = np.asarray(ts, dtype=float)
            return c + np.cos(ts)[..., None] * M + np.sin(ts)[..., None] * m

        def deriv(t):
            return tuple(-math.sin(t) * M + math.cos(t) * m)

        self._curve(ref, point, deriv, breaks, t1 - t0)

    def spline(self, e, ref):
        try:
            bs = e.construction_tool()
        except Exception as exc:
            raise self.err(ref, f"spline cannot be evaluated ({exc})") from None
        ex = e.dxf.get("extrusion", (0.0, 0.0, 1.0))
        cps = np.asarray([tuple(p) for p in bs.control_points], dtype=float)
        if len(cps) and np.ptp(cps[:, 2]) > 1e-9 * max(1.0, float(np.max(np.abs(cps)))):
            self.skipped.append(f"{ref} (not in the XY plane)")
            return
        del ex
        knots = list(bs.knots())
        d = bs.degree
        lo, hi = knots[d], knots[-d - 1]
        breaks = sorted({k for k in knots if lo <= k <= hi})

        def point(ts):
            ts = np.atleast_1d(np.asarray(ts, dtype=float))
            return np.array([tuple(p)[:2] for p in bs.points(ts)], dtype=float).reshape(ts.shape + (2,))

        def deriv(t):
            t = min(max(t, lo), hi)
            d1 = bs.derivative(t, n=1)[1]
            return (float(d1[0]), float(d1[1]))

        self._curve(ref, point, deriv, breaks, hi - lo)


def _one_line(exc) -> str:
    """ezdxf's message on one printable line (it may quote the raw group code, newline and all)."""
    return " ".join(str(exc).encode("unicode_escape").decode("ascii").replace("\\n", " ").split())


def _load(path: Path):
    """The ezdxf document of ``path``; one-line :class:`DxfError` otherwise."""
    import ezdxf  # lazy: ezdxf loads only when this is used

    if not path.exists():
        raise DxfError(f"{path}: no such DXF file")
    try:
        check_input(path, "DXF drawing")
    except InputFileError as exc:
        raise DxfError(str(exc)) from None
    first: Exception
    try:
        return ezdxf.readfile(str(path)), None
    except ezdxf.DXFStructureError as exc:
        first = exc
    except Exception as exc:  # ezdxf raises assorted errors on garbage  # noqa: BLE001
        first = exc
    try:
        from ezdxf import recover  # lazy: ezdxf loads only when this is used

        doc, auditor = recover.readfile(str(path))
    except Exception:  # noqa: BLE001
        raise DxfError(f"{path}: not a readable DXF file ({type(first).__name__}: {_one_line(first)})") from None
    if not len(doc.modelspace()):
        raise DxfError(f"{path}: not a readable DXF file ({type(first).__name__}: {_one_line(first)})")
    return (
        doc,
        f"{path}: the file is damaged ({_one_line(first)}); read in ezdxf's recover mode, {len(auditor.fixes)} fixes",
    )


MIN_TOL_MM = 1e-6  # 1 nm


def read_drawing(path: str | Path, *, layers=(), units: str | None = None, tol_mm: float = 0.001) -> DrawingEdges:
    """The edges [mm] of the drawing at ``path`` (module doc).

    ``layers``: layer names to read (case-insensitive; empty = all);
    ``units``: override of $INSUNITS (a key of :data:`UNIT_CODES`);
    ``tol_mm``: largest distance of an ellipse's or spline's biarcs from the
    curve [mm].
    """
    from ezdxf import units as ezu  # lazy: ezdxf loads only when this is used

    path = Path(path)
    if not (math.isfinite(tol_mm) and tol_mm > 0):
        raise DxfError(f"--dxf-tol must be > 0 [mm], got {tol_mm!r}")
    if tol_mm < MIN_TOL_MM:  # a smaller tolerance splits a curve into ever more biarcs: a hang, not a finer cut
        raise DxfError(
            f"--dxf-tol must be >= {MIN_TOL_MM:g} [mm] (the G-code's own resolution is 1e-9 mm), got {tol_mm:g}"
        )
    doc, repaired = _load(path)
    warn = [repaired] if repaired else []
    if units:
        code = UNIT_CODES.get(units.lower())
        if code is None:
            raise DxfError(f"--dxf-units {units!r}: choose from {', '.join(sorted(UNIT_CODES))}")
    else:
        code = int(doc.header.get("$INSUNITS", 0) or 0)
        if code == 0:
            warn.append(f"{path}: the drawing has no units ($INSUNITS unset): taken as mm (override with --dxf-units)")
            code = 4
    try:
        mm = float(ezu.conversion_factor(code, 4))  # type: ignore[arg-type]
    except Exception:  # noqa: BLE001
        raise DxfError(f"{path}: unknown $INSUNITS {code}; give the units with --dxf-units") from None
    if layers:
        have = {ly.dxf.name.upper(): ly.dxf.name for ly in doc.layers}
        for e in doc.modelspace():
            have.setdefault(e.dxf.get("layer", "0").upper(), e.dxf.get("layer", "0"))
        missing = [x for x in layers if x.upper() not in have]
        if missing:
            raise DxfError(
                f"{path}: no layer {missing[0]!r} in the drawing (layers: {', '.join(sorted(have.values()))})"
            )
    rd = _Reader(str(path), mm, tol_mm, layers)
    for e in doc.modelspace():
        rd.entity(e, e.dxf.get("layer", "0"), entity_ref(e))
    if rd.zero:
        more = f" (and {len(rd.zero) - 1} more)" if len(rd.zero) > 1 else ""
        raise DxfError(f"{path}: {rd.zero[0]}: zero length{more}; delete it from the drawing")
    if rd.skipped:
        shown = ", ".join(rd.skipped[:8]) + (f", ... ({len(rd.skipped)} in all)" if len(rd.skipped) > 8 else "")
        warn.append(
            f"{path}: skipped {len(rd.skipped)} unsupported entit{'y' if len(rd.skipped) == 1 else 'ies'}: {shown}"
        )
    if not rd.edges:
        what = f"on layer{'s' if len(layers) > 1 else ''} {', '.join(layers)}" if layers else "in model space"
        raise DxfError(f"{path}: nothing to cut: no LINE, ARC, CIRCLE, polyline, ELLIPSE or SPLINE {what}")
    return DrawingEdges(tuple(rd.edges), tuple(warn), ezu.unit_name(code), mm)
