"""Motion planning between the program and the interpolator: machine limits,
exact stop (G61), corner blending (G64 P Q), grbl's junction deviation.

See :mod:`.plan` for the equations and docs/planner.md for the user's view.
"""

from .config import MODES, PlannerConfig
from .limits import MachineLimits
from .plan import Plan, PlanSamples, plan

__all__ = ["MODES", "MachineLimits", "Plan", "PlanSamples", "PlannerConfig", "plan"]
