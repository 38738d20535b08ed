"""What the launch file resolves before it starts a node (no launch import
here, so it is testable without the launch tools)."""

from __future__ import annotations

from pathlib import Path

from cnc_analysis.model.machine import preset_path


def machine_params_file(machine: str) -> str:
    """The parameter file of ``machine:=...``: a preset name (``paper``,
    ``mismatched``; ``paper_machine.yaml`` too) from the package's config, or
    a path to a YAML file. A path that is not a file is refused with its name
    (launch_ros would warn and start the nodes on built-in defaults)."""
    value = str(machine).strip()
    if not value:
        raise ValueError("launch argument machine is empty: give a preset name (paper, mismatched) or a YAML path")
    p = Path(value).expanduser()
    if p.parent == Path(".") and p.name.endswith("_machine.yaml") and not p.is_file():
        value = p.name[: -len("_machine.yaml")]  # the preset's file name, as in share/cnc_analysis/presets
    try:
        return str(preset_path(value).resolve())
    except ValueError as exc:
        raise ValueError(f"launch argument machine:={machine}: {exc}") from None


def out_dir(value: str) -> str:
    """``out_dir:=...`` as an absolute path; an existing run is never overwritten."""
    if not str(value).strip():
        raise ValueError("launch argument out_dir is empty: give the run's output directory")
    p = Path(value).expanduser().resolve()
    if (p / "summary.json").exists() or (p / "bag").exists():
        raise ValueError(f"launch argument out_dir:={value}: {p} already holds a run; give a new directory")
    return str(p)
