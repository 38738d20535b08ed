"""The reader's one-line error and its warning class."""

from __future__ import annotations


def printable(text: str, limit: int = 24) -> str:
    """``text`` shortened and with control and non-ASCII characters escaped
    (a NUL byte shows as ``\\x00``), safe for a one-line message."""
    out = []
    for ch in text[:limit]:
        out.append(ch if " " <= ch <= "~" else ch.encode("unicode_escape").decode("ascii"))
    return "".join(out) + ("..." if len(text) > limit else "")


class GCodeError(ValueError):
    """A G-code program that LinuxCNC refuses, or that this 2-axis emulator
    cannot run.

    ``str(err)`` is ``"<file>:<line>: <message> (word '<word>')"``; the parts
    are kept as ``source``, ``line_no`` (1-based, 0 = the whole file) and
    ``word`` ('' if none).
    """

    def __init__(self, source: str, line_no: int, message: str, word: str = ""):
        word = printable(word) if word else ""
        self.source, self.line_no, self.word, self.message = source, int(line_no), word, message
        where = f"{source}:{line_no}" if line_no else source
        super().__init__(f"{where}: {message}" + (f" (word '{word}')" if word else ""))


class GCodeWarning(UserWarning):
    """Something in a G-code program was accepted but ignored or changed."""
