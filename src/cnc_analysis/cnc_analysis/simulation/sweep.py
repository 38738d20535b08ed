"""Tuning studies: sweep one or two parameters over a grid of circle tests.

Every configuration is a full batch simulation. The configurations run in one
compiled kernel, :func:`_run_many`, parallel over configurations (numba
``prange``, all cores); per configuration it calls the cross-coupling kernel
:func:`cnc_analysis.simulation.coupled._run_coupled`, which calls the drive's own
per-sample ``control_step`` with the drive's own ``pvec``, ``Ad``, ``Bd``: a swept
configuration gives the samples of :func:`cnc_analysis.simulation.batch.simulate` for
the same configuration bit for bit (tests/analysis/test_study.py checks it).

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
transient, see :func:`cnc_analysis.metrics.summary.circle_samples`): largest
|contour error|, circular deviation G, mismatch ellipse amplitude and tilt,
radius loss, the radial deviation where the circle crosses the X axis and the
Y axis, and the largest following error of each axis. Settings the stability
check refuses are kept in the table as ``unstable`` and not run.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numba import njit, prange

from cnc_analysis.metrics.circle import circle_figures
from cnc_analysis.metrics.sanity import fault_problem, motion_problem
from cnc_analysis.metrics.stability import UnstableSettingError, check_cross_coupling, check_machine
from cnc_analysis.model.machine import AXES, Machine
from cnc_analysis.model.result import AxisResult, SimResult
from cnc_analysis.simulation.batch import make_interpolator
from cnc_analysis.simulation.coupled import run_coupled
from cnc_axis_drive.cross_coupling import path_table
from cnc_axis_drive.drive import DcServoDrive
from cnc_axis_drive.layout import N_O, N_S
from cnc_axis_drive.params import CrossCouplingParams
from cnc_interp.interpolation.interpolators import Interpolator
from cnc_interp.program.geometry import circle_program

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
    "max_contour_error_m": ("max |contour error| on the steady circle [um]", 1e6),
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
        run_coupled(
            px[i],
            adx[i],
            bdx[i],
            st[i, 0],
            py[i],
            ady[i],
            bdy[i],
            st[i, 1],
            cmd[a:b],
            vel[a:b],
            seg[a:b],
            paths[poff[t] : poff[t + 1]],
            cc[i],
            outx[i, :n],
            outy[i, :n],
            corr[i, :n],
        )


def simulate_many(interps, machines, ccs=None, chunk: int = 64, progress=None):
    """Run configuration i (``interps[i]`` on ``machines[i]``, cross-coupling
    ``ccs[i]`` or none) in the parallel kernel; yields ``(i, SimResult)`` in
    order. ``progress``: a callable taking the number of finished configurations."""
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
            part = idx[c0 : c0 + chunk]
            # the distinct trajectories of this chunk (an interpolator may serve many configurations)
            tkeys: dict[int, int] = {}  # id of an interpolator -> its index in tlist
            tlist: list[Interpolator] = []
            traj = []
            for i in part:
                t = tkeys.setdefault(id(interps[i]), len(tkeys))
                if t == len(tlist):
                    tlist.append(interps[i])
                traj.append(t)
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
                np.array([d.pvec for d in dxs]),
                np.array([d.Ad for d in dxs]),
                np.array([d.Bd for d in dxs]),
                np.array([d.pvec for d in dys]),
                np.array([d.Ad for d in dys]),
                np.array([d.Bd for d in dys]),
                st,
                np.array(traj, dtype=np.int64),
                offs,
                cmd,
                vel,
                seg,
                paths,
                poff,
                ccv,
                outx,
                outy,
                corr,
            )
            for j, i in enumerate(part):
                it = interps[i]
                n = it.n_samples
                cfg = {"cross_coupling": ccs[i].to_dict()} if ccs is not None and ccs[i] is not None else None
                done[i] = SimResult.from_axes(
                    it,
                    machines[i],
                    AxisResult.from_outputs(it.pos[:, 0], it.vel[:, 0], outx[j, :n]),
                    AxisResult.from_outputs(it.pos[:, 1], it.vel[:, 1], outy[j, :n]),
                    cfg,
                )
            if progress is not None:
                progress(m)
            while next_out in done:
                yield next_out, done.pop(next_out)
                next_out += 1


# ----------------------------------------------------------------- the study


@dataclass(frozen=True)
class Config:
    """One grid point, resolved."""

    values: dict
    machine: Machine
    feed_mm_min: float
    ts_s: float | None
    cross_coupling: CrossCouplingParams | None


def configure(
    machine: Machine,
    values: dict,
    *,
    feed_mm_min: float = 2000.0,
    ts_s: float | None = None,
    cross_coupling: CrossCouplingParams | None = None,
) -> Config:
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
        cc = CrossCouplingParams(
            kcc=float(values["kcc"]), delay_samples=base.delay_samples, max_correction_m=base.max_correction_m
        )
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


def run_study(
    machine: Machine,
    sweeps: dict,
    *,
    diameter_mm: float = 44.0,
    feed_mm_min: float = 2000.0,
    ccw: bool = True,
    ts_rule: str = "paper",
    ts_s: float | None = None,
    objective: str = "circular_deviation_m",
    cross_coupling: CrossCouplingParams | None = None,
    quantize_setpoints: bool = True,
    progress=None,
    chunk: int = 64,
    program_for_feed=None,
) -> StudyResult:
    """Sweep ``sweeps`` (name -> values; one or two names) over their grid.
    ``progress``: a callable taking the number of configurations just finished
    (a progress bar's ``update``), or None. ``program_for_feed``: a callable
    giving the program to run at a feed [mm/min] (a part with a full circle,
    whose circle is measured), instead of the test circle."""
    if not 1 <= len(sweeps) <= 2:
        raise ValueError(f"sweep one or two parameters, got {len(sweeps)}")
    if objective not in METRICS:
        raise ValueError(f"unknown objective {objective!r}; choose from {', '.join(METRICS)}")
    names = tuple(sweeps)
    grid = [dict(zip(names, v)) for v in itertools.product(*(list(sweeps[n]) for n in names))]
    rows: list[dict[str, Any]] = []  # StudyResult.rows
    run_cfg: list[tuple[int, Interpolator, Config]] = []  # (row, interpolator, configuration) of each run
    interps: dict[tuple, Interpolator] = {}  # one per (feed, Ts rule, Ts)
    for values in grid:
        cfg = configure(machine, values, feed_mm_min=feed_mm_min, ts_s=ts_s, cross_coupling=cross_coupling)
        rule = "fixed" if cfg.ts_s is not None else ts_rule
        key = (cfg.feed_mm_min, rule, cfg.ts_s)
        if key not in interps:
            prog = (
                program_for_feed(cfg.feed_mm_min)
                if program_for_feed is not None
                else circle_program(diameter_mm, cfg.feed_mm_min, ccw=ccw)
            )
            interps[key] = make_interpolator(
                prog, cfg.machine, ts_rule=rule, ts_s=cfg.ts_s, quantize_setpoints=quantize_setpoints
            )
        it = interps[key]
        row = {
            **values,
            "ks_x_per_s": cfg.machine.x.ks_per_s,
            "ks_y_per_s": cfg.machine.y.ks_per_s,
            "kpy_over_kpx": cfg.machine.y.kp_bit_per_m / cfg.machine.x.kp_bit_per_m,
            "feed_mm_min": cfg.feed_mm_min,
            "ts_ms": it.ts_ns * 1e-6,
            "kcc": cfg.cross_coupling.kcc if cfg.cross_coupling else 0.0,
        }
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
    results = simulate_many(
        [c[1] for c in run_cfg],
        [c[2].machine for c in run_cfg],
        [c[2].cross_coupling for c in run_cfg],
        chunk=chunk,
        progress=progress,
    )
    for j, res in results:
        row = rows[run_cfg[j][0]]
        row.update(circle_figures(res))
        why = fault_problem(res) or motion_problem(res)
        if why is not None:  # figures without physical meaning: never the best setting
            row["status"] = "faulted" if row["fault"] else "no motion"
            row["message"] = why
    ok = [r for r in rows if r["status"] in ("ok", "badly damped") and math.isfinite(r.get(objective, math.nan))]
    best = min(ok, key=lambda r: r[objective]) if ok else None
    return StudyResult(
        names,
        rows,
        objective,
        best,
        {"machine": machine.name, "diameter_mm": diameter_mm, "ccw": ccw, "ts_rule": ts_rule},
    )
