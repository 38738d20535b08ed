"""How lengths are shown: micrometres, with the micro sign."""

from __future__ import annotations

import math

UM = "\u00b5m"


def fmt_um(v_m, nd: int = 3) -> str:
    """Metres as micrometres with ``nd`` decimals ('-' for None / NaN)."""
    if v_m is None or (isinstance(v_m, float) and not math.isfinite(v_m)):
        return "-"
    return f"{v_m * 1e6:.{nd}f}"
