"""The motion planner on LinuxCNC's own sample programs that move in XY
(/usr/share/linuxcnc/ncfiles, Debian package linuxcnc-uspace), read as the
rs274 oracle tests read them (tests/interp/test_rs274_oracle.py: native unit inch,
the oracle's tool table, the plasmac samples' HAL feed defined).

Per sample, at the ``linuxcnc`` preset's limits, for ``blend`` and
``exact-stop``: the finite differences of the setpoints stay within vmax and
amax per axis, every setpoint stays within P of its programmed block (the
program's own G64 P where it sets one, plus its Q), and
exact stop reaches every block end on its target at rest; ``blend`` with
jmax (its jerk filter) keeps jmax too, on every sample. Jerk-limited exact
stop (ruckig, one call per block) and the cycle time against toppra's
optimum run on the samples that plan in a few seconds (the whole list:
``bench/planner.py``).

Ts is 5 ms (the bounds hold at any Ts: a k-th difference over Ts^k is a
weighted mean of the k-th derivative), so the largest samples (comp311.ngc:
18 minutes of motion) stay small.

Skipped, with the reason shown, when the samples are not installed.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest

from cnc_analysis.model.machine import load_machine
from cnc_interp.interpolation.interpolators import Interpolator
from cnc_interp.planner import PlannerConfig, plan
from cnc_interp.rs274.reader import GCodeError, read_gcode
from plannerutil import assert_exact_stops, assert_within_limits, block_tolerance, distance_to_own_block
from rs274util import NCFILES

pytestmark = [pytest.mark.oracle, pytest.mark.skipif(not NCFILES.is_dir(), reason=f"LinuxCNC's sample programs ({NCFILES}) are not "
                                                             "installed (apt-get install linuxcnc-uspace); skipped")]

TOOLS = Path(__file__).resolve().parents[1] / "gcode_samples" / "tools_inch.tbl"
HAL = {"_hal[plasmac.cut-feed-rate]": 2000.0}  # as tests/interp/test_rs274_oracle.py defines it
TS_NS = 5_000_000
LIM = load_machine("linuxcnc").limits

#: every sample of ncfiles the G-code reader runs: the ones that move only in
#: XY (test_rs274_oracle.py checks that the reader refuses every other one);
#: test_the_list_is_every_xy_sample keeps the list complete
XY_SAMPLES = [
    "3D_Chips.ngc", "arcspiral.ngc", "cds.ngc", "comp-g1.ngc", "comp311.ngc", "comp311_2.ngc", "flowsnake.ngc",
    "gmoccapy_2_tools_with_cutter_radius_compensation.ngc", "plasmatest.ngc", "spiral.ngc", "systems.ngc", "toplevel.ngc",
] + [f"plasmac/{u}_{n}.ngc" for u in ("imperial", "metric") for n in (
    "air_scribe", "circles", "ihs_skip_thc_off", "ihs_skip_thc_on", "line", "material_change", "squares",
    "temporary_materials", "wrench")]

#: small enough for ruckig (one call per block) and toppra in the test suite
SMALL = ["comp-g1.ngc", "comp311_2.ngc", "gmoccapy_2_tools_with_cutter_radius_compensation.ngc", "toplevel.ngc",
         "plasmac/metric_squares.ngc", "plasmac/imperial_wrench.ngc", "plasmac/metric_circles.ngc",
         "plasmac/imperial_circles.ngc"]


def read(name: str):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return read_gcode(NCFILES / name, native_units="inch", tool_table=TOOLS,
                          defines=HAL if name.startswith("plasmac/") else None).program


def interp(prog, mode, lim=LIM):
    return Interpolator(prog, TS_NS, planner=PlannerConfig(mode, lim), settle_s=0.0)


def test_the_list_is_every_xy_sample():
    readable = []
    for p in sorted(NCFILES.rglob("*.ngc")):
        name = str(p.relative_to(NCFILES))
        try:
            read(name)
        except GCodeError:
            continue
        readable.append(name)
    assert sorted(readable) == sorted(XY_SAMPLES)


@pytest.mark.parametrize("mode", ["blend", "exact-stop"])
@pytest.mark.parametrize("name", XY_SAMPLES)
def test_linuxcnc_sample_keeps_the_limits_and_p(name, mode):
    prog = read(name)
    it = interp(prog, mode)
    assert_within_limits(it, LIM)
    # within the block's G64 P (the program's own, else the preset's) and Q
    assert np.all(distance_to_own_block(prog, it) <= block_tolerance(prog, it, LIM.path_tol_m) * (1 + 1e-9))
    if mode == "exact-stop":
        assert_exact_stops(prog, it)


@pytest.mark.parametrize("name", XY_SAMPLES)
def test_linuxcnc_sample_jerk_filtered_blend_keeps_jmax_and_p(name):
    """blend with jmax (a moving average of 3 samples, 2 amax/jmax = 10 ms at
    Ts = 5 ms): vmax, amax, jmax per axis and each block's P and Q. The
    plasmac samples set G64 P0.005 mm, below the 0.024 mm that window may
    round by, so they run at Ts = 1 ms with 2 amax/jmax = 2.7 ms (0.9 um)."""
    fine = name.startswith("plasmac/")
    lim = LIM.replace(jmax_m_s3=(1500.0, 2000.0) if fine else (400.0, 600.0))
    prog = read(name)
    it = Interpolator(prog, 1_000_000 if fine else TS_NS, planner=PlannerConfig("blend", lim), settle_s=0.0)
    assert it.plan.filter_samples == 3
    assert_within_limits(it, lim, jerk=True)
    assert np.all(distance_to_own_block(prog, it) <= block_tolerance(prog, it, LIM.path_tol_m) * (1 + 1e-9))


@pytest.mark.parametrize("name", SMALL)
def test_linuxcnc_sample_jerk_limited_exact_stop_keeps_jmax(name):
    lim = LIM.replace(jmax_m_s3=(40.0, 60.0))
    prog = read(name)
    it = interp(prog, "exact-stop", lim)
    assert_within_limits(it, lim, jerk=True)
    assert_exact_stops(prog, it)


toppra = pytest.importorskip("toppra")


@pytest.mark.parametrize("mode", ["blend", "exact-stop"])
@pytest.mark.parametrize("name", SMALL)
def test_linuxcnc_sample_cycle_time_within_10_percent_of_toppra(name, mode):
    """toppra on a 1 mm grid, at least 5 points per piece (its time converges
    from above: the lower bound 0.99 also bounds its discretisation)."""
    from cnc_interp.planner.reference import toppra_time_s

    pl = plan(read(name), PlannerConfig(mode, LIM))
    t_opt = toppra_time_s(pl, step_m=1e-3, min_points=5)
    assert pl.motion_time_s <= 1.10 * t_opt
    assert pl.motion_time_s >= 0.99 * t_opt
