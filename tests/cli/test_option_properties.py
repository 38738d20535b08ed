"""Property-based input fuzzing (hypothesis, pinned).

Random bytes and random token soup go into the G-code reader, the machine
YAML reader, the CSV/IGES point readers and the DXF reader (and blocks of
well-formed G-code words, most of which run, into the G-code reader); random
numbers go into every numeric option of cnc-batch, cnc-sim, cnc-replay,
cnc-study, cnc-compare, cnc-advise (--points) and cnc-gcode (the planner's,
cutter compensation's and DXF drawings' where they apply; cnc-study's sweep
and cnc-replay's graph are stubbed: only the checks before start are run).
The one property everywhere: the answer is a result, or a ``ValueError``
whose message is one line naming the file (and line) or the option; never
another exception (a traceback), and never longer than the stated bound
(hypothesis' deadline per example). Nothing here asserts what a reader
accepts, so the readers may change freely.
"""

import math
import warnings
from pathlib import Path

import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

import cnc_analysis.cli.offline  # noqa: E402,F401  (imported once here: the first example must not pay for it)
import cnc_analysis.cli.study  # noqa: E402,F401
import cnc_analysis.io.measured  # noqa: E402,F401
import cnc_bringup.runner  # noqa: E402,F401
import cnc_interp.rs274.reader  # noqa: E402,F401

BOUND_MS = 10_000  # no single input may take longer (the hang bound), on a loaded 2-core machine
FUZZ = settings(max_examples=50, deadline=BOUND_MS, derandomize=True,
                suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])


def one_line(msg: str) -> bool:
    return bool(msg.strip()) and "\n" not in msg.strip() and "Traceback" not in msg


# ------------------------------------------------------------ G-code

GCODE_TOKENS = ["G0", "G1", "G2", "G3", "G17", "G18", "G20", "G21", "G90", "G91", "G90.1", "G91.1", "G4", "G28",
                "X", "Y", "Z", "I", "J", "K", "R", "F", "P", "N", "M2", "M3", "M30", "T1", "S1000", "%", "(", ")",
                ";", " ", "\n", "\r\n", "\t", "-", "+", ".", "e", "1", "0", "10", "-5.5", "1e308", "nan", "inf",
                "0.0000001", "#1", "=", "[", "]", "*", "/", "O100", "é", "\x00", "\xff", "Ω"]


def _check_gcode(tmp_path: Path, data: bytes):
    """A program, or one printable line naming the file; a program's moves
    have a finite length and a feed > 0 (no cutting move runs at a default
    feed: LinuxCNC refuses G1 with zero feed rate). Returns the program or None."""
    from cnc_interp.rs274.reader import read_program

    p = tmp_path / "fuzz.ngc"
    p.write_bytes(data)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            prog = read_program(p)
        except ValueError as exc:
            msg = str(exc)
            assert one_line(msg) and msg.isprintable(), repr(msg)  # a NUL or binary byte is escaped, not echoed
            assert msg.startswith(f"{p}:"), msg  # names the file (and its line)
            return None
    assert prog.segments
    for s in prog.segments:
        assert math.isfinite(s.length) and s.length >= 0.0 and math.isfinite(s.feed_m_s) and s.feed_m_s > 0.0, s
    return prog


@FUZZ
@given(data=st.binary(max_size=400))
def test_gcode_reader_on_random_bytes(tmp_path, data):
    _check_gcode(tmp_path, data)


@FUZZ
@given(toks=st.lists(st.sampled_from(GCODE_TOKENS), max_size=80))
def test_gcode_reader_on_token_soup(tmp_path, toks):
    _check_gcode(tmp_path, "".join(toks).encode("utf-8", "surrogatepass"))


# Blocks of well-formed words after a valid start (a motion, coordinates, arc
# centre or radius, feed, a modal word): most such programs run, so the property
# is exercised on results too, not only on the first refusal.
COORD = st.one_of(st.integers(-60, 60).map(str), st.floats(-1e3, 1e3, allow_nan=False).map(lambda v: f"{v:.4f}"))
JUNK = st.sampled_from([""] * 60 + ["X[1/0]", "Ynan", "X1e999", "F0", "N5", "Q1", "R0", "I0 J0", "G33", "#1=[#1+1]"])
BLOCK = st.tuples(st.sampled_from(["", "G0", "G1", "G1", "G2", "G3", "G4 P0.1", "G91", "G90", "G20", "G21", "M3 S500",
                                   "M5"]),
                  *([st.one_of(st.just(""), COORD)] * 2),
                  st.one_of(st.tuples(COORD, COORD).map(lambda ij: f"I{ij[0]} J{ij[1]}"), COORD.map(lambda r: f"R{r}")),
                  st.one_of(st.just(""), st.just(""), st.floats(0.1, 1e5).map(lambda f: f"F{f:.3f}")), JUNK).map(
    lambda b: " ".join(w for w in (b[0], b[1] and f"X{b[1]}", b[2] and f"Y{b[2]}",
                                   b[3] if b[0] in ("G2", "G3") else "", *b[4:]) if w))


@FUZZ
@given(blocks=st.lists(BLOCK, max_size=12))
def test_gcode_reader_on_word_soup(tmp_path, blocks):
    text = "G21 G90 F1000\nG1 X1 Y1\n" + "".join(b + "\n" for b in blocks) + "M2\n"
    _check_gcode(tmp_path, text.encode())


# ------------------------------------------------------------ machine YAML

YAML_TOKENS = ["/**:", "ros__parameters:", "machine:", "x:", "y:", "name:", "fmax_mm_min:", "umax_v:", "r_ohm:",
               "kp_bit_per_m:", "ks_per_s:", "dac_bits:", "quadrature:", "cross_coupling:", "kcc:", "  ", "    ", "\n",
               "- ", "[", "]", "{", "}", ",", ":", "'", '"', "&a", "*a", "!!binary", "!!python/object", "10", "-1",
               "1e308", ".nan", ".inf", "fast", "true", "~", "0x10", "é", "\x00", "\t"]


def _check_yaml(tmp_path: Path, data: bytes):
    from cnc_analysis.model.machine import load_machine

    p = tmp_path / "fuzz.yaml"
    p.write_bytes(data)
    try:
        load_machine(p)
    except ValueError as exc:
        msg = str(exc)
        assert one_line(msg), msg
        assert "fuzz.yaml" in msg, msg


@FUZZ
@given(data=st.binary(max_size=400))
def test_machine_reader_on_random_bytes(tmp_path, data):
    _check_yaml(tmp_path, data)


@FUZZ
@given(toks=st.lists(st.sampled_from(YAML_TOKENS), max_size=60))
def test_machine_reader_on_token_soup(tmp_path, toks):
    _check_yaml(tmp_path, "".join(toks).encode("utf-8", "surrogatepass"))


@FUZZ
@given(key=st.sampled_from(["umax_v", "r_ohm", "kp_bit_per_m", "dac_bits", "quadrature", "ferror_limit_m", "ka"]),
       value=st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-10**30, 10**30),
                       st.text(max_size=8)))
@pytest.mark.slow
def test_machine_reader_on_one_bad_value_in_the_preset(tmp_path, key, value):
    import yaml

    from cnc_analysis.model.machine import preset_path

    doc = yaml.safe_load(preset_path("paper").read_text())
    doc["/**"]["ros__parameters"]["x"][key] = value
    _check_yaml(tmp_path, yaml.safe_dump(doc).encode())


# ------------------------------------------------------------ CSV / IGES points

CSV_TOKENS = ["x,y", "x;y", "1", "2.5", "-3", "1e300", "nan", "inf", ",", ";", "\t", " ", "\n", "#", "a", "é", "\x00"]
IGES_TOKENS = ["S", "G", "D", "P", "T", "      1", "116", "1H,", "1H;", "2HMM", ",", ";", "0.0", "1.5E1", "E", "D",
               "\n", " " * 8, " " * 64, "0000001", "       0", "x", "1H", "5H", "é"]


def _check_points(tmp_path: Path, data: bytes, suffix: str):
    from cnc_analysis.io.measured import read_points

    p = tmp_path / f"fuzz{suffix}"
    p.write_bytes(data)
    try:
        pts = read_points(p)
        assert pts.ndim == 2 and pts.shape[1] in (2, 3)
    except ValueError as exc:
        msg = str(exc)
        assert one_line(msg), msg
        assert f"fuzz{suffix}" in msg, msg


@FUZZ
@given(data=st.binary(max_size=400), suffix=st.sampled_from([".csv", ".igs"]))
def test_point_readers_on_random_bytes(tmp_path, data, suffix):
    _check_points(tmp_path, data, suffix)


@FUZZ
@given(toks=st.lists(st.sampled_from(CSV_TOKENS), max_size=80))
def test_csv_reader_on_token_soup(tmp_path, toks):
    _check_points(tmp_path, "".join(toks).encode(), ".csv")


@FUZZ
@given(toks=st.lists(st.sampled_from(IGES_TOKENS), max_size=80))
def test_iges_reader_on_token_soup(tmp_path, toks):
    _check_points(tmp_path, "".join(toks).encode(), ".igs")


# ------------------------------------------------------------ numeric options

NUMBERS = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0.0, -0.0, -1.0, 1e-300, 1e-9, 1e-3, 0.5, 1.0, 5.0, 44.0, 2000.0, 1e6, 1e9, 1e308, -1e308]),
)


def _num(v: float) -> str:
    return repr(float(v)) if math.isfinite(v) else ("nan" if math.isnan(v) else ("inf" if v > 0 else "-inf"))


@pytest.fixture
def small_memory(monkeypatch):
    """A 32 MB memory budget beside the working passes: any run larger than that is refused
    (quickly) instead of simulated."""
    from cnc_interp.interpolation import budget

    avail = int((budget.WORKING_BYTES + 32 * 10**6) / budget.USABLE_FRACTION)
    monkeypatch.setattr(budget, "available_bytes", lambda: avail)


RUN_OPTIONS = ["--diameter", "--feed", "--ts", "--chord-tol", "--accel", "--settle", "--kpy-ratio", "--kcc"]


def _prepare_batch(argv):
    """cnc-batch up to the simulation: options, machine, run spec and its interpolator."""
    import argparse

    from cnc_analysis.cli.option_checks import check_run_options
    from cnc_analysis.cli.run_args import (
        add_run_arguments,
        cross_coupling_from_args,
        machine_from_args,
        run_spec_from_args,
    )

    ap = argparse.ArgumentParser()
    add_run_arguments(ap)
    args = ap.parse_args(argv)
    check_run_options(args)
    m = machine_from_args(args)
    cross_coupling_from_args(args)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        run_spec_from_args(args, m.blu_m).interpolator  # noqa: B018


@settings(FUZZ, max_examples=30)
@given(option=st.sampled_from(RUN_OPTIONS), value=NUMBERS)
def test_every_numeric_run_option_gives_a_run_or_one_line(small_memory, option, value):
    argv = [f"{option}={_num(value)}"]  # the = form: argparse reads "-1e+16" after a space as an option
    if option == "--ts":
        argv += ["--ts-rule", "fixed"]
    if option == "--chord-tol":
        argv += ["--ts-rule", "chord"]
    try:
        _prepare_batch(argv)
    except ValueError as exc:
        msg = str(exc)
        assert one_line(msg), msg
        assert option in msg or "samples" in msg or "Ts" in msg or "axis" in msg, msg


@settings(FUZZ, max_examples=20)
@given(window=st.integers(-10**6, 10**6), timeout=NUMBERS, domain=st.integers(-1000, 1000))
def test_cnc_sim_graph_options_are_checked_before_start(small_memory, tmp_path, window, timeout, domain):
    """--window, --timeout, --domain-id: refused with one line naming the
    option, or accepted (the run is not started here)."""
    from cnc_analysis.cli.option_checks import check_number
    from cnc_bringup import runner

    args = runner.parse_args([f"--window={window}", f"--timeout={_num(timeout)}", f"--domain-id={domain}",
                              "--diameter", "10", "--feed", "3000", "--ts-rule", "fixed", "--ts", "1"])
    for name, check in (("--window/--timeout", lambda: runner.prepare(args)),
                        ("--domain-id", lambda: runner.check_domain_id(args.domain_id))):
        try:
            check()
        except ValueError as exc:
            msg = str(exc)
            assert one_line(msg) and any(o in msg for o in name.split("/")), msg
    del check_number


@FUZZ
@given(spec=st.tuples(NUMBERS, NUMBERS, st.integers(-5, 10**9)) | st.lists(NUMBERS, max_size=5),
       name=st.sampled_from(["kpy_ratio", "kp_scale", "ks_per_s", "feed_mm_min", "ts_ms", "kff", "kaff", "kcc"]))
def test_study_sweep_values_give_a_sweep_or_one_line(spec, name):
    from cnc_analysis.cli.study import MAX_CONFIGS, parse_sweep

    text = f"{name}=" + (":".join([_num(spec[0]), _num(spec[1]), str(spec[2])]) if isinstance(spec, tuple)
                         else ",".join(_num(v) for v in spec))
    try:
        n, vals = parse_sweep(text)
        assert n == name and 1 <= len(vals) <= MAX_CONFIGS
    except ValueError as exc:
        assert one_line(str(exc)) and name in str(exc), str(exc)


@settings(FUZZ, max_examples=20)
@given(diameter=NUMBERS, cx=NUMBERS, cy=NUMBERS)
def test_compare_diameter_and_center_give_a_comparison_or_one_line(tmp_path, capsys, diameter, cx, cy):
    """cnc-compare of a measured circle with itself: --diameter and --center."""
    import numpy as np

    from cnc_analysis.cli.offline import compare_main
    from cnc_analysis.io.measured import write_csv_points

    cloud = tmp_path / "c.csv"
    if not cloud.exists():
        a = np.linspace(0, 2 * np.pi, 90, endpoint=False)
        write_csv_points(cloud, np.column_stack([22 * np.cos(a), 22 * np.sin(a)]) + 0.001 * np.sin(3 * a)[:, None])
    rc = compare_main([str(cloud), str(cloud), f"--diameter={_num(diameter)}", f"--center={_num(cx)},{_num(cy)}"])
    err = capsys.readouterr().err
    assert rc in (0, 2)
    if rc == 2:
        assert one_line(err) and ("--diameter" in err or "--center" in err or "c.csv" in err), err


# ------------------------------------------------------------ DXF

DXF_TOKENS = ["0\n", "SECTION\n", "ENDSEC\n", "EOF\n", "2\n", "ENTITIES\n", "HEADER\n", "LINE\n", "ARC\n", "CIRCLE\n",
              "LWPOLYLINE\n", "SPLINE\n", "8\n", "0\n", "10\n", "20\n", "11\n", "21\n", "40\n", "50\n", "51\n", "70\n",
              "90\n", "42\n", "1\n", "-1\n", "0.5\n", "1e308\n", "nan\n", "inf\n", "$INSUNITS\n", "4\n", "999\n", " ",
              "\r\n", "é", "\x00", "\xff"]


def _check_dxf(tmp_path: Path, data: bytes):
    """A program, or one printable line naming the drawing; never an ezdxf
    exception or a traceback."""
    from cnc_interp.runspec import read_dxf_program

    p = tmp_path / "fuzz.dxf"
    p.write_bytes(data)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            prog = read_dxf_program(p)
        except ValueError as exc:
            msg = str(exc)
            assert one_line(msg) and msg.isprintable(), repr(msg)
            assert "fuzz.dxf" in msg, msg
            return
    for s in prog.segments:
        assert math.isfinite(s.length) and math.isfinite(s.feed_m_s) and s.feed_m_s > 0.0, s


@FUZZ
@given(data=st.binary(max_size=400))
def test_dxf_reader_on_random_bytes(tmp_path, data):
    _check_dxf(tmp_path, data)


@FUZZ
@given(toks=st.lists(st.sampled_from(DXF_TOKENS), max_size=120))
def test_dxf_reader_on_token_soup(tmp_path, toks):
    _check_dxf(tmp_path, ("0\nSECTION\n2\nENTITIES\n" + "".join(toks) + "0\nENDSEC\n0\nEOF\n").encode())


# ------------------------------------------------------------ the other numeric options

SMALL_RUN = ["--diameter", "10", "--feed", "3000", "--ts-rule", "fixed", "--ts", "1"]
PROGRAMS = Path(__file__).resolve().parents[2] / "src" / "cnc_bringup" / "cnc_bringup" / "programs"
KERF_NGC = "G21 G90 G0 X0 Y0\nG41 G1 X10 F1000\nY10\nX0\nY0\nG40 G1 X-1\nM2\n"


def _context(option: str, tmp_path: Path) -> list[str]:
    """What makes ``option`` matter: the planner for its limits, a program
    with G41 for --kerf, a drawing for the DXF options."""
    if option in ("--blend-tol", "--naive-tol", "--amax", "--jmax", "--lookahead"):
        return ["--planner", "blend", *SMALL_RUN]
    if option == "--kerf":
        p = tmp_path / "kerf.ngc"
        p.write_text(KERF_NGC)
        return ["--program", str(p)]
    if option.startswith(("--dxf-", "--join-", "--lead-")):
        return ["--program", str(PROGRAMS / "laser_plate.dxf")]
    return []


PLANNER_DXF_OPTIONS = ["--blend-tol", "--naive-tol", "--amax", "--jmax", "--kerf", "--dxf-tol", "--join-tol",
                       "--lead-in", "--lead-out"]


@pytest.mark.slow
@settings(FUZZ, max_examples=40)
@given(option=st.sampled_from(PLANNER_DXF_OPTIONS), value=NUMBERS)
def test_planner_kerf_and_dxf_options_give_a_run_or_one_line(small_memory, tmp_path, option, value):
    """The numeric options of the planner, of cutter compensation and of DXF
    drawings, each where it applies."""
    try:
        _prepare_batch([f"{option}={_num(value)}", *_context(option, tmp_path)])
    except ValueError as exc:
        msg = str(exc)
        assert one_line(msg), msg
        assert option in msg or "samples" in msg or "Ts" in msg or "axis" in msg or "laser_plate" in msg \
            or "kerf.ngc" in msg, msg


@settings(FUZZ, max_examples=20)
@given(value=st.integers(-10**9, 10**9))
def test_lookahead_gives_a_run_or_one_line(small_memory, value):
    try:
        _prepare_batch([f"--lookahead={value}", "--planner", "blend", *SMALL_RUN])
    except ValueError as exc:
        assert one_line(str(exc)) and "--lookahead" in str(exc), str(exc)


@settings(FUZZ, max_examples=20)
@given(value=NUMBERS)
def test_max_late_fraction_is_checked_before_start(small_memory, value):
    from cnc_bringup import runner

    args = runner.parse_args([f"--max-late-fraction={_num(value)}", "--mode", "realtime", "--diameter", "10",
                              "--feed", "3000", "--ts-rule", "fixed", "--ts", "1"])
    try:
        runner.prepare(args)
    except ValueError as exc:
        assert one_line(str(exc)) and "--max-late-fraction" in str(exc), str(exc)


# ------------------------------------------------------------ cnc-gcode, cnc-advise, cnc-study, cnc-replay options


def _one_line_naming(err: str, *names: str) -> bool:
    """The error lines of stderr (warnings aside): exactly one, naming one of ``names``."""
    lines = [ln for ln in err.splitlines() if ln.strip() and ": warning: " not in ln]
    return len(lines) == 1 and one_line(lines[0]) and any(n in lines[0] for n in names)


@pytest.fixture(scope="module")
def small_dxf(tmp_path_factory):
    """A plate with a hole and an elliptic cut-out (so --dxf-tol matters): cheap to read."""
    import ezdxf

    p = tmp_path_factory.mktemp("dxf") / "plate.dxf"
    doc = ezdxf.new()
    doc.header["$INSUNITS"] = 4
    msp = doc.modelspace()
    msp.add_lwpolyline([(0, 0), (40, 0), (40, 30), (0, 30)], close=True)
    msp.add_circle((10, 15), 4)
    msp.add_ellipse((28, 15), major_axis=(6, 0), ratio=0.5)
    doc.saveas(p)
    return p


GCODE_OPTIONS = ["--feed", "--dxf-tol", "--join-tol", "--kerf", "--lead-in", "--lead-out"]


@settings(FUZZ, max_examples=30)
@given(option=st.sampled_from(GCODE_OPTIONS), value=NUMBERS, lead=st.sampled_from(["line", "arc"]))
def test_cnc_gcode_options_give_gcode_or_one_line(small_dxf, capsys, option, value, lead):
    from cnc_interp.drawing.options import gcode_main

    rc = gcode_main([str(small_dxf), f"{option}={_num(value)}", "--lead", lead])
    err = capsys.readouterr().err
    assert rc in (0, 2)
    if rc == 2:
        assert _one_line_naming(err, option, "plate.dxf"), err


@pytest.fixture(scope="module")
def circle_cloud(tmp_path_factory):
    import numpy as np

    from cnc_analysis.io.measured import write_csv_points

    p = tmp_path_factory.mktemp("cloud") / "c.csv"
    a = np.linspace(0, 2 * np.pi, 180, endpoint=False)
    r = 22 + 0.004 * np.cos(2 * a - np.pi / 2)
    write_csv_points(p, np.column_stack([r * np.cos(a), r * np.sin(a)]))
    return p


ADVISE_OPTIONS = ["--known-ks", "--diameter", "--feed", "--ts"]


@settings(FUZZ, max_examples=25)
@given(option=st.sampled_from(ADVISE_OPTIONS), value=NUMBERS, cx=NUMBERS)
def test_cnc_advise_points_options_give_advice_or_one_line(small_memory, circle_cloud, capsys, option, value, cx):
    """cnc-advise --points: --known-ks, --center and the test's --diameter, --feed, --ts."""
    from cnc_analysis.cli.advise import main

    argv = ["--points", str(circle_cloud), "--no-verify", f"{option}={_num(value)}", f"--center={_num(cx)},0"]
    if option == "--ts":
        argv += ["--ts-rule", "fixed"]
    rc = main(argv)
    err = capsys.readouterr().err
    assert rc in (0, 2)
    if rc == 2:
        assert _one_line_naming(err, option, "--center", "c.csv", "Ts", "axis"), err


class _Started(Exception):
    """The study got past its checks (the sweep itself is not run here)."""


STUDY_OPTIONS = ["--diameter", "--feed", "--ts", "--kcc", "--dxf-tol", "--join-tol", "--kerf", "--lead-in",
                 "--lead-out"]


@pytest.mark.slow
@settings(FUZZ, max_examples=30)
@given(option=st.sampled_from(STUDY_OPTIONS), value=NUMBERS)
def test_cnc_study_options_give_a_study_or_one_line(monkeypatch, small_dxf, capsys, option, value):
    """cnc-study's own numeric options (the sweep values have their own
    property): refused with one line, or the study starts (stubbed here,
    after building the drawing's program at the study's feed)."""
    from cnc_analysis.cli import study

    def started(machine, sweeps, **kw):
        if kw.get("program_for_feed"):
            kw["program_for_feed"](kw["feed_mm_min"])
        raise _Started

    monkeypatch.setattr(study, "run_study", started)
    argv = [f"{option}={_num(value)}", "--sweep", "kpy_ratio=1,1.2"]
    if option.startswith(("--dxf-", "--join-", "--lead-", "--kerf")):
        argv += ["--program", str(small_dxf)]
    try:
        rc = study.main(argv)
    except _Started:
        return
    err = capsys.readouterr().err
    assert rc == 2 and _one_line_naming(err, option, "plate.dxf"), err


@pytest.fixture(scope="module")
def small_bag(tmp_path_factory):
    """A bag as cnc-batch --bag writes it (10 mm circle, Ts 1 ms)."""
    from cnc_analysis.io.bag_writer import write_result_bag
    from cnc_analysis.model.machine import load_machine
    from cnc_analysis.simulation.batch import simulate
    from cnc_interp.program.geometry import circle_program
    from cnc_interp.runspec import InterpOptions, ProgramSource, RunSpec

    m = load_machine("mismatched")
    spec = RunSpec(ProgramSource.circle(10.0, 3000.0), InterpOptions(ts_rule="fixed", ts_s=1e-3, settle_s=0.05),
                   m.blu_m, mode="batch")
    r = simulate(circle_program(10.0, 3000.0), m, ts_rule="fixed", ts_s=1e-3, settle_s=0.05)
    return write_result_bag(r, spec, tmp_path_factory.mktemp("bags") / "bag")


REPLAY_OPTIONS = ["--kpy-ratio", "--kcc", "--timeout"]


@settings(FUZZ, max_examples=12)
@given(option=st.sampled_from(REPLAY_OPTIONS), value=NUMBERS, window=st.integers(-10**6, 10**6))
def test_cnc_replay_options_are_checked_before_start(monkeypatch, small_bag, capsys, option, value, window):
    """cnc-replay --kpy-ratio, --kcc, --timeout, --window: refused with one
    line naming the option, or the graph would start (stubbed here)."""
    from cnc_bringup import runner

    monkeypatch.setattr(runner, "execute", lambda *a, **kw: 0)
    rc = runner.replay_main([str(small_bag), f"{option}={_num(value)}", f"--window={window}"])
    err = capsys.readouterr().err
    assert rc in (0, 2)
    if rc == 2:
        assert _one_line_naming(err, option, "--window", "Ts", "axis", "unstable"), err
