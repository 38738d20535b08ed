"""A G-code file, parsed once: its blocks and the structure of its O-words.

LinuxCNC's O-word statements (``sub``/``endsub``, ``if``/``elseif``/``else``/
``endif``, ``while``/``endwhile``, ``do``/``while``, ``repeat``/``endrepeat``,
``break``, ``continue``, ``return``) are matched by label when the file is
read, in one pass with a stack (so a 10^6-line file costs O(lines)), and
every mismatch is an error naming the line. The interpreter then jumps by
index.

``%`` lines: when the first line with code is ``%``, the program ends at the
next ``%`` (lines after it are ignored).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from cnc_interp.rs274.errors import GCodeError
from cnc_interp.rs274.lexer import Block, parse_line

LOOPS = ("while", "do", "repeat")


@dataclass
class NgcFile:
    """Blocks of one file (``blocks[i]`` is line ``i + 1``; None for lines
    that hold no code) and the O-word structure, all by line index."""

    path: str
    blocks: list
    subs: dict = field(default_factory=dict)  # label -> (sub index, endsub index)
    jumps: dict[int, tuple] = field(default_factory=dict)  # index -> data, see _scan()
    first: int = 0  # first index to execute
    stop: int = 0  # index after the last one (a closing '%')
    percent_end: int | None = None  # index of the closing '%', if any


def read_source(text: str, path: str) -> NgcFile:
    """Parse every line of ``text`` and match its O-words."""
    lines = text.splitlines()
    blocks: list = [None] * len(lines)
    first = 0
    stop = len(lines)
    percent_end = None
    opened = False
    seen_code = False
    for k, raw in enumerate(lines):
        st = raw.strip()
        if st.startswith("%"):
            if not opened and not seen_code:
                opened = True
                first = k + 1
                continue
            percent_end = k
            stop = k
            break
        blk = parse_line(raw, path, k + 1)
        if blk.empty:
            continue
        seen_code = True
        blocks[k] = blk
    f = NgcFile(path, blocks, first=first, stop=stop, percent_end=percent_end)
    _scan(f)
    return f


def _scan(f: NgcFile) -> None:
    """Match O-words: ``jumps[i]`` is, for
    sub: the endsub index; endsub/return: the sub index;
    if/elseif/else: the next branch (elseif/else) or the endif index, with
    ``("if", next, endif)``; while: ``("while", endwhile)``; endwhile:
    ``("endwhile", while)``; do: ``("do", closing while)``; the closing while:
    ``("do-while", do)``; repeat: ``("repeat", endrepeat)``; endrepeat:
    ``("endrepeat", repeat)``; break/continue: ``(kind, loop start index)``."""
    stack: list = []  # (kind, label, index, [branches])
    jumps = f.jumps

    def err(k, msg, word=""):
        return GCodeError(f.path, k + 1, msg, word)

    for k in range(f.first, f.stop):
        blk: Block | None = f.blocks[k]
        if blk is None or blk.oword is None:
            continue
        ow = blk.oword
        lab, kw = ow.label, ow.keyword
        word = f"O{lab} {kw}".strip().upper()
        top = stack[-1] if stack else None
        if kw == "sub":
            if any(e[0] == "sub" for e in stack):
                raise err(k, "a subroutine definition inside another subroutine", word)
            stack.append(["sub", lab, k, []])
        elif kw in ("endsub",):
            if top is None or top[0] != "sub" or top[1] != lab:
                raise err(k, f"'endsub' without a matching 'o{lab} sub'", word)
            stack.pop()
            f.subs[lab] = (top[2], k)
            jumps[top[2]] = ("sub", k)
            jumps[k] = ("endsub", top[2])
        elif kw == "return":
            if not any(e[0] == "sub" for e in stack):
                raise err(k, "'return' outside a subroutine definition", word)
            jumps[k] = ("return",)
        elif kw == "if":
            stack.append(["if", lab, k, [k]])
        elif kw in ("elseif", "else"):
            if top is None or top[0] != "if" or top[1] != lab:
                raise err(k, f"'{kw}' without a matching 'o{lab} if'", word)
            if top[3] and f.blocks[top[3][-1]].oword.keyword == "else":
                raise err(k, f"'{kw}' after 'else' of o{lab}", word)
            top[3].append(k)
        elif kw == "endif":
            if top is None or top[0] != "if" or top[1] != lab:
                raise err(k, f"'endif' without a matching 'o{lab} if'", word)
            stack.pop()
            branches = top[3] + [k]
            for a, b in zip(branches, branches[1:]):
                jumps[a] = ("if", b, k)
            jumps[k] = ("endif",)
        elif kw == "while":
            if top is not None and top[0] == "do" and top[1] == lab:
                stack.pop()
                jumps[top[2]] = ("do", k)
                jumps[k] = ("do-while", top[2])
            else:
                stack.append(["while", lab, k, []])
        elif kw == "endwhile":
            if top is None or top[0] != "while" or top[1] != lab:
                raise err(k, f"'endwhile' without a matching 'o{lab} while'", word)
            stack.pop()
            jumps[top[2]] = ("while", k)
            jumps[k] = ("endwhile", top[2])
        elif kw == "do":
            stack.append(["do", lab, k, []])
        elif kw == "repeat":
            stack.append(["repeat", lab, k, []])
        elif kw == "endrepeat":
            if top is None or top[0] != "repeat" or top[1] != lab:
                raise err(k, f"'endrepeat' without a matching 'o{lab} repeat'", word)
            stack.pop()
            jumps[top[2]] = ("repeat", k)
            jumps[k] = ("endrepeat", top[2])
        elif kw in ("break", "continue"):
            loop = next((e for e in reversed(stack) if e[0] in LOOPS and e[1] == lab), None)
            if loop is None:
                raise err(k, f"'{kw}' outside the loop o{lab}", word)
            jumps[k] = (kw, loop[2])
        elif kw in ("call", ""):
            pass
    if stack:
        kind, lab, k, _ = stack[-1]
        ends = {"sub": "endsub", "if": "endif", "while": "endwhile", "do": "while", "repeat": "endrepeat"}
        raise err(k, f"'o{lab} {kind}' is never closed (no 'o{lab} {ends[kind]}')", f"O{lab} {kind}".upper())
