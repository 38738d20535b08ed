"""Motion planning between the program and the interpolator: machine limits,
exact stop (G61), corner blending (G64 P Q), grbl's junction deviation.

See :mod:`.plan` for the equations and docs/planner.md for the user's view.
"""

from cnc_interp.planner.config import PlannerConfig
from cnc_interp.planner.limits import MachineLimits
from cnc_interp.planner.modes import MODES
from cnc_interp.planner.plan import Plan, PlanSamples, plan

__all__ = ["MODES", "MachineLimits", "Plan", "PlanSamples", "PlannerConfig", "plan"]
