"""Checks of numbers handed in by users or by files: the one validator of a
finite, positive quantity, whose error names the value, its unit and where
it came from (``machine limits: vmax_m_s [m/s] must be ...``)."""

from __future__ import annotations

import math


def positive_number(name: str, v, *, unit: str = "", where: str = "") -> float:
    """``v`` as a float, finite and ``> 0``; otherwise a ValueError that names
    ``name`` (with ``[unit]``, after ``where:`` when given) and the value.
    Numbers as text (``"1e-3"``, as YAML reads some) are taken; booleans are
    not numbers here."""
    u = f" [{unit}]" if unit else ""
    at = f"{where}: " if where else ""
    try:
        if isinstance(v, bool):
            raise TypeError
        x = float(v)
    except (TypeError, ValueError):
        raise ValueError(f"{at}{name}{u} must be a number, got {v!r}") from None
    if not math.isfinite(x) or x <= 0:
        raise ValueError(f"{at}{name}{u} must be a finite number > 0, got {v!r}")
    return x
