"""Tuning studies: sweep one or two parameters over a grid of circle tests.

Every configuration is a full batch simulation. The configurations run in one
compiled kernel, :func:`_run_many`, parallel over configurations (numba
``prange``, all cores); per configuration it calls the cross-coupling kernel
:func:`cnc_analysis.crosscoupling._run_coupled`, which calls the drive's own
per-sample ``_step`` with the drive's own ``pvec``, ``Ad``, ``Bd``: a swept
configuration gives the samples of :func:`cnc_analysis.batch.simulate` for
the same configuration bit for bit (tests/test_study.py checks it).

Sweepable parameters (:data:`SWEEP_PARAMS`), applied in this order to a copy
of the machine:

- ``ks_per_s``: the X servo gain K_sx [1/s]; Kpy keeps the machine's Kpy/Kpx;
- ``kp_scale``: both Kp multiplied by this factor [1];
- ``kpy_ratio``: Kpy = ratio * Kpx [1] (the paper's remedy);
- ``kff``, ``kaff``: velocity (FF1) and acceleration (FF2) feed-forward of both axes [1];
- ``kcc``: cross-coupled contour control gain [1] (:mod:`.crosscoupling`);
- ``feed_mm_min``: the circle's feed F [mm/min];
- ``ts_ms``: a fixed sampling period [ms] (otherwise the ``ts_rule``).

Figures per configuration (steady part of the circle, after the start
transient, see :func:`cnc_analysis.summary.circle_samples`): largest
|contour error|, circular deviation G, mismatch ellipse amplitude and tilt,
radius loss, the radial deviation where the circle crosses the X axis and the
Y axis, and the largest following error of each axis. Settings the stability
check refuses are kept in the table as ``unstable`` and not run.
"""

from __future__ import annotations

import argparse
import csv
import itertools
import math
import sys
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numba import njit, prange

from cnc_axis_drive.dc_servo import N_O, N_S, DcServoDrive
from cnc_interp.geometry import circle_program

from .crosscoupling import CrossCouplingParams, _run_coupled, check_cross_coupling, path_table
from .machine import AXES, Machine, load_machine

SWEEP_PARAMS = {
    "kpy_ratio": ("1", "Kpy / Kpx"),
    "kp_scale": ("1", "factor on both axes' Kp"),
    "ks_per_s": ("1/s", "X servo gain K_sx (Kpy/Kpx held)"),
    "feed_mm_min": ("mm/min", "feed F"),
    "ts_ms": ("ms", "sampling period Ts (fixed)"),
    "kff": ("1", "velocity feed-forward FF1, both axes"),
    "kaff": ("1", "acceleration feed-forward FF2, both axes"),
    "kcc": ("1", "cross-coupling gain"),
}

METRICS = {
    # key: (label, scale to the table/plot unit)
    "max_contour_error_m": ("max |contour error| [um]", 1e6),
    "circular_deviation_m": ("circular deviation G [um]", 1e6),
    "ellipse_amplitude_m": ("mismatch ellipse amplitude [um]", 1e6),
    "radius_loss_m": ("radius loss [um]", 1e6),
    "deviation_x_axis_m": ("radial deviation at the X-axis crossings [um]", 1e6),
    "deviation_y_axis_m": ("radial deviation at the Y-axis crossings [um]", 1e6),
    "max_following_error_x_m": ("max following error X [um]", 1e6),
    "max_following_error_y_m": ("max following error Y [um]", 1e6),
    "steady_following_error_x_m": ("max following error X on the steady circle [um]", 1e6),
    "steady_following_error_y_m": ("max following error Y on the steady circle [um]", 1e6),
}
DEFAULT_PLOT_METRICS = ("max_contour_error_m", "circular_deviation_m", "ellipse_amplitude_m", "radius_loss_m")


# ----------------------------------------------------------------- kernel


@njit(parallel=True, cache=True)
def _run_many(px, adx, bdx, py, ady, bdy, st, traj, offs, cmd, vel, seg, paths, poff, cc, outx, outy, corr):
    """Configuration i runs trajectory ``traj[i]`` (samples ``offs[t]:offs[t+1]``
    of ``cmd``/``vel``/``seg``, path rows ``poff[t]:poff[t+1]``) on drives
    ``px[i], adx[i], bdx[i]`` / ``py[i], ...`` from states ``st[i, 0|1]``
    with cross-coupling ``cc[i]``; outputs into ``outx[i, :n]`` etc."""
    for i in prange(px.shape[0]):
        t = traj[i]
        a = offs[t]
        b = offs[t + 1]
        n = b - a
        _run_coupled(px[i], adx[i], bdx[i], st[i, 0], py[i], ady[i], bdy[i], st[i, 1],
                     cmd[a:b], vel[a:b], seg[a:b], paths[poff[t]:poff[t + 1]], cc[i],
                     outx[i, :n], outy[i, :n], corr[i, :n])


def simulate_many(interps, machines, ccs=None, chunk: int = 64, progress=None):
    """Run configuration i (``interps[i]`` on ``machines[i]``, cross-coupling
    ``ccs[i]`` or none) in the parallel kernel; yields ``(i, SimResult)`` in
    order. ``progress``: a callable taking the number of finished configurations."""
    from .batch import AxisResult, SimResult

    n_cfg = len(machines)
    if len(interps) != n_cfg or (ccs is not None and len(ccs) != n_cfg):
        raise ValueError("interps, machines and ccs must have one entry per configuration")
    zero_cc = CrossCouplingParams(kcc=0.0)
    drives = []
    for i in range(n_cfg):
        drives.append(tuple(DcServoDrive(machines[i].axis(ax), interps[i].ts_ns) for ax in AXES))
    # group by state dimensions (the kernel's arrays are uniform), keep order inside groups
    groups: dict = {}
    for i, (dx, dy) in enumerate(drives):
        groups.setdefault((dx.Ad.shape[0], dy.Ad.shape[0]), []).append(i)
    done = {}
    next_out = 0
    for idx in groups.values():
        for c0 in range(0, len(idx), chunk):
            part = idx[c0:c0 + chunk]
            tkeys, traj = {}, []
            for i in part:
                traj.append(tkeys.setdefault(id(interps[i]), len(tkeys)))
            tlist = [None] * len(tkeys)
            for i in part:
                tlist[tkeys[id(interps[i])]] = interps[i]
            lens = [it.n_samples for it in tlist]
            offs = np.concatenate([[0], np.cumsum(lens)]).astype(np.int64)
            cmd = np.ascontiguousarray(np.concatenate([it.pos for it in tlist]), dtype=float)
            vel = np.ascontiguousarray(np.concatenate([it.vel for it in tlist]), dtype=float)
            seg = np.ascontiguousarray(np.concatenate([it.segment for it in tlist]), dtype=np.int64)
            ptabs = [path_table(it.program) for it in tlist]
            poff = np.concatenate([[0], np.cumsum([len(p) for p in ptabs])]).astype(np.int64)
            paths = np.ascontiguousarray(np.concatenate(ptabs))
            nmax = max(lens)
            m = len(part)
            dxs = [drives[i][0] for i in part]
            dys = [drives[i][1] for i in part]
            st = np.empty((m, 2, N_S))
            for j, i in enumerate(part):
                it = interps[i]
                st[j, 0] = dxs[j].initial_state(float(it.pos[0, 0]))
                st[j, 1] = dys[j].initial_state(float(it.pos[0, 1]))
            ccv = np.array([(ccs[i] if ccs is not None and ccs[i] is not None else zero_cc).vector() for i in part])
            outx = np.empty((m, nmax, N_O))
            outy = np.empty((m, nmax, N_O))
            corr = np.empty((m, nmax, 2))
            _run_many(
                np.array([d.pvec for d in dxs]), np.array([d.Ad for d in dxs]), np.array([d.Bd for d in dxs]),
                np.array([d.pvec for d in dys]), np.array([d.Ad for d in dys]), np.array([d.Bd for d in dys]),
                st, np.array(traj, dtype=np.int64), offs, cmd, vel, seg, paths, poff, ccv, outx, outy, corr,
            )
            for j, i in enumerate(part):
                it = interps[i]
                n = it.n_samples
                cfg = {"cross_coupling": ccs[i].to_dict()} if ccs is not None and ccs[i] is not None else None
                done[i] = SimResult.from_axes(
                    it, machines[i], AxisResult.from_outputs(it.pos[:, 0], it.vel[:, 0], outx[j, :n]),
                    AxisResult.from_outputs(it.pos[:, 1], it.vel[:, 1], outy[j, :n]), cfg,
                )
            if progress is not None:
                progress(m)
            while next_out in done:
                yield next_out, done.pop(next_out)
                next_out += 1


# ----------------------------------------------------------------- figures


def axis_crossing_deviation(pts, center, radius) -> tuple[float, float]:
    """Radial deviation [m] where the circle crosses the X axis (0 and 180 deg)
    and the Y axis (90 and 270 deg), the larger magnitude of each pair, from
    the harmonic fit (orders 0..2) of ``r - R`` about the nominal centre (so
    the encoder's quantisation steps do not decide it)."""
    from .iso230 import harmonics

    c = np.asarray(center, dtype=float)
    p = np.asarray(pts, dtype=float)
    th = np.arctan2(p[:, 1] - c[1], p[:, 0] - c[0])
    a0, a1, b1, a2, b2 = harmonics(th, np.hypot(p[:, 0] - c[0], p[:, 1] - c[1]) - radius, 2)

    def dr(t):
        return a0 + a1 * math.cos(t) + b1 * math.sin(t) + a2 * math.cos(2 * t) + b2 * math.sin(2 * t)

    dx = max(abs(dr(0.0)), abs(dr(math.pi)))
    dy = max(abs(dr(0.5 * math.pi)), abs(dr(1.5 * math.pi)))
    return float(dx), float(dy)


def circle_figures(result) -> dict:
    """The study's figures of one circle run [m, deg] (module doc)."""
    from .iso230 import circle_metrics
    from .summary import circle_samples

    circ = circle_samples(result)
    if circ is None:
        raise ValueError("the study needs a program with a full circle")
    pts, arc, skip = circ
    cm = circle_metrics(pts, arc.radius, arc.center)
    on = np.nonzero(result.segment[: result.n_program_samples] == result.program.segments.index(arc))[0]
    on = on[on * (result.ts_ns * 1e-9) >= on[0] * (result.ts_ns * 1e-9) + skip]
    c = np.asarray(arc.center)
    dr = np.hypot(pts[:, 0] - c[0], pts[:, 1] - c[1]) - arc.radius
    dev_x, dev_y = axis_crossing_deviation(pts, arc.center, arc.radius)
    n = result.n_program_samples
    return {
        "max_contour_error_m": float(np.max(np.abs(dr))),
        "circular_deviation_m": cm.circular_deviation_m,
        "ellipse_amplitude_m": cm.ellipse_amplitude_m,
        "ellipse_orientation_deg": cm.ellipse_orientation_deg,
        "radius_loss_m": arc.radius - cm.mean_radius_about_nominal_center_m,
        "deviation_x_axis_m": dev_x,
        "deviation_y_axis_m": dev_y,
        "max_following_error_x_m": float(np.max(np.abs(result.x.ferr_m[:n]))),
        "max_following_error_y_m": float(np.max(np.abs(result.y.ferr_m[:n]))),
        "steady_following_error_x_m": float(np.max(np.abs(result.x.ferr_m[on]))),
        "steady_following_error_y_m": float(np.max(np.abs(result.y.ferr_m[on]))),
        "saturated_samples": int(np.count_nonzero(result.x.saturated) + np.count_nonzero(result.y.saturated)),
        "fault": bool(result.x.fault_sample is not None or result.y.fault_sample is not None),
    }


# ----------------------------------------------------------------- the study


@dataclass(frozen=True)
class Config:
    """One grid point, resolved."""

    values: dict
    machine: Machine
    feed_mm_min: float
    ts_s: float | None
    cross_coupling: CrossCouplingParams | None


def configure(machine: Machine, values: dict, *, feed_mm_min: float = 2000.0, ts_s: float | None = None,
              cross_coupling: CrossCouplingParams | None = None) -> Config:
    """Apply swept ``values`` to a copy of ``machine`` (order as in the module doc)."""
    unknown = set(values) - set(SWEEP_PARAMS)
    if unknown:
        raise ValueError(f"unknown sweep parameter(s) {sorted(unknown)}; choose from {', '.join(SWEEP_PARAMS)}")
    m = machine
    r0 = m.y.kp_bit_per_m / m.x.kp_bit_per_m
    if "ks_per_s" in values:
        kpx = m.x.kp_for_ks(float(values["ks_per_s"]))
        m = m.replace_axis("x", kp_bit_per_m=kpx).replace_axis("y", kp_bit_per_m=kpx * r0)
    if "kp_scale" in values:
        s = float(values["kp_scale"])
        m = m.replace_axis("x", kp_bit_per_m=m.x.kp_bit_per_m * s).replace_axis("y", kp_bit_per_m=m.y.kp_bit_per_m * s)
    if "kpy_ratio" in values:
        r = float(values["kpy_ratio"])
        if not r > 0:
            raise ValueError(f"kpy_ratio must be > 0, got {r!r}")
        m = m.replace_axis("y", kp_bit_per_m=m.x.kp_bit_per_m * r)
    for k in ("kff", "kaff"):
        if k in values:
            m = m.replace_axis("x", **{k: float(values[k])}).replace_axis("y", **{k: float(values[k])})
    cc = cross_coupling
    if "kcc" in values:
        base = cc or CrossCouplingParams()
        cc = CrossCouplingParams(kcc=float(values["kcc"]), delay_samples=base.delay_samples,
                                 max_correction_m=base.max_correction_m)
    feed = float(values.get("feed_mm_min", feed_mm_min))
    ts = float(values["ts_ms"]) * 1e-3 if "ts_ms" in values else ts_s
    return Config(dict(values), m, feed, ts, cc)


@dataclass
class StudyResult:
    names: tuple
    rows: list  # one dict per configuration: swept values, settings, status, figures (SI)
    objective: str
    best: dict | None = None
    meta: dict = field(default_factory=dict)

    def best_text(self) -> str:
        if self.best is None:
            return "no stable configuration"
        label, scale = METRICS[self.objective]
        vals = ", ".join(f"{n} = {self.best[n]:g}" for n in self.names)
        return f"best setting: {vals}  ({label.split(' [')[0]} {self.best[self.objective] * scale:.3f} um)"


def run_study(machine: Machine, sweeps: dict, *, diameter_mm: float = 44.0, feed_mm_min: float = 2000.0,
              ccw: bool = True, ts_rule: str = "paper", ts_s: float | None = None, objective: str = "circular_deviation_m",
              cross_coupling: CrossCouplingParams | None = None, quantize_setpoints: bool = True,
              show_progress: bool = True, chunk: int = 64) -> StudyResult:
    """Sweep ``sweeps`` (name -> values; one or two names) over their grid."""
    from .batch import make_interpolator
    from .stability import UnstableSettingError, check_machine

    if not 1 <= len(sweeps) <= 2:
        raise ValueError(f"sweep one or two parameters, got {len(sweeps)}")
    if objective not in METRICS:
        raise ValueError(f"unknown objective {objective!r}; choose from {', '.join(METRICS)}")
    names = tuple(sweeps)
    grid = [dict(zip(names, v)) for v in itertools.product(*(list(sweeps[n]) for n in names))]
    rows, run_cfg, interps = [], [], {}
    for values in grid:
        cfg = configure(machine, values, feed_mm_min=feed_mm_min, ts_s=ts_s, cross_coupling=cross_coupling)
        prog = circle_program(diameter_mm, cfg.feed_mm_min, ccw=ccw)
        rule = "fixed" if cfg.ts_s is not None else ts_rule
        key = (cfg.feed_mm_min, rule, cfg.ts_s)
        if key not in interps:
            interps[key] = make_interpolator(prog, cfg.machine, ts_rule=rule, ts_s=cfg.ts_s,
                                             quantize_setpoints=quantize_setpoints)
        it = interps[key]
        row = {**values, "ks_x_per_s": cfg.machine.x.ks_per_s, "ks_y_per_s": cfg.machine.y.ks_per_s,
               "kpy_over_kpx": cfg.machine.y.kp_bit_per_m / cfg.machine.x.kp_bit_per_m,
               "feed_mm_min": cfg.feed_mm_min, "ts_ms": it.ts_ns * 1e-6,
               "kcc": cfg.cross_coupling.kcc if cfg.cross_coupling else 0.0}
        try:
            rep = check_machine(cfg.machine, it.ts_ns, warn=False)
            if cfg.cross_coupling is not None and cfg.cross_coupling.kcc > 0:
                check_cross_coupling(cfg.machine, it.ts_ns, cfg.cross_coupling)
            row["min_damping"] = min(a.min_damping for a in rep.axes.values())
            row["status"] = "ok" if not rep.warnings else "badly damped"
            run_cfg.append((len(rows), it, cfg))
        except UnstableSettingError as exc:
            row["status"] = "unstable"
            row["message"] = str(exc)
        rows.append(row)
    bar = None
    if show_progress:
        from tqdm import tqdm

        bar = tqdm(total=len(run_cfg), desc="sweep", unit="cfg", disable=not sys.stderr.isatty())
    try:
        results = simulate_many([c[1] for c in run_cfg], [c[2].machine for c in run_cfg],
                                [c[2].cross_coupling for c in run_cfg], chunk=chunk,
                                progress=None if bar is None else bar.update)
        for j, res in results:
            rows[run_cfg[j][0]].update(circle_figures(res))
    finally:
        if bar is not None:
            bar.close()
    ok = [r for r in rows if r["status"] != "unstable" and math.isfinite(r.get(objective, math.nan))]
    best = min(ok, key=lambda r: r[objective]) if ok else None
    return StudyResult(names, rows, objective, best,
                       {"machine": machine.name, "diameter_mm": diameter_mm, "ccw": ccw, "ts_rule": ts_rule})


# ----------------------------------------------------------------- output

_CSV_SETTINGS = ("ks_x_per_s", "ks_y_per_s", "kpy_over_kpx", "feed_mm_min", "ts_ms", "kcc", "min_damping", "status")


def write_csv(study: StudyResult, path: Path) -> None:
    """One row per configuration; lengths in micrometres (``_um`` columns)."""
    cols = list(study.names) + [c for c in _CSV_SETTINGS if c not in study.names]
    mcols = list(METRICS) + ["ellipse_orientation_deg", "saturated_samples", "fault"]
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(cols + [m[:-2] + "_um" if m.endswith("_m") else m for m in mcols])
        for r in study.rows:
            vals = [r.get(c, "") for c in cols]
            for m in mcols:
                v = r.get(m, "")
                vals.append(f"{v * 1e6:.4f}" if m.endswith("_m") and v != "" else v)
            w.writerow(vals)


def plot_study(study: StudyResult, metrics=DEFAULT_PLOT_METRICS):
    """A matplotlib Figure (Agg): each metric against the first swept
    parameter, one line per value of the second; the best setting marked."""
    from matplotlib.figure import Figure

    n = len(metrics)
    cols = 2 if n > 1 else 1
    rws = math.ceil(n / cols)
    fig = Figure(figsize=(5.2 * cols, 3.6 * rws), layout="constrained")
    xname = study.names[0]
    groups = [None]
    if len(study.names) == 2:
        groups = sorted({r[study.names[1]] for r in study.rows})
    for k, m in enumerate(metrics):
        ax = fig.add_subplot(rws, cols, k + 1)
        label, scale = METRICS[m]
        for g in groups:
            rs = [r for r in study.rows if g is None or r[study.names[1]] == g]
            xs = [r[xname] for r in rs]
            ys = [r.get(m, math.nan) * scale if r["status"] != "unstable" else math.nan for r in rs]
            ax.plot(xs, ys, marker="o", ms=3, label=None if g is None else f"{study.names[1]} = {g:g}")
        if study.best is not None and math.isfinite(study.best.get(m, math.nan)):
            ax.plot([study.best[xname]], [study.best[m] * scale], "r*", ms=12, label="best")
        ax.set_xlabel(f"{xname} [{SWEEP_PARAMS[xname][0]}]")
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
        if k == 0:
            ax.legend(fontsize=7)
    fig.suptitle(f"{study.meta.get('machine', '')}: {study.best_text()}", fontsize=9)
    return fig


def format_table(study: StudyResult, metrics=DEFAULT_PLOT_METRICS) -> str:
    head = "".join(f"{n:>13}" for n in study.names) + f"{'K_sx':>9}{'K_sy':>9}{'status':>14}"
    head += "".join(f"{METRICS[m][0].split(' [')[0][:14]:>16}" for m in metrics)
    lines = [head + "   [um]"]
    for r in study.rows:
        s = "".join(f"{r[n]:13.5g}" for n in study.names) + f"{r['ks_x_per_s']:9.2f}{r['ks_y_per_s']:9.2f}{r['status']:>14}"
        s += "".join(f"{r.get(m, math.nan) * 1e6:16.3f}" for m in metrics)
        lines.append(s + ("   <- best" if r is study.best else ""))
    return "\n".join(lines)


def parse_sweep(text: str) -> tuple[str, list]:
    """``name=a:b:n`` (n values from a to b) or ``name=v1,v2,...``."""
    if "=" not in text:
        raise ValueError(f"--sweep wants name=start:stop:count or name=v1,v2,..., got {text!r}")
    name, spec = text.split("=", 1)
    name = name.strip()
    if name not in SWEEP_PARAMS:
        raise ValueError(f"unknown sweep parameter {name!r}; choose from {', '.join(SWEEP_PARAMS)}")
    try:
        if ":" in spec:
            a, b, n = spec.split(":")
            n = int(n)
            if n < 1:
                raise ValueError
            vals = list(np.linspace(float(a), float(b), n))
        else:
            vals = [float(v) for v in spec.split(",") if v.strip()]
    except ValueError:
        raise ValueError(f"cannot read sweep values {spec!r} for {name}") from None
    if not vals or not all(math.isfinite(v) for v in vals):
        raise ValueError(f"sweep values for {name} must be finite numbers, got {spec!r}")
    return name, [float(v) for v in vals]


# ----------------------------------------------------------------- the paper's study

PAPER_RATIOS = (1.0, 1.2, 1.5)
# Breaz et al., section 3 (simulation, Fig. 5 and 6): deviation between the
# reference and the actual trajectory, read off a detail of the plot. Not
# reported for 1.2 (only the cut parts, Fig. 9 and 10: 1.5 is the most accurate).
PAPER_REPORTED_UM = {1.0: (10.0, 27.0), 1.2: (None, None), 1.5: (7.0, 7.0)}


def paper_study(show_progress: bool = True) -> list[dict]:
    """The paper's experiment: 44 mm circle, F = 2000 mm/min, Ts by eq. (24),
    Kpy/Kpx in {1.0, 1.2, 1.5}, on the paper's identical axes and on the
    mismatched-axis machine. Rows with the figures and the paper's."""
    out = []
    for name in ("paper", "mismatched"):
        st = run_study(load_machine(name), {"kpy_ratio": list(PAPER_RATIOS)}, show_progress=show_progress)
        for r in st.rows:
            px, py = PAPER_REPORTED_UM[round(r["kpy_ratio"], 3)]
            out.append({"machine": name, **r, "paper_x_um": px, "paper_y_um": py, "best": r is st.best})
    return out


def format_paper_table(rows: list[dict]) -> str:
    def um(v):
        return f"{v * 1e6:8.1f}"

    def pp(v):
        return f"{v:8.0f}" if v is not None else f"{'-':>8}"

    lines = [
        "circle D44 mm CCW, F 2000 mm/min, Ts = BLU pi / F = 0.377 ms (eq. 24); steady part of the circle; um",
        f"{'machine':<11}{'Kpy/Kpx':>8}{'K_sx':>8}{'K_sy':>8}{'dev X':>8}{'dev Y':>8}{'paper X':>8}{'paper Y':>8}"
        f"{'max|e|':>8}{'G':>8}{'ellipse':>8}{'tilt':>7}{'r.loss':>8}{'FE X':>8}{'FE Y':>8}",
    ]
    for r in rows:
        lines.append(
            f"{r['machine']:<11}{r['kpy_ratio']:8.2f}{r['ks_x_per_s']:8.1f}{r['ks_y_per_s']:8.1f}"
            f"{um(r['deviation_x_axis_m'])}{um(r['deviation_y_axis_m'])}{pp(r['paper_x_um'])}{pp(r['paper_y_um'])}"
            f"{um(r['max_contour_error_m'])}{um(r['circular_deviation_m'])}{um(r['ellipse_amplitude_m'])}"
            f"{r['ellipse_orientation_deg']:7.0f}{um(r['radius_loss_m'])}"
            f"{um(r['max_following_error_x_m'])}{um(r['max_following_error_y_m'])}"
        )
    lines.append("dev X / dev Y: radial deviation where the circle crosses the X / Y axis (harmonic fit);")
    lines.append("max|e|: largest |contour error|; G: circular deviation (ISO 230-4); ellipse: 2nd harmonic, tilt [deg];")
    lines.append("r.loss: radius loss; FE X / FE Y: largest following error of each axis.")
    lines.append("paper X / Y: the paper's simulated figures (Fig. 5: Kpy = Kpx, Fig. 6: Kpy = 1.5 Kpx).")
    return "\n".join(lines)


# ----------------------------------------------------------------- command


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="cnc-study", description="Sweep one or two parameters over circle tests "
                                 "(batch simulation, all cores); writes study.csv and study.png, names the best setting.")
    ap.add_argument("--paper", action="store_true", help="reproduce the paper's study (Kpy/Kpx 1.0, 1.2, 1.5 on both presets)")
    ap.add_argument("--machine", default="mismatched", help="machine preset (paper, mismatched) or a parameter YAML file")
    ap.add_argument("--sweep", action="append", default=[], metavar="NAME=A:B:N|V1,V2,...",
                    help=f"parameter and values (once or twice); names: {', '.join(SWEEP_PARAMS)}")
    ap.add_argument("--diameter", type=float, default=44.0, help="circle diameter [mm]")
    ap.add_argument("--feed", type=float, default=2000.0, help="feed F [mm/min] when not swept")
    ap.add_argument("--cw", action="store_true", help="clockwise circle")
    ap.add_argument("--ts", type=float, default=None, help="fixed sampling period [ms] (default: the paper rule)")
    ap.add_argument("--kcc", type=float, default=None, help="cross-coupling gain for every configuration")
    ap.add_argument("--objective", default="circular_deviation_m", choices=list(METRICS), help="figure to minimise")
    ap.add_argument("--out", type=Path, default=None, help="write study.csv and study.png into this directory")
    args = ap.parse_args(argv)
    warnings.simplefilter("default")
    try:
        if args.paper:
            rows = paper_study()
            print(format_paper_table(rows))
            if args.out is not None:
                args.out.mkdir(parents=True, exist_ok=True)
                with open(args.out / "paper_study.csv", "w", newline="") as fh:
                    keys = ["machine", "kpy_ratio", "ks_x_per_s", "ks_y_per_s", *METRICS, "ellipse_orientation_deg",
                            "paper_x_um", "paper_y_um"]
                    w = csv.DictWriter(fh, keys, extrasaction="ignore")
                    w.writeheader()
                    w.writerows(rows)
                print(f"wrote {args.out / 'paper_study.csv'}")
            return 0
        if not args.sweep:
            args.sweep = ["kpy_ratio=1.0:2.0:21"]
        sweeps = dict(parse_sweep(s) for s in args.sweep)
        cc = CrossCouplingParams(kcc=args.kcc) if args.kcc is not None else None
        study = run_study(load_machine(args.machine), sweeps, diameter_mm=args.diameter, feed_mm_min=args.feed,
                          ccw=not args.cw, ts_rule="fixed" if args.ts else "paper",
                          ts_s=args.ts * 1e-3 if args.ts else None, objective=args.objective, cross_coupling=cc)
    except ValueError as exc:
        print(f"cnc-study: error: {exc}", file=sys.stderr)
        return 2
    print(format_table(study))
    for r in study.rows:
        if r["status"] == "unstable":
            print(f"refused: {r['message']}")
    print(study.best_text())
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        write_csv(study, args.out / "study.csv")
        plot_study(study).savefig(args.out / "study.png", dpi=120)
        print(f"wrote {args.out / 'study.csv'} and {args.out / 'study.png'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
