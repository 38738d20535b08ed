"""A two-axis machine: one :class:`DriveParams` per axis, read from a preset
(the one preset reader: :func:`load_machine`, strict as
:mod:`cnc_analysis.model.machine_file` says).

Presets are ROS 2 parameter files (``/**: ros__parameters:``) with an ``x:``
and a ``y:`` section of drive parameters, an optional ``machine:`` section
(``name``, ``fmax_mm_min``) and an optional ``limits:`` section (per-axis
vmax/amax/jmax for the motion planner, :class:`MachineLimits`); the
axis_drive nodes read the very same file.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

from cnc_analysis.model.machine_file import (
    check_sections,
    controller_section,
    cross_coupling_section,
    machine_section,
    read_yaml_file,
    ros_parameters,
)
from cnc_axis_drive.params import DriveParams, axis_params
from cnc_base.files import check_input
from cnc_interp.planner import MachineLimits
from cnc_interp.program.geometry import AXES


@dataclass(frozen=True)
class Machine:
    x: DriveParams
    y: DriveParams
    name: str = "machine"
    fmax_mm_min: float = 10000.0
    source: str = ""
    limits: MachineLimits | None = None  # the preset's limits: section (motion planning)
    # the controller's (machine: section, e.g. imported by cnc-preset from a LinuxCNC INI)
    servo_period_s: float | None = None  # fixed servo period [s]: the default Ts for programs
    linear_units: str = "mm"  # machine units: the tool table, #5161-#5390 and #5410 are in them
    tool_table: str = ""
    subroutine_path: tuple = ()
    parameter_file: str = ""
    # the preset's cross_coupling: section (CrossCouplingParams), None when absent or kcc 0
    cross_coupling: Any = None

    def axis(self, name: str) -> DriveParams:
        if name not in AXES:
            raise ValueError(f"axis must be 'x' or 'y', got {name!r}")
        return getattr(self, name)

    def replace_axis(self, name: str, **changes) -> Machine:
        """A copy with drive parameters of one axis changed (validated)."""
        new = self.axis(name).replace(**changes)
        return dataclasses.replace(self, x=new) if name == "x" else dataclasses.replace(self, y=new)

    @property
    def blu_m(self) -> tuple[float, float]:
        return (self.x.blu_m, self.y.blu_m)


def preset_path(name_or_path: str | Path) -> Path:
    """A preset by name (``paper``, ``mismatched``) or a path to a YAML file."""
    p = Path(name_or_path)
    if p.suffix in (".yaml", ".yml") or p.exists():
        if p.is_dir():
            raise ValueError(f"machine file {p} is a directory; give a preset name or a parameter .yaml file")
        if not p.exists():
            raise ValueError(f"machine file {p} does not exist")
        check_input(p, "machine file")  # a device or FIFO, or a file above the limit: one line
        return p
    cfg = resources.files("cnc_analysis.model") / "presets"
    cand = cfg / f"{name_or_path}_machine.yaml"
    if not cand.is_file():
        names = sorted(f.name[: -len("_machine.yaml")] for f in cfg.iterdir() if f.name.endswith("_machine.yaml"))
        raise ValueError(f"unknown machine preset {name_or_path!r}; presets: {', '.join(names)} (or give a .yaml path)")
    return Path(str(cand))


def load_machine(name_or_path: str | Path = "paper") -> Machine:
    """The machine of a preset: the one preset reader.

    Parameters
    ----------
    name_or_path : str or Path
        A shipped preset's name (``paper``, ``mismatched``, ``linuxcnc``) or
        a ROS 2 parameter file (``/**: ros__parameters:`` with ``x:``, ``y:``,
        optional ``machine:`` and ``limits:`` sections).

    Returns
    -------
    Machine

    Raises
    ------
    ValueError
        One line naming the file (and line) for a missing, binary or invalid
        file, a duplicate or unknown key, or a value out of its range.
    """
    path = preset_path(name_or_path)
    # strict: one line naming the file (and line) for a binary, invalid or duplicate-key file
    params = ros_parameters(read_yaml_file(path), path)
    check_sections(params, path)
    axes = {ax: axis_params(params, path, ax) for ax in AXES}
    name, fmax = machine_section(params.get("machine"), path)
    lim = params.get("limits")
    return Machine(
        axes["x"],
        axes["y"],
        name=name,
        fmax_mm_min=fmax,
        source=str(path),
        limits=None if lim is None else MachineLimits.from_mapping(lim, where=f"{path} (limits)"),
        cross_coupling=cross_coupling_section(params.get("cross_coupling"), path),
        **controller_section(params.get("machine"), path),
    )
