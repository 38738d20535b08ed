"""The motion figures drawn: feed along the path (programmed, planned,
achieved) and laser energy per mm against its nominal (overburn)."""

from __future__ import annotations

import numpy as np

from cnc_analysis.presentation.plots import DPI, FORMATS, PlotData, line_data, new_figure, plain_text, save_figure


def feed_plot(result, fig_data: dict, out_dir, *, stem="feed", formats=FORMATS, dpi: int = DPI) -> PlotData:
    """Programmed, planned and achieved feed [mm/min] against path position [mm]."""
    f = fig_data["feed"]
    x = f["path_s_m"] * 1e3
    fig = new_figure(8.0, 3.2)
    ax = fig.add_subplot(1, 1, 1)
    (lp,) = ax.plot(x, f["programmed_m_s"] * 6e4, lw=1.0, color="0.5", ls="--", label="programmed F")
    (ln,) = ax.plot(x, f["planned_m_s"] * 6e4, lw=1.0, color="C0", label="planned")
    (la,) = ax.plot(x, f["achieved_m_s"] * 6e4, lw=0.8, color="C3", alpha=0.8, label="achieved (table)")
    ax.set_xlabel("programmed path position [mm]")
    ax.set_ylabel("feed [mm/min]")
    title = plain_text(f"{result.program.name} on {result.machine.name}: feed, cycle {fig_data['cycle_s']:.3f} s")
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=7, loc="lower right")
    ax.grid(alpha=0.3)
    paths = save_figure(fig, out_dir, stem, formats, dpi)
    return PlotData(
        stem,
        title,
        paths,
        {"programmed": line_data(lp), "planned": line_data(ln), "achieved": line_data(la)},
        {"units": "mm, mm/min"},
    )


def energy_plot(result, fig_data: dict, out_dir, *, stem="energy", formats=FORMATS, dpi: int = DPI) -> PlotData:
    """Laser energy per mm over its nominal S/F, against path position [mm]."""
    e = fig_data["energy"]
    fig = new_figure(8.0, 3.0)
    ax = fig.add_subplot(1, 1, 1)
    x = e["bin_centres_m"] * 1e3
    (ln,) = ax.plot(x, e["ratio_to_nominal"], lw=0.9, color="C1", drawstyle="steps-mid")
    ax.axhline(1.0, color="0.5", lw=0.8, ls="--")
    ax.set_xlabel("programmed path position [mm]")
    ax.set_ylabel("energy per mm / nominal S/F")
    w = e["worst_ratio"]
    title = plain_text(
        f"{result.program.name}: laser energy per mm" + (f", worst {w:.2f}x at line {e['worst_line']}" if w else "")
    )
    ax.set_title(title, fontsize=9)
    ax.grid(alpha=0.3)
    if np.isfinite(e["ratio_to_nominal"]).any():
        ax.set_ylim(0, max(2.0, float(np.nanmax(e["ratio_to_nominal"])) * 1.05))
    paths = save_figure(fig, out_dir, stem, formats, dpi)
    return PlotData(stem, title, paths, {"ratio": line_data(ln)}, {"source": e["source"]})
