"""Write the sample drawing src/cnc_bringup/cnc_bringup/programs/laser_plate.dxf
(see docs/dxf.md) with ezdxf:

    .venv/bin/python docs/make_laser_plate.py

A 120 x 80 mm plate on layer CUT, drawn as a CAD user would: the outline a
closed LWPOLYLINE with R6 corners (bulges) and a notch, the D44 hole a
CIRCLE, an obround slot of two LINEs and two ARCs (drawn in no particular
direction), an elliptical window (ELLIPSE), a kidney-shaped window (a closed
SPLINE through fit points), and a mounting-hole block (two D8 holes and a
D4 pilot hole) INSERTed twice, rotated and scaled. A dimension line and a
label on layer NOTES are not to be cut (``--layers CUT``).
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import ezdxf

OUT = Path(__file__).resolve().parents[1] / "src" / "cnc_bringup" / "cnc_bringup" / "programs" / "laser_plate.dxf"


def build() -> ezdxf.document.Drawing:
    doc = ezdxf.new("R2010")
    doc.units = ezdxf.units.MM
    doc.layers.add("CUT", color=1)
    doc.layers.add("NOTES", color=3)
    msp = doc.modelspace()
    cut = {"layer": "CUT"}
    # outline: R6 corners as 90-degree bulges (tan(22.5 deg)), a 20 x 10 notch in the top edge
    b = math.tan(math.pi / 8)
    r = 6.0
    outline = [
        (r, 0, 0), (120 - r, 0, b), (120, r, 0), (120, 80 - r, b), (120 - r, 80, 0),
        (70, 80, 0), (70, 70, 0), (50, 70, 0), (50, 80, 0),
        (r, 80, b), (0, 80 - r, 0), (0, r, b),
    ]
    msp.add_lwpolyline(outline, format="xyb", close=True, dxfattribs=cut)
    msp.add_circle((35, 35), 22, dxfattribs=cut)
    # obround slot 30 x 10, centre line y = 14, x 70..94
    msp.add_line((70, 9), (94, 9), dxfattribs=cut)
    msp.add_arc((94, 14), 5, -90, 90, dxfattribs=cut)
    msp.add_line((70, 19), (94, 19), dxfattribs=cut)  # the other way round than a chain would run
    msp.add_arc((70, 14), 5, 90, 270, dxfattribs=cut)
    msp.add_ellipse((95, 44), major_axis=(12, 4), ratio=0.45, dxfattribs=cut)
    msp.add_spline([(72, 58), (80, 62), (90, 63), (100, 60), (106, 62), (104, 68), (92, 70), (78, 68), (72, 58)],
                   dxfattribs=cut).closed = False
    blk = doc.blocks.new("MOUNT")
    blk.add_circle((0, 0), 4)
    blk.add_circle((8, 0), 2)
    msp.add_blockref("MOUNT", (10, 66), dxfattribs={**cut, "rotation": -30, "xscale": 0.8, "yscale": 0.8})
    msp.add_blockref("MOUNT", (108, 10), dxfattribs={**cut, "rotation": 150, "xscale": 0.8, "yscale": 0.8})
    notes = {"layer": "NOTES"}
    msp.add_line((0, -8), (120, -8), dxfattribs=notes)
    msp.add_text("LASER PLATE 120 x 80", height=3, dxfattribs=notes).set_placement((30, -14))
    return doc


def main() -> int:
    build().saveas(OUT)
    print(f"wrote {OUT} ({OUT.stat().st_size / 1024:.0f} kB)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
