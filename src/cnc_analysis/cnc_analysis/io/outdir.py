"""New output directories: a run's results never overwrite another's, one
rule for all six commands with ``--out``.

Every command checks before any work (:func:`refuse_existing`) and creates
the directory when it writes (:func:`make_new_dir`), which checks again (a
race with another process). Refused, with a ValueError naming the option and
the path that the commands print as one line: a path that exists, a path
below a file, and a path whose nearest existing parent cannot be written
(tried by making and removing a temporary directory there: this holds for
read-only mounts and for root alike); an ``OSError`` of the creation (a full
disk) likewise.
"""

from __future__ import annotations

import os
import sys
import tempfile
from pathlib import Path

from cnc_base import exits


def _nearest_existing(p: Path) -> Path:
    for a in (p, *p.parents):
        if a.exists() or a.is_symlink():
            return a
    return Path(".")


def check_out_dir(path, option: str = "--out") -> Path:
    """``path`` as a Path if it can become a new output directory, else ValueError."""
    p = Path(path)
    if p.exists() or p.is_symlink():
        kind = "directory" if p.is_dir() else "file"
        raise ValueError(
            f"{option} {p}: a {kind} of that name already exists; not overwriting it (choose another {option})"
        )
    base = _nearest_existing(p.parent if str(p.parent) else Path("."))
    if not base.is_dir():
        raise ValueError(f"{option} {p}: {base} is a file, not a directory")
    try:
        os.rmdir(tempfile.mkdtemp(prefix=".cnc-probe-", dir=base))
    except OSError as exc:
        raise ValueError(f"{option} {p}: cannot write into {base} ({_why(exc)})") from None
    return p


def refuse_existing(path, option: str = "--out") -> None:
    """ValueError if ``path`` (a planned output directory, None for none) cannot be made new."""
    if path is not None:
        check_out_dir(path, option)


def make_new_dir(path, option: str = "--out") -> Path:
    """Check ``path`` (:func:`check_out_dir`) and create it with its parents."""
    p = check_out_dir(path, option)
    try:
        p.mkdir(parents=True)
    except FileExistsError:
        raise ValueError(
            f"{option} {p}: it was created meanwhile by another process; already exists, not overwriting it"
        ) from None
    except OSError as exc:
        raise ValueError(f"{option} {p}: cannot create it ({_why(exc)})") from None
    return p


make_out_dir = make_new_dir


def _why(exc: OSError) -> str:
    return os.strerror(exc.errno) if exc.errno else str(exc)


def write_failed(prog: str, exc: OSError, out: Path) -> int:
    """One line for a write error (a full disk): the file, the reason, what is kept."""
    kept = sorted(str(p.relative_to(out)) for p in out.rglob("*") if p.is_file() and not p.name.startswith("."))
    whole = (
        "each file complete"
        if getattr(exc, "what", "") != "bag"
        else "each file complete, the bag up to its checkpoint"
    )
    print(f"{prog}: error: {exc}; kept in {out}: {', '.join(kept) if kept else 'nothing'} ({whole})", file=sys.stderr)
    return exits.FAILED
