"""Machine limits for motion planning, and what they allow along a path.

Per axis ``i`` (x, y): ``vmax_i`` [m/s], ``amax_i`` [m/s^2] and optionally
``jmax_i`` [m/s^3]; the rapid (G0) rate [m/s]; the default path tolerance
``P`` (G64 P) and the default collinear-merge tolerance ``Q`` (G64 Q) [m].

Along a straight move of unit direction ``t`` the axis velocities are
``v t_i`` and the axis accelerations ``a t_i``, so the path may use::

    v <= min_i vmax_i / |t_i|          a <= min_i amax_i / |t_i|

(the box of the axis limits, as LinuxCNC and grbl read it). On a curve the
direction turns, so the planner uses the isotropic bounds ``min_i vmax_i``,
``min_i amax_i`` (a vector of that length never exceeds any axis' limit).

Read from the ``limits:`` section of a machine preset (ROS parameter file)::

    limits:
      x: {vmax_m_s: 0.1667, amax_m_s2: 2.0, jmax_m_s3: 0.0}
      y: {vmax_m_s: 0.1667, amax_m_s2: 2.0, jmax_m_s3: 0.0}
      rapid_m_s: 0.1667
      path_tol_m: 5.0e-5
      naive_tol_m: 0.0

``jmax_m_s3: 0`` means no jerk limit (ROS parameter files have no null).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from cnc_base.checks import positive_number

#: the entries of a preset's ``limits:`` section: per axis, and for the machine
AXIS_LIMIT_KEYS = ("vmax_m_s", "amax_m_s2", "jmax_m_s3")
MACHINE_LIMIT_KEYS = ("rapid_m_s", "path_tol_m", "naive_tol_m")


def limit_parameter_names(section: str = "limits") -> tuple[str, ...]:
    """The ROS parameter names of a preset's ``limits:`` section as a node
    sees them from a parameter file (``limits.x.vmax_m_s``, ...)."""
    return tuple(f"{section}.{a}.{k}" for a in ("x", "y") for k in AXIS_LIMIT_KEYS) + tuple(
        f"{section}.{k}" for k in MACHINE_LIMIT_KEYS
    )


def _pair(name: str, v, where: str) -> tuple[float, float]:
    b = np.broadcast_to(np.asarray(v, dtype=float), (2,))
    return (positive_number(name, b[0], where=where), positive_number(name, b[1], where=where))


@dataclass(frozen=True)
class MachineLimits:
    """Per-axis kinematic limits (x, y) [SI units] and planning defaults."""

    vmax_m_s: tuple[float, float]
    amax_m_s2: tuple[float, float]
    jmax_m_s3: tuple[float, float] | None = None
    rapid_m_s: float | None = None  # None: min(vmax)
    path_tol_m: float = 5e-5  # G64 P default
    naive_tol_m: float = 0.0  # G64 Q default (0: no merging)

    def __post_init__(self):
        w = "machine limits"
        object.__setattr__(self, "vmax_m_s", _pair("vmax_m_s", self.vmax_m_s, w))
        object.__setattr__(self, "amax_m_s2", _pair("amax_m_s2", self.amax_m_s2, w))
        if self.jmax_m_s3 is not None:
            object.__setattr__(self, "jmax_m_s3", _pair("jmax_m_s3", self.jmax_m_s3, w))
        r = min(self.vmax_m_s) if self.rapid_m_s is None else positive_number("rapid_m_s", self.rapid_m_s, where=w)
        object.__setattr__(self, "rapid_m_s", r)
        for name in ("path_tol_m", "naive_tol_m"):
            v = float(getattr(self, name))
            if not math.isfinite(v) or v < 0:
                raise ValueError(f"{w}: {name} must be >= 0 [m], got {v!r}")
            object.__setattr__(self, name, v)

    # -- derived bounds --------------------------------------------------
    @property
    def v_iso_m_s(self) -> float:
        return min(self.vmax_m_s)

    @property
    def a_iso_m_s2(self) -> float:
        return min(self.amax_m_s2)

    @property
    def j_iso_m_s3(self) -> float | None:
        return None if self.jmax_m_s3 is None else min(self.jmax_m_s3)

    @staticmethod
    def _along(limit: tuple[float, float], t: np.ndarray) -> np.ndarray:
        """``min_i limit_i / |t_i|`` for unit directions ``t`` (N, 2)."""
        t = np.abs(np.asarray(t, dtype=float))
        with np.errstate(divide="ignore"):
            return np.minimum(
                np.where(t[..., 0] > 0, limit[0] / t[..., 0], np.inf),
                np.where(t[..., 1] > 0, limit[1] / t[..., 1], np.inf),
            )

    def v_along(self, t) -> np.ndarray:
        return self._along(self.vmax_m_s, t)

    def a_along(self, t) -> np.ndarray:
        return self._along(self.amax_m_s2, t)

    def j_along(self, t) -> np.ndarray | None:
        return None if self.jmax_m_s3 is None else self._along(self.jmax_m_s3, t)

    # -- I/O ---------------------------------------------------------------
    def replace(self, **changes) -> MachineLimits:

        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict:
        return {
            "vmax_m_s": list(self.vmax_m_s),
            "amax_m_s2": list(self.amax_m_s2),
            "jmax_m_s3": None if self.jmax_m_s3 is None else list(self.jmax_m_s3),
            "rapid_m_s": self.rapid_m_s,
            "path_tol_m": self.path_tol_m,
            "naive_tol_m": self.naive_tol_m,
        }

    @classmethod
    def from_dict(cls, d: dict) -> MachineLimits:
        j = d.get("jmax_m_s3")
        return cls(
            tuple(d["vmax_m_s"]),
            tuple(d["amax_m_s2"]),
            None if j is None else tuple(j),
            d.get("rapid_m_s"),
            float(d.get("path_tol_m", 5e-5)),
            float(d.get("naive_tol_m", 0.0)),
        )

    @classmethod
    def from_mapping(cls, m: dict, where: str = "limits") -> MachineLimits:
        """From a preset's ``limits:`` section (see the module docstring)."""
        if not isinstance(m, dict):
            raise ValueError(f"{where}: the limits: section must be a mapping")
        known = {"x", "y", *MACHINE_LIMIT_KEYS}
        extra = sorted(set(m) - known)
        if extra:
            raise ValueError(f"{where}: unknown entries {', '.join(extra)} (expected {', '.join(sorted(known))})")
        ax = {}
        for a in ("x", "y"):
            s = m.get(a)
            if not isinstance(s, dict):
                raise ValueError(f"{where}: needs an '{a}:' section with vmax_m_s and amax_m_s2")
            bad = sorted(set(s) - set(AXIS_LIMIT_KEYS))
            if bad:
                raise ValueError(f"{where} ({a}): unknown entries {', '.join(bad)}")
            for k in ("vmax_m_s", "amax_m_s2"):
                if k not in s:
                    raise ValueError(f"{where} ({a}): {k} is missing")
            ax[a] = s
        jx, jy = (float(ax[a].get("jmax_m_s3", 0.0) or 0.0) for a in ("x", "y"))
        if (jx > 0) != (jy > 0):
            raise ValueError(f"{where}: jmax_m_s3 must be set (> 0) on both axes or on neither")
        try:
            return cls(
                (ax["x"]["vmax_m_s"], ax["y"]["vmax_m_s"]),
                (ax["x"]["amax_m_s2"], ax["y"]["amax_m_s2"]),
                (jx, jy) if jx > 0 else None,
                m.get("rapid_m_s"),
                float(m.get("path_tol_m", 5e-5)),
                float(m.get("naive_tol_m", 0.0)),
            )
        except ValueError as exc:
            raise ValueError(f"{where}: {exc}".replace("machine limits: ", "")) from None
