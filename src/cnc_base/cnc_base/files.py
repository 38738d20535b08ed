"""Files users hand in, checked before a byte is read; files commands write,
complete or absent.

A command reads only a regular file of at most a documented size: a device
(``/dev/zero`` grows without end, ``/dev/urandom`` never ends), a FIFO
(blocks forever), a socket or a directory is refused in one line, and so is
a file above its limit, which names the limit and how to raise it. The
limits are generous for real work:

==============  ========  ======================================================
file            limit     why this much
==============  ========  ======================================================
G-code file     256 MB    a 50 MB CAM program runs; 10^6 blocks are about 30 MB
subroutine      256 MB    as the program that calls it
DXF drawing     256 MB    ezdxf holds the whole drawing; large sheets are tens of MB
point cloud     256 MB    CMM exports of 10^6 points are about 30 MB
machine file    1 MB      a preset is a few kB; PyYAML needs seconds per MB
tool table      4 MB      thousands of tools fit in 100 kB
INI, HAL file   4 MB      a LinuxCNC configuration's files are a few kB each
grbl settings   1 MB      ``$$`` prints about 40 lines
run summary     64 MB     ``summary.json`` of the largest runs is a few MB
==============  ========  ======================================================

Every file a command writes goes through :func:`write_atomic` or
:func:`atomic_output`: written under a temporary name in the same directory,
flushed to disk, then renamed over its name, so that a full disk or another
write error leaves the file complete or absent, never cut short; the error is
one :class:`OutputFileError` line naming the file.

``--max-input-mb N`` on every command (or ``CNC_MAX_INPUT_MB=N`` in the
environment, which the nodes a command starts inherit) raises every limit
to N MB.
"""

from __future__ import annotations

import argparse
import contextlib
import functools
import math
import os
import stat
import sys
import warnings
from pathlib import Path

MB = 1024 * 1024
LIMITS_MB = {
    "G-code file": 256,
    "subroutine": 256,
    "DXF drawing": 256,
    "point cloud": 256,
    "machine file": 1,
    "tool table": 4,
    "INI file": 4,
    "HAL file": 4,
    "grbl settings file": 1,
    "run summary": 64,
}
DEFAULT_LIMIT_MB = 64  # a kind of file not in the table
ENV = "CNC_MAX_INPUT_MB"
OPTION = "--max-input-mb"


class InputFileError(ValueError):
    """A file that is not read: not a regular file, too large, or unreadable.

    ``str(err)`` is ``"<path>: <reason>"``; ``reason`` names the kind of file
    (``the G-code file is a FIFO, not a regular file``), ``oserror`` is the
    OSError behind an unreadable one (None otherwise), so that each reader can
    keep its own wording for that case.
    """

    def __init__(self, path, what: str, reason: str, oserror: OSError | None = None):
        self.path, self.what, self.reason, self.oserror = str(path), what, reason, oserror
        super().__init__(f"{path}: {reason}")


def limit_bytes(what: str) -> int:
    """The size limit [bytes] of a ``what`` file (``--max-input-mb`` overrides all)."""
    env = os.environ.get(ENV)
    if env:
        return int(float(env) * MB)
    return int(LIMITS_MB.get(what, DEFAULT_LIMIT_MB) * MB)


def _mb(n: int) -> str:
    return f"{n / MB:.3g} MB"


def check_input(path: str | Path, what: str = "file") -> int:
    """The size [bytes] of ``path`` if it is a regular file within its limit;
    otherwise an :class:`InputFileError` naming the file and the reason."""
    p = Path(path)
    try:
        st = p.stat()
    except OSError as exc:
        raise InputFileError(p, what, f"cannot read the {what}: {exc.strerror or exc}", exc) from None
    if stat.S_ISDIR(st.st_mode):
        raise InputFileError(p, what, f"the {what} is a directory, not a file")
    if not stat.S_ISREG(st.st_mode):
        kind = (
            "a FIFO"
            if stat.S_ISFIFO(st.st_mode)
            else "a character device"
            if stat.S_ISCHR(st.st_mode)
            else "a block device"
            if stat.S_ISBLK(st.st_mode)
            else "a socket"
            if stat.S_ISSOCK(st.st_mode)
            else "not a regular file"
        )
        raise InputFileError(p, what, f"the {what} is {kind}, not a regular file")
    limit = limit_bytes(what)
    if st.st_size > limit:
        raise InputFileError(
            p,
            what,
            f"the {what} is {_mb(st.st_size)}, above the limit of {_mb(limit)} for a {what} ({OPTION} raises it)",
        )
    return st.st_size


def read_input_bytes(path: str | Path, what: str = "file") -> bytes:
    """The bytes of ``path`` after :func:`check_input`; at most the limit is
    read, so a file that grows while it is read (or reports no size) is refused
    at the limit too."""
    check_input(path, what)
    limit = limit_bytes(what)
    try:
        with open(path, "rb") as f:
            data = f.read(limit + 1)
    except OSError as exc:
        raise InputFileError(path, what, f"cannot read the {what}: {exc.strerror or exc}", exc) from None
    if len(data) > limit:
        raise InputFileError(
            path, what, f"the {what} is larger than the limit of {_mb(limit)} for a {what} ({OPTION} raises it)"
        )
    return data


class _SetInputLimit(argparse.Action):
    def __call__(self, parser, namespace, values, option_string=None):
        try:
            mb = float(values)
        except ValueError:
            parser.error(f"{OPTION} must be a number of MB, got {values!r}")
        if not (math.isfinite(mb) and 0 < mb <= 1e6):
            parser.error(f"{OPTION} must be > 0 and <= 1e6 [MB], got {values}")
        os.environ[ENV] = f"{mb:g}"  # the nodes a command starts inherit it
        setattr(namespace, self.dest, mb)


def add_input_limit_argument(ap: argparse.ArgumentParser) -> None:
    """``--max-input-mb N``: raise every input file's size limit to N MB."""
    ap.add_argument(
        OPTION,
        action=_SetInputLimit,
        default=None,
        metavar="MB",
        help="raise the size limit of every file read to this many MB (defaults per kind of file: "
        "G-code 256, DXF 256, point cloud 256, machine file 1, tool table 4)",
    )


class OutputFileError(OSError):
    """A file that could not be written whole (nothing is left under its name)."""

    def __init__(self, path, what: str, reason: str):
        self.path, self.what, self.reason = str(path), what, reason
        super().__init__(f"cannot write the {what} {path}: {reason}")


def _tmp_name(path: Path) -> Path:
    return path.with_name(f".{path.name}.{os.getpid()}.tmp")


@contextlib.contextmanager
def atomic_output(path: str | Path, what: str = "file"):
    """A temporary path beside ``path`` to write to (a plot's ``savefig``, a CSV);
    renamed to ``path`` when the block ends without an error, removed otherwise.
    An OSError (a full disk) becomes an :class:`OutputFileError` naming ``path``."""
    path = Path(path)
    tmp = _tmp_name(path)
    try:
        yield tmp
        with open(tmp, "rb+") as f:
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except OSError as exc:
        with contextlib.suppress(OSError):
            tmp.unlink()
        if isinstance(exc, OutputFileError):
            raise
        raise OutputFileError(path, what, exc.strerror or str(exc)) from None
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise


def check_output_file(path: str | Path, what: str = "file") -> None:
    """Refuse (ValueError, one line) an output file that cannot be written,
    before any work: one that exists (never overwritten), or whose directory
    is missing, no directory, or not writable (tried by making and removing
    a temporary file there, so a read-only mount is caught as root too)."""
    path = Path(path)
    if path.exists() or path.is_symlink():
        raise ValueError(f"{path} already exists; not overwriting it")
    parent = path.parent
    if not parent.exists():
        raise ValueError(f"cannot write the {what} {path}: its directory {parent} does not exist")
    if not parent.is_dir():
        raise ValueError(f"cannot write the {what} {path}: {parent} is not a directory")
    probe = _tmp_name(path)
    try:
        fd = os.open(probe, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    except OSError as exc:
        raise ValueError(f"cannot write the {what} {path}: {parent}: {exc.strerror or exc}") from None
    os.close(fd)
    with contextlib.suppress(OSError):
        os.unlink(probe)


def write_atomic(path: str | Path, data: str | bytes, what: str = "file") -> Path:
    """Write ``data`` (text as UTF-8) to ``path``, complete or not at all."""
    raw = data.encode("utf-8") if isinstance(data, str) else bytes(data)
    with atomic_output(path, what) as tmp:
        with open(tmp, "wb") as f:
            f.write(raw)
    return Path(path)


def guard_stdout(prog: str):
    """Decorate a command's ``main``: standard output that cannot be written
    (``> /dev/full``, a closed pipe) ends the command with one line on
    standard error and exit status 1, not a traceback at exit; and a warning
    that reaches the user (one not caught by the command itself) is one line
    ``PROG: warning: MESSAGE``, not Python's form with a file and source line."""

    def show(message, category, filename, lineno, file=None, line=None):
        print(f"{prog}: warning: {message}", file=sys.stderr)

    def wrap(main):
        @functools.wraps(main)
        def guarded(*args, **kwargs):
            shown = warnings.showwarning
            warnings.showwarning = show
            try:
                rc = main(*args, **kwargs)
                sys.stdout.flush()
                return rc
            except OSError as exc:
                if isinstance(exc, OutputFileError):
                    raise
                try:
                    sys.stdout = open(os.devnull, "w")  # nothing more to flush at exit
                    print(f"{prog}: error: cannot write the standard output: {exc.strerror or exc}", file=sys.stderr)
                except OSError:
                    pass
                return 1
            finally:
                warnings.showwarning = shown

        return guarded

    return wrap
