"""Checks of numbers handed in by users or by files: the one validator of a
quantity, whose error names the value, its unit and where it came from
(``machine limits: vmax_m_s must be > 0 [m/s], got -1``).

Every option checker (``cnc_analysis.cli.option_checks``), file reader
(presets, planner limits) and model constructor (a segment's feed) calls
:func:`number` or :func:`positive_number`.
"""

from __future__ import annotations

import math


def number(
    name: str,
    v,
    *,
    unit: str = "",
    where: str = "",
    lo: float | None = None,
    lo_ok: bool = False,
    hi: float | None = None,
    hi_ok: bool = True,
) -> float:
    """``v`` as a float, finite and within the bounds; otherwise a ValueError
    that names ``name`` (after ``where:`` when given), the bound, ``[unit]``
    and the value.

    Parameters
    ----------
    name : str
        What the user calls the value: an option (``--feed``) or a key (``vmax_m_s``).
    v : float, int or str
        The value; numbers as text (``"1e-3"``, as YAML reads some) are taken,
        booleans are not numbers here.
    unit : str
        The unit the value is given in, as the user typed it (``mm/min``).
    where : str
        The file or section it came from, put in front of the message.
    lo, hi : float, optional
        The bounds; ``lo_ok`` / ``hi_ok`` say whether the bound itself is allowed.
    """
    u = f" [{unit}]" if unit else ""
    at = f"{where}: " if where else ""
    try:
        if isinstance(v, bool):
            raise TypeError
        x = float(v)
    except (TypeError, ValueError):
        raise ValueError(f"{at}{name} must be a number{u}, got {v!r}") from None
    if not math.isfinite(x):
        raise ValueError(f"{at}{name} must be a finite number{u}, got {v!r}")
    if lo is not None and (x < lo or (x == lo and not lo_ok)):
        raise ValueError(f"{at}{name} must be {'>=' if lo_ok else '>'} {lo:g}{u}, got {x:g}")
    if hi is not None and (x > hi or (x == hi and not hi_ok)):
        raise ValueError(f"{at}{name} must be {'<=' if hi_ok else '<'} {hi:g}{u}, got {x:g}")
    return x


def positive_number(name: str, v, *, unit: str = "", where: str = "") -> float:
    """``v`` as a float, finite and ``> 0`` (:func:`number` with ``lo=0``)."""
    return number(name, v, unit=unit, where=where, lo=0.0)
