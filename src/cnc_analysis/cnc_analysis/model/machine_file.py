"""A machine parameter file read strictly: one line naming the file (and
line) for anything wrong with it.

- not UTF-8 text (a binary file): the offending byte and its offset;
- not YAML: ``file:line:column`` and the parser's problem, on one line;
- a key given twice in one mapping: refused (YAML says keys are unique;
  PyYAML would silently keep the last one), with both lines;
- ``machine:`` keys other than those of :data:`MACHINE_KEYS` are refused, as
  unknown axis keys are; ``fmax_mm_min`` must be a number > 0 [mm/min]; the
  controller's keys (``servo_period_s``, ``linear_units``, ``tool_table``,
  ``subroutine_path``, ``parameter_file``) are read by :func:`controller_section`.
"""

from __future__ import annotations

import math
from pathlib import Path

from cnc_axis_drive.params import CrossCouplingParams
from cnc_base.files import InputFileError, read_input_bytes

MACHINE_KEYS = {
    "name": "machine name (for reports)",
    "fmax_mm_min": "highest feed [mm/min]",
    "servo_period_s": "the controller's fixed servo period [s], the default Ts for programs",
    "linear_units": "machine units (mm or inch): tool table and #5161-#5390, #5410",
    "tool_table": "LinuxCNC tool table file (relative to the preset)",
    "subroutine_path": "':'-separated directories searched for <name>.ngc",
    "parameter_file": "LinuxCNC parameter (var) file: numbered parameters at the start",
}


def _loader():
    import yaml  # lazy: PyYAML loads only when this is used

    # libyaml's parser where PyYAML has it (its wheels do): about 10 times the pure-Python one's speed,
    # with the same safe constructor and the same marks (line, column) in its errors
    base = getattr(yaml, "CSafeLoader", yaml.SafeLoader)

    class StrictLoader(base):
        """SafeLoader that refuses duplicate keys."""

    def construct_mapping(loader, node, deep=False):
        seen = {}
        for key_node, _value in node.value:
            key = loader.construct_object(key_node, deep=deep)
            try:
                hash(key)
            except TypeError:
                continue  # the base constructor reports unhashable keys
            if key in seen:
                raise yaml.constructor.ConstructorError(
                    None,
                    None,
                    f"key {key!r} given twice (first on line {seen[key] + 1}); give each key once",
                    key_node.start_mark,
                )
            seen[key] = key_node.start_mark.line
        return base.construct_mapping(loader, node, deep=deep)

    StrictLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, construct_mapping)
    return StrictLoader


def read_yaml_file(path: Path, what: str = "machine file"):
    """The YAML document of ``path``; ValueError (one line, naming it) otherwise."""
    import yaml  # lazy: PyYAML loads only when this is used

    try:
        data = read_input_bytes(path, what)
    except InputFileError as exc:
        if exc.oserror is not None:
            raise ValueError(f"{what} {path}: cannot read it ({exc.oserror.strerror or exc.oserror})") from None
        raise ValueError(str(exc)) from None
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ValueError(
            f"{what} {path} is not a text file: byte 0x{data[exc.start]:02x} at offset {exc.start} is not UTF-8"
        ) from None
    try:
        return yaml.load(text, Loader=_loader())  # noqa: S506 - a (C)SafeLoader subclass
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None) or getattr(exc, "context_mark", None)
        where = f"{path}:{mark.line + 1}:{mark.column + 1}" if mark is not None else str(path)
        problem = getattr(exc, "problem", None) or str(exc)
        context = getattr(exc, "context", None)
        text = f"{problem} ({context})" if context and context not in problem else problem
        raise ValueError(f"{what} {where}: not valid YAML: {' '.join(str(text).split())}") from None


def machine_section(meta, path) -> tuple[str, float]:
    """``(name, fmax_mm_min)`` of the ``machine:`` section (strict)."""
    if meta is None:
        meta = {}
    if not isinstance(meta, dict):
        raise ValueError(f"machine file {path}: 'machine:' must be a mapping (name, fmax_mm_min), got {meta!r}")
    unknown = sorted(set(meta) - set(MACHINE_KEYS))
    if unknown:
        raise ValueError(
            f"machine file {path}: unknown key(s) {unknown} under 'machine:'; known: {sorted(MACHINE_KEYS)}"
        )
    name = meta.get("name", Path(path).stem)
    if isinstance(name, (dict, list, bool)) or name is None:
        raise ValueError(f"machine file {path}: machine.name must be a text (the machine's name), got {name!r}")
    name = str(name)
    fmax = meta.get("fmax_mm_min", 10000.0)
    if isinstance(fmax, bool) or not isinstance(fmax, (int, float)):
        raise ValueError(f"machine file {path}: machine.fmax_mm_min [mm/min] must be a number, got {fmax!r}")
    if not (math.isfinite(fmax) and fmax > 0):
        raise ValueError(f"machine file {path}: machine.fmax_mm_min must be > 0 [mm/min], got {fmax!r}")
    return name, float(fmax)


def controller_section(meta, path) -> dict:
    """The controller's keys of the ``machine:`` section, checked: ``servo_period_s``
    (None or > 0 [s]), ``linear_units`` ("mm" or "inch"), ``tool_table`` and
    ``parameter_file`` (paths relative to the preset's directory, "" none),
    ``subroutine_path`` (a tuple of directories)."""
    meta = meta or {}
    out: dict = {
        "servo_period_s": None,
        "linear_units": "mm",
        "tool_table": "",
        "subroutine_path": (),
        "parameter_file": "",
    }
    sp = meta.get("servo_period_s")
    if sp is not None:
        if isinstance(sp, bool) or not isinstance(sp, (int, float)) or not (math.isfinite(sp) and sp > 0):
            raise ValueError(f"machine file {path}: machine.servo_period_s must be a number > 0 [s], got {sp!r}")
        if sp > 1.0:
            raise ValueError(f"machine file {path}: machine.servo_period_s is in seconds (1 ms = 0.001), got {sp!r}")
        out["servo_period_s"] = float(sp)
    lu = meta.get("linear_units", "mm")
    if lu not in ("mm", "inch"):
        raise ValueError(f"machine file {path}: machine.linear_units must be mm or inch, got {lu!r}")
    out["linear_units"] = lu
    base = Path(path).parent
    for key in ("tool_table", "parameter_file"):
        v = meta.get(key, "")
        if not isinstance(v, str):
            raise ValueError(f"machine file {path}: machine.{key} must be a file name, got {v!r}")
        out[key] = str(base / v) if v else ""
    sub = meta.get("subroutine_path", "")
    if not isinstance(sub, str):
        raise ValueError(f"machine file {path}: machine.subroutine_path must be ':'-separated directories, got {sub!r}")
    out["subroutine_path"] = tuple(str(base / d) for d in sub.split(":") if d.strip())
    return out


def ros_parameters(doc, path) -> dict:
    """The merged ``ros__parameters`` of all node sections of a parameter file."""
    if not isinstance(doc, dict):
        raise ValueError(f"{path}: expected a mapping of node names to 'ros__parameters'")
    out: dict = {}
    for node, body in doc.items():
        if not isinstance(body, dict) or "ros__parameters" not in body:
            raise ValueError(f"{path}: section {node!r} has no 'ros__parameters'")
        params = body["ros__parameters"] or {}
        if not isinstance(params, dict):
            raise ValueError(f"{path}: 'ros__parameters' of section {node!r} must be a mapping, got {params!r}")
        out.update(params)
    return out


#: the sections (mappings) of ``ros__parameters`` a reader takes; scalar keys are node parameters
SECTIONS = {
    "x": "the X drive",
    "y": "the Y drive",
    "machine": "name, fmax_mm_min and the controller's figures",
    "limits": "motion planning limits",
    "cross_coupling": "cross-coupled contour control (kcc, max_correction_m)",
}


def check_sections(params: dict, path) -> None:
    """Refuse a section (a mapping) that no reader takes, naming the nearest
    known one: a misspelt ``limts:`` would otherwise be ignored without a word."""
    import difflib  # lazy: only a misspelt section needs the suggestion

    for key, value in params.items():
        if isinstance(value, dict) and key not in SECTIONS:
            near = difflib.get_close_matches(str(key), SECTIONS, n=1)
            hint = f" (did you mean '{near[0]}:'?)" if near else ""
            raise ValueError(f"machine file {path}: unknown section '{key}:'{hint}; known: {', '.join(SECTIONS)}")


def cross_coupling_section(section, path):
    """The ``cross_coupling:`` section as
    :class:`~cnc_axis_drive.params.CrossCouplingParams` (None when
    absent or ``kcc: 0``), checked like the drive parameters."""
    if section is None:
        return None
    if not isinstance(section, dict):
        raise ValueError(f"machine file {path}: 'cross_coupling:' must be a mapping (kcc, max_correction_m)")
    unknown = sorted(set(section) - {"kcc", "max_correction_m"})
    if unknown:
        raise ValueError(
            f"machine file {path}: unknown key(s) {unknown} under 'cross_coupling:'; known: kcc, max_correction_m"
        )
    for k, v in section.items():
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise ValueError(f"machine file {path}: cross_coupling.{k} must be a number, got {v!r}")
    try:
        cc = CrossCouplingParams(delay_samples=1, **section)
    except ValueError as exc:
        raise ValueError(f"machine file {path}: cross_coupling: {exc}") from None
    return cc if cc.kcc > 0 else None
