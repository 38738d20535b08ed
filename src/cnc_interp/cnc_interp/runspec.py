"""The description of one run, made once and handed to everyone: :class:`RunSpec`.

A run is a program (:class:`ProgramSource`: the test circle, or a G-code file
that travels as its text) plus every interpolation and timing option
(:class:`InterpOptions`, the one list of them), the BLU of each axis and the
graph's timing mode and window. Whoever starts a run makes the spec once
(the runner ``cnc-sim``, the batch ``cnc-batch``, a study); it builds its
:class:`~cnc_interp.interpolation.interpolators.Interpolator` once (:attr:`RunSpec.interpolator`).

The spec is plain JSON (:meth:`RunSpec.to_dict` / :meth:`RunSpec.from_dict`):
the runner writes it to ``run_info.json``, hands that file to the
interpolator node, the node publishes it on ``/cnc/run_info`` (so it lands in
the bag), the drives and the analysis read it from there, and the summary
carries it again. Everywhere it reads back into an equal spec, so every sample
k means the same point everywhere. Besides the spec's own fields the JSON
holds what follows from them (``ts_ns``, ``n_samples``, ``n_program_samples``,
``program_name``) for readers that do not rebuild the interpolator; reading it
back checks them, so a spec never silently means another run.

Units: SI throughout (m, s, m/s^2); the CLI's mm, ms and um are converted
once, in :func:`cnc_analysis.cli.run_args.run_spec_from_args`.
"""

from __future__ import annotations

import dataclasses
import json
import math
import warnings
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

from cnc_base.timing import DEFAULT_WINDOW, LOCKSTEP, MODES, check_mode
from cnc_interp.drawing.to_gcode import DxfOptions, DxfWarning, dxf_to_gcode
from cnc_interp.interpolation.interpolators import SCHEMES, TS_RULES, Interpolator, sampling_period_ns
from cnc_interp.planner import PlannerConfig
from cnc_interp.program.geometry import Program, circle_program
from cnc_interp.rs274.reader import parse_program, read_text
from cnc_interp.rs274.tools import read_tool_table

RUN_SPEC_VERSION = 2


@dataclass(frozen=True)
class ProgramSource:
    """Where a run's program comes from, in a form that travels as JSON.

    ``kind = "circle"``: the test circle (``diameter_mm``, ``feed_mm_min``,
    ``ccw``); ``kind = "gcode"``: a G-code file, read once when the spec is
    made (``path`` for its name, ``text`` its content, ``options`` the G-code
    reader's options of :func:`cnc_interp.rs274.reader.parse_gcode`, JSON-ready: a
    tool table travels as ``{"tool": diameter}``); ``kind = "dxf"``: a DXF
    drawing, converted once when the spec is made (:mod:`cnc_interp.drawing.to_gcode`)
    at ``feed_mm_min`` and travelling as the G-code it became (``text``), with
    its ``dxf_options`` for the record, so that nobody downstream needs the
    drawing.
    """

    kind: str
    diameter_mm: float | None = None
    feed_mm_min: float | None = None
    ccw: bool = True
    path: str | None = None
    text: str | None = None
    options: dict = field(default_factory=dict)
    dxf_options: dict | None = None

    def __post_init__(self):
        if self.kind not in ("circle", "gcode", "dxf"):
            raise ValueError(f"unknown program kind {self.kind!r} (expected 'circle', 'gcode' or 'dxf')")

    @classmethod
    def circle(cls, diameter_mm: float = 44.0, feed_mm_min: float = 2000.0, ccw: bool = True) -> ProgramSource:
        return cls("circle", diameter_mm=float(diameter_mm), feed_mm_min=float(feed_mm_min), ccw=bool(ccw))

    @classmethod
    def gcode(cls, path: str | Path, **options) -> ProgramSource:
        """A G-code program; the file (and a tool table file) is read now
        (UTF-8, else Latin-1). ``options`` as :func:`cnc_interp.rs274.reader.parse_gcode`."""
        opts = {k: v for k, v in options.items() if v is not None}
        if isinstance(opts.get("tool_table"), (str, Path)):
            opts["tool_table"] = read_tool_table(opts["tool_table"])
        if isinstance(opts.get("tool_table"), dict):
            opts["tool_table"] = {str(k): float(v) for k, v in opts["tool_table"].items()}
        if "subroutine_path" in opts:
            opts["subroutine_path"] = [str(Path(d).resolve()) for d in opts["subroutine_path"]]
        if "defines" in opts:
            opts["defines"] = {str(k): float(v) for k, v in opts["defines"].items()}
        return cls("gcode", path=str(path), text=read_text(path), options=opts)

    @classmethod
    def dxf(cls, path: str | Path, feed_mm_min: float | None = None, options=None) -> ProgramSource:
        """A DXF drawing (:class:`cnc_interp.drawing.to_gcode.DxfOptions`), converted
        now at ``feed_mm_min`` (default 2000); what it skipped or changed is
        issued as :class:`cnc_interp.drawing.to_gcode.DxfWarning`."""

        options = options or DxfOptions()
        feed = 2000.0 if feed_mm_min is None else float(feed_mm_min)
        text, notes = dxf_to_gcode(path, options, feed)
        for w in notes:
            warnings.warn(w, DxfWarning, stacklevel=2)
        return cls("dxf", path=str(path), text=text, feed_mm_min=feed, dxf_options=options.to_dict())

    def build(self) -> Program:
        """The program (G-code warnings are given here)."""
        if self.kind == "circle":
            assert self.diameter_mm is not None and self.feed_mm_min is not None, "a circle has its diameter and feed"
            return circle_program(self.diameter_mm, self.feed_mm_min, ccw=self.ccw)
        path = self.path or "<program>"
        # as cnc_interp.rs274.reader.read_program names it: the file name, the path as source
        opts = dict(self.options or {})
        if isinstance(opts.get("tool_table"), dict):
            opts["tool_table"] = {int(k): float(v) for k, v in opts["tool_table"].items()}
        if isinstance(opts.get("parameters"), dict):
            opts["parameters"] = {int(k): float(v) for k, v in opts["parameters"].items()}
        assert self.text is not None, "a G-code or DXF source carries its text (read when it was made)"
        return parse_program(self.text, name=Path(path).name, source=path, **opts)

    def to_dict(self) -> dict:
        if self.kind == "circle":
            return {"kind": "circle", "diameter_mm": self.diameter_mm, "feed_mm_min": self.feed_mm_min, "ccw": self.ccw}
        d: dict[str, Any] = {
            "kind": self.kind,
            "path": self.path,
            "text": self.text,
            "options": dict(self.options or {}),
        }
        if self.kind == "dxf":
            d.update(feed_mm_min=self.feed_mm_min, dxf_options=self.dxf_options)
        return d

    @classmethod
    def from_dict(cls, d: dict) -> ProgramSource:
        names = {f.name for f in dataclasses.fields(cls)}
        d = dict(d)
        if d.pop("default_feed_mm_min", None) is not None:
            raise ValueError(
                "this run spec gives a default feed for its G-code program: no longer supported "
                "(a cutting move needs an F word, as in LinuxCNC)"
            )
        unknown = set(d) - names
        if unknown:
            raise ValueError(f"unknown program field(s) {sorted(unknown)}")
        return cls(**d)


@dataclass(frozen=True)
class InterpOptions:
    """Every option of the interpolation and its timing (SI units).

    ``ts_rule``: ``paper`` (eq. 24, Ts = BLU pi / F), ``chord`` (chord error
    within ``chord_tol_m``) or ``fixed`` (``ts_s``); ``scheme``: the circular
    interpolation scheme; ``quantize_setpoints``: round setpoints to BLU
    words; ``accel_m_s2``: trapezoidal ramps (None: full feed at once, as in
    the paper); ``settle_s``: hold the end point this long after the program;
    ``planner``: the motion planner (:class:`cnc_interp.planner.PlannerConfig`,
    None = the paper's constant feed); ``ts_max_s``: the paper rule's Ts at
    most this (None: no bound).
    """

    ts_rule: str = "paper"
    ts_s: float | None = None
    chord_tol_m: float = 1e-6
    scheme: str = "exact"
    quantize_setpoints: bool = True
    accel_m_s2: float | None = None
    settle_s: float = 0.1
    planner: PlannerConfig | None = None
    ts_max_s: float | None = None  # the paper rule's longest Ts (programs: PROGRAM_TS_MAX_S)

    def __post_init__(self):
        if self.ts_max_s is not None and not (math.isfinite(self.ts_max_s) and self.ts_max_s > 0):
            raise ValueError(f"ts_max_s must be > 0 [s], got {self.ts_max_s!r}")
        if isinstance(self.planner, dict):  # read back from JSON
            object.__setattr__(self, "planner", PlannerConfig.from_dict(self.planner))
        if self.planner is not None and not self.planner.active:
            object.__setattr__(self, "planner", None)
        if self.ts_rule not in TS_RULES:
            raise ValueError(f"unknown sampling-period rule {self.ts_rule!r}; choose one of {', '.join(TS_RULES)}")
        if self.scheme not in SCHEMES:
            raise ValueError(f"unknown interpolation scheme {self.scheme!r}; choose one of {', '.join(SCHEMES)}")

    def interpolator(self, program: Program, blu_m: tuple[float, float]) -> Interpolator:
        """The interpolator of ``program`` for axes of BLU ``blu_m`` (x, y) [m]:
        the one rule the graph and the batch simulation share (the paper's Ts
        rule takes the finer BLU of the two axes)."""
        bx, by = float(blu_m[0]), float(blu_m[1])
        ts_ns = sampling_period_ns(
            self.ts_rule,
            program,
            blu_m=min(bx, by),
            chord_tol_m=self.chord_tol_m,
            ts_s=self.ts_s,
            paper_max_ts_s=self.ts_max_s,
        )
        return Interpolator(
            program,
            ts_ns,
            self.scheme,
            blu_m=(bx, by) if self.quantize_setpoints else None,
            accel_m_s2=self.accel_m_s2,
            settle_s=self.settle_s,
            planner=self.planner,
        )

    def to_dict(self) -> dict:
        d = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        d["planner"] = None if self.planner is None else self.planner.to_dict()
        return d


@dataclass(frozen=True)
class RunSpec:
    """One run: program, options, the axes' BLU [m], graph timing mode and
    lockstep window [samples]; ``replayed_from``: the bag a replay came from;
    ``run_id``: the graph run's id (every message of the run carries it,
    :mod:`cnc_ros.contract`; "" outside a graph)."""

    program_source: ProgramSource
    options: InterpOptions = field(default_factory=InterpOptions)
    blu_m: tuple[float, float] = (4e-6, 4e-6)
    mode: str = LOCKSTEP
    window: int = DEFAULT_WINDOW
    replayed_from: str | None = None
    run_id: str = ""

    def __post_init__(self):
        b = tuple(float(v) for v in self.blu_m)
        if len(b) != 2 or not all(math.isfinite(v) and v > 0 for v in b):
            raise ValueError(f"blu_m must be two lengths > 0 [m], got {self.blu_m!r}")
        object.__setattr__(self, "blu_m", b)  # normalise a list to a tuple (frozen)
        check_mode(self.mode, MODES)
        if int(self.window) != self.window or self.window < 1:
            raise ValueError(f"window must be an integer >= 1 [samples], got {self.window!r}")

    @cached_property
    def program(self) -> Program:
        return self.program_source.build()

    @cached_property
    def interpolator(self) -> Interpolator:
        """Built once, on first use."""
        return self.options.interpolator(self.program, self.blu_m)

    def replace(self, **changes) -> RunSpec:
        """A copy with ``changes``; the interpolator is rebuilt only if the
        program, options or BLU change."""
        new = dataclasses.replace(self, **changes)
        if "interpolator" in self.__dict__ and not {"program_source", "options", "blu_m"} & set(changes):
            new.__dict__["program"] = self.program
            new.__dict__["interpolator"] = self.interpolator
        return new

    def to_dict(self) -> dict:
        it = self.interpolator
        d = {
            "version": RUN_SPEC_VERSION,
            "program": self.program_source.to_dict(),
            "options": self.options.to_dict(),
            "blu_m": list(self.blu_m),
            "mode": self.mode,
            "window": int(self.window),
            # follows from the above; checked when read back
            "program_name": self.program.name,
            "ts_ns": it.ts_ns,
            "n_samples": it.n_samples,
            "n_program_samples": it.n_program_samples,
        }
        if self.replayed_from is not None:
            d["replayed_from"] = self.replayed_from
        if self.run_id:
            d["run_id"] = self.run_id
        return d

    def to_json(self, indent: int | None = None) -> str:
        return json.dumps(self.to_dict(), indent=indent)

    @classmethod
    def from_dict(cls, d: dict, *, quiet: bool = True) -> RunSpec:
        """The spec of ``d`` (as :meth:`to_dict` wrote it), its interpolator
        built and checked against the recorded ``ts_ns`` and sample counts.
        ``quiet``: do not repeat the program's G-code warnings (they were
        given when the run was made)."""
        if d.get("version") != RUN_SPEC_VERSION:
            raise ValueError(f"run spec version {d.get('version')!r} is not {RUN_SPEC_VERSION}")
        spec = cls(
            ProgramSource.from_dict(d["program"]),
            InterpOptions(**d["options"]),
            tuple(d["blu_m"]),
            d.get("mode", LOCKSTEP),
            int(d.get("window", DEFAULT_WINDOW)),
            d.get("replayed_from"),
            str(d.get("run_id", "")),
        )
        with warnings.catch_warnings():
            if quiet:
                warnings.simplefilter("ignore")
            it = spec.interpolator
        for key, have in (
            ("ts_ns", it.ts_ns),
            ("n_samples", it.n_samples),
            ("n_program_samples", it.n_program_samples),
        ):
            if key in d and d[key] != have:
                raise ValueError(
                    f"run spec says {key} = {d[key]} but the program gives {have} samples"
                    if key != "ts_ns"
                    else f"run spec says ts_ns = {d[key]} but its options give {have}"
                )
        return spec

    @classmethod
    def from_json(cls, text: str, *, quiet: bool = True) -> RunSpec:
        return cls.from_dict(json.loads(text), quiet=quiet)


def blu_of(kg_m_per_rad: float, ke_pulses_per_rad: float, quadrature: int) -> float:
    """BLU [m] of an axis: one encoder count at the table, Kg / (Ke q)."""
    return kg_m_per_rad / (ke_pulses_per_rad * quadrature)


def read_dxf_program(path: str | Path, options=None, feed_mm_min: float = 2000.0) -> Program:
    """The :class:`Program` of the drawing at ``path``: the G-code reader's
    reading of :func:`cnc_interp.drawing.to_gcode.dxf_to_gcode`, as every run
    builds it from its spec. ``options`` is a
    :class:`~cnc_interp.drawing.to_gcode.DxfOptions` (the defaults when None);
    skipped items are issued as :class:`~cnc_interp.drawing.to_gcode.DxfWarning`."""
    return ProgramSource.dxf(path, feed_mm_min, options).build()
