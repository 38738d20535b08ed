"""A batch run written as the bag a graph run of it records.

The graph's samples equal the batch simulation's (tested), so a batch
result can be written in the graph's bag layout (:data:`cnc_analysis.io.bags.RUN_TOPICS`):
run_info, both drives' parameters, every setpoint and both feedbacks per
sample, with the stamps ``k Ts``. ``cnc-batch --bag`` writes one (to open a
batch run in Foxglove or ``ros2 bag play``, or to analyse it with
``cnc-analyze``); ``bench/scale.py`` uses it to time the offline analysis of
long runs without streaming them through the graph first.
"""

from __future__ import annotations

from pathlib import Path

from cnc_analysis.io.bags import BagRecorder
from cnc_analysis.model.machine import AXES
from cnc_interp.runspec import RunSpec
from cnc_ros import contract as c
from cnc_ros.cdr import pack_joint_state


def write_result_bag(result, spec: RunSpec, path: str | Path, *, run_id: str = "", checkpoint_every: int = 0) -> Path:
    """Write ``result`` (a :class:`SimResult` of the run ``spec``) as a bag
    at ``path`` (must not exist). ``checkpoint_every`` > 0 brings the file and
    metadata.yaml up to date every that many samples, as the recording node
    does about once a second. Returns the bag directory."""
    rec = BagRecorder(path)
    ts = int(result.ts_ns)
    try:
        rec.write_string(c.TOPIC_RUN_INFO, 0, spec.to_json())
        cc = result.config.get("cross_coupling") or {"kcc": 0.0, "delay_samples": 1, "max_correction_m": 0.001}
        for ax in AXES:
            rec.write_string(
                c.drive_params_topic(ax),
                0,
                c.dumps(
                    {
                        "axis": ax,
                        "machine": result.machine.name,
                        "params": result.machine.axis(ax).to_dict(),
                        "cross_coupling": cc,
                    }
                ),
            )
        x, y = result.x, result.y
        sp = (x.cmd_m, y.cmd_m, x.vel_cmd_m_s, y.vel_cmd_m_s)
        fbs = {ax: (a.enc_m, a.load_m, a.vel_m_s, a.current_a, a.dac_v) for ax, a in (("x", x), ("y", y))}
        topics = {ax: c.feedback_topic(ax) for ax in AXES}
        for k in range(int(result.k.size)):
            sec, nsec = c.stamp_of(k, ts)
            t = k * ts  # log time: the machine time (a graph run logs receive times)
            rec.write(
                c.TOPIC_SETPOINT,
                t,
                pack_joint_state(sec, nsec, run_id, ("x", "y"), (sp[0][k], sp[1][k]), (sp[2][k], sp[3][k]), ()),
            )
            for ax in AXES:
                e, ld, v, cur, dac = fbs[ax]
                rec.write(
                    topics[ax],
                    t,
                    pack_joint_state(
                        sec, nsec, run_id, (ax, f"{ax}_load"), (e[k], ld[k]), (v[k], v[k]), (cur[k], dac[k])
                    ),
                )
            if checkpoint_every and (k + 1) % checkpoint_every == 0:
                rec.checkpoint()
    except BaseException:
        rec.close()
        raise
    rec.close()
    return rec.path
