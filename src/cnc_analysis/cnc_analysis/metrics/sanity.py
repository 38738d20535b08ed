"""Whether a run's figures mean anything physically, before they are called a result.

A run can complete and still say nothing about the machine: an axis that
faulted (following error over its limit: the drive stops), setpoints that
never move (a planner whose limits forbid motion, a path shorter than one
BLU), or a circle fitted to points that do not span a circle. Each check
returns the reason in one line, or None; the commands refuse to call such a
run ``ok``, a study never names it best, and the advisor never recommends
from it.
"""

from __future__ import annotations

import math

import numpy as np

#: a circle fit for advice needs points all round: at least this much of the circle, and this many points
MIN_COVERAGE_DEG = 270.0
MIN_POINTS = 16
#: the points' mean radius about the nominal centre may differ from the nominal radius by at most this fraction
MAX_RADIUS_MISMATCH = 0.1


def fault_problem(result) -> str | None:
    """The axes whose drive faulted (following error over ``ferror_limit_m``), with the sample."""
    bad = [
        f"{ax.upper()} at sample {result.axis(ax).fault_sample}"
        for ax in ("x", "y")
        if result.axis(ax).fault_sample is not None
    ]
    if not bad:
        return None
    return (
        f"the drive faulted (following error over its limit) on {', '.join(bad)}: the figures after it are "
        "not the machine's contouring"
    )


def motion_problem(result) -> str | None:
    """None if the setpoints travel the program's cutting path; otherwise why not.

    The commanded travel ``sum |Delta cmd|`` over the program's samples is
    compared with the program's length: below one BLU of travel, or below half
    the program's length, the run did not cut its program (a planner's limits
    that forbid motion, a path shorter than the machine's resolution)."""
    n = result.n_program_samples
    cmd = result.command_xy[:n]
    travel = float(np.sum(np.hypot(*np.diff(cmd, axis=0).T))) if len(cmd) > 1 else 0.0
    length = float(result.program.length)
    blu = min(result.machine.blu_m)
    if length <= blu:
        return (
            f"the program's path is {length * 1e3:.3g} mm long, not more than one BLU "
            f"({blu * 1e6:.3g} um): nothing can move"
        )
    if travel < 0.5 * length:
        return (
            f"the setpoints travel {travel * 1e3:.4g} mm of the program's {length * 1e3:.4g} mm: the run "
            "did not cut its program (check the planner's limits --amax, --jmax and the feed)"
        )
    return None


def coverage_deg(points, center) -> float:
    """How much of a circle about ``center`` the points span [deg]: 360 less the largest angular gap."""
    p = np.asarray(points, dtype=float)
    if len(p) < 2:
        return 0.0
    a = np.sort(np.arctan2(p[:, 1] - center[1], p[:, 0] - center[0]))
    gaps = np.diff(np.concatenate([a, [a[0] + 2 * math.pi]]))
    return float(360.0 - math.degrees(gaps.max()))


def circle_support_problem(points, center, radius_m: float) -> str | None:
    """None if the points support a circle fit about ``center`` of ``radius_m``;
    otherwise why not (too few points, too little of the circle, another radius)."""
    p = np.asarray(points, dtype=float)
    if len(p) < MIN_POINTS:
        return f"{len(p)} points; a circle test needs at least {MIN_POINTS} round the circle (--points)"
    cov = coverage_deg(p, center)
    if cov < MIN_COVERAGE_DEG:
        return (
            f"the points span {cov:.1f} degrees of the circle about its centre (--center); a circle test "
            f"needs at least {MIN_COVERAGE_DEG:g} (a fit to a short arc gives any radius)"
        )
    r = float(np.mean(np.hypot(p[:, 0] - center[0], p[:, 1] - center[1])))
    if abs(r - radius_m) > MAX_RADIUS_MISMATCH * radius_m:
        return (
            f"the points lie {r * 1e3:.4g} mm from the centre, not on the {2 * radius_m * 1e3:.4g} mm circle "
            "(--diameter, --center)"
        )
    return None
