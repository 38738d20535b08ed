"""Lines of RS274NGC (LinuxCNC dialect) to blocks: comments, words, parameter
settings, O-words and expressions.

A line is read as LinuxCNC reads it: comments ``( )`` and ``;`` removed,
then spaces removed and letters lowered everywhere else (so ``#<my name>``
is ``#<myname>``). What is left is, in order: an optional block delete ``/``,
an optional ``N`` number, then either an O-word statement or any mix of
words (``G1``, ``X[#1+2]``, ``F#<feed>``) and parameter settings
(``#1=5``, ``#<depth>=[#1*2]``).

Values (LinuxCNC's *real value*): a number (``-1.5``, ``.5``; no exponent), an
expression in brackets, a parameter (``#5``, ``##1``, ``#[1+2]``, ``#<name>``),
or a unary function (``sin[30]``, ``atan[1]/[2]``, ``exists[#<x>]``); any of
them may carry a sign. Expressions use LinuxCNC's precedence, highest first:
``**``; ``*`` ``/`` ``mod``; ``+`` ``-``; ``eq ne gt ge lt le``; ``and or xor``;
operators of one precedence are applied left to right. ``eq``/``ne`` compare
with LinuxCNC's tolerance 1e-6; angles are in degrees.

Values are compiled once per line into constants (floats) or small closures
``f(ctx)`` evaluated when the block runs (``ctx`` is the interpreter, giving
parameters through ``ctx.param(ref)``), so a loop body is parsed once.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field

from cnc_interp.rs274.errors import GCodeError

#: LinuxCNC's tolerance of ``eq`` and ``ne`` (interp_internal.hh TOLERANCE_EQUAL)
TOLERANCE_EQUAL = 1e-6

WORD_LETTERS = frozenset("abcdefghijklmnpqrstuvwxyz$@^")  # 'o' starts an O-word; @ ^ polar
_NUMBER_RE = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)")
_FAST_LINE_RE = re.compile(r"(?:[a-mp-z][+-]?(?:\d+\.?\d*|\.\d+))+")
_FAST_WORD_RE = re.compile(r"([a-mp-z])([+-]?(?:\d+\.?\d*|\.\d+))")
_NAME_RE = re.compile(r"<([^>]*)>")
_OKEYWORDS = (
    "endrepeat",
    "endwhile",
    "continue",
    "elseif",
    "endsub",
    "repeat",
    "return",
    "endif",
    "break",
    "while",
    "call",
    "else",
    "sub",
    "if",
    "do",
)
_FUNCTIONS = ("exists", "round", "acos", "asin", "atan", "sqrt", "abs", "cos", "exp", "fix", "fup", "sin", "tan", "ln")
# binary operators by text, longest first, with (precedence, function)
_BINOPS = ("**", "*", "/", "+", "-", "mod", "eq", "ne", "gt", "ge", "lt", "le", "and", "xor", "or")


class EvalError(ArithmeticError):
    """An expression that cannot be evaluated (division by zero, ...)."""


def _div(a, b):
    if b == 0.0:
        raise EvalError("attempt to divide by zero")
    return a / b


def _mod(a, b):
    if b == 0.0:
        raise EvalError("attempt to divide by zero (mod 0)")
    r = math.fmod(a, b)
    return r + abs(b) if r < 0.0 else r


def _pow(a, b):
    if a < 0.0 and b != math.floor(b):
        raise EvalError("attempt to raise a negative number to a non-integer power")
    if a == 0.0 and b < 0.0:
        raise EvalError("attempt to divide by zero (0 to a negative power)")
    try:
        return math.pow(a, b)
    except OverflowError:
        raise EvalError("number too large (overflow)") from None


_OPS = {
    "**": (6, _pow),
    "*": (5, lambda a, b: a * b),
    "/": (5, _div),
    "mod": (5, _mod),
    "+": (4, lambda a, b: a + b),
    "-": (4, lambda a, b: a - b),
    "eq": (3, lambda a, b: 1.0 if abs(a - b) < TOLERANCE_EQUAL else 0.0),
    "ne": (3, lambda a, b: 0.0 if abs(a - b) < TOLERANCE_EQUAL else 1.0),
    "gt": (3, lambda a, b: 1.0 if a > b else 0.0),
    "ge": (3, lambda a, b: 1.0 if a >= b else 0.0),
    "lt": (3, lambda a, b: 1.0 if a < b else 0.0),
    "le": (3, lambda a, b: 1.0 if a <= b else 0.0),
    "and": (2, lambda a, b: 0.0 if (a == 0.0 or b == 0.0) else 1.0),
    "or": (2, lambda a, b: 1.0 if (a != 0.0 or b != 0.0) else 0.0),
    "xor": (2, lambda a, b: 1.0 if ((a == 0.0) != (b == 0.0)) else 0.0),
}


def _acos(x):
    if not -1.0 <= x <= 1.0:
        raise EvalError(f"argument to acos out of range: {x:g}")
    return math.degrees(math.acos(x))


def _asin(x):
    if not -1.0 <= x <= 1.0:
        raise EvalError(f"argument to asin out of range: {x:g}")
    return math.degrees(math.asin(x))


def _ln(x):
    if x <= 0.0:
        raise EvalError(f"zero or negative argument to ln: {x:g}")
    return math.log(x)


def _sqrt(x):
    if x < 0.0:
        raise EvalError(f"negative argument to sqrt: {x:g}")
    return math.sqrt(x)


def _exp(x):
    try:
        return math.exp(x)
    except OverflowError:
        raise EvalError("number too large (exp overflow)") from None


def _round(x):
    # LinuxCNC: (int)(x +- 0.5), i.e. halves away from zero
    return float(math.trunc(x + (-0.5 if x < 0.0 else 0.5)))


_UNARY = {
    "abs": abs,
    "acos": _acos,
    "asin": _asin,
    "cos": lambda x: math.cos(math.radians(x)),
    "exp": _exp,
    "fix": lambda x: float(math.floor(x)),
    "fup": lambda x: float(math.ceil(x)),
    "ln": _ln,
    "round": _round,
    "sin": lambda x: math.sin(math.radians(x)),
    "sqrt": _sqrt,
    "tan": lambda x: math.tan(math.radians(x)),
}


def _safe(f):
    """``f`` with overflow, domain errors and non-finite results as EvalError."""

    def g(*args):
        try:
            r = f(*args)
        except (OverflowError, ValueError):
            raise EvalError("number too large or out of range") from None
        if not math.isfinite(r):
            raise EvalError("number too large (not finite)")
        return r

    return g


_OPS = {k: (p, _safe(f)) for k, (p, f) in _OPS.items()}
_UNARY = {k: _safe(f) for k, f in _UNARY.items()}
_ATAN2 = _safe(lambda a, b: math.degrees(math.atan2(a, b)))


def ev(v, ctx) -> float:
    """The value of a compiled value: a float, or a closure of ``ctx``."""
    return v if v.__class__ is float else v(ctx)


@dataclass(frozen=True)
class ParamRef:
    """A parameter: numbered (``index`` a compiled value) or named
    (``name`` without the brackets, lower case, no spaces)."""

    name: str | None = None
    index: object = None


@dataclass
class OWord:
    """An O-word statement: label (``<name>`` text or the number as text),
    keyword ('' for a bare program number) and its bracketed arguments."""

    label: str
    keyword: str
    args: list = field(default_factory=list)


@dataclass
class Block:
    """One line, parsed. ``words``: (letter, compiled value, text);
    ``assigns``: (ParamRef, compiled value); ``oword``: an O-word statement or
    None; ``delete``: a leading ``/``; ``comments``: the texts of the
    comments (for messages such as ``(MSG, ...)``)."""

    line_no: int
    words: list
    assigns: list
    oword: OWord | None = None
    delete: bool = False
    comments: tuple = ()
    empty: bool = False


def strip_comments(raw: str, src: str, n: int) -> tuple[str, tuple]:
    """Code part of a line and its comments: ``( )`` removed (not nested),
    ``;`` ends the line."""
    if "(" not in raw and ")" not in raw and ";" not in raw:
        return raw, ()
    out = []
    comments = []
    start = -1
    for i, ch in enumerate(raw):
        if start >= 0:
            if ch == ")":
                comments.append(raw[start + 1 : i])
                start = -1
            elif ch == "(":
                raise GCodeError(
                    src, n, "nested comment: '(' inside a comment", raw[max(start, i - 15) : i + 1].strip()
                )
            continue
        if ch == "(":
            start = i
        elif ch == ")":
            raise GCodeError(src, n, "')' without an opening '('", ")")
        elif ch == ";":
            comments.append(raw[i + 1 :])
            break
        else:
            out.append(ch)
    if start >= 0:
        raise GCodeError(src, n, "unclosed comment: '(' without ')'", raw[start:].strip()[:20])
    return "".join(out), tuple(comments)


class _LineParser:
    """Recursive-descent reader of one normalised line (see the module doc)."""

    def __init__(self, s: str, src: str, n: int):
        self.s, self.src, self.n, self.i = s, src, n, 0

    def err(self, message: str, at: int | None = None) -> GCodeError:
        i = self.i if at is None else at
        return GCodeError(self.src, self.n, message, self.s[max(0, i - 8) : i + 8] or self.s[-8:])

    def peek(self) -> str:
        return self.s[self.i] if self.i < len(self.s) else ""

    def startswith(self, text: str) -> bool:
        return self.s.startswith(text, self.i)

    # -- values

    def real_value(self):
        c = self.peek()
        if c and c in "+-":
            self.i += 1
            nxt = self.peek()
            if nxt.isdigit() or nxt == ".":
                self.i -= 1
            else:
                v = self.real_value()
                if c == "+":
                    return v
                return -v if v.__class__ is float else (lambda ctx, v=v: -v(ctx))
        c = self.peek()
        if c == "[":
            return self.expression()
        if c == "#":
            ref = self.param_ref()
            return lambda ctx, ref=ref: ctx.param(ref)
        if "a" <= c <= "z":
            return self.function()
        m = _NUMBER_RE.match(self.s, self.i)
        if m is None:
            if c == "":
                raise self.err("a number or value is missing at the end of the line")
            raise self.err(f"bad number format at {_show(c)!r}")
        self.i = m.end()
        if self.peek() == ".":
            raise self.err("bad number format (two decimal points)")
        v = float(m.group(0))
        if not math.isfinite(v):
            raise self.err("number too large")
        return v

    def param_ref(self) -> ParamRef:
        assert self.peek() == "#"
        self.i += 1
        if self.peek() == "<":
            m = _NAME_RE.match(self.s, self.i)
            if m is None:
                raise self.err("named parameter not terminated with '>'")
            self.i = m.end()
            name = m.group(1)
            if not name:
                raise self.err("named parameter with an empty name")
            return ParamRef(name=name)
        if self.peek() == "":
            raise self.err("parameter number missing after '#'")
        return ParamRef(index=self.real_value())

    def function(self):
        for name in _FUNCTIONS:
            if self.startswith(name):
                start = self.i
                self.i += len(name)
                if self.peek() != "[":
                    raise self.err(f"left bracket missing after the function name {name!r}", start)
                if name == "exists":
                    self.i += 1
                    if not (self.peek() == "#" and self.s.startswith("<", self.i + 1)):
                        raise self.err("exists[] needs a named parameter, e.g. exists[#<name>]")
                    ref = self.param_ref()
                    if self.peek() != "]":
                        raise self.err("right bracket missing after exists[#<name>")
                    self.i += 1
                    return lambda ctx, ref=ref: ctx.exists(ref)
                arg = self.expression()
                if name == "atan":
                    if self.peek() != "/":
                        raise self.err("atan needs two arguments: atan[y]/[x]")
                    self.i += 1
                    if self.peek() != "[":
                        raise self.err("left bracket missing after atan[y]/")
                    arg2 = self.expression()
                    return _fold2(_ATAN2, arg, arg2)
                return _fold1(_UNARY[name], arg)
        raise self.err(f"unknown word or function starting with {_show(self.peek())!r}")

    def expression(self):
        assert self.peek() == "["
        start = self.i
        self.i += 1
        values = [self.real_value()]
        ops = []
        while True:
            c = self.peek()
            if c == "]":
                self.i += 1
                break
            if c == "":
                raise self.err("unclosed expression: ']' missing", start)
            for op in _BINOPS:
                if self.startswith(op):
                    self.i += len(op)
                    break
            else:
                raise self.err(f"unknown operator at {_show(c)!r} in an expression")
            prec = _OPS[op][0]
            while ops and _OPS[ops[-1]][0] >= prec:
                b, a = values.pop(), values.pop()
                values.append(_fold2(_OPS[ops.pop()][1], a, b))
            ops.append(op)
            values.append(self.real_value())
        while ops:
            b, a = values.pop(), values.pop()
            values.append(_fold2(_OPS[ops.pop()][1], a, b))
        return values[0]

    # -- the line

    def block(self) -> Block:
        s = self.s
        blk = Block(self.n, [], [])
        if self.peek() == "/":
            blk.delete = True
            self.i += 1
        if self.peek() == "n":
            m = re.compile(r"n\d+(?:\.\d*)?").match(s, self.i)
            if m is None:
                raise self.err("N word without a line number")
            self.i = m.end()
        if self.peek() == "o":
            blk.oword = self.oword()
            return blk
        while self.i < len(s):
            c = s[self.i]
            if c == "#":
                ref = self.param_ref()
                if self.peek() != "=":
                    raise self.err("equal sign missing in parameter setting")
                self.i += 1
                blk.assigns.append((ref, self.real_value()))
            elif c in WORD_LETTERS:
                start = self.i
                self.i += 1
                if c == "n":
                    raise self.err("N word (line number) only at the start of a line", start)
                v = self.real_value()
                blk.words.append((c, v, s[start : self.i].upper()))
            else:
                raise self.err(f"bad character {_show(c)!r}")
        return blk

    def oword(self) -> OWord:
        s = self.s
        start = self.i
        self.i += 1
        if self.peek() == "<":
            m = _NAME_RE.match(s, self.i)
            if m is None:
                raise self.err("O-word name not terminated with '>'", start)
            label = "<" + m.group(1) + ">"
            self.i = m.end()
        else:
            m = re.compile(r"\d+").match(s, self.i)
            if m is None:
                raise self.err("O-word without a number or <name>", start)
            label = str(int(m.group(0)))
            self.i = m.end()
        if self.i == len(s):
            return OWord(label, "")  # a program number (O1001)
        for kw in _OKEYWORDS:
            if s.startswith(kw, self.i):
                self.i += len(kw)
                break
        else:
            raise self.err("unknown O-word statement (expected sub, endsub, call, if, while, do, repeat, ...)")
        args = []
        while self.peek() == "[":
            args.append(self.expression())
        if self.i != len(s):
            raise self.err("unexpected characters after the O-word statement")
        if kw != "call" and len(args) > 1:
            raise self.err(f"'{kw}' takes at most one [expression]")
        if kw in ("if", "elseif", "while", "repeat") and not args:
            raise self.err(f"'{kw}' needs an [expression]")
        return OWord(label, kw, args)


def _fold1(f, a):
    if a.__class__ is float:
        try:
            return f(a)
        except EvalError:
            pass  # raised when (if ever) the block runs
    return lambda ctx: f(ev(a, ctx))


def _fold2(f, a, b):
    if a.__class__ is float and b.__class__ is float:
        try:
            return f(a, b)
        except EvalError:
            pass
    return lambda ctx: f(ev(a, ctx), ev(b, ctx))


def _show(ch: str) -> str:
    return ch if " " <= ch <= "~" else ch.encode("unicode_escape").decode("ascii")


_BAD_CHARS_RE = re.compile(r"[^\x20-\x7e\t\r\n\f\v]")


def parse_line(raw: str, src: str, n: int) -> Block:
    """One source line to a :class:`Block` (``empty`` when it holds no code)."""
    bad = _BAD_CHARS_RE.search(raw)
    if bad is not None:
        # outside comments only: comments may hold any text (an 8-bit code page)
        code_only, _ = strip_comments(raw, src, n)
        bad = _BAD_CHARS_RE.search(code_only)
        if bad is not None:
            raise GCodeError(
                src,
                n,
                f"character {_show(bad.group(0))!r} is not G-code (binary data or a non-ASCII "
                "letter outside a comment)",
                code_only[max(0, bad.start() - 6) : bad.start() + 2],
            )
    code, comments = strip_comments(raw, src, n)
    s = "".join(code.split()).lower()
    if not s:
        return Block(n, [], [], comments=comments, empty=True)
    if s[0] in "gxymfijr" and _FAST_LINE_RE.fullmatch(s):
        # the common case: plain words with numbers only
        words = []
        for m in _FAST_WORD_RE.finditer(s):
            v = float(m.group(2))
            if not math.isfinite(v):
                raise GCodeError(src, n, "number too large", m.group(0))
            words.append((m.group(1), v, m.group(0).upper()))
        return Block(n, words, [], comments=comments)
    try:
        blk = _LineParser(s, src, n).block()
    except RecursionError:
        raise GCodeError(src, n, "expression nested too deeply", s[:16]) from None
    blk.comments = comments
    return blk
