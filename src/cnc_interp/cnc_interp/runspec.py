"""A run description (``run_info``) and the one function that turns it into
an :class:`Interpolator`.

The interpolator node publishes its run_info on ``/cnc/run_info``; the
analysis node, the offline analysis and the replay rebuild the very same
interpolator from it, so every sample k means the same point everywhere.
The run_info is plain JSON: a G-code program travels as its text.
"""

from __future__ import annotations

import warnings
from pathlib import Path

from cnc_interp.ros.contract import DEFAULT_WINDOW
from cnc_interp.geometry import Program, circle_program
from cnc_interp.interpolators import Interpolator, sampling_period_ns

RUN_INFO_VERSION = 1


def circle_spec(diameter_mm: float = 44.0, feed_mm_min: float = 2000.0, ccw: bool = True) -> dict:
    return {"kind": "circle", "diameter_mm": float(diameter_mm), "feed_mm_min": float(feed_mm_min), "ccw": bool(ccw)}


def gcode_spec(path: str | Path, default_feed_mm_min: float | None = None) -> dict:
    """A G-code program spec; the file is read now and travels as text."""
    from cnc_interp.gcode import read_text

    return {"kind": "gcode", "path": str(path), "text": read_text(path), "default_feed_mm_min": default_feed_mm_min}


def build_program(spec: dict) -> Program:
    kind = spec.get("kind")
    if kind == "circle":
        return circle_program(spec["diameter_mm"], spec["feed_mm_min"], ccw=spec["ccw"])
    if kind == "gcode":
        from cnc_interp.gcode import parse_program

        path = spec.get("path", "<program>")
        # as cnc_interp.gcode.read_program names it: the file name, the path as source
        return parse_program(spec["text"], name=Path(path).name, source=path,
                             default_feed_mm_min=spec.get("default_feed_mm_min"))
    raise ValueError(f"unknown program kind {kind!r} (expected 'circle' or 'gcode')")


def blu_of(kg_m_per_rad: float, ke_pulses_per_rad: float, quadrature: int) -> float:
    """BLU [m] of an axis: one encoder count at the table, Kg / (Ke q)."""
    return kg_m_per_rad / (ke_pulses_per_rad * quadrature)


def make_run_info(
    program_spec: dict,
    *,
    blu_m: tuple[float, float],
    ts_rule: str = "paper",
    ts_s: float | None = None,
    chord_tol_m: float = 1e-6,
    scheme: str = "exact",
    quantize_setpoints: bool = True,
    accel_m_s2: float | None = None,
    settle_s: float = 0.1,
    mode: str = "lockstep",
    window: int = DEFAULT_WINDOW,
) -> tuple[dict, Interpolator]:
    """Resolve a program and options into a run_info dict and its interpolator."""
    program = build_program(program_spec)
    interp = interpolator_for(
        program, blu_m=blu_m, ts_rule=ts_rule, ts_s=ts_s, chord_tol_m=chord_tol_m, scheme=scheme,
        quantize_setpoints=quantize_setpoints, accel_m_s2=accel_m_s2, settle_s=settle_s,
    )
    info = {
        "version": RUN_INFO_VERSION,
        "program": program_spec,
        "program_name": program.name,
        "ts_rule": ts_rule,
        "ts_ns": interp.ts_ns,
        "scheme": scheme,
        "blu_m": [float(blu_m[0]), float(blu_m[1])] if quantize_setpoints else None,
        "accel_m_s2": accel_m_s2,
        "settle_s": float(settle_s),
        "mode": mode,
        "window": int(window),
        "n_samples": interp.n_samples,
        "n_program_samples": interp.n_program_samples,
    }
    return info, interp


def interpolator_for(
    program: Program,
    *,
    blu_m: tuple[float, float],
    ts_rule: str = "paper",
    ts_s: float | None = None,
    chord_tol_m: float = 1e-6,
    scheme: str = "exact",
    quantize_setpoints: bool = True,
    accel_m_s2: float | None = None,
    settle_s: float = 0.1,
) -> Interpolator:
    """The interpolator of ``program`` for axes of BLU ``blu_m`` (x, y): the
    one rule the graph and the batch simulation share (the paper's Ts rule
    takes the finer BLU of the two axes)."""
    bx, by = float(blu_m[0]), float(blu_m[1])
    ts_ns = sampling_period_ns(ts_rule, program, blu_m=min(bx, by), chord_tol_m=chord_tol_m, ts_s=ts_s)
    return Interpolator(
        program, ts_ns, scheme, blu_m=(bx, by) if quantize_setpoints else None,
        accel_m_s2=accel_m_s2, settle_s=settle_s,
    )


def interpolator_from_run_info(info: dict) -> Interpolator:
    """The run's interpolator, rebuilt (the program's G-code warnings were
    given when the run was made, so they are not repeated here)."""
    if info.get("version") != RUN_INFO_VERSION:
        raise ValueError(f"run_info version {info.get('version')!r} is not {RUN_INFO_VERSION}")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        program = build_program(info["program"])
    blu = info.get("blu_m")
    interp = Interpolator(
        program, int(info["ts_ns"]), info["scheme"], blu_m=None if blu is None else tuple(blu),
        accel_m_s2=info.get("accel_m_s2"), settle_s=float(info.get("settle_s", 0.1)),
    )
    n = info.get("n_samples")
    if n is not None and n != interp.n_samples:
        raise ValueError(f"run_info says {n} samples but the program gives {interp.n_samples}")
    return interp
