"""Numeric options checked in the units the user typed them in, before any
work: one line naming the option, its unit and the value (a ValueError the
commands print as ``<command>: error: ...`` with exit code 2)."""

from __future__ import annotations

from cnc_axis_drive.params import KCC_MAX
from cnc_base.checks import number

MAX_DIAMETER_MM = 1e6  # 1 km: beyond any machine's travel, still far from float overflow

#: option -> (attribute, unit, lower bound, lower bound allowed)
RUN_OPTIONS = {
    "--diameter": ("diameter", "mm", 0.0, False),
    "--feed": ("feed", "mm/min", 0.0, False),
    "--ts": ("ts", "ms", 0.0, False),
    "--chord-tol": ("chord_tol", "um", 0.0, False),
    "--accel": ("accel", "mm/s^2", 0.0, False),
    "--settle": ("settle", "s", 0.0, True),
    "--kpy-ratio": ("kpy_ratio", "", 0.0, False),
    "--kcc": ("kcc", "", 0.0, True),
    "--timeout": ("timeout", "s", 0.0, False),
    "--window": ("window", "samples", 1.0, True),
}


def check_number(option: str, value, unit: str, lo: float, lo_ok: bool) -> None:
    """An option's value (None: not given) against its lower bound (:func:`cnc_base.checks.number`)."""
    if value is not None:
        number(option, value, unit=unit, lo=lo, lo_ok=lo_ok)


def check_run_options(args) -> None:
    """Every numeric run option present on ``args`` (cnc-batch, cnc-sim)."""
    for option, (attr, unit, lo, lo_ok) in RUN_OPTIONS.items():
        if hasattr(args, attr):
            check_number(option, getattr(args, attr), unit, lo, lo_ok)
    k = getattr(args, "kcc", None)
    if k is not None and k > KCC_MAX:
        raise ValueError(f"--kcc must be <= {KCC_MAX:g} (metres of command per metre of contour error), got {k:g}")
    d = getattr(args, "diameter", None)
    if d is not None and d > MAX_DIAMETER_MM:
        raise ValueError(
            f"--diameter must be <= {MAX_DIAMETER_MM:g} [mm] (larger than any machine's travel), got {d:g}"
        )
    if getattr(args, "ts", None) is not None and getattr(args, "ts_rule", "fixed") not in ("fixed", None):
        raise ValueError(
            f"--ts {args.ts:g} ms is used only with --ts-rule fixed (the {args.ts_rule} rule sets Ts "
            "itself); add --ts-rule fixed"
        )
