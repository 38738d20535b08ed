"""One block, read and checked: LinuxCNC's ``read_line`` and ``check_items``.

:func:`read_block` evaluates a block's words (expressions and parameters
take the values from before the block, as LinuxCNC's do), performs its
parameter assignments, and sorts its G and M codes into their modal groups,
refusing what a 2-axis laser cutter cannot run (:data:`codes.REFUSED_G`).
:func:`check_block` refuses words that nothing in the block (or the motion
mode in effect) uses. Executing the checked block, in LinuxCNC's order, is
:meth:`cnc_interp.rs274.interp.Interpreter.execute`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from cnc_interp.rs274.codes import (
    ARCS,
    GROUP_OF,
    M_GROUP,
    M_USER,
    REFUSED_G,
    ROTARY_OR_EXTRA,
    G,
)
from cnc_interp.rs274.cycles import CYCLES, DWELL_CYCLES, PECK_CYCLES


@dataclass
class Block:
    """A read block: ``words`` {letter: (value, text)} other than G and M;
    ``groups`` {modal group: (code x10, text)}; ``ms`` {M group: (code, text)};
    ``mcodes`` the M words in order; ``axis_words`` {x|y|z: (value, text)}."""

    words: dict
    groups: dict
    ms: dict
    mcodes: list = field(default_factory=list)
    #: X, Y, Z words (polar ``@ ^`` words become X and Y here when executed)
    axis_words: dict = field(default_factory=dict)

    def code(self, group: str):
        """The code of ``group`` in this block, or None."""
        return self.groups[group][0] if group in self.groups else None

    def text(self, group: str) -> str:
        return self.groups[group][1]

    @property
    def nonmodal(self):
        return self.code("non-modal")

    @property
    def motion(self):
        """(code, text) of the block's motion code, or None."""
        return self.groups.get("motion")


def read_block(interp, blk) -> Block | None:
    """Evaluate ``blk`` (a lexed line) with the parameters of ``interp``, do
    its assignments, and group its codes; None for a block with no words."""
    err = interp.err
    words: dict = {}
    gcodes: list = []
    mcodes: list = []
    for letter, v, text in blk.words:
        val = v if v.__class__ is float else v(interp)
        if not math.isfinite(val):
            raise err("value is not a finite number", text)
        if letter == "g":
            gcodes.append((val, text))
        elif letter == "m":
            mcodes.append((val, text))
        else:
            if letter in words:
                raise err(f"word {letter.upper()} given twice in one block", text)
            words[letter] = (val, text)
    if blk.assigns:
        vals = [(ref, v if v.__class__ is float else v(interp)) for ref, v in blk.assigns]
        for ref, val in vals:
            interp.set_param(ref, val)
    if not (words or gcodes or mcodes):
        return None
    axis_words = {a: words[a] for a in "xyz" if a in words}
    return Block(words, _g_groups(gcodes, err), _m_groups(mcodes, err), mcodes, axis_words)


def _g_groups(gcodes, err) -> dict:
    """G codes, one per modal group."""
    groups: dict = {}
    for val, text in gcodes:
        g10 = round(val * 10)
        if abs(val * 10 - g10) > 1e-3:
            raise err(f"unknown G code G{val:g}", text)
        grp = GROUP_OF.get(g10)
        if grp is None:
            raise err(f"unknown G code G{val:g}", text)
        if g10 in REFUSED_G:
            raise err(f"G{val:g}: {REFUSED_G[g10]}", text)
        if grp in groups:
            if grp == "motion" and G.G80 in (g10, groups[grp][0]):  # G80 with a motion code: LinuxCNC runs it
                if g10 == G.G80:
                    continue
            else:
                raise err(f"two G codes of the {grp} group in one block ({groups[grp][1]} and {text})", text)
        groups[grp] = (G(g10), text)
    return groups


def _m_groups(mcodes, err) -> dict:
    """M codes, one per group, at most four a block."""
    ms: dict = {}
    for val, text in mcodes:
        m = round(val)
        if abs(val - m) > 1e-4:
            raise err(f"unknown M code M{val:g}", text)
        grp = M_GROUP.get(m)
        if grp is None:
            if m in M_USER:
                grp = "user"
            else:
                raise err(f"unknown M code M{m}", text)
        if grp in ms:
            raise err(f"two M codes of one group in one block ({ms[grp][1]} and {text})", text)
        ms[grp] = (m, text)
    if len(mcodes) > 4:
        raise err("more than four M words in one block", mcodes[4][1])
    return ms


def check_block(b: Block, motion_in_effect, err, *, nurbs_open: bool = False) -> None:
    """Refuse axes this machine lacks and words that nothing uses: P (G4,
    G10, G64, G2/G3 turns, G5/G5.2 weights, dwelling cycles, M codes), Q (G64,
    G5, pecking cycles, M codes), L (G10, G5.2 order, cycle repeats), E, H
    (G43); between G5.2 and G5.3 (``nurbs_open``) only G5.2 points."""
    words = b.words
    if not ROTARY_OR_EXTRA.isdisjoint(words):
        letter = next(a for a in sorted(ROTARY_OR_EXTRA) if a in words)
        raise err(f"axis {letter.upper()} is not on this 2-axis XY machine", words[letter][1])
    nonmodal = b.nonmodal
    motion = b.code("motion")
    new_motion = motion_in_effect if motion is None else motion  # the motion this block runs in
    if nurbs_open and new_motion not in (G.G5_2, G.G5_3):
        raise err("between G5.2 and G5.3 only NURBS control points (G5.2) are allowed", b.motion[1] if b.motion else "")
    if "p" in words:
        uses_p = (
            nonmodal in (G.G4, G.G10)
            or b.code("path control") == G.G64
            or motion in ARCS
            or (motion_in_effect in ARCS and motion is None)
            or bool(b.mcodes)
            or new_motion in (G.G5, G.G5_2)
            or new_motion in DWELL_CYCLES
        )
        if not uses_p:
            raise err("P word with no G or M code that uses it", words["p"][1])
    if "q" in words and not (
        b.code("path control") == G.G64 or b.mcodes or new_motion == G.G5 or new_motion in PECK_CYCLES
    ):
        raise err("Q word with no G or M code that uses it", words["q"][1])
    if "l" in words and nonmodal != G.G10 and not b.mcodes and new_motion != G.G5_2 and new_motion not in CYCLES:
        raise err("L word with no G10 to use it", words["l"][1])
    if "e" in words and not b.mcodes:
        raise err("E word with no M code that uses it", words["e"][1])
    if "h" in words and b.code("tool length") not in (G.G43, G.G43_1, G.G43_2):
        raise err("H word with no G43 to use it", words["h"][1])
