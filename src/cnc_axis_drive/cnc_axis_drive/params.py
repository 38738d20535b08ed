"""Typed, validated parameters of one DC servo feed drive (paper section 3).

Every quantity carries its unit in its name. The position gain is held as
``kp_bit_per_m`` (DAC bits per metre of following error); it can be given as
the servo (position-loop) gain ``ks_per_s`` instead, see
:meth:`DriveParams.from_mapping` and docs/errata.md#e2: the paper's printed
Kp = 2730.7 bit/m would give K_s = 0.02 1/s, so presets use eq. (27).

Derived figures (users tune with them)::

    BLU     = Kg / (Ke q)                         [m]    (4 um, 1 um with x4)
    B_eq    = B + Kt (Kv + Ka Kth) / R            [N m s/rad]
    tau     = J / B_eq                            [s]    (3.0 ms)
    K_omega = Kt Ka / (R B_eq)                    [rad/s per V] (32.9)
    K_s     = Kp Kc K_omega Kg                    [1/s]
    e_ss    = F / K_s                             [m]    steady following error
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from cnc_base.checks import positive_number

# name: (unit, description, min, min_inclusive, max)
PARAM_SPECS: dict[str, tuple[str, str, float, bool, float]] = {
    "r_ohm": ("ohm", "motor armature resistance R", 0.0, False, math.inf),
    "j_kg_m2": ("kg m^2", "rotor and load inertia J, referred to the motor", 0.0, False, math.inf),
    "b_nm_s_per_rad": ("N m s/rad", "viscous friction B", 0.0, True, math.inf),
    "kt_nm_per_a": ("N m/A", "motor torque constant Kt", 0.0, False, math.inf),
    "kv_v_s_per_rad": ("V s/rad", "motor back-emf (velocity) constant Kv", 0.0, True, math.inf),
    "ka": ("V/V", "amplifier gain Ka", 0.0, False, math.inf),
    "kth_v_s_per_rad": ("V s/rad", "tachometer gain Kth", 0.0, True, math.inf),
    "kp_bit_per_m": ("bit/m", "position controller proportional gain Kp", 0.0, False, math.inf),
    "kd_bit_s_per_m": ("bit s/m", "position controller derivative gain Kd", 0.0, True, math.inf),
    "kff": (
        "1",
        "velocity feed-forward gain (FF1), 1 = full: the DAC word that holds the commanded velocity",
        0.0,
        True,
        2.0,
    ),
    "kaff": (
        "1",
        "acceleration feed-forward gain (FF2), 1 = full: tau times the commanded acceleration",
        0.0,
        True,
        2.0,
    ),
    "kc_v_per_bit": ("V/bit", "DAC gain Kc", 0.0, False, math.inf),
    "ke_pulses_per_rad": ("pulse/rad", "encoder gain Ke (lines per radian of the motor)", 0.0, False, math.inf),
    "kg_m_per_rad": ("m/rad", "lead screw gain Kg (pitch / 2 pi)", 0.0, False, math.inf),
    "umax_v": ("V", "DAC output saturation +-Umax", 0.0, False, math.inf),
    "l_h": ("H", "armature inductance L (0 = neglected, as in the paper)", 0.0, True, math.inf),
    "quadrature": ("1", "encoder edge multiplication (1, 2 or 4)", 1.0, True, 4.0),
    "dac_bits": ("bit", "DAC word length incl. sign (0 = ideal, unquantised DAC)", 0.0, True, 32.0),
    "quantize_encoder": ("bool", "quantise the encoder to whole counts (BLU)", 0.0, True, 1.0),
    "ferror_limit_m": (
        "m",
        "following-error alarm limit (0 = off); over it the drive disables its output",
        0.0,
        True,
        math.inf,
    ),
    "coulomb_nm": ("N m", "Coulomb (dry) friction torque on the motor shaft", 0.0, True, math.inf),
    "backlash_m": ("m", "backlash between motor (encoder) and table", 0.0, True, math.inf),
    "delay_samples": (
        "sample",
        "computation delay: 0 = DAC updated at the sample, 1 = one sample later",
        0.0,
        True,
        1.0,
    ),
}

INT_FIELDS = {"quadrature", "dac_bits", "delay_samples"}
#: the largest rate [1/s] of a drive's continuous model taken (an entry of its A or B matrix, or the servo
#: gain K_s): the paper's drive has 1.1e4 1/s; far beyond, the ZOH's matrix exponential overflows
MAX_MODEL_RATE = 1e12
BOOL_FIELDS = {"quantize_encoder"}


@dataclass(frozen=True)
class DriveParams:
    """Parameters of one axis. Defaults are the paper's drive (section 3)
    with Kp from eq. (27) (1 mm following error at F/Fmax = 0.2 of Umax)."""

    r_ohm: float = 0.18
    j_kg_m2: float = 0.26e-2
    b_nm_s_per_rad: float = 0.75e-4
    kt_nm_per_a: float = 0.6
    kv_v_s_per_rad: float = 0.2
    ka: float = 8.557
    kth_v_s_per_rad: float = 0.007
    kp_bit_per_m: float = 2.0 / 0.000144 / 1e-3  # eq. (27): 2 V per 1 mm following error
    kd_bit_s_per_m: float = 0.0
    kff: float = 0.0
    kaff: float = 0.0
    kc_v_per_bit: float = 0.000144
    ke_pulses_per_rad: float = 2500.0 / (2.0 * math.pi)
    kg_m_per_rad: float = 0.01 / (2.0 * math.pi)
    umax_v: float = 10.0
    l_h: float = 0.0
    quadrature: int = 1
    dac_bits: int = 18
    quantize_encoder: bool = True
    ferror_limit_m: float = 0.005
    coulomb_nm: float = 0.0
    backlash_m: float = 0.0
    delay_samples: int = 0

    def __post_init__(self):
        for f in dataclasses.fields(self):
            name = f.name
            unit, desc, lo, lo_incl, hi = PARAM_SPECS[name]
            v = getattr(self, name)
            if name in BOOL_FIELDS:
                if not isinstance(v, (bool, int)) or v not in (0, 1, True, False):
                    raise ValueError(f"{name} ({desc}) must be true or false, got {v!r}")
                object.__setattr__(self, name, bool(v))
                continue
            try:
                x = float(v)
            except (TypeError, ValueError):
                raise ValueError(f"{name} [{unit}] ({desc}) must be a number, got {v!r}") from None
            if math.isnan(x) or math.isinf(x):
                raise ValueError(f"{name} [{unit}] ({desc}) must be finite, got {v!r}")
            if (x < lo) or (x == lo and not lo_incl) or x > hi:
                lo_txt = f">= {lo:g}" if lo_incl else f"> {lo:g}"
                rng = lo_txt if hi == math.inf else f"{lo_txt} and <= {hi:g}"
                raise ValueError(f"{name} [{unit}] ({desc}) must be {rng}, got {v!r}")
            if name in INT_FIELDS:
                if x != int(x):
                    raise ValueError(f"{name} [{unit}] ({desc}) must be a whole number, got {v!r}")
                x = int(x)
            object.__setattr__(self, name, x)
        if self.quadrature not in (1, 2, 4):
            raise ValueError(f"quadrature [1] must be 1, 2 or 4, got {self.quadrature!r}")
        if self.dac_bits == 1:
            raise ValueError("dac_bits [bit] must be 0 (ideal) or >= 2 (sign + magnitude), got 1")
        self._check_model_rates()

    def _check_model_rates(self) -> None:
        """Refuse parameters whose drive model (:mod:`.linear_model`) has a rate
        beyond :data:`MAX_MODEL_RATE`: its matrix exponential overflows there
        (``ka: 1e308`` ended in numpy's "Array must not contain infs or NaNs").
        The message names the parameter furthest from the paper's value in the
        direction that raises the rate."""
        r, j, kt, ka = self.r_ohm, self.j_kg_m2, self.kt_nm_per_a, self.ka
        kv, kth, b, lh = self.kv_v_s_per_rad, self.kth_v_s_per_rad, self.b_nm_s_per_rad, self.l_h
        with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
            f = np.float64
            beq = f(b) + f(kt) * (f(kv) + f(ka) * f(kth)) / f(r)
            # (formula, rate [1/s], parameters that raise it, parameters that lower it)
            rates = [
                ("Kt Ka / (R J)", f(kt) * f(ka) / (f(r) * f(j)), ("kt_nm_per_a", "ka"), ("r_ohm", "j_kg_m2")),
                (
                    "B_eq / J = (B + Kt (Kv + Ka Kth) / R) / J",
                    beq / f(j),
                    ("b_nm_s_per_rad", "kt_nm_per_a", "kv_v_s_per_rad", "ka", "kth_v_s_per_rad"),
                    ("r_ohm", "j_kg_m2"),
                ),
                (
                    "K_s = Kp Kc K_omega Kg",
                    f(self.kp_bit_per_m) * f(self.kc_v_per_bit) * f(kt) * f(ka) / (f(r) * beq) * f(self.kg_m_per_rad),
                    ("kp_bit_per_m", "kc_v_per_bit", "kg_m_per_rad"),
                    (),
                ),
            ]
            if lh > 0:
                rates += [
                    ("R / L", f(r) / f(lh), ("r_ohm",), ("l_h",)),
                    (
                        "(Kv + Ka Kth) / L",
                        (f(kv) + f(ka) * f(kth)) / f(lh),
                        ("kv_v_s_per_rad", "ka", "kth_v_s_per_rad"),
                        ("l_h",),
                    ),
                    ("Ka / L", f(ka) / f(lh), ("ka",), ("l_h",)),
                    ("Kt / J", f(kt) / f(j), ("kt_nm_per_a",), ("j_kg_m2",)),
                ]
        paper: dict[str, Any] = {fl.name: fl.default for fl in dataclasses.fields(self)}

        def excess(name: str, raises: bool) -> float:
            """How far ``name`` is from the paper's value, in the direction that raises the rate."""
            v, ref = float(getattr(self, name)), float(paper[name]) or 1.0
            return (v / ref if raises else ref / v) if v > 0 else 0.0

        for formula, rate, up, down in rates:
            if np.isfinite(rate) and abs(rate) <= MAX_MODEL_RATE:
                continue
            name = max([(excess(n, True), n) for n in up] + [(excess(n, False), n) for n in down])[1]
            unit, desc = PARAM_SPECS[name][:2]
            raise ValueError(
                f"{name} = {getattr(self, name):g} [{unit}] ({desc}) makes the drive model overflow: "
                f"{formula} = {rate:.3g} 1/s, above {MAX_MODEL_RATE:g} 1/s (a time constant below 1 ps)"
            )

    # ------------------------------------------------------------- derived
    @property
    def dac_word_max(self) -> int:
        """Largest DAC word magnitude, ``2^(dac_bits - 1) - 1`` (0 for an ideal DAC)."""
        return 2 ** (self.dac_bits - 1) - 1 if self.dac_bits else 0

    @property
    def dac_limit_v(self) -> float:
        """Largest |DAC output| [V]: Umax, or the word's full scale ``Kc (2^(bits-1) - 1)``
        where that is lower (a 16-bit DAC whose full scale equals Umax, say)."""
        w = self.dac_word_max
        return min(self.umax_v, self.kc_v_per_bit * w) if w else self.umax_v

    @property
    def blu_m(self) -> float:
        """Basic length unit: one encoder count at the table [m]."""
        return self.kg_m_per_rad / (self.ke_pulses_per_rad * self.quadrature)

    @property
    def b_eq_nm_s_per_rad(self) -> float:
        """Equivalent damping of the velocity loop: B + Kt (Kv + Ka Kth) / R."""
        return (
            self.b_nm_s_per_rad + self.kt_nm_per_a * (self.kv_v_s_per_rad + self.ka * self.kth_v_s_per_rad) / self.r_ohm
        )

    @property
    def tau_s(self) -> float:
        """Velocity-loop time constant J / B_eq [s] (with L = 0)."""
        return self.j_kg_m2 / self.b_eq_nm_s_per_rad

    @property
    def k_omega(self) -> float:
        """Velocity-loop static gain Kt Ka / (R B_eq) [rad/s per V]."""
        return self.kt_nm_per_a * self.ka / (self.r_ohm * self.b_eq_nm_s_per_rad)

    @property
    def ks_per_s(self) -> float:
        """Servo (position-loop) gain K_s = Kp Kc K_omega Kg [1/s]."""
        return self.kp_bit_per_m * self.kc_v_per_bit * self.k_omega * self.kg_m_per_rad

    @property
    def bits_per_m_s(self) -> float:
        """DAC bits that hold 1 m/s at steady state: 1 / (Kc K_omega Kg)."""
        return 1.0 / (self.kc_v_per_bit * self.k_omega * self.kg_m_per_rad)

    @property
    def vmax_m_s(self) -> float:
        """Table speed at the DAC's Umax [m/s]."""
        return self.umax_v * self.k_omega * self.kg_m_per_rad

    def following_error_m(self, feed_m_s: float) -> float:
        """Steady following error F / K_s [m] at ``feed_m_s`` (no feed-forward)."""
        return (1.0 - self.kff) * feed_m_s / self.ks_per_s

    def kp_for_ks(self, ks_per_s: float) -> float:
        """The Kp [bit/m] that gives servo gain ``ks_per_s`` [1/s] on this drive."""
        return float(ks_per_s) / (self.kc_v_per_bit * self.k_omega * self.kg_m_per_rad)

    def with_ks(self, ks_per_s: float) -> DriveParams:
        """A copy with the position gain set by the servo gain K_s [1/s]."""
        positive_number("ks_per_s", ks_per_s, unit="1/s")
        return dataclasses.replace(self, kp_bit_per_m=self.kp_for_ks(ks_per_s))

    def replace(self, **changes) -> DriveParams:
        """A validated copy with ``changes`` (``ks_per_s`` allowed, as in
        :meth:`from_mapping`)."""
        d = self.to_dict()
        d.update(changes)
        if "ks_per_s" in changes:
            d.pop("kp_bit_per_m")
        return DriveParams.from_mapping(d)

    def derived(self) -> dict[str, float]:
        """The figures every run prints."""
        return {
            "blu_m": self.blu_m,
            "b_eq_nm_s_per_rad": self.b_eq_nm_s_per_rad,
            "tau_s": self.tau_s,
            "k_omega_rad_s_per_v": self.k_omega,
            "ks_per_s": self.ks_per_s,
            "vmax_m_s": self.vmax_m_s,
        }

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    @classmethod
    def from_mapping(cls, m: dict, where: str = "") -> DriveParams:
        """Build from a mapping of parameter names; the position gain may be
        ``kp_bit_per_m`` or ``ks_per_s`` (not both). Unknown keys raise."""
        m = dict(m)
        ctx = f" in {where}" if where else ""
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = set(m) - known - {"ks_per_s"}
        if unknown:
            import difflib  # lazy: only a misspelt key needs the suggestion

            near = {k: difflib.get_close_matches(str(k), sorted(known | {"ks_per_s"}), n=1) for k in sorted(unknown)}
            hint = "".join(f" ('{k}': did you mean '{v[0]}'?)" for k, v in near.items() if v)
            raise ValueError(
                f"unknown drive parameter(s) {sorted(unknown)}{ctx}{hint}; known: {sorted(known | {'ks_per_s'})}"
            )
        for k, v in m.items():  # YAML reads "true" as a boolean: it is not a number here
            if isinstance(v, bool) and k not in BOOL_FIELDS:
                raise ValueError(f"{k} must be a number, got {v!r}{ctx}")
        ks = m.pop("ks_per_s", None)
        if ks is not None and "kp_bit_per_m" in m:
            raise ValueError(f"give the position gain as kp_bit_per_m or ks_per_s, not both{ctx}")
        try:
            p = cls(**m)
            if ks is not None:
                p = p.with_ks(ks)
        except ValueError as exc:
            raise ValueError(f"{exc}{ctx}") from None
        return p


def axis_params(params: dict, path: str | Path, axis: str) -> DriveParams:
    """One axis' :class:`DriveParams` from a preset's ``ros__parameters``."""
    if not isinstance(params.get(axis), dict):
        raise ValueError(f"machine file {path} has no '{axis}:' section under ros__parameters")
    section = params[axis]
    p = DriveParams.from_mapping(section, where=f"{path} ({axis} axis)")
    given = set(section) | ({"kp_bit_per_m"} if "ks_per_s" in section else set())
    missing = [f for f in dataclasses.fields(DriveParams) if f.name not in given]
    if missing:
        taken = ", ".join(f"{f.name} = {f.default} {PARAM_SPECS[f.name][0]}" for f in missing)
        warnings.warn(
            f"machine file {path} ({axis} axis) does not give {taken}: the paper's values taken", stacklevel=2
        )
    return p


KCC_MAX = 100.0  # the largest cross-coupling gain accepted [1]

_CC_SPECS = {
    # name: (unit, description, min, min_inclusive, max)
    "kcc": ("1", "cross-coupling gain: metres of command per metre of contour error", 0.0, True, KCC_MAX),
    "delay_samples": (
        "sample",
        "0 = encoders of sample k (one controller), 1 = of sample k-1 (the graph)",
        0.0,
        True,
        1.0,
    ),
    "max_correction_m": ("m", "largest correction vector length", 0.0, False, math.inf),
}


@dataclass(frozen=True)
class CrossCouplingParams:
    """Cross-coupled contour control, validated like the drive parameters."""

    kcc: float = 1.0
    delay_samples: int = 1
    max_correction_m: float = 0.001

    def __post_init__(self):
        for name, (unit, desc, lo, lo_incl, hi) in _CC_SPECS.items():
            v = getattr(self, name)
            try:
                x = float(v)
            except (TypeError, ValueError):
                raise ValueError(f"{name} [{unit}] ({desc}) must be a number, got {v!r}") from None
            if not math.isfinite(x):
                raise ValueError(f"{name} [{unit}] ({desc}) must be finite, got {v!r}")
            if x < lo or (x == lo and not lo_incl) or x > hi:
                lo_txt = f">= {lo:g}" if lo_incl else f"> {lo:g}"
                rng = lo_txt if hi == math.inf else f"{lo_txt} and <= {hi:g}"
                raise ValueError(f"{name} [{unit}] ({desc}) must be {rng}, got {v!r}")
            if name == "delay_samples":
                if x != int(x):
                    raise ValueError(f"{name} [{unit}] must be 0 or 1, got {v!r}")
                x = int(x)
            object.__setattr__(self, name, x)

    def vector(self) -> np.ndarray:
        """``[kcc, delay, max_correction_m]`` as the kernel takes it."""
        return np.array([self.kcc, float(self.delay_samples), self.max_correction_m])

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_mapping(cls, m: dict, where: str = "") -> CrossCouplingParams:
        unknown = set(m) - set(_CC_SPECS)
        if unknown:
            raise ValueError(
                f"unknown cross-coupling parameter(s) {sorted(unknown)}{' in ' + where if where else ''}; "
                f"known: {sorted(_CC_SPECS)}"
            )
        return cls(**m)
