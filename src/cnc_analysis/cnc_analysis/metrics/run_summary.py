"""The end-of-run summary as typed, frozen data: :class:`RunSummary`.

:func:`cnc_analysis.metrics.summary.summarize` builds it (batch, live
analysis node and offline analysis alike); the report, the diagnosis, the
offline tools and the runner read its attributes. ``to_dict()`` is the
``summary.json`` users and tests read, key for key and in the same order
(``json.dumps(s.to_dict(), indent=2)`` gives the same bytes as the summary
dict of earlier versions), and ``RunSummary.from_dict`` reads such a file
back, older ones too (a key an older file lacks gets its default, a key
this version does not know is kept in ``extra`` and written back last).

Values are SI, units in the names: metres (``_m``), seconds (``_s``),
nanoseconds (``ts_ns``), volts, amperes, ``1/s`` (``ks_per_s``). Where the
summary passes on a record that another module types (the run spec, the
run's configuration options, the interpolator's program-end message, the
cross-coupling settings) it holds that record as recorded, a read-only
mapping in its JSON form, so a file reads back to the same bytes whatever
the key order of its writer.

The JSON layout::

    summary_version, program{...}, sampling{ts_ns, <options>, n_samples,
    n_program_samples}, machine{name, source}, axes{x{...}, y{...}},
    contour_error{...}, [circle{<CircleMetrics>, direction, ..., predicted{...},
    [hysteresis_m]}], [circle_pair{CCW|CW: <CircleMetrics>}], [cross_coupling],
    [run_spec], [graph{...}, gaps, received, latency, interrupted, [stalled]]
"""

from __future__ import annotations

import copy
import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, ClassVar

from cnc_analysis.metrics.iso230 import CircleMetrics
from cnc_interp.runspec import RunSpec

SUMMARY_VERSION = 1


def _copy(m) -> dict | None:
    """A deep copy of a JSON-like mapping (None stays None): a summary
    shares no dict with its producer."""
    return None if m is None else copy.deepcopy(dict(m))


def _plain(v):
    """A mapping (or list) of the summary back as plain dicts and lists for JSON."""
    if isinstance(v, Mapping):
        return {k: _plain(x) for k, x in v.items()}
    if isinstance(v, list):
        return [_plain(x) for x in v]
    return v


def _sorted(v):
    """``v`` with the keys of every mapping in it sorted (as ``json.dumps(sort_keys=True)``)."""
    if isinstance(v, Mapping):
        return {k: _sorted(v[k]) for k in sorted(v)}
    if isinstance(v, list):
        return [_sorted(x) for x in v]
    return v


def _fields(cls, d: Mapping) -> dict:
    """The entries of ``d`` that are fields of the dataclass ``cls``."""
    names = {f.name for f in dataclasses.fields(cls)}
    return {k: v for k, v in d.items() if k in names}


class _Record:
    """A flat part of the summary: its JSON is its fields, in their order."""

    if TYPE_CHECKING:  # every subclass is a dataclass (for dataclasses.asdict)
        __dataclass_fields__: ClassVar[dict[str, dataclasses.Field[Any]]]

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, d: Mapping):
        return cls(**_fields(cls, d))


# ----------------------------------------------------------------- program, sampling, machine


@dataclass(frozen=True)
class ProgramSummary(_Record):
    """The part program: its name and source, segment counts, path length
    [m] and the highest cutting feed [m/s]."""

    name: str
    source: str
    segments: int
    cutting_segments: int
    length_m: float
    feed_m_s: float


@dataclass(frozen=True)
class SamplingSummary:
    """The sampling: Ts [ns], the number of samples (all, and those of the
    program before the settle time), and the run's configuration options
    in the order the result holds them (``ts_rule``, ``scheme``, ``blu_m``,
    ``accel_m_s2``, ``settle_s``, ``planner``; a graph run adds ``mode`` and
    ``window``; a cross-coupled run ``cross_coupling``); the typed form of
    the options is the run spec (:class:`cnc_interp.runspec.RunSpec`)."""

    ts_ns: int
    n_samples: int
    n_program_samples: int
    options: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self):
        object.__setattr__(self, "options", _copy(self.options))

    @property
    def ts_s(self) -> float:
        return self.ts_ns * 1e-9

    @property
    def ts_rule(self) -> str | None:
        return self.options.get("ts_rule")

    @property
    def scheme(self) -> str | None:
        return self.options.get("scheme")

    @property
    def mode(self) -> str | None:
        """``lockstep`` or ``realtime`` for a graph run, None for a batch run."""
        return self.options.get("mode")

    @property
    def planner(self) -> Mapping | None:
        """The planner's settings (:meth:`PlannerConfig.to_dict`), None without a planner."""
        return self.options.get("planner")

    def to_dict(self) -> dict:
        return {
            "ts_ns": self.ts_ns,
            **_plain(self.options),
            "n_samples": self.n_samples,
            "n_program_samples": self.n_program_samples,
        }

    @classmethod
    def from_dict(cls, d: Mapping) -> SamplingSummary:
        opts = {k: v for k, v in d.items() if k not in ("ts_ns", "n_samples", "n_program_samples")}
        return cls(d["ts_ns"], d.get("n_samples", 0), d.get("n_program_samples", 0), opts)


@dataclass(frozen=True)
class MachineRef(_Record):
    """Which machine ran: its preset name and the file it came from."""

    name: str
    source: str


# ----------------------------------------------------------------- per axis


@dataclass(frozen=True)
class AxisSummary(_Record):
    """One axis: its gains and derived figures
    (:meth:`cnc_axis_drive.params.DriveParams.derived`), the steady
    following error ``F / K_s`` at the program's feed, and what the run did
    (largest following error, DAC voltage and current, saturated samples,
    the sample of a following-error fault or None)."""

    kp_bit_per_m: float
    kff: float
    blu_m: float
    b_eq_nm_s_per_rad: float
    tau_s: float
    k_omega_rad_s_per_v: float
    ks_per_s: float
    vmax_m_s: float
    steady_following_error_at_feed_m: float
    max_following_error_m: float
    max_abs_dac_v: float
    max_abs_current_a: float
    saturated_samples: int
    fault_sample: int | None

    @classmethod
    def from_dict(cls, d: Mapping) -> AxisSummary:
        vals: dict[str, Any] = {f.name: d.get(f.name) for f in dataclasses.fields(cls)}
        vals["saturated_samples"] = vals["saturated_samples"] or 0
        return cls(**vals)


# ----------------------------------------------------------------- contour error, circle


@dataclass(frozen=True)
class ContourErrorSummary(_Record):
    """The signed contour error of the table, positive outside, over the
    ``samples`` samples that have one [m]: largest magnitude, RMS, largest
    outside and largest inside (both >= 0 when the contour crosses)."""

    max_abs_m: float
    rms_m: float
    max_outside_m: float
    max_inside_m: float
    samples: int


@dataclass(frozen=True)
class CirclePrediction(_Record):
    """The closed forms of a circle (:mod:`cnc_analysis.metrics.predict`)
    [m]: radius loss ``R (1 - |G(e^{jwTs})|)`` of the sampled loop (mean of
    X and Y, and each), of the continuous loop, and the 45-degree mismatch
    ellipse ``(F/2)|1/K_sx - 1/K_sy|``; with cross-coupled control the
    ellipse divided by ``1 + kcc`` and the uncoupled one beside it."""

    radius_loss_m: float
    radius_loss_x_m: float
    radius_loss_y_m: float
    radius_loss_continuous_m: float
    mismatch_ellipse_m: float
    mismatch_ellipse_uncoupled_m: float | None = None

    def to_dict(self) -> dict:
        d = dataclasses.asdict(self)
        if self.mismatch_ellipse_uncoupled_m is None:
            del d["mismatch_ellipse_uncoupled_m"]
        return d


@dataclass(frozen=True)
class CircleSummary:
    """The ISO 230-4 circle test of the program's circle after the start
    transient: its figures (:class:`~cnc_analysis.metrics.iso230.CircleMetrics`),
    direction, feed [m/s], ``omega = F / R`` [rad/s], the transient skipped
    [s], the radius loss (nominal radius minus the mean radius about the
    nominal centre) [m], the closed forms, and the hysteresis H [m] when the
    program runs the circle both ways."""

    metrics: CircleMetrics
    direction: str  # "CCW" or "CW"
    feed_m_s: float
    omega_rad_s: float
    transient_skipped_s: float
    radius_loss_m: float
    predicted: CirclePrediction
    hysteresis_m: float | None = None

    def to_dict(self) -> dict:
        d = {
            **self.metrics.to_dict(),
            "direction": self.direction,
            "feed_m_s": self.feed_m_s,
            "omega_rad_s": self.omega_rad_s,
            "transient_skipped_s": self.transient_skipped_s,
            "radius_loss_m": self.radius_loss_m,
            "predicted": self.predicted.to_dict(),
        }
        if self.hysteresis_m is not None:
            d["hysteresis_m"] = self.hysteresis_m
        return d

    @classmethod
    def from_dict(cls, d: Mapping) -> CircleSummary:
        return cls(
            CircleMetrics(**_fields(CircleMetrics, d)),
            d["direction"],
            d["feed_m_s"],
            d["omega_rad_s"],
            d["transient_skipped_s"],
            d["radius_loss_m"],
            CirclePrediction.from_dict(d["predicted"]),
            d.get("hysteresis_m"),
        )


# ----------------------------------------------------------------- graph run


@dataclass(frozen=True)
class LatencyHistogram:
    """Lateness per bin of ``bin_s`` from 0; ``over`` beyond the range, ``under`` early."""

    bin_s: float
    counts: tuple[int, ...]
    over: int
    under: int

    def to_dict(self) -> dict:
        return {"bin_s": self.bin_s, "counts": list(self.counts), "over": self.over, "under": self.under}


@dataclass(frozen=True)
class Overrun(_Record):
    """A late sample: its index, due time [s] and lateness [s]."""

    sample: int
    due_s: float
    lateness_s: float


@dataclass(frozen=True)
class LatencyReport:
    """The interpolator's real-time latency report
    (:func:`cnc_interp.node.realtime.latency_report`) [s]: lateness
    ``l_k = t_pub,k - k Ts`` of each published sample, its percentiles and
    extremes, the late samples (``l_k > late_after_s``), a histogram and the
    worst overruns. A report of no samples has only the first five fields.
    It is written with its keys sorted (:meth:`to_dict`)."""

    samples: int
    late_samples: int
    late_fraction: float
    late_after_s: float
    ts_s: float
    p50_s: float | None = None
    p99_s: float | None = None
    p99_9_s: float | None = None
    max_s: float | None = None
    min_s: float | None = None
    mean_s: float | None = None
    histogram: LatencyHistogram | None = None
    worst_overruns: tuple[Overrun, ...] = ()
    extra: Mapping[str, Any] = field(default_factory=dict)  # entries of a newer report, kept as read

    def __post_init__(self):
        object.__setattr__(self, "extra", _copy(self.extra))

    def to_dict(self) -> dict:
        """The report's JSON, keys sorted at every level: the order of the
        topic contract's JSON, in which the interpolator's program-end
        message brings the report to the analysis (live and from the bag)."""
        d: dict[str, Any] = {
            "samples": self.samples,
            "late_samples": self.late_samples,
            "late_fraction": self.late_fraction,
            "late_after_s": self.late_after_s,
            "ts_s": self.ts_s,
        }
        if self.samples:
            d.update(
                p50_s=self.p50_s,
                p99_s=self.p99_s,
                p99_9_s=self.p99_9_s,
                max_s=self.max_s,
                min_s=self.min_s,
                mean_s=self.mean_s,
                histogram=self.histogram.to_dict() if self.histogram else None,
                worst_overruns=[w.to_dict() for w in self.worst_overruns],
            )
        return _sorted({**d, **_plain(self.extra)})

    @classmethod
    def from_dict(cls, d: Mapping | None) -> LatencyReport | None:
        if d is None:
            return None
        vals = _fields(cls, d)
        vals["extra"] = {k: v for k, v in d.items() if k not in vals}
        h = d.get("histogram")
        vals["histogram"] = (
            None if h is None else LatencyHistogram(h["bin_s"], tuple(h["counts"]), h.get("over", 0), h.get("under", 0))
        )
        vals["worst_overruns"] = tuple(Overrun.from_dict(w) for w in d.get("worst_overruns") or ())
        return cls(**vals)


@dataclass(frozen=True)
class StallReport(_Record):
    """A graph run ended because one node stopped: which node, the sample
    its stream stops at, where the others are, the timeout [s]."""

    node: str
    stalled_at_sample: int
    others_at_sample: int
    timeout_s: float

    @classmethod
    def from_dict(cls, d: Mapping | None) -> StallReport | None:
        return None if d is None else super().from_dict(d)


@dataclass(frozen=True)
class GraphSummary:
    """What the analysis node received in a graph run (live, or rebuilt
    offline from the bag): messages per topic that arrived (``received``),
    are missing and came twice, messages out of the run's range, complete
    samples, the interpolator's program-end message as recorded, the bag's
    path and the run id. In ``summary.json`` these are the ``graph`` entry;
    ``gaps`` (all missing messages), ``received_samples`` (the complete
    samples, JSON ``received``), ``latency``, ``interrupted`` and ``stalled``
    sit beside it at the top level. A realtime run adds ``drive_latency``
    (per axis, the drive's receive lateness ``t_recv,k - (t0 + k Ts)`` as a
    :class:`LatencyReport`) and ``scheduling`` (per node of the servo path,
    what real-time scheduling it asked for and got: :mod:`cnc_ros.rt`)."""

    received: Mapping[str, int]
    missing: Mapping[str, int]
    duplicates: Mapping[str, int]
    out_of_range: int
    complete_samples: int
    program_end: Mapping | None
    bag: str
    run_id: str
    gaps: int
    received_samples: int
    latency: LatencyReport | None
    interrupted: bool
    stalled: StallReport | None = None
    drive_latency: Mapping[str, LatencyReport | None] = field(default_factory=dict)
    scheduling: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self):
        object.__setattr__(self, "drive_latency", dict(self.drive_latency))
        for name in ("received", "missing", "duplicates", "program_end", "scheduling"):
            object.__setattr__(self, name, _copy(getattr(self, name)))

    def to_dict(self) -> dict:
        """The top-level entries of ``summary.json`` (``graph``, ``gaps``, ...)."""
        d = {
            "graph": {
                "received": dict(self.received),
                "missing": dict(self.missing),
                "duplicates": dict(self.duplicates),
                "out_of_range": self.out_of_range,
                "complete_samples": self.complete_samples,
                "program_end": _plain(self.program_end),
                "bag": self.bag,
                "run_id": self.run_id,
            },
            "gaps": self.gaps,
            "received": self.received_samples,
            "latency": None if self.latency is None else self.latency.to_dict(),
            "interrupted": self.interrupted,
        }
        if self.stalled is not None:
            d["stalled"] = self.stalled.to_dict()
        if self.drive_latency:
            d["drive_latency"] = {ax: None if r is None else r.to_dict() for ax, r in self.drive_latency.items()}
        if self.scheduling:
            d["scheduling"] = _plain(self.scheduling)
        return d

    @classmethod
    def from_dict(cls, d: Mapping) -> GraphSummary:
        """From the top-level entries of a summary dict (``d["graph"]`` present)."""
        g = d["graph"]
        return cls(
            g.get("received", {}),
            g.get("missing", {}),
            g.get("duplicates", {}),
            g.get("out_of_range", 0),
            g.get("complete_samples", d.get("received", 0)),
            g.get("program_end"),
            g.get("bag", ""),
            g.get("run_id", ""),
            d.get("gaps", 0),
            d.get("received", 0),
            LatencyReport.from_dict(d.get("latency")),
            bool(d.get("interrupted", False)),
            StallReport.from_dict(d.get("stalled")),
            {ax: LatencyReport.from_dict(r) for ax, r in (d.get("drive_latency") or {}).items()},
            d.get("scheduling") or {},
        )


GRAPH_KEYS = ("graph", "gaps", "received", "latency", "interrupted", "stalled", "drive_latency", "scheduling")


# ----------------------------------------------------------------- the run


@dataclass(frozen=True)
class RunSummary:
    """The summary of one run (module docstring): read its attributes; write
    ``to_dict()`` as ``summary.json``."""

    program: ProgramSummary
    sampling: SamplingSummary
    machine: MachineRef
    x: AxisSummary
    y: AxisSummary
    contour_error: ContourErrorSummary
    circle: CircleSummary | None = None
    circle_pair: Mapping[str, CircleMetrics] | None = None  # "CCW"/"CW": each direction's figures
    cross_coupling: Mapping | None = None  # CrossCouplingParams.to_dict() of a cross-coupled run
    run_spec: Mapping | None = None  # RunSpec.to_dict(): read it with spec()
    graph: GraphSummary | None = None  # a graph run's reception figures
    extra: Mapping[str, Any] = field(default_factory=dict)  # keys of a newer file, kept as read
    summary_version: int = SUMMARY_VERSION

    def __post_init__(self):
        if self.circle_pair is not None:
            object.__setattr__(self, "circle_pair", dict(self.circle_pair))
        for name in ("cross_coupling", "run_spec", "extra"):
            object.__setattr__(self, name, _copy(getattr(self, name)))

    def axis(self, name: str) -> AxisSummary:
        """``"x"`` or ``"y"``."""
        if name not in ("x", "y"):
            raise KeyError(name)
        return getattr(self, name)

    @property
    def interrupted(self) -> bool:
        """A graph run that was cut short (a batch run never is)."""
        return self.graph is not None and self.graph.interrupted

    def spec(self):
        """The run's :class:`~cnc_interp.runspec.RunSpec` (None if the summary has none)."""
        return None if self.run_spec is None else RunSpec.from_dict(_plain(self.run_spec))

    def replace(self, **changes) -> RunSummary:
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict:
        """The ``summary.json`` dict (module docstring)."""
        out: dict = {
            "summary_version": self.summary_version,
            "program": self.program.to_dict(),
            "sampling": self.sampling.to_dict(),
            "machine": self.machine.to_dict(),
            "axes": {"x": self.x.to_dict(), "y": self.y.to_dict()},
            "contour_error": self.contour_error.to_dict(),
        }
        if self.circle is not None:
            out["circle"] = self.circle.to_dict()
        if self.circle_pair is not None:
            out["circle_pair"] = {d: m.to_dict() for d, m in self.circle_pair.items()}
        if self.cross_coupling is not None:
            out["cross_coupling"] = _plain(self.cross_coupling)
        if self.run_spec is not None:
            out["run_spec"] = _plain(self.run_spec)
        if self.graph is not None:
            out.update(self.graph.to_dict())
        out.update(_plain(self.extra))
        return out

    @classmethod
    def from_dict(cls, d: Mapping) -> RunSummary:
        """Read a ``summary.json`` dict back (module docstring)."""
        known = {
            "summary_version",
            "program",
            "sampling",
            "machine",
            "axes",
            "contour_error",
            "circle",
            "circle_pair",
            "cross_coupling",
            "run_spec",
            *GRAPH_KEYS,
        }
        try:
            axes = d["axes"]
            pair = d.get("circle_pair")
            return cls(
                program=ProgramSummary.from_dict(d.get("program") or {}),
                sampling=SamplingSummary.from_dict(d["sampling"]),
                machine=MachineRef.from_dict(d.get("machine") or {}),
                x=AxisSummary.from_dict(axes["x"]),
                y=AxisSummary.from_dict(axes["y"]),
                contour_error=ContourErrorSummary.from_dict(d["contour_error"]),
                circle=CircleSummary.from_dict(d["circle"]) if d.get("circle") else None,
                circle_pair=None
                if pair is None
                else {k: CircleMetrics(**_fields(CircleMetrics, v)) for k, v in pair.items()},
                cross_coupling=d.get("cross_coupling"),
                run_spec=d.get("run_spec"),
                graph=GraphSummary.from_dict(d) if d.get("graph") is not None else None,
                extra={k: v for k, v in d.items() if k not in known},
                summary_version=d.get("summary_version", SUMMARY_VERSION),
            )
        except (KeyError, TypeError, AttributeError) as exc:
            raise ValueError(f"not a run summary of this project: {type(exc).__name__}: {exc}") from None
