"""Drawing of a tuning study: each figure against the first swept parameter."""

from __future__ import annotations

import math

from cnc_analysis.simulation.sweep import DEFAULT_PLOT_METRICS, METRICS, SWEEP_PARAMS, StudyResult


def plot_study(study: StudyResult, metrics=DEFAULT_PLOT_METRICS):
    """A matplotlib Figure (Agg): each metric against the first swept
    parameter, one line per value of the second; the best setting marked."""
    from matplotlib.figure import Figure  # noqa: PLC0415  (keeps matplotlib out of the sweep's import)

    n = len(metrics)
    cols = 2 if n > 1 else 1
    rws = math.ceil(n / cols)
    fig = Figure(figsize=(5.2 * cols, 3.6 * rws), layout="constrained")
    xname = study.names[0]
    groups = [None]
    if len(study.names) == 2:
        groups = sorted({r[study.names[1]] for r in study.rows})
    for k, m in enumerate(metrics):
        ax = fig.add_subplot(rws, cols, k + 1)
        label, scale = METRICS[m]
        for g in groups:
            rs = [r for r in study.rows if g is None or r[study.names[1]] == g]
            xs = [r[xname] for r in rs]
            ys = [r.get(m, math.nan) * scale if r["status"] != "unstable" else math.nan for r in rs]
            ax.plot(xs, ys, marker="o", ms=3, label=None if g is None else f"{study.names[1]} = {g:g}")
        if study.best is not None and math.isfinite(study.best.get(m, math.nan)):
            ax.plot([study.best[xname]], [study.best[m] * scale], "r*", ms=12, label="best")
        ax.set_xlabel(f"{xname} [{SWEEP_PARAMS[xname][0]}]")
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
        if k == 0:
            ax.legend(fontsize=7)
    fig.suptitle(f"{study.meta.get('machine', '')}: {study.best_text()}", fontsize=9)
    return fig
