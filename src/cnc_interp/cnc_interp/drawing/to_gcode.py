"""A DXF drawing to the G-code of its cut, and so to a :class:`Program`.

The pipeline: :func:`cnc_interp.drawing.dxf.read_drawing` (entities to lines and
arcs in mm), :func:`cnc_interp.drawing.contours.contours_of` (chaining, nesting,
direction, kerf, order, start points, leads), then :func:`write_gcode`. The
program the emulator runs is the G-code reader's reading of that text
(:func:`cnc_interp.rs274.reader.parse_program`), so ``cnc-gcode part.dxf --out
part.ngc`` followed by ``--program part.ngc`` runs exactly the same segments
as ``--program part.dxf``, and a run's ``run_info`` carries the G-code (the
graph's nodes rebuild the identical program without reading the DXF).

The G-code: ``G21 G90 G17 G90.1`` (mm, absolute, XY, absolute arc centres),
the feed ``F``, then per contour a ``G0`` to its start, ``G1``/``G2``/``G3``
moves (a full circle as one block) and ``M2`` at the end. Numbers are written
to 1e-9 mm. Laser on/off are comments (the emulator does not switch a beam).

With ``--kerf-by g41`` the contours are written as drawn and the G-code
compensates the kerf itself: ``G42.1 D<kerf>`` (``G41.1`` with
``--direction cw``: the scrap is then on the left of travel) on each
contour's arc lead-in (the entry move, tangent to the contour), ``G40``
after its lead-out. The G-code reader's cutter compensation (LinuxCNC's
algorithm, :mod:`cnc_interp.rs274.comp`) then offsets the contour by half
the kerf: the same path as the drawing's own offset (tests/interp/test_dxf.py).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from pathlib import Path

from cnc_interp.drawing.contours import CutOptions, contours_of, scrap_on_right
from cnc_interp.drawing.dxf import read_drawing


class DxfWarning(UserWarning):
    """Something in a drawing was skipped or changed (one line each)."""


@dataclass(frozen=True)
class DxfOptions:
    """Everything that turns a drawing into its cut (docs/dxf.md)."""

    layers: tuple[str, ...] = ()
    units: str | None = None
    tol_mm: float = 0.001
    cut: CutOptions = field(default_factory=CutOptions)

    def to_dict(self) -> dict:
        return {"layers": list(self.layers), "units": self.units, "tol_mm": self.tol_mm, **asdict(self.cut)}

    @classmethod
    def from_dict(cls, d: dict) -> DxfOptions:
        d = dict(d)
        layers = tuple(d.pop("layers", ()) or ())
        units = d.pop("units", None)
        tol = float(d.pop("tol_mm", 0.001))
        return cls(layers, units, tol, CutOptions(**d))


def _num(v: float) -> str:
    s = f"{v:.9f}".rstrip("0").rstrip(".")
    return "0" if s in ("-0", "", "-") else s


def _comment(text: str) -> str:
    return "(" + text.replace("(", "[").replace(")", "]") + ")"


def write_gcode(
    cuts, feed_mm_min: float, header: list[str] | tuple[str, ...] = (), comp: tuple[str, float] | None = None
) -> str:
    """The G-code of ``cuts`` (:class:`cnc_interp.drawing.contours.Cut`) at
    ``feed_mm_min``; ``comp = ("G41.1" or "G42.1", kerf_mm)`` compensates
    each cut from its lead-in on (module doc)."""
    if not (math.isfinite(feed_mm_min) and feed_mm_min > 0):
        raise ValueError(f"--feed must be > 0 [mm/min], got {feed_mm_min!r}")
    if _num(feed_mm_min) == "0":  # written to 1e-9 mm/min: the program would say F0, which every reader refuses
        raise ValueError(f"--feed must be >= 1e-9 [mm/min] (the G-code's resolution), got {feed_mm_min:g}")
    out = [_comment(h) for h in header]
    out += ["G21 G90 G17 G90.1 G94", f"F{_num(feed_mm_min)}"]
    for n, cut in enumerate(cuts, start=1):
        out.append(_comment(f"cut {n} of {len(cuts)}: {'hole' if cut.is_hole else 'outer contour'}, {cut.ref}"))
        p = cut.start
        out.append(f"G0 X{_num(p[0])} Y{_num(p[1])}")
        out.append(_comment("laser on"))
        for k, e in enumerate(cut.all_edges):
            x, y = e.end
            on = f"{comp[0]} D{_num(comp[1])} " if comp and k == 0 else ""
            if not e.is_arc:
                out.append(f"{on}G1 X{_num(x)} Y{_num(y)}")
            else:
                g = "G3" if e.sweep_rad > 0 else "G2"
                out.append(f"{on}{g} X{_num(x)} Y{_num(y)} I{_num(e.center[0])} J{_num(e.center[1])}")
        if comp:
            out.append("G40")
        out.append(_comment("laser off"))
    out.append("M2")
    return "\n".join(out) + "\n"


def dxf_to_gcode(
    path: str | Path, options: DxfOptions = DxfOptions(), feed_mm_min: float = 2000.0
) -> tuple[str, tuple[str, ...]]:
    """``(gcode text, warnings)`` of the drawing at ``path``."""
    path = Path(path)
    drawing = read_drawing(path, layers=options.layers, units=options.units, tol_mm=options.tol_mm)
    cuts, warn = contours_of(drawing.edges, options.cut, str(path))
    c = options.cut
    header = [
        f"{path.name}: {len(cuts)} contours, drawing units {drawing.unit_name}",
        f"layers {', '.join(options.layers) or 'all'}; curve tolerance {options.tol_mm:g} mm; join tolerance {c.join_tol_mm:g} mm",
        f"outer contours {'CCW' if c.outer_ccw else 'CW'}, holes {'CW' if c.outer_ccw else 'CCW'}; start at {c.start_at}; "
        f"kerf {c.kerf_mm:g} mm{' by G41/G42' if c.kerf_by == 'g41' else ''}; lead-in {c.lead_in_mm:g} mm, lead-out {c.lead_out_mm:g} mm ({c.lead})",
    ]
    comp = None
    if c.kerf_by == "g41" and c.kerf_mm > 0:
        comp = ("G42.1" if scrap_on_right(None, c.outer_ccw) else "G41.1", c.kerf_mm)
    return write_gcode(cuts, feed_mm_min, header, comp), drawing.warnings + tuple(warn)
