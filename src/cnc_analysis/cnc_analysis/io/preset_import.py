"""A machine preset from the user's own controller: a LinuxCNC INI file (and
the HAL files it names) or a grbl / grblHAL ``$$`` settings dump.

The result is the preset YAML that ``--machine`` reads (``/**:
ros__parameters:`` with ``machine:``, ``limits:``, ``x:``, ``y:``). What a
controller's configuration does not hold (the drives' motor, amplifier and
encoder figures) comes from a base preset (``--base``, default ``linuxcnc``
for an INI and ``paper`` for grbl). Every key read, and every one ignored, is
listed in docs/presets.md; :data:`INI_KEYS_READ` and :data:`GRBL_SETTINGS`
are the lists the code uses.

Bad input raises :class:`PresetImportError`: one line naming the file and
the line (``my.ini:12: ...``).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path

from cnc_analysis.model.machine import load_machine
from cnc_axis_drive.params import DriveParams
from cnc_base.files import InputFileError, read_input_bytes, write_atomic

INCH_MM = 25.4
HALLIB = Path("/usr/share/linuxcnc/hallib")  # where LinuxCNC finds HAL files an INI names without a path


class PresetImportError(ValueError):
    """One line naming the file (and line) of the bad input."""

    def __init__(self, path, line: int | None, message: str):
        where = f"{path}:{line}" if line else f"{path}"
        super().__init__(f"{where}: {message}")


# ---------------------------------------------------------------------------
# the imported machine


@dataclass
class Imported:
    """What a controller's configuration gives (SI units, m and s)."""

    source: str
    kind: str  # "linuxcnc" or "grbl"
    vmax_m_s: dict = field(default_factory=dict)  # axis -> m/s
    amax_m_s2: dict = field(default_factory=dict)  # axis -> m/s^2
    rapid_m_s: float | None = None
    fmax_m_s: float | None = None
    servo_period_s: float | None = None
    linear_units: str = "mm"
    path_tol_m: float | None = None
    subroutine_path: list = field(default_factory=list)
    parameter_file: str = ""
    tool_table: str = ""
    drive: dict = field(default_factory=dict)  # axis -> {drive key: value} overriding the base
    notes: list = field(default_factory=list)  # what was read, ignored or assumed (for the YAML's head)
    name: str = ""


# ---------------------------------------------------------------------------
# LinuxCNC INI


def _read_text(path, kind: str, what: str, give: str) -> str:
    """The text of a ``kind`` file within its size limit (:mod:`cnc_base.files`),
    refused in one line naming ``what`` when unreadable or binary (``give`` says
    what to give instead)."""
    try:
        data = read_input_bytes(path, kind)
    except InputFileError as exc:
        why = f"cannot read {what} ({exc.oserror.strerror or exc.oserror})" if exc.oserror else exc.reason
        raise PresetImportError(path, None, why) from None
    if b"\0" in data:
        raise PresetImportError(path, None, f"not a text file (it holds NUL bytes); give {give}")
    return data.decode("utf-8", errors="replace")


def read_ini(path: Path, notes: list | None = None) -> tuple[dict, dict]:
    """``(sections, lines)``: ``{SECTION: {KEY: [values]}}`` (LinuxCNC allows a
    key more than once, e.g. HALFILE) and ``{(SECTION, KEY): (file, line)}``
    of each key's first line. Read as LinuxCNC's INI reader does: comments
    (``#``, ``;``) and blank lines skipped, a trailing backslash continues a
    line, ``#INCLUDE file`` inserts the file, lines that are not ``KEY = VALUE``
    or ``[SECTION]`` are ignored (counted in ``notes``)."""
    text = _read_text(path, "INI file", "the INI file", "a LinuxCNC INI file")
    notes = [] if notes is None else notes
    sections: dict = {}
    lines: dict = {}
    cur = None
    ignored = 0
    pending = None  # a line continued by a trailing backslash
    for where, n, raw in _with_includes(Path(path), text, notes):
        if pending is not None:
            where, n, head = pending
            raw = head + " " + raw.strip()
            pending = None
        if raw.rstrip().endswith("\\"):
            pending = (where, n, raw.rstrip()[:-1])
            continue
        s = raw.strip()
        if not s or s[0] in "#;":
            continue
        if s.startswith("[") and "]" in s:
            cur = s[1 : s.index("]")].strip().upper()
            sections.setdefault(cur, {})
            continue
        if "=" not in s or cur is None:
            ignored += 1
            continue
        k, v = s.split("=", 1)
        k = k.strip().upper()
        sections[cur].setdefault(k, []).append(v.strip())
        lines.setdefault((cur, k), (where, n))
    if ignored:
        notes.append(f"{ignored} INI line(s) that are not KEY = VALUE ignored, as LinuxCNC ignores them")
    return sections, lines


def _with_includes(path: Path, text: str, notes: list, depth: int = 0) -> list:
    """The INI's lines with LinuxCNC's ``#INCLUDE file`` lines replaced by the
    file's (relative to the INI's directory), as the linuxcnc script expands them.
    Each line as ``(file, line number, text)``, so that messages name the file it is in."""
    out = []
    for n, raw in enumerate(text.splitlines(), start=1):
        s = raw.strip()
        if s.upper().startswith("#INCLUDE"):
            name = s[len("#INCLUDE") :].strip()
            inc = Path(name).expanduser()
            inc = inc if inc.is_absolute() else path.parent / inc
            if not name or depth > 8 or not inc.is_file():
                notes.append(f"{path.name}:{n}: #INCLUDE {name or '(no file)'} not found, ignored")
                continue
            text = read_input_bytes(inc, "INI file").decode("utf-8", errors="replace")
            out.extend(_with_includes(inc, text, notes, depth + 1))
            continue
        out.append((path, n, raw))
    return out


#: every INI key the importer reads: (section, key) -> what it becomes
INI_KEYS_READ = {
    ("EMC", "MACHINE"): "machine.name",
    ("TRAJ", "LINEAR_UNITS"): "machine.linear_units (mm, metric, inch, imperial) and the unit of every length below",
    ("TRAJ", "COORDINATES"): "which joint drives X and Y (trivial kinematics: the n-th letter is joint n)",
    ("TRAJ", "MAX_LINEAR_VELOCITY"): "machine.fmax_mm_min and limits.rapid_m_s (older INIs: MAX_VELOCITY)",
    ("TRAJ", "MAX_VELOCITY"): "as MAX_LINEAR_VELOCITY when that is absent",
    ("KINS", "KINEMATICS"): "checked: trivkins (coordinates=...) maps joints to axes",
    ("AXIS_X", "MAX_VELOCITY"): "limits.x.vmax_m_s",
    ("AXIS_X", "MAX_ACCELERATION"): "limits.x.amax_m_s2",
    ("AXIS_Y", "MAX_VELOCITY"): "limits.y.vmax_m_s",
    ("AXIS_Y", "MAX_ACCELERATION"): "limits.y.amax_m_s2",
    ("JOINT_n", "MAX_VELOCITY"): "the axis' vmax where [AXIS_<L>] lacks it; the smaller of the two where both give one",
    ("JOINT_n", "MAX_ACCELERATION"): "as MAX_VELOCITY, for amax",
    ("AXIS_<L>", "FF0/FF1/FF2"): "the values a HAL file's 'setp pid.N.FFk [AXIS_<L>]FFk' refers to",
    ("EMCMOT", "SERVO_PERIOD"): "machine.servo_period_s (ns in the INI): the default sampling period for programs",
    ("RS274NGC", "SUBROUTINE_PATH"): "machine.subroutine_path (':'-separated, relative to the INI's directory)",
    ("RS274NGC", "PARAMETER_FILE"): "machine.parameter_file (numbered parameters at the start, e.g. offsets)",
    ("EMCIO", "TOOL_TABLE"): "machine.tool_table (diameters for G41/G42, in machine units)",
    ("HAL", "HALFILE"): "the HAL files searched for 'setp pid.<n>.FF0/FF1/FF2 <value>'",
}

_NUMBER = re.compile(r"^[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?$")


def _ini_number(sections, lines, path, sec, key, *, positive=True):
    vals = sections.get(sec, {}).get(key)
    if not vals:
        return None
    v = vals[0]
    where, n = lines.get((sec, key), (path, None))
    if not _NUMBER.match(v):
        raise PresetImportError(where, n, f"[{sec}]{key} must be a number, got {v!r}")
    f = float(v)
    if positive and not (math.isfinite(f) and f > 0):
        raise PresetImportError(where, n, f"[{sec}]{key} must be > 0, got {v!r}")
    return f


def _ini_units(sections, lines, path) -> tuple[str, float]:
    """``(linear_units, metres per INI length unit)``."""
    v = (sections.get("TRAJ", {}).get("LINEAR_UNITS") or ["mm"])[0].strip().lower()
    if v in ("mm", "metric", "millimeter", "millimetre"):
        return "mm", 1e-3
    if v in ("inch", "in", "imperial"):
        return "inch", INCH_MM * 1e-3
    try:
        f = float(v)  # LinuxCNC also takes the number of units per mm
    except ValueError:
        f = math.nan
    if f == 1.0:
        return "mm", 1e-3
    if math.isfinite(f) and abs(f - 1 / INCH_MM) < 1e-6:
        return "inch", INCH_MM * 1e-3
    where, n = lines.get(("TRAJ", "LINEAR_UNITS"), (path, None))
    raise PresetImportError(where, n, f"[TRAJ]LINEAR_UNITS must be mm or inch, got {v!r}")


def _joint_letters(sections, lines, path) -> dict:
    """``{axis letter: [joint numbers]}`` by [TRAJ]COORDINATES or trivkins' coordinates=."""
    coords = None
    kins = (sections.get("KINS", {}).get("KINEMATICS") or [""])[0]
    m = re.search(r"coordinates\s*=\s*([A-Za-z]+)", kins)
    if m:
        coords = m.group(1)
    if coords is None:
        coords = (sections.get("TRAJ", {}).get("COORDINATES") or [""])[0]
    letters = [c.upper() for c in coords if c.isalpha()]
    out: dict = {}
    for j, c in enumerate(letters):
        out.setdefault(c, []).append(j)
    return out


_SETP = re.compile(r"^\s*setp\s+(\S+)\s+(\S+)", re.IGNORECASE)
_NET = re.compile(r"^\s*net\s+\S+\s+(.*)$", re.IGNORECASE)
_PID_PIN = re.compile(r"^pid\.([^.]+)\.(ff[012]|command|feedback)$", re.IGNORECASE)
_INI_REF = re.compile(r"^\[([^\]]+)\]\s*(\S+)$")


def _hal_ff(sections, lines, path: Path, joints_of: dict, notes: list) -> dict:
    """``{axis: {"FF0": v, "FF1": v, "FF2": v}}`` from the HAL files' plain
    ``setp pid.<n>.FFk VALUE`` lines (VALUE a number or ``[SECTION]KEY``);
    the PID belongs to the axis whose joint's motor-pos-cmd feeds its
    command, else to the one whose joint number or letter it is named by."""
    files = sections.get("HAL", {}).get("HALFILE", [])
    base = Path(path).parent
    setps: dict = {}  # pid name -> {FFk: value}
    owner: dict = {}  # pid name -> joint number
    signals: dict = {}  # HAL signal -> its pins
    for f in files:
        name = f[4:] if f.upper().startswith("LIB:") else f
        hp = Path(name) if Path(name).is_absolute() else base / name
        if not hp.is_file() and (HALLIB / name).is_file():  # LinuxCNC's own HAL library
            hp = HALLIB / name
        if not hp.is_file():
            notes.append(f"HAL file {f} not read (neither beside the INI nor in {HALLIB})")
            continue
        for raw in read_input_bytes(hp, "HAL file").decode("utf-8", errors="replace").splitlines():
            line = raw.split("#", 1)[0]
            m = _SETP.match(line)
            if m:
                pin, val = m.group(1), m.group(2)
                pm = _PID_PIN.match(pin)
                if pm and pm.group(2).upper().startswith("FF"):
                    r = _INI_REF.match(val)
                    if r:
                        v = (sections.get(r.group(1).upper(), {}).get(r.group(2).upper()) or [None])[0]
                    else:
                        v = val
                    if v is not None and _NUMBER.match(v):
                        setps.setdefault(pm.group(1).lower(), {})[pm.group(2).upper()] = float(v)
                    else:
                        notes.append(f"{hp.name}: setp {pin} {val} not a plain number, ignored")
                continue
            m = _NET.match(line)
            if m:
                words = line.split()
                signals.setdefault(words[1], []).extend(w for w in words[2:] if w not in ("=>", "<=", "<=>"))
    for pins in signals.values():  # a signal may be named on several net lines
        joint = [int(q.group(1)) for p in pins if (q := re.match(r"^(?:joint|axis)\.(\d+)\.motor-pos-cmd$", p))]
        pid = [q.group(1).lower() for p in pins if (q := re.match(r"^pid\.([^.]+)\.command$", p, re.I))]
        if joint and pid:
            owner.setdefault(pid[0], joint[0])
    out: dict = {}
    for ax in ("X", "Y"):
        js = joints_of.get(ax, [])
        for name, ffs in setps.items():
            j = owner.get(name)
            mine = (j in js) if j is not None else (name == ax.lower() or (name.isdigit() and int(name) in js))
            if mine and ax.lower() not in out:
                out[ax.lower()] = dict(ffs)
                notes.append(f"PID pid.{name} ({', '.join(f'{k} {v:g}' for k, v in sorted(ffs.items()))}) drives {ax}")
    return out


def import_linuxcnc(path: str | Path) -> Imported:
    """What a LinuxCNC INI gives for X and Y (see :data:`INI_KEYS_READ`)."""
    path = Path(path)
    notes: list = []
    sections, lines = read_ini(path, notes)
    units, m_per_unit = _ini_units(sections, lines, path)
    joints_of = _joint_letters(sections, lines, path)
    imp = Imported(str(path), "linuxcnc", linear_units=units, notes=notes)
    imp.name = (sections.get("EMC", {}).get("MACHINE") or [path.stem])[0]
    for ax in ("X", "Y"):
        for key, dest in (("MAX_VELOCITY", imp.vmax_m_s), ("MAX_ACCELERATION", imp.amax_m_s2)):
            vals = []
            v = _ini_number(sections, lines, path, f"AXIS_{ax}", key)
            if v is not None:
                vals.append(v)
            for j in joints_of.get(ax, []):
                v = _ini_number(sections, lines, path, f"JOINT_{j}", key)
                if v is not None:
                    vals.append(v)
            if not joints_of and not vals:
                j = "XYZABCUVW".index(ax)
                v = _ini_number(sections, lines, path, f"JOINT_{j}", key)
                if v is None:
                    v = _ini_number(sections, lines, path, f"AXIS_{j}", key)  # LinuxCNC 2.7: [AXIS_0]
                if v is not None:
                    vals.append(v)
            if vals:
                dest[ax.lower()] = min(vals) * m_per_unit
    missing = [
        f"{k} of {ax.upper()}"
        for ax in ("x", "y")
        for k, d in (("MAX_VELOCITY", imp.vmax_m_s), ("MAX_ACCELERATION", imp.amax_m_s2))
        if ax not in d
    ]
    if missing:
        raise PresetImportError(
            path,
            None,
            "no X/Y axis limits: " + ", ".join(missing) + " not found in "
            "[AXIS_X]/[AXIS_Y] or the [JOINT_n] of [TRAJ]COORDINATES (an XY machine's INI)",
        )
    vt = _ini_number(sections, lines, path, "TRAJ", "MAX_LINEAR_VELOCITY")
    if vt is None:
        vt = _ini_number(sections, lines, path, "TRAJ", "MAX_VELOCITY")
    if vt is not None:
        imp.fmax_m_s = imp.rapid_m_s = vt * m_per_unit
    sp = _ini_number(sections, lines, path, "EMCMOT", "SERVO_PERIOD")
    if sp is not None:
        imp.servo_period_s = sp * 1e-9
    base = path.parent.resolve()
    sub = (sections.get("RS274NGC", {}).get("SUBROUTINE_PATH") or [""])[0]
    imp.subroutine_path = [str((base / d).resolve()) for d in sub.split(":") if d.strip()]
    pf = (sections.get("RS274NGC", {}).get("PARAMETER_FILE") or [""])[0]
    if pf:
        imp.parameter_file = str((base / pf).resolve())
    tt = (sections.get("EMCIO", {}).get("TOOL_TABLE") or [""])[0]
    if tt:
        imp.tool_table = str((base / tt).resolve())
    for ax, ffs in _hal_ff(sections, lines, path, joints_of, imp.notes).items():
        d = {}
        if "FF1" in ffs:
            d["kff"] = ffs["FF1"]
        if "FF2" in ffs:
            d["ff2_s"] = ffs["FF2"]  # seconds: kaff = FF2 / tau of the base drive (write_preset)
        if ffs.get("FF0", 0.0) != 0.0:
            imp.notes.append(
                f"{ax.upper()}: FF0 = {ffs['FF0']:g} ignored (the drive model has no position feed-forward)"
            )
        imp.drive[ax] = d
    return imp


# ---------------------------------------------------------------------------
# grbl $$ dump

#: the grbl settings read: number -> (what, unit, what it becomes)
GRBL_SETTINGS = {
    11: ("junction deviation", "mm", "limits.path_tol_m (grbl's delta for --planner junction-deviation)"),
    12: ("arc tolerance", "mm", "noted in the preset's head (the emulator interpolates arcs exactly)"),
    13: ("report in inches", "bool", "ignored (reports only)"),
    32: ("laser mode", "bool", "noted in the preset's head (M3/M4 beam on during moves, as the emulator runs)"),
    100: ("X steps/mm", "step/mm", "x.ke_pulses_per_rad (BLU = 1 step, quadrature 1)"),
    101: ("Y steps/mm", "step/mm", "y.ke_pulses_per_rad (BLU = 1 step, quadrature 1)"),
    110: ("X max rate", "mm/min", "limits.x.vmax_m_s"),
    111: ("Y max rate", "mm/min", "limits.y.vmax_m_s"),
    120: ("X acceleration", "mm/s^2", "limits.x.amax_m_s2"),
    121: ("Y acceleration", "mm/s^2", "limits.y.amax_m_s2"),
}

_GRBL_LINE = re.compile(r"^\$(\d+)\s*=\s*([^\s(;]*)\s*(\(.*\))?\s*$")


def import_grbl(path: str | Path) -> Imported:
    """What a grbl ``$$`` dump gives (one ``$N=value`` a line, as grbl prints
    it, optionally with grbl 0.9's ``(comment)``; ``ok`` and ``[...]``
    messages are skipped). Settings not in :data:`GRBL_SETTINGS` are ignored."""
    path = Path(path)
    data = _read_text(path, "grbl settings file", "the grbl settings", "grbl's $$ output")
    vals: dict = {}
    where: dict = {}
    for n, raw in enumerate(data.splitlines(), start=1):
        s = raw.strip()
        if not s or s.lower() == "ok" or s.startswith("[") or s.startswith("<") or s.startswith(";"):
            continue
        m = _GRBL_LINE.match(s)
        if not m:
            raise PresetImportError(path, n, f"not a grbl setting ($N=value): {s[:40]!r}")
        k, v = int(m.group(1)), m.group(2)
        if not _NUMBER.match(v):
            if k in GRBL_SETTINGS:
                raise PresetImportError(path, n, f"${k} ({GRBL_SETTINGS[k][0]}) must be a number, got {v!r}")
            continue  # e.g. grblHAL's string settings ($70 and up)
        if k in vals:
            raise PresetImportError(path, n, f"${k} given twice (first on line {where[k]})")
        vals[k], where[k] = float(v), n
    need = [k for k in (110, 111, 120, 121) if k not in vals]
    if need:
        raise PresetImportError(
            path,
            None,
            "no XY limits: "
            + ", ".join(f"${k} ({GRBL_SETTINGS[k][0]})" for k in need)
            + " missing; give the whole output of $$",
        )

    def pos(k):
        if not (math.isfinite(vals[k]) and vals[k] > 0):
            raise PresetImportError(
                path, where[k], f"${k} ({GRBL_SETTINGS[k][0]}) must be > 0 [{GRBL_SETTINGS[k][1]}], got {vals[k]:g}"
            )
        return vals[k]

    imp = Imported(str(path), "grbl", name=path.stem)
    imp.vmax_m_s = {"x": pos(110) / 60e3, "y": pos(111) / 60e3}
    imp.amax_m_s2 = {"x": pos(120) * 1e-3, "y": pos(121) * 1e-3}
    imp.fmax_m_s = imp.rapid_m_s = min(imp.vmax_m_s.values())
    if 11 in vals:
        if not (vals[11] >= 0 and math.isfinite(vals[11])):
            raise PresetImportError(path, where[11], f"$11 (junction deviation) must be >= 0 [mm], got {vals[11]:g}")
        imp.path_tol_m = vals[11] * 1e-3
    for ax, k in (("x", 100), ("y", 101)):
        if k in vals:
            imp.drive[ax] = {"steps_per_m": pos(k) * 1e3}
    if 12 in vals:
        imp.notes.append(
            f"$12 arc tolerance {vals[12]:g} mm: the emulator's arcs are exact (--scheme grbl for grbl's chords)"
        )
    if 32 in vals:
        imp.notes.append(f"$32 laser mode {'on' if vals[32] else 'off'}")
    ignored = sorted(set(vals) - set(GRBL_SETTINGS))
    if ignored:
        imp.notes.append("ignored: " + " ".join(f"${k}" for k in ignored))
    return imp


# ---------------------------------------------------------------------------
# writing the preset


def preset_document(imp: Imported, base: str = "linuxcnc") -> tuple[dict, list]:
    """``(document, notes)``: the preset's ``{"/**": {"ros__parameters": ...}}``."""

    bm = load_machine(base)
    notes = list(imp.notes)
    axes = {}
    for ax in ("x", "y"):
        d = bm.axis(ax).to_dict()
        over = dict(imp.drive.get(ax, {}))
        if "ff2_s" in over:
            tau = bm.axis(ax).tau_s
            over["kaff"] = over.pop("ff2_s") / tau
            if over["kaff"]:
                notes.append(
                    f"{ax.upper()}: FF2 {over['kaff'] * tau:g} s over the drive's tau {tau * 1e3:.3g} ms "
                    f"= kaff {over['kaff']:.4g}"
                )
        if over.get("kaff", 0.0) > 2.0:
            raise PresetImportError(
                imp.source,
                None,
                f"{ax.upper()}: the HAL file's FF2 = {over['kaff'] * bm.axis(ax).tau_s:g} s "
                f"is {over['kaff']:.3g} times the base drive's velocity-loop tau "
                f"({bm.axis(ax).tau_s * 1e3:.3g} ms; kaff at most 2): give a --base preset whose "
                "drive matches this machine",
            )
        if "steps_per_m" in over:
            steps = over.pop("steps_per_m")
            over["ke_pulses_per_rad"] = d["kg_m_per_rad"] * steps
            over["quadrature"] = 1
        d.update(over)

        try:
            DriveParams.from_mapping(d)
        except ValueError as exc:
            raise PresetImportError(
                imp.source, None, f"{ax.upper()} drive from it and the base preset {base}: {exc}"
            ) from None
        axes[ax] = d
    lim_base = bm.limits
    limits: dict = {
        ax: {"vmax_m_s": float(imp.vmax_m_s[ax]), "amax_m_s2": float(imp.amax_m_s2[ax]), "jmax_m_s3": 0.0}
        for ax in ("x", "y")
    }
    limits["rapid_m_s"] = float(imp.rapid_m_s if imp.rapid_m_s is not None else min(imp.vmax_m_s.values()))
    limits["path_tol_m"] = float(
        imp.path_tol_m if imp.path_tol_m is not None else (lim_base.path_tol_m if lim_base else 5e-5)
    )
    limits["naive_tol_m"] = float(lim_base.naive_tol_m if lim_base else 0.0)
    fmax = max(imp.vmax_m_s.values()) if imp.fmax_m_s is None else min(imp.fmax_m_s, max(imp.vmax_m_s.values()))
    machine = {
        "name": str(imp.name or Path(imp.source).stem),
        "fmax_mm_min": float(fmax * 60e3),
        "linear_units": imp.linear_units,
    }
    if imp.servo_period_s is not None:
        machine["servo_period_s"] = float(imp.servo_period_s)
    elif bm.servo_period_s is not None:
        machine["servo_period_s"] = float(bm.servo_period_s)
        notes.append(f"servo period {bm.servo_period_s * 1e3:g} ms from the base preset {base}")
    if imp.tool_table:
        machine["tool_table"] = imp.tool_table
    if imp.subroutine_path:
        machine["subroutine_path"] = ":".join(imp.subroutine_path)
    if imp.parameter_file:
        machine["parameter_file"] = imp.parameter_file
    for ax in ("x", "y"):
        vdrive = bm.axis(ax).vmax_m_s
        if imp.vmax_m_s[ax] > vdrive * (1 + 1e-9):
            notes.append(
                f"{ax.upper()}: vmax {imp.vmax_m_s[ax] * 60e3:.6g} mm/min is above where the base drive's "
                f"DAC saturates ({vdrive * 60e3:.6g} mm/min)"
            )
    body = {"machine": machine, "limits": limits, "x": axes["x"], "y": axes["y"]}
    return {"/**": {"ros__parameters": body}}, notes


def write_preset(imp: Imported, out: Path, base: str) -> list:
    """Write the preset of ``imp`` to ``out``; the notes (also in its head)."""
    import yaml  # lazy: PyYAML loads only when this is used

    doc, notes = preset_document(imp, base)
    head = [
        f"# machine preset imported from {imp.source} ({'LinuxCNC INI' if imp.kind == 'linuxcnc' else 'grbl $$'})",
        f"# by cnc-preset; the drives' servo parameters from the base preset {base!r}",
    ]
    head += [f"# {n}" for n in notes]
    text = "\n".join(head) + "\n" + yaml.safe_dump(doc, sort_keys=False, default_flow_style=None)
    write_atomic(out, text, "preset")
    return notes
