"""Measured contours: CSV and IGES point clouds, their circle metrics, and a
comparison with a simulated run.

What a user brings from the CMM (the paper's Fig. 8: the 44 mm circle scanned
to an IGES "point cloud") or from any other measurement:

- CSV: one point a line, ``x, y`` [mm] (a third column, z, is ignored);
  comma, semicolon, tab or space separated; an optional header line (columns
  named ``x`` and ``y`` are then used, else the first two); ``#`` comment
  lines; with ``;`` as separator a decimal comma is accepted.
- IGES 5.x fixed 80-column format: point entities (type 116), optionally
  under a transformation matrix (type 124, form 0); units and scale from the
  Global section; every other entity is skipped.

Points are returned in metres as an (N, 2) array. Errors are
:class:`MeasuredDataError` naming the file and the line.

Radial deviation here is ``dr(theta) = r(theta) - R_nominal`` about the
least-squares centre (ISO 230-4), the programmed circle being ``dr = 0``.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

from cnc_analysis.metrics.iso230 import CircleMetrics, circle_metrics, fit_circle, radial_profile
from cnc_analysis.metrics.summary import circle_samples
from cnc_base.files import write_atomic
from cnc_interp.program.geometry import MM
from cnc_interp.program.textfile import read_text

#: IGES Global field 14 (units flag) -> metres per unit
IGES_UNITS_M = {
    1: 0.0254,
    2: 1e-3,
    4: 0.3048,
    5: 1609.344,
    6: 1.0,
    7: 1000.0,
    8: 0.0254e-3,
    9: 1e-6,
    10: 1e-2,
    11: 0.0254e-6,
}
#: IGES Global field 15 (units name), used when the flag is 3
IGES_UNIT_NAMES_M = {
    "IN": 0.0254,
    "INCH": 0.0254,
    "MM": 1e-3,
    "FT": 0.3048,
    "MI": 1609.344,
    "M": 1.0,
    "KM": 1000.0,
    "MIL": 0.0254e-3,
    "UM": 1e-6,
    "CM": 1e-2,
    "UIN": 0.0254e-6,
}


class MeasuredDataError(ValueError):
    """A measured-data file that cannot be read; names the file and line."""

    def __init__(self, source: str, line_no: int, message: str):
        self.source, self.line_no, self.message = source, int(line_no), message
        super().__init__(f"{source}:{line_no}: {message}" if line_no else f"{source}: {message}")


MAX_COORD_M = 1e3  # 1 km: no machine coordinate is larger (and 1e300 overflows the fit)


def _check_points(pts: np.ndarray, src: str) -> np.ndarray:
    """At least 3 finite points of machine size that span a plane: a circle
    can be fitted (identical or collinear points have no circle)."""
    if pts.shape[0] < 3:
        raise MeasuredDataError(src, 0, f"needs at least 3 points, found {pts.shape[0]}")
    xy = pts[:, :2]
    if not np.isfinite(xy).all():
        raise MeasuredDataError(src, 0, "holds coordinates that are not finite numbers (nan, inf)")
    big = float(np.max(np.abs(xy)))
    if big > MAX_COORD_M:
        raise MeasuredDataError(
            src,
            0,
            f"holds a coordinate of {big * 1e3:.3g} mm: beyond any machine "
            f"(|x|, |y| <= {MAX_COORD_M * 1e3:g} mm); is the unit right?",
        )
    q = xy - xy.mean(axis=0)
    sv = np.linalg.svd(q, compute_uv=False)
    if sv[0] <= 1e-12:  # all within a picometre
        raise MeasuredDataError(src, 0, f"all {pts.shape[0]} points are the same point: there is no circle to fit")
    if sv[1] <= 1e-9 * sv[0]:
        raise MeasuredDataError(
            src, 0, f"all {pts.shape[0]} points lie on one straight line: there is no circle to fit"
        )
    return pts


# ----------------------------------------------------------------------------
# CSV


def parse_csv_points(text: str, name: str = "<string>") -> np.ndarray:
    """Points (N, 2) [m] from CSV text of x, y in mm (see the module docstring)."""
    rows = []
    col_x, col_y = 0, 1
    first = True
    for n, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line or line.startswith("#") or line.startswith("//"):
            continue
        if ";" in line:  # European CSV: ';' separates, ',' may be the decimal mark
            fields = [f.strip().replace(",", ".") for f in line.split(";")]
        elif "," in line:
            fields = [f.strip() for f in line.split(",")]
        else:
            fields = line.split()
        need = max(col_x, col_y) + 1
        try:
            if len(fields) < need:
                raise ValueError
            vals = [float(f) for f in fields[:need]]
        except ValueError:
            if first and any(re.search(r"[A-Za-z_]", f) for f in fields):
                names = [f.strip().strip('"').strip("'").lower() for f in fields]
                if "x" in names and "y" in names:
                    col_x, col_y = names.index("x"), names.index("y")
                first = False
                continue  # the header line
            raise MeasuredDataError(
                name, n, f"expected numbers x, y [mm] (comma, semicolon or space separated), got {raw.strip()[:40]!r}"
            ) from None
        first = False
        x, y = vals[col_x], vals[col_y]
        if not (math.isfinite(x) and math.isfinite(y)):
            raise MeasuredDataError(name, n, f"x, y must be finite numbers [mm], got {raw.strip()[:40]!r}")
        rows.append((x, y))
    pts = np.asarray(rows, dtype=float).reshape(-1, 2) * MM
    return _check_points(pts, name)


def read_csv_points(path) -> np.ndarray:
    """Points (N, 2) [m] from a CSV file of x, y in mm."""
    return parse_csv_points(read_text(path, what="point cloud", error=MeasuredDataError), str(path))


def write_csv_points(path, pts_mm) -> None:
    """Write points (N, 2) [mm] as CSV with an ``x,y`` header (12 significant
    digits; for tests and exports)."""
    p = np.asarray(pts_mm, dtype=float).reshape(-1, 2)
    lines = ["x,y"] + [f"{x:.12g},{y:.12g}" for x, y in p]
    write_atomic(path, "\n".join(lines) + "\n", "point cloud")


# ----------------------------------------------------------------------------
# IGES (fixed 80-column ASCII form)


def _iges_float(text: str, src: str, line_no: int, what: str) -> float:
    t = text.strip().upper().replace("D", "E")
    try:
        v = float(t)
    except ValueError:
        raise MeasuredDataError(src, line_no, f"{what}: {text.strip()!r} is not a number") from None
    if not math.isfinite(v):
        raise MeasuredDataError(src, line_no, f"{what}: {text.strip()!r} is not finite")
    return v


_HOLLERITH_RE = re.compile(r"\s*(\d+)H")


def _split_params(data: str, pdelim: str, rdelim: str) -> list[str]:
    """Fields of one parameter record, up to the record delimiter; Hollerith
    strings (``nH...``) may contain either delimiter."""
    if "H" not in data.upper():  # numbers only: the common, fast case
        return data.split(rdelim, 1)[0].split(pdelim)
    out, cur, i = [], "", 0
    while i < len(data):
        ch = data[i]
        if ch in (pdelim, rdelim):
            out.append(cur)
            cur = ""
            if ch == rdelim:
                return out
            i += 1
            continue
        m = _HOLLERITH_RE.match(data, i) if not cur.strip() else None
        if m:
            end = m.end() + int(m.group(1))
            cur += data[i:end]
            i = end
            continue
        cur += ch
        i += 1
    out.append(cur)
    return out


def _hollerith(field: str) -> str:
    m = re.match(r"\s*(\d+)H", field)
    return field[m.end() : m.end() + int(m.group(1))] if m else field.strip()


def _global_delimiters(gdata: str) -> tuple[str, str]:
    """Parameter and record delimiters from the start of the Global section."""
    s = gdata
    pos = 0

    def one(default, other=None):
        nonlocal pos
        while pos < len(s) and s[pos] == " ":
            pos += 1
        m = re.match(r"1H(.)", s[pos:])
        if m:
            pos += 3
            return m.group(1)
        return default

    pd = one(",")
    # after field 1 comes the parameter delimiter (or the record delimiter)
    if pos < len(s) and s[pos] == pd:
        pos += 1
    rd = one(";")
    return pd, rd


@dataclass(frozen=True)
class IgesPoints:
    """Points read from an IGES file (coordinates in metres)."""

    xyz_m: np.ndarray  # (N, 3)
    unit_m: float  # metres per model unit, including the scale
    units_flag: int
    skipped: dict  # entity type -> count, for entities that are not points

    @property
    def xy_m(self) -> np.ndarray:
        return self.xyz_m[:, :2].copy()


def parse_iges(text: str, name: str = "<string>") -> IgesPoints:
    """Point entities (type 116) of a fixed-format IGES file.

    Directory Entry lines ('D' in column 73) come in pairs: entity type
    (columns 1-8), parameter data pointer (9-16) and transformation matrix
    pointer (49-56) on the first, parameter line count (25-32) on the second.
    Parameter data ('P') lines carry the record in columns 1-64; records may
    span lines. Delimiters, units flag (Global field 14), unit name (15) and
    model space scale (13, model = scale * real world) come from the Global
    section ('G').
    """
    sections: dict[str, list[tuple[int, str]]] = {"S": [], "G": [], "D": [], "P": [], "T": []}
    order = "SGDPT"
    last = 0
    for n, raw in enumerate(text.splitlines(), start=1):
        if not raw.strip():
            continue
        line = raw.rstrip("\r\n").ljust(80)
        if len(line) > 80 and line[80:].strip():
            raise MeasuredDataError(
                name, n, f"line is longer than 80 columns ({len(line.rstrip())}): not a fixed-format IGES file"
            )
        sec = line[72]
        if sec == "C" or sec == "B":
            raise MeasuredDataError(
                name, n, f"{'compressed' if sec == 'C' else 'binary'} IGES is not supported; export fixed-format ASCII"
            )
        if sec not in sections:
            raise MeasuredDataError(name, n, f"column 73 must be S, G, D, P or T (the section), got {sec!r}")
        k = order.index(sec)
        if k < last:
            raise MeasuredDataError(
                name, n, f"section {sec} after section {order[last]}: sections must come in the order S, G, D, P, T"
            )
        last = k
        sections[sec].append((n, line))
    for sec in "GDP":
        if not sections[sec]:
            raise MeasuredDataError(
                name,
                0,
                f"no {dict(G='Global', D='Directory Entry', P='Parameter Data')[sec]} section: not an IGES file",
            )

    # Global section
    gdata = "".join(l[:72] for _, l in sections["G"])
    g_line = sections["G"][0][0]
    pd, rd = _global_delimiters(gdata)
    gfields = _split_params(gdata, pd, rd)
    # the delimiter fields themselves are Hollerith '1H,' or empty
    scale = 1.0
    flag = 2
    if len(gfields) >= 13 and gfields[12].strip():
        scale = _iges_float(gfields[12], name, g_line, "Global field 13 (model space scale)")
        if scale <= 0:
            raise MeasuredDataError(name, g_line, f"Global field 13 (model space scale) must be > 0, got {scale}")
    if len(gfields) >= 14 and gfields[13].strip():
        flag = int(_iges_float(gfields[13], name, g_line, "Global field 14 (units flag)"))
    if flag == 3:
        uname = _hollerith(gfields[14]).strip().upper() if len(gfields) >= 15 else ""
        if uname not in IGES_UNIT_NAMES_M:
            raise MeasuredDataError(name, g_line, f"Global field 15: unknown unit name {uname!r}")
        unit = IGES_UNIT_NAMES_M[uname]
    elif flag in IGES_UNITS_M:
        unit = IGES_UNITS_M[flag]
    else:
        raise MeasuredDataError(name, g_line, f"Global field 14: unknown units flag {flag}")
    unit_m = unit / scale

    # Parameter Data lines by sequence number
    p_lines: dict[int, tuple[int, str]] = {}
    for n, l in sections["P"]:
        try:
            seq = int(l[73:80])
        except ValueError:
            raise MeasuredDataError(name, n, f"columns 74-80 must hold the sequence number, got {l[73:80]!r}") from None
        p_lines[seq] = (n, l)

    # Directory Entry pairs
    d = sections["D"]
    if len(d) % 2:
        raise MeasuredDataError(name, d[-1][0], "the Directory Entry section must have two lines per entity")
    entities = {}
    for i in range(0, len(d), 2):
        (n1, l1), (n2, l2) = d[i], d[i + 1]

        def field(l, k, n, what):
            t = l[8 * k : 8 * k + 8].strip()
            if not t:
                return 0
            try:
                return int(t)
            except ValueError:
                raise MeasuredDataError(
                    name, n, f"Directory Entry {what} (columns {8 * k + 1}-{8 * k + 8}) must be an integer, got {t!r}"
                ) from None

        try:
            seq = int(l1[73:80])
        except ValueError:
            raise MeasuredDataError(
                name, n1, f"columns 74-80 must hold the sequence number, got {l1[73:80]!r}"
            ) from None
        etype = field(l1, 0, n1, "entity type")
        if field(l2, 0, n2, "entity type") != etype:
            raise MeasuredDataError(name, n2, f"second Directory Entry line has another entity type than line {n1}")
        entities[seq] = dict(
            type=etype,
            pd=field(l1, 1, n1, "parameter data pointer"),
            tm=field(l1, 6, n1, "transformation matrix pointer"),
            count=field(l2, 3, n2, "parameter line count"),
            form=field(l2, 4, n2, "form number"),
            line=n1,
        )

    def params(de: int, ent: dict) -> tuple[list[str], int]:
        first = ent["pd"]
        cnt = max(ent["count"], 1)
        if first not in p_lines:
            raise MeasuredDataError(name, ent["line"], f"parameter data pointer {first} points to no P line")
        n0 = p_lines[first][0]
        chunks = []
        for s in range(first, first + cnt):
            if s not in p_lines:
                raise MeasuredDataError(name, n0, f"parameter record of entity D{de} runs past the last P line")
            chunks.append(p_lines[s][1][:64])
        f = _split_params("".join(chunks), pd, rd)
        try:
            t = int(_iges_float(f[0], name, n0, "entity type"))
        except MeasuredDataError:
            t = None
        if t != ent["type"]:
            raise MeasuredDataError(
                name, n0, f"parameter record starts with {f[0].strip()!r}, not the entity type {ent['type']} of D{de}"
            )
        return f, n0

    def transform(de: int, depth=0):
        if de == 0:
            return np.eye(3), np.zeros(3)
        ent = entities.get(de)
        if ent is None or ent["type"] != 124:
            raise MeasuredDataError(name, 0, f"transformation matrix pointer {de} does not point to an entity 124")
        if ent["form"] not in (0, 1) or depth > 16:
            raise MeasuredDataError(name, ent["line"], f"transformation matrix form {ent['form']} is not supported")
        f, n0 = params(de, ent)
        v = [_iges_float(x, name, n0, "transformation matrix") for x in f[1:13]]
        if len(v) < 12:
            raise MeasuredDataError(name, n0, "transformation matrix (124) needs 12 numbers")
        m = np.array(v).reshape(3, 4)
        r2, t2 = transform(ent["tm"], depth + 1)
        return r2 @ m[:, :3], r2 @ m[:, 3] + t2

    pts: list = []
    skipped: dict = {}
    for de, ent in entities.items():
        if ent["type"] != 116:
            if ent["type"] != 124:
                skipped[ent["type"]] = skipped.get(ent["type"], 0) + 1
            continue
        f, n0 = params(de, ent)
        if len(f) < 4:
            raise MeasuredDataError(name, n0, f"point entity D{de} needs x, y, z, got {len(f) - 1} parameter(s)")
        xyz = np.array(
            [_iges_float(f[k], name, n0, f"point D{de} {'xyz'[k - 1]}") if f[k].strip() else 0.0 for k in (1, 2, 3)]
        )
        if ent["tm"]:
            r, t = transform(ent["tm"])
            xyz = r @ xyz + t
        pts.append(xyz)
    if not pts:
        found = ", ".join(f"{k} x{v}" for k, v in sorted(skipped.items())) or "none"
        raise MeasuredDataError(name, 0, f"no point entities (type 116) found; entity types present: {found}")
    return IgesPoints(np.asarray(pts) * unit_m, unit_m, flag, skipped)


def parse_iges_points(text: str, name: str = "<string>") -> np.ndarray:
    """Points (N, 2) [m] of the point entities of IGES text (z ignored)."""
    return _check_points(parse_iges(text, name).xy_m, name)


def read_iges_points(path) -> np.ndarray:
    """Points (N, 2) [m] of the point entities (type 116) of an IGES file."""
    return parse_iges_points(read_text(path, what="point cloud", error=MeasuredDataError), str(path))


def _hstr(s: str) -> str:
    return f"{len(s)}H{s}"


def _pack(fields: list[str], width: int) -> list[str]:
    """Fields (each ending in its delimiter) packed into lines of ``width``."""
    lines, cur = [], ""
    for f in fields:
        if cur and len(cur) + len(f) > width:
            lines.append(cur)
            cur = ""
        while len(f) > width:  # only long strings; IGES lets them continue
            lines.append(f[:width])
            f = f[width:]
        cur += f
    if cur:
        lines.append(cur)
    return lines


def write_iges_points(path, pts_mm, *, units: str = "mm", z_mm: float = 0.0) -> None:
    """Write points (N, 2) [mm] (or (N, 3)) as point entities (type 116) of a
    fixed-format IGES 5.3 file; ``units`` 'mm' or 'inch' (coordinates are
    then converted to inches)."""
    p = np.asarray(pts_mm, dtype=float)
    if p.ndim != 2 or p.shape[1] not in (2, 3) or p.shape[0] == 0:
        raise ValueError(f"pts_mm must be (N, 2) or (N, 3), got shape {p.shape}")
    if p.shape[1] == 2:
        p = np.column_stack([p, np.full(len(p), float(z_mm))])
    if units == "mm":
        flag, uname, k = 2, "MM", 1.0
    elif units == "inch":
        flag, uname, k = 1, "INCH", 1.0 / 25.4
    else:
        raise ValueError(f"units must be 'mm' or 'inch', got {units!r}")
    p = p * k
    stamp = datetime.now(UTC).strftime("%Y%m%d.%H%M%S")
    fname = Path(path).name
    maxc = float(np.max(np.abs(p))) or 1.0
    g = [
        _hstr(","),
        _hstr(";"),
        _hstr("cnc_analysis point cloud"),
        _hstr(fname),
        _hstr("cnc_analysis"),
        _hstr("cnc_analysis.measured"),
        "32",
        "38",
        "6",
        "308",
        "15",
        _hstr("cnc_analysis point cloud"),
        "1.0",
        str(flag),
        _hstr(uname),
        "1",
        "1.0",
        _hstr(stamp),
        "1.0E-6",
        f"{maxc:.6G}",
        _hstr("cnc_analysis"),
        _hstr("cnc_contouring"),
        "11",
        "0",
        _hstr(stamp),
    ]
    g_lines = _pack([f + "," for f in g[:-1]] + [g[-1] + ";"], 72)
    s_lines = [
        f"Point cloud: {len(p)} point entities (116), {uname}",
        "written by cnc_analysis.measured.write_iges_points",
    ]
    d_lines: list = []
    p_lines: list = []
    for i, (x, y, z) in enumerate(p):
        de = 2 * i + 1
        rec = _pack(["116,", f"{x:.15G},", f"{y:.15G},", f"{z:.15G},", "0;"], 64)
        pd0 = len(p_lines) + 1
        for r in rec:
            p_lines.append(f"{r:<64}{de:>8}")
        d_lines.append(f"{116:>8}{pd0:>8}{0:>8}{0:>8}{0:>8}{0:>8}{0:>8}{0:>8}{'00000000':>8}")
        d_lines.append(f"{116:>8}{0:>8}{0:>8}{len(rec):>8}{0:>8}{'':>8}{'':>8}{'POINT':>8}{i + 1:>8}")
    out = []
    for sec, lines in (("S", s_lines), ("G", g_lines), ("D", d_lines), ("P", p_lines)):
        out += [f"{l:<72}{sec}{j:>7}" for j, l in enumerate(lines, start=1)]
    t = f"S{len(s_lines):>7}G{len(g_lines):>7}D{len(d_lines):>7}P{len(p_lines):>7}"
    out.append(f"{t:<72}T{1:>7}")
    write_atomic(path, "\n".join(out) + "\n", "point cloud")


def read_points(path) -> np.ndarray:
    """Points (N, 2) [m] from a measured-data file: IGES (``.igs``, ``.iges``)
    or CSV (anything else)."""
    if Path(path).suffix.lower() in (".igs", ".iges"):
        return read_iges_points(path)
    return read_csv_points(path)


# ----------------------------------------------------------------------------
# circle report and comparison with a simulated run


@dataclass(frozen=True)
class MeasuredCircleReport:
    """ISO 230-4 figures of a measured circle against its nominal size."""

    metrics: CircleMetrics
    nominal_diameter_mm: float
    lsc_diameter_mm: float  # least-squares circle
    diameter_error_um: float  # LSC minus nominal
    circular_deviation_um: float  # G
    ellipse_amplitude_um: float  # 2nd harmonic of dr (servo mismatch)
    ellipse_orientation_deg: float

    def to_dict(self) -> dict:
        d = {k: getattr(self, k) for k in self.__dataclass_fields__ if k != "metrics"}
        d["metrics"] = self.metrics.to_dict()
        return d


def measured_circle_report(pts, nominal_diameter_mm: float, nominal_center_mm=(0.0, 0.0)) -> MeasuredCircleReport:
    """Least-squares circle and ISO 230-4 metrics of measured points (N, 2) [m].

    Parameters
    ----------
    pts : (N, 2) array [m]
    nominal_diameter_mm : float
        The programmed diameter [mm] (44 for the paper's test).
    nominal_center_mm : (float, float)
        The programmed centre [mm] in the measurement's frame (for the centre
        offset only; F and G are about the least-squares centre).
    """
    d = float(nominal_diameter_mm)
    if not (math.isfinite(d) and d > 0):
        raise ValueError(f"nominal_diameter_mm must be > 0, got {nominal_diameter_mm!r}")
    m = circle_metrics(
        np.asarray(pts, dtype=float), 0.5 * d * MM, (nominal_center_mm[0] * MM, nominal_center_mm[1] * MM)
    )
    return MeasuredCircleReport(
        metrics=m,
        nominal_diameter_mm=d,
        lsc_diameter_mm=2 * m.lsc_radius_m / MM,
        diameter_error_um=2 * (m.lsc_radius_m - m.nominal_radius_m) * 1e6,
        circular_deviation_um=m.circular_deviation_m * 1e6,
        ellipse_amplitude_um=m.ellipse_amplitude_m * 1e6,
        ellipse_orientation_deg=m.ellipse_orientation_deg,
    )


@dataclass(frozen=True)
class RadialComparison:
    """Radial deviation against angle of a measured and a simulated circle on
    one angle grid; the programmed circle is ``dr = 0``.

    Each cloud is taken about its own least-squares centre (a CMM frame does
    not share the machine's origin); angles are measured from +X of each
    frame, so the two frames are assumed parallel.
    """

    theta_rad: np.ndarray  # bin centres in [-pi, pi)
    measured_dr_m: np.ndarray
    simulated_dr_m: np.ndarray
    nominal_radius_m: float
    measured_center_m: tuple[float, float]
    simulated_center_m: tuple[float, float]

    @property
    def difference_m(self) -> np.ndarray:
        """measured minus simulated [m]."""
        return self.measured_dr_m - self.simulated_dr_m

    @property
    def rms_difference_m(self) -> float:
        return float(np.sqrt(np.mean(self.difference_m**2)))


def _simulated_circle_points(simulated):
    if isinstance(simulated, np.ndarray) or isinstance(simulated, (list, tuple)):
        return np.asarray(simulated, dtype=float), None
    got = circle_samples(simulated)
    if got is None:
        raise ValueError("the simulated run has no full circle to compare with (Program.circle() is None)")
    pts, arc, _ = got
    return pts, arc.radius


def compare_radial(
    measured_pts, simulated, nominal_diameter_mm: float | None = None, n_bins: int = 360
) -> RadialComparison:
    """Radial deviation of a measured cloud and a simulated run against angle.

    Parameters
    ----------
    measured_pts : (N, 2) array [m]
    simulated : SimResult or (M, 2) array [m]
        A run (its test circle after the start transient is used, as in the
        summary) or the simulated table positions on the circle.
    nominal_diameter_mm : float or None
        The programmed diameter [mm]; None takes the run's programmed circle.
    n_bins : int
        Angle bins over the full turn (:func:`iso230.radial_profile`).
    """
    sim_pts, sim_r = _simulated_circle_points(simulated)
    if nominal_diameter_mm is None:
        if sim_r is None:
            raise ValueError("nominal_diameter_mm is needed when the simulated run is given as points")
        r_nom = sim_r
    else:
        r_nom = 0.5 * float(nominal_diameter_mm) * MM
    mp = np.asarray(measured_pts, dtype=float)
    mcx, mcy, _ = fit_circle(mp)
    scx, scy, _ = fit_circle(sim_pts)
    th, rm = radial_profile(mp, (mcx, mcy), n_bins)
    _, rs = radial_profile(sim_pts, (scx, scy), n_bins)
    return RadialComparison(th, rm - r_nom, rs - r_nom, float(r_nom), (mcx, mcy), (scx, scy))


__all__ = [
    "MeasuredDataError",
    "IgesPoints",
    "MeasuredCircleReport",
    "RadialComparison",
    "compare_radial",
    "measured_circle_report",
    "parse_csv_points",
    "parse_iges",
    "parse_iges_points",
    "read_csv_points",
    "read_iges_points",
    "read_points",
    "write_csv_points",
    "write_iges_points",
]
