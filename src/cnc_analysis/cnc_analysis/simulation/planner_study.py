"""The planner's trade-off on a part: sweep amax, jmax, P and F, and see
cycle time against worst contour error against worst overburn.

Each configuration is one batch run of the part (the program's cutting moves
at F when F is swept; rapids unchanged) under ``--planner MODE`` with the
swept limits; its figures: cycle time [s] (program samples), the largest
contour error of the table while cutting [m], the farthest the table passes
from a programmed corner [m], and the worst laser energy per mm against its
nominal S/F (:mod:`cnc_analysis.metrics.motion`). A configuration is on the
Pareto front when no other is at least as good in all three of cycle time,
contour error and overburn and better in one.
"""

from __future__ import annotations

import dataclasses
import itertools

import numpy as np

from cnc_analysis.metrics.contour import run_contour_error
from cnc_analysis.metrics.motion import motion_figures
from cnc_analysis.model.machine import Machine
from cnc_analysis.simulation.batch import simulate_interpolated
from cnc_interp.planner import PlannerConfig
from cnc_interp.program.geometry import Program
from cnc_interp.runspec import InterpOptions

# name: (unit, description)
PLANNER_SWEEP = {
    "amax": ("mm/s^2", "acceleration limit of both axes"),
    "jmax": ("mm/s^3", "jerk limit of both axes (exact-stop S-curves, blend's jerk filter; 0 = none)"),
    "blend_tol": ("mm", "G64 P (blend) or junction deviation"),
    "feed": ("mm/min", "F of every cutting move"),
}
OBJECTIVES = ("cycle_s", "max_contour_error_m", "worst_overburn")


def with_feed(program: Program, feed_m_s: float) -> Program:
    segs = tuple(
        s if getattr(s, "rapid", False) else dataclasses.replace(s, feed_m_s=feed_m_s) for s in program.segments
    )
    return dataclasses.replace(program, segments=segs)


def pareto(rows: list[dict], keys=OBJECTIVES) -> list[bool]:
    """True for the rows no other row dominates (all ``keys`` <=, one <)."""
    v = np.array([[r[k] for k in keys] for r in rows], dtype=float)
    out = []
    for i in range(len(rows)):
        dom = np.all(v <= v[i], axis=1) & np.any(v < v[i], axis=1)
        out.append(not bool(dom.any()))
    return out


def run_planner_study(
    machine: Machine,
    program: Program,
    mode: str,
    sweeps: dict,
    *,
    ts_s: float = 1e-3,
    settle_s: float = 0.1,
    progress=None,
) -> list[dict]:
    """One row per combination of the ``sweeps`` ({name: [values]} in the
    units of :data:`PLANNER_SWEEP`)."""
    for name in sweeps:
        if name not in PLANNER_SWEEP:
            raise ValueError(f"unknown planner sweep {name!r}; choose from {', '.join(PLANNER_SWEEP)}")
    if machine.limits is None:
        raise ValueError(f"machine {machine.name!r} has no limits: section (needed by the planner)")
    names = list(sweeps)
    rows = []
    for combo in itertools.product(*(sweeps[n] for n in names)):
        vals = dict(zip(names, combo))
        lim = machine.limits
        if "amax" in vals:
            if not vals["amax"] > 0:
                raise ValueError(f"amax must be > 0 [mm/s^2], got {vals['amax']}")
            lim = lim.replace(amax_m_s2=(vals["amax"] * 1e-3,) * 2)
        if "jmax" in vals:
            if not vals["jmax"] >= 0:
                raise ValueError(f"jmax must be >= 0 [mm/s^3], got {vals['jmax']}")
            lim = lim.replace(jmax_m_s3=(vals["jmax"] * 1e-3,) * 2 if vals["jmax"] > 0 else None)
        if "blend_tol" in vals and not vals["blend_tol"] >= 0:
            raise ValueError(f"blend_tol must be >= 0 [mm], got {vals['blend_tol']}")
        cfg = PlannerConfig(mode, lim, vals["blend_tol"] * 1e-3 if "blend_tol" in vals else None)
        prog = program
        if "feed" in vals:
            if not vals["feed"] > 0:
                raise ValueError(f"feed must be > 0 [mm/min], got {vals['feed']}")
            prog = with_feed(program, vals["feed"] / 6e4)
        it = InterpOptions(ts_rule="fixed", ts_s=ts_s, settle_s=settle_s, planner=cfg).interpolator(prog, machine.blu_m)
        res = simulate_interpolated(it, machine)
        mf = motion_figures(res)
        ce = run_contour_error(res)[: res.n_program_samples]
        corners = mf["corners"]
        rows.append(
            {
                **vals,
                "cycle_s": mf["cycle_s"],
                "max_contour_error_m": float(np.nanmax(np.abs(ce))) if np.isfinite(ce).any() else 0.0,
                "worst_corner_m": max((c.actual_m for c in corners), default=0.0),
                "worst_overburn": mf["energy"]["worst_ratio"] or 0.0,
            }
        )
        if progress:
            progress(1)
    for r, p in zip(rows, pareto(rows)):
        r["pareto"] = p
    return rows


def plot_pareto(rows: list[dict], names: list[str]):
    """Cycle time against the largest contour error; colour: worst overburn;
    the Pareto front ringed."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg  # lazy: matplotlib loads only when this is used
    from matplotlib.figure import Figure  # lazy: matplotlib loads only when this is used

    fig = Figure(figsize=(6.4, 4.2), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    t = np.array([r["cycle_s"] for r in rows])
    e = np.array([r["max_contour_error_m"] for r in rows]) * 1e6
    o = np.array([r["worst_overburn"] for r in rows])
    sc = ax.scatter(t, e, c=o, cmap="viridis", s=30)
    fr = np.array([r["pareto"] for r in rows])
    ax.scatter(t[fr], e[fr], facecolors="none", edgecolors="C3", s=90, label="Pareto front")
    for r, x, y in zip(rows, t, e):
        ax.annotate(",".join(f"{r[n]:g}" for n in names), (x, y), fontsize=6, xytext=(3, 3), textcoords="offset points")
    fig.colorbar(sc, ax=ax, label="worst energy per mm / nominal")
    ax.set_xlabel("cycle time [s]")
    ax.set_ylabel("largest contour error [\u00b5m]")
    ax.set_title("planner trade-off (labels: " + ", ".join(names) + ")", fontsize=9)
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    return fig
