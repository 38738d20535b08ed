"""New output directories: a run's results never overwrite another's.

Every command with ``--out`` checks before any work (:func:`refuse_existing`)
and creates the directory when it writes (:func:`make_new_dir`), which
refuses again if something appeared meanwhile. Both raise ValueError naming
the directory, which the commands print as one line.
"""

from __future__ import annotations

from pathlib import Path


def _message(path: Path) -> str:
    return f"output directory {path} already exists; not overwriting it (choose another --out)"


def refuse_existing(path: str | Path | None) -> None:
    """ValueError if ``path`` (a planned output directory, None for none) exists."""
    if path is not None and Path(path).exists():
        raise ValueError(_message(Path(path)))


def make_new_dir(path: str | Path) -> Path:
    """Create ``path`` (and its parents); ValueError if it exists already."""
    p = Path(path)
    try:
        p.mkdir(parents=True)
    except FileExistsError:
        raise ValueError(_message(p)) from None
    return p
