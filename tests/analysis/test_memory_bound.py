"""The memory admission holds: a command run in a child process on
adversarial inputs either refuses before it allocates (one line with the
estimate, exit status 2) or stays within the estimate it admitted
(``estimate_bytes``: per sample and per segment, above the interpreter's
own footprint).
The peak is the child's ``ru_maxrss`` (``RUSAGE_CHILDREN`` of a wrapper
process of its own, so earlier children do not count)."""

import json
import math
import re
import subprocess
import sys
import textwrap

import pytest

from cnc_interp.interpolation.budget import estimate_bytes

pytestmark = [pytest.mark.slow, pytest.mark.timeout(120)]

# runs argv as a child and prints its exit status, stderr and peak RSS [bytes] as JSON
WRAP = textwrap.dedent("""
    import json, resource, subprocess, sys
    p = subprocess.run(sys.argv[1:], capture_output=True, text=True, timeout=60)
    peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss * 1024
    print(json.dumps({"rc": p.returncode, "out": p.stdout, "err": p.stderr, "peak": peak}))
""")
BATCH = [sys.executable, "-m", "cnc_analysis.cli.batch"]


def measured(*args):
    p = subprocess.run([sys.executable, "-c", WRAP, *BATCH, *args], capture_output=True, text=True, timeout=100)
    assert p.returncode == 0, p.stderr
    return json.loads(p.stdout)


def samples_of(out: str) -> int:
    return int(re.search(r"scheme \w+, (\d+) samples", out).group(1))


@pytest.fixture(scope="module")
def footprint():
    """The peak of a small run: the interpreter, numpy, scipy, numba and the project loaded."""
    r = measured("--diameter", "2", "--feed", "3000", "--no-plots")
    assert r["rc"] == 0, r["err"]
    return r["peak"], samples_of(r["out"])


@pytest.mark.parametrize("limit, says", [
    (("--amax", "1e-20"), r"samples .* needs about [\d.]+ (GB|MB) of memory"),
    # a jerk limit within MAX_RAMP_S moves a 10 mm circle in minutes (--jmax 0.01: 119 s of S-curve, 316,086 samples), so
    # the one that forbids motion is refused for its ramp before the samples are counted
    (("--jmax", "1e-20"), r"the jerk limit 1e-20 mm/s\^3 needs 3e\+23 s .* raise --jmax"),
], ids=["amax", "jmax"])
def test_a_planner_that_forbids_motion_is_refused_before_it_allocates(footprint, limit, says):
    """--planner exact-stop --amax 1e-20 asked numpy for 3 PiB (a traceback) before,
    --jmax 1e-20 7 PiB; a jerk limit whose ramp outlasts MAX_RAMP_S is refused for it."""
    r = measured("--diameter", "10", "--planner", "exact-stop", *limit, "--no-plots")
    err = r["err"].strip().splitlines()
    assert r["rc"] == 2 and len(err) == 1 and "Traceback" not in r["err"], r["err"]
    assert re.search(says, err[0]), err[0]
    assert r["peak"] < footprint[0] + 100e6  # refused before the samples were made


def test_an_admitted_planned_run_stays_within_its_estimate(footprint):
    """exact-stop at --amax 1e-3 mm/s^2: 1.4 million samples of a 10 mm circle."""
    base, n0 = footprint
    r = measured("--diameter", "10", "--planner", "exact-stop", "--amax", "1e-3", "--no-plots")
    assert r["rc"] == 0, r["err"]
    n = samples_of(r["out"])
    assert n > 10**6
    assert r["peak"] - base <= estimate_bytes(n - n0, 4)


def _polyline(path, n: int, r_mm: float):
    import ezdxf

    doc = ezdxf.new("R2010")
    doc.units = ezdxf.units.MM
    pts = [(r_mm * math.cos(2 * math.pi * i / n), r_mm * math.sin(2 * math.pi * i / n)) for i in range(n)]
    doc.modelspace().add_lwpolyline(pts, close=True)
    doc.saveas(path)
    return path


def test_a_fine_closed_polyline_stays_within_its_estimate(footprint, tmp_path):
    """20,000 points on R 20 mm (6 um edges: 300 segments within the servo lag
    of each sample; the contour error's pairs took 850 MB before they were
    evaluated in bounded passes; the estimate counts the segments beside
    the samples)."""
    base, n0 = footprint
    p = _polyline(tmp_path / "fine.dxf", 20_000, 20.0)
    r = measured("--program", str(p), "--join-tol", "0.001", "--no-plots")
    assert r["rc"] == 0, r["err"]
    n = samples_of(r["out"])
    assert r["peak"] - base <= estimate_bytes(n - n0, 20_000)


def test_an_o_word_loop_of_tiny_moves_stays_within_its_estimate(footprint, tmp_path):
    """10,000 moves of 1.4 um made by an O-word loop (a zigzag: about 1,400
    segments within the servo lag of each sample, the contour error's worst
    case of samples x window; a 10^6-move loop took 10.5 GB against an
    estimate of 3.0 GB before the pairs were evaluated in bounded passes)."""
    base, n0 = footprint
    n_moves = 10_000
    prog = tmp_path / "loop.ngc"
    prog.write_text(
        "G21 G90 G17\nG0 X0 Y0\nF2000\n#1=0\n"
        f"o100 while [#1 LT {n_moves}]\n  G1 X[#1*0.001] Y[[#1 MOD 2]*0.001]\n  #1=[#1+1]\no100 endwhile\nM2\n"
    )
    r = measured("--program", str(prog), "--no-plots")
    assert r["rc"] == 0, r["err"]
    assert f"({n_moves - 1} segments" in r["out"]
    n = samples_of(r["out"])
    assert r["peak"] - base <= estimate_bytes(n - n0, n_moves)


def test_cnc_gcode_of_a_huge_circle_stays_within_a_small_drawing_s_memory(tmp_path):
    """A circle of R 1e12 mm (a drawing in the wrong units): its containment
    polygon had 7e7 points, 8 GB and 88 s of cnc-gcode; now at most
    MAX_POLYLINE_POINTS per arc, the peak of a 10 mm circle's run plus 50 MB."""
    import ezdxf

    from cnc_interp.curves.edges import MAX_POLYLINE_POINTS, Edge

    def drawing(r_mm):
        doc = ezdxf.new("R2010")
        doc.units = ezdxf.units.MM
        doc.modelspace().add_circle((0.0, 0.0), r_mm)
        path = tmp_path / f"c{r_mm:g}.dxf"
        doc.saveas(path)
        return path

    gcode = [sys.executable, "-m", "cnc_interp.drawing.options"]
    runs = {}
    for r_mm in (10.0, 1e12):
        p = subprocess.run([sys.executable, "-c", WRAP, *gcode, str(drawing(r_mm))], capture_output=True, text=True,
                           timeout=100)
        runs[r_mm] = json.loads(p.stdout)
        out = runs[r_mm]["out"]
        assert runs[r_mm]["rc"] == 0 and ("G2" in out or "G3" in out), runs[r_mm]["err"]
    assert runs[1e12]["peak"] <= runs[10.0]["peak"] + 50e6
    # an ordinary arc keeps its 1 um chords; only a huge one is capped
    small = Edge((10.0, 0.0), (10.0, 0.0), (0.0, 0.0), 2 * math.pi, "c")
    assert len(small.polyline()) == math.ceil(2 * math.pi / (2 * math.acos(1 - 1e-3 / 10.0))) + 1
    huge = Edge((1e12, 0.0), (1e12, 0.0), (0.0, 0.0), 2 * math.pi, "c")
    assert len(huge.polyline()) == MAX_POLYLINE_POINTS
