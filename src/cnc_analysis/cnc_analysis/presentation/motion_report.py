"""The report's motion section: cycle time, limit use per axis, corner
deviation per corner, energy per mm, and the diagnosis in plain words."""

from __future__ import annotations

import html

from cnc_base.units import UM
from cnc_interp.planner.modes import mode_of


def _e(s) -> str:
    return html.escape(str(s))


def _table(header, rows) -> str:
    h = "".join(f"<th>{_e(c)}</th>" for c in header)
    b = "".join("<tr>" + "".join(f"<td>{_e(c)}</td>" for c in r) + "</tr>" for r in rows)
    return f"<table><tr>{h}</tr>{b}</table>"


def _pct(v, lim):
    return "-" if lim is None or not lim else f"{100.0 * v / lim:.0f} %"


def motion_diagnosis(fig_data: dict, planner: dict | None) -> list[str]:
    """Plain-words findings: rounded corners, overburn, limits exceeded."""
    out = []
    p_um = None
    if planner:
        lim = planner.get("limits") or {}
        p = planner.get("path_tol_m")
        p_um = 1e6 * (lim.get("path_tol_m", 0.0) if p is None else p)
    worst = sorted(fig_data["corners"], key=lambda c: -c.actual_m)[:3]
    for c in worst:
        if c.actual_m < 5e-6:
            continue
        why = (
            f"lower P (--blend-tol, now {p_um:.0f} {UM}) for less planned rounding, "
            if planner and mode_of(planner["mode"]).corners == "blend" and c.planned_m > 2e-6
            else ""
        )
        out.append(
            f"corner at line {c.line_no} ({c.turn_deg:.0f} deg): the table passes {c.actual_m * 1e6:.0f} {UM} "
            f"from it (the plan {c.planned_m * 1e6:.0f} {UM}): {why}"
            f"lower F or amax, or raise Kp, for less servo lag at the corner"
        )
    e = fig_data["energy"]
    if e["worst_ratio"] is not None and e["worst_ratio"] > 1.5:
        out.append(
            f"laser energy per mm reaches {e['worst_ratio']:.1f} x its nominal S/F near line "
            f"{e['worst_line']} (the head slows with the beam on): M4 scales power with speed"
        )
    for ax, u in fig_data["limit_use"].items():
        if planner and u.get("amax_m_s2") and u["a_peak_m_s2"] > 1.05 * u["amax_m_s2"]:
            out.append(
                f"{ax.upper()} axis acceleration peaks at {_pct(u['a_peak_m_s2'], u['amax_m_s2'])} of amax "
                f"({u['a_peak_m_s2'] * 1e3:.0f} mm/s^2): "
                "velocity steps at corners (junction deviation) or a too short Ts"
            )
    return out


def motion_section(fig_data: dict, planner: dict | None) -> str:
    rows = []
    for ax, u in fig_data["limit_use"].items():
        rows.append(
            [
                ax.upper(),
                f"{u['v_peak_m_s'] * 1e3:.1f}",
                _pct(u["v_peak_m_s"], u.get("vmax_m_s")),
                f"{u['a_peak_m_s2'] * 1e3:.0f}",
                _pct(u["a_peak_m_s2"], u.get("amax_m_s2")),
                f"{u['j_peak_m_s3'] * 1e3:.3g}",
                _pct(u["j_peak_m_s3"], u.get("jmax_m_s3")),
            ]
        )
    parts = [
        "<h2>Motion</h2>",
        f"<p>planner <b>{_e(planner['mode'] if planner else 'none')}</b> "
        f"({_e(mode_of(planner['mode'] if planner else 'none').help)}); "
        f"cycle time <b>{fig_data['cycle_s']:.3f} s</b> (program samples, dwells included)</p>",
        _table(
            ["axis", "peak |v| [mm/s]", "of vmax", "peak |a| [mm/s^2]", "of amax", "peak |j| [mm/s^3]", "of jmax"], rows
        ),
    ]
    cs = fig_data["corners"]
    if cs:
        parts += [
            "<p>Corners (between cutting blocks turning by 5 degrees or more): closest approach to the "
            "programmed corner of the setpoints (planned) and of the table (actual).</p>",
            _table(
                ["line", "turn [deg]", f"planned [{UM}]", f"actual [{UM}]", "planned feed there [mm/min]"],
                [
                    [
                        c.line_no,
                        f"{c.turn_deg:.0f}",
                        f"{c.planned_m * 1e6:.1f}",
                        f"{c.actual_m * 1e6:.1f}",
                        f"{c.planned_speed_m_s * 6e4:.0f}",
                    ]
                    for c in cs[:100]
                ],
            ),
        ]
    e = fig_data["energy"]
    if e["worst_ratio"] is not None:
        parts.append(
            f"<p>laser energy per mm ({_e(e['source'])}): worst <b>{e['worst_ratio']:.2f} x</b> the nominal "
            f"S/F, near line {e['worst_line']}</p>"
        )
    return "\n".join(parts)
