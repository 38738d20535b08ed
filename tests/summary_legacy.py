"""The summary dict as cnc_analysis built it before the typed RunSummary
(the body of ``summarize`` up to that change, kept verbatim): the reference
the typed summary's ``to_dict()`` is checked against, byte for byte once
written as JSON (tests/analysis/test_run_summary.py)."""

import numpy as np

from cnc_analysis.metrics import predict
from cnc_analysis.metrics.contour import run_contour_error
from cnc_analysis.metrics.iso230 import circle_metrics, hysteresis
from cnc_analysis.metrics.summary import circle_samples
from cnc_analysis.model.machine import AXES

SUMMARY_VERSION = 1


def legacy_summary_dict(result, extra: dict | None = None) -> dict:
    m = result.machine
    prog = result.program
    cut = np.array([not getattr(s, "rapid", False) for s in prog.segments])
    ce = run_contour_error(result)
    sel = np.isfinite(ce)
    feed = max((s.feed_m_s for s in prog.segments if not getattr(s, "rapid", False)), default=0.0)
    out: dict = {
        "summary_version": SUMMARY_VERSION,
        "program": {
            "name": prog.name,
            "source": prog.source,
            "segments": len(prog.segments),
            "cutting_segments": int(cut.sum()),
            "length_m": prog.length,
            "feed_m_s": feed,
        },
        "sampling": {
            "ts_ns": result.ts_ns,
            **{k: v for k, v in result.config.items() if k != "ts_ns"},
            "n_samples": int(result.k.size),
            "n_program_samples": int(result.n_program_samples),
        },
        "machine": {"name": m.name, "source": m.source},
        "axes": {},
        "contour_error": {
            "max_abs_m": float(np.max(np.abs(ce[sel]))) if sel.any() else 0.0,
            "rms_m": float(np.sqrt(np.mean(ce[sel] ** 2))) if sel.any() else 0.0,
            "max_outside_m": float(np.max(ce[sel])) if sel.any() else 0.0,
            "max_inside_m": float(-np.min(ce[sel])) if sel.any() else 0.0,
            "samples": int(sel.sum()),
        },
    }
    for ax in AXES:
        p = m.axis(ax)
        a = result.axis(ax)
        fault = a.fault_sample
        out["axes"][ax] = {
            "kp_bit_per_m": p.kp_bit_per_m,
            "kff": p.kff,
            **p.derived(),
            "steady_following_error_at_feed_m": p.following_error_m(feed),
            "max_following_error_m": float(np.max(np.abs(a.ferr_m))),
            "max_abs_dac_v": float(np.max(np.abs(a.dac_v))),
            "max_abs_current_a": float(np.max(np.abs(a.current_a))),
            "saturated_samples": int(np.count_nonzero(a.saturated)),
            "fault_sample": fault,
        }
    circ = circle_samples(result)
    if circ is not None:
        pts, arc, skip = circ
        cm = circle_metrics(pts, arc.radius, arc.center)
        w = arc.feed_m_s / arc.radius
        loss_x = predict.radius_loss_m(m.x, result.ts_ns, arc.radius, arc.feed_m_s)
        loss_y = predict.radius_loss_m(m.y, result.ts_ns, arc.radius, arc.feed_m_s)
        out["circle"] = {
            **cm.to_dict(),
            "direction": "CCW" if arc.ccw else "CW",
            "feed_m_s": arc.feed_m_s,
            "omega_rad_s": w,
            "transient_skipped_s": skip,
            "radius_loss_m": arc.radius - cm.mean_radius_about_nominal_center_m,
            "predicted": {
                "radius_loss_m": 0.5 * (loss_x + loss_y),
                "radius_loss_x_m": loss_x,
                "radius_loss_y_m": loss_y,
                "radius_loss_continuous_m": 0.5 * (
                    predict.radius_loss_continuous_m(m.x, arc.radius, arc.feed_m_s)
                    + predict.radius_loss_continuous_m(m.y, arc.radius, arc.feed_m_s)
                ),
                "mismatch_ellipse_m": predict.mismatch_ellipse_m(arc.feed_m_s, m.x.ks_per_s, m.y.ks_per_s),
            },
        }
        pair = prog.circle_pair()
        if pair is not None:
            both = [circle_samples(result, arc=a) for a in pair]
            if all(b is not None for b in both):
                out["circle"]["hysteresis_m"] = hysteresis(both[1][0], both[0][0])
                out["circle_pair"] = {
                    ("CCW" if a.ccw else "CW"): circle_metrics(p, a.radius, a.center).to_dict() for p, a, _ in both
                }
        kcc = (result.config.get("cross_coupling") or {}).get("kcc", 0.0)
        if kcc:
            # cross-coupled control raises the radial loop gain about (1 + kcc) times: the
            # ellipse shrinks by about 1 / (1 + kcc) (tests/drive/test_crosscoupling.py has the exact form)
            pdx = out["circle"]["predicted"]
            pdx["mismatch_ellipse_uncoupled_m"] = pdx["mismatch_ellipse_m"]
            pdx["mismatch_ellipse_m"] = pdx["mismatch_ellipse_m"] / (1.0 + kcc)
            out["cross_coupling"] = result.config["cross_coupling"]
    if result.spec is not None:
        out["run_spec"] = result.spec.to_dict()
    if extra:
        out.update(extra)
    return out


def legacy_graph_extra(n: int, n_ok: int, received: dict, duplicates: dict, out_of_range: int, program_end: dict | None,
                       bag, interrupted: bool, run_id: str = "") -> dict:
    """``cnc_analysis.io.bags.graph_extra`` as it was before the typed summary."""
    missing = {t: int(n - v + duplicates[t]) for t, v in received.items()}
    return {
        "graph": {
            "received": {t: int(v) for t, v in received.items()},
            "missing": missing,
            "duplicates": {t: int(v) for t, v in duplicates.items()},
            "out_of_range": int(out_of_range),
            "complete_samples": int(n_ok),
            "program_end": program_end,
            "bag": str(bag),
            "run_id": run_id,
        },
        "gaps": int(sum(missing.values())),
        "received": int(n_ok),
        "latency": (program_end or {}).get("latency"),
        "interrupted": bool(interrupted),
    }


def legacy_json(result, extra: dict | None = None, stalled: dict | None = None, realtime: dict | None = None) -> str:
    """summary.json as the dict path wrote it (the analysis node added ``stalled`` last)."""
    import json

    from cnc_ros.contract import json_default

    d = legacy_summary_dict(result, extra)
    if stalled is not None:
        d["stalled"] = stalled
    d.update(realtime or {})
    return json.dumps(d, indent=2, default=json_default)


def realtime_entries(program_end: dict | None, drive_reports: dict) -> dict:
    """What a realtime run adds after the legacy keys: each drive's receive
    lateness report (keys sorted at every level, as the contract's JSON) and
    the servo path's scheduling records, as the nodes sent them."""
    import json

    if not drive_reports:
        return {}
    out = {"drive_latency": {ax: json.loads(json.dumps(drive_reports[ax]["latency"], sort_keys=True))
                             for ax in sorted(drive_reports)}}
    sched = {}
    if (program_end or {}).get("rt") is not None:
        sched["interpolator"] = program_end["rt"]
    for ax in sorted(drive_reports):
        if drive_reports[ax].get("rt") is not None:
            sched[f"{ax}_drive"] = drive_reports[ax]["rt"]
    if sched:
        out["scheduling"] = sched
    return out


def assert_live_summary_is_legacy(an) -> None:
    """The summary.json a graph run's analysis node wrote is, byte for byte,
    what the dict path gives for the same samples and reception figures."""
    from cnc_analysis.io.bags import machine_from_params, result_from_samples

    n_ok = an.samples.complete_prefix()
    machine = machine_from_params(an.params["x"], an.params["y"], an.machine_name)
    result = result_from_samples(an.spec, machine, an.samples, n_ok, an.fault_samples, an.cross_coupling)
    extra = legacy_graph_extra(an.samples.n, n_ok, an.received, an.duplicates, an.out_of_range, an.program_end,
                               an.bag.path, an.summary.interrupted, run_id=an.run_id)
    written = (an.out_dir / "summary.json").read_text()
    assert written == legacy_json(result, extra, an.stalled, realtime_entries(an.program_end, an.drive_reports))
