"""The output directory of every command (``--out DIR``), one rule for all six.

A command's output directory must be new: it is never overwritten, nor
written into. :func:`check_out_dir` refuses, before any work is done, a path
that exists, a path below a file, and a path whose nearest existing parent
cannot be written (tried by making and removing a temporary directory there:
this holds for read-only mounts and for root alike). :func:`make_out_dir`
then creates it; an ``OSError`` of either (a full disk, a race with another
process) becomes one line naming the option and the path.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path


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
        raise ValueError(f"{option} {p}: a {kind} of that name already exists; not overwriting it (choose a new {option})")
    base = _nearest_existing(p.parent if str(p.parent) else Path("."))
    if not base.is_dir():
        raise ValueError(f"{option} {p}: {base} is a file, not a directory")
    try:
        os.rmdir(tempfile.mkdtemp(prefix=".cnc-probe-", dir=base))
    except OSError as exc:
        raise ValueError(f"{option} {p}: cannot write into {base} ({_why(exc)})") from None
    return p


def make_out_dir(path, option: str = "--out") -> Path:
    """Check ``path`` (:func:`check_out_dir`) and create it with its parents."""
    p = check_out_dir(path, option)
    try:
        p.mkdir(parents=True)
    except FileExistsError:
        raise ValueError(f"{option} {p}: it was created meanwhile by another process; not overwriting it") from None
    except OSError as exc:
        raise ValueError(f"{option} {p}: cannot create it ({_why(exc)})") from None
    return p


def _why(exc: OSError) -> str:
    return os.strerror(exc.errno) if exc.errno else str(exc)
