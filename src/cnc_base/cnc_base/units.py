"""SI node parameters and the CNC's shop units.

Node parameters are in SI units (REP 103: ``feed_m_s``, ``kerf_m``); the
program spec and the command lines keep the units CNC users think in (mm,
mm/min). :func:`shop_units` converts one way, so that a value typed in
either comes out as the same double.
"""

from __future__ import annotations

import math

M_S_TO_MM_MIN = 60_000.0
M_TO_MM = 1e3


def shop_units(si_value: float, factor: float) -> float:
    """An SI parameter in the program spec's shop units (``factor`` 60000 for
    m/s to mm/min, 1000 for m to mm), to 12 significant digits: a feed the
    user thinks of as 2000 mm/min and gives as 2000/60000 m/s comes back as
    the very double ``--feed 2000`` gives the batch simulation, so a node
    started by hand runs the program cnc-batch runs, bit for bit (cnc-sim
    hands the interpolator its run spec file instead)."""
    return float(f"{float(si_value) * factor:.12g}")


UM = "\u00b5m"  # how lengths are shown to users: micrometres, with the micro sign


def fmt_um(v_m, nd: int = 3) -> str:
    """Metres as micrometres with ``nd`` decimals ('-' for None / NaN)."""
    if v_m is None or (isinstance(v_m, float) and not math.isfinite(v_m)):
        return "-"
    return f"{v_m * 1e6:.{nd}f}"
