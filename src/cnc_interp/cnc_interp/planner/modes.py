"""The planner modes: one registration each, read by every stage that
behaves differently per mode (the path's corners, the jerk limit, the
command-line help, the report).

To add a mode: one :class:`PlannerMode` in :data:`REGISTRY` (and, for a new
kind of corner, the module that computes it, called from
:func:`cnc_interp.planner.blend.build_pieces` where ``corners`` is read).
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class PlannerMode:
    """How one planner mode treats a program.

    name : what ``--planner`` takes.
    help : one line for the help text and the report.
    plans : False for ``none`` (the paper's constant feed: no plan at all).
    corners : ``"stop"`` (every junction stops), ``"blend"`` (a tangent arc
        within G64 P), ``"speed"`` (grbl's junction-deviation speed), or
        ``"free"`` (only G61 blocks and cut/rapid changes stop).
    merges_collinear : blocks within G64 Q of a line are merged first.
    jerk : what ``jmax`` does: ``"filter"`` (a moving average after
        interpolation, :mod:`.jerk_filter`), ``"scurve"`` (ruckig S-curves,
        :mod:`.scurve`), ``"refused"`` (the mode has no jerk limit).
    """

    name: str
    help: str
    plans: bool = True
    corners: str = "stop"
    merges_collinear: bool = False
    jerk: str = "refused"


REGISTRY: dict[str, PlannerMode] = {
    m.name: m
    for m in (
        PlannerMode("none", "the paper's constant feed: no acceleration limit (default)", plans=False, corners="free"),
        PlannerMode("exact-stop", "G61: every block starts and ends at rest", corners="stop", jerk="scurve"),
        PlannerMode(
            "blend",
            "G64 P Q: corners blended within P, collinear blocks within Q merged",
            corners="blend",
            merges_collinear=True,
            jerk="filter",
        ),
        PlannerMode("junction-deviation", "grbl: each corner's speed from the junction deviation", corners="speed"),
    )
}
MODES = tuple(REGISTRY)


def mode_of(name: str) -> PlannerMode:
    """The registered mode ``name``; ValueError naming the choices otherwise."""
    try:
        return REGISTRY[name]
    except KeyError:
        raise ValueError(f"unknown planner {name!r}; choose one of {', '.join(MODES)}") from None


def modes_help(names=MODES) -> str:
    """``name: help; ...`` for a command's ``--planner`` help."""
    return "; ".join(f"{n}: {REGISTRY[n].help}" for n in names)
