"""What a run asks of the planner: the mode, the limits, the tolerances."""

from __future__ import annotations

import math
from dataclasses import dataclass

from cnc_interp.planner.limits import MachineLimits
from cnc_interp.planner.modes import PlannerMode, mode_of


@dataclass(frozen=True)
class PlannerConfig:
    """The planner stage of a run.

    mode : one of :data:`MODES`; ``none`` is the paper's constant feed (no
        planner at all).
    limits : the machine's :class:`MachineLimits`.
    path_tol_m : G64 P [m] for blocks that carry none (None: the preset's);
        in ``junction-deviation`` mode grbl's junction deviation delta.
    naive_tol_m : G64 Q [m], collinear merging (None: the preset's).
    lookahead_blocks : plan over a window of this many blocks ahead, as a
        controller with a finite queue does; 0 = the whole program.
    """

    mode: str
    limits: MachineLimits | None = None
    path_tol_m: float | None = None
    naive_tol_m: float | None = None
    lookahead_blocks: int = 0

    def __post_init__(self):
        spec = mode_of(self.mode)
        if spec.plans and self.limits is None:
            raise ValueError(f"planner {self.mode!r} needs machine limits (a limits: section in the machine preset)")
        for name in ("path_tol_m", "naive_tol_m"):
            v = getattr(self, name)
            if v is not None and (not math.isfinite(v) or v < 0):
                raise ValueError(f"{name} must be >= 0 [m], got {v!r}")
        if int(self.lookahead_blocks) != self.lookahead_blocks or self.lookahead_blocks < 0:
            raise ValueError(
                f"look-ahead must be a whole number of blocks >= 0 (0 = whole program), got {self.lookahead_blocks!r}"
            )
        object.__setattr__(self, "lookahead_blocks", int(self.lookahead_blocks))
        if spec.plans and spec.jerk == "refused" and self.limits.jmax_m_s3 is not None:
            raise ValueError(
                f"planner {self.mode} has no jerk limit (grbl's model turns the velocity at each "
                "junction within one sample): drop --jmax (or the preset's jmax_m_s3), or use "
                "--planner blend or exact-stop"
            )

    @property
    def spec(self) -> PlannerMode:
        """The registered mode (:mod:`cnc_interp.planner.modes`)."""
        return mode_of(self.mode)

    @property
    def active(self) -> bool:
        return self.spec.plans

    @property
    def p_m(self) -> float:
        if self.path_tol_m is not None:
            return float(self.path_tol_m)
        assert self.limits is not None, "an active planner has limits (checked at construction)"
        return self.limits.path_tol_m

    @property
    def q_m(self) -> float:
        if self.naive_tol_m is not None:
            return float(self.naive_tol_m)
        assert self.limits is not None, "an active planner has limits (checked at construction)"
        return self.limits.naive_tol_m

    def to_dict(self) -> dict:
        return {
            "mode": self.mode,
            "limits": None if self.limits is None else self.limits.to_dict(),
            "path_tol_m": self.path_tol_m,
            "naive_tol_m": self.naive_tol_m,
            "lookahead_blocks": self.lookahead_blocks,
        }

    @classmethod
    def from_dict(cls, d: dict | None) -> PlannerConfig | None:
        if not d:
            return None
        lim = d.get("limits")
        return cls(
            d["mode"],
            None if lim is None else MachineLimits.from_dict(lim),
            d.get("path_tol_m"),
            d.get("naive_tol_m"),
            int(d.get("lookahead_blocks", 0)),
        )
