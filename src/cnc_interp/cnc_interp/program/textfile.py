"""The one reader of the text files users bring (G-code, point clouds).

UTF-8 (with or without a byte-order mark), else Latin-1: workshop files often
carry comments in an 8-bit code page, and Latin-1 decodes any byte, so a
file is never refused for its encoding.
"""

from __future__ import annotations

from pathlib import Path

from cnc_base.files import InputFileError, read_input_bytes


def read_text(path: str | Path, *, what: str = "file", error=None) -> str:
    """The text of ``path``, a regular file within the size limit of a ``what``
    (:mod:`cnc_base.files`). A file that cannot be read raises
    ``error(source, 0, message)`` (the project's file-and-line errors, e.g.
    :class:`cnc_interp.rs274.reader.GCodeError`), or the
    :class:`~cnc_base.files.InputFileError` if ``error`` is None; the message
    names ``what`` and the reason."""
    try:
        data = read_input_bytes(path, what)
    except InputFileError as exc:
        if error is None:
            raise
        raise error(str(path), 0, exc.reason) from None
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError:
        return data.decode("latin-1")
