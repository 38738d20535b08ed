"""The G and M codes by name, and LinuxCNC's modal groups.

G codes are keyed as LinuxCNC keys them internally: ten times the number
(``G64`` is 640, ``G90.1`` is 901), so that ``G5.2`` and ``G52`` stay
apart. :class:`G` names each one; being an ``IntEnum``, ``G.G64 == 640``.
To support a code that is refused today: take it out of :data:`REFUSED_G`,
and give it a step in :meth:`cnc_interp.rs274.interp.Interpreter.execute`
(motion codes in ``move``; splines in :mod:`.splines`, canned cycles in
:mod:`.cycles`, spiral arcs in :mod:`.spiral`, as G5.x, G73/G81-G89 and
spiral arcs were added).
"""

from __future__ import annotations

from enum import IntEnum


class G(IntEnum):
    """A G code, ten times its number."""

    G0 = 0
    G1 = 10
    G2 = 20
    G3 = 30
    G4 = 40
    G5 = 50
    G5_1 = 51
    G5_2 = 52
    G5_3 = 53
    G5_4 = 54
    G7 = 70
    G8 = 80
    G10 = 100
    G17 = 170
    G17_1 = 171
    G18 = 180
    G18_1 = 181
    G19 = 190
    G19_1 = 191
    G20 = 200
    G21 = 210
    G28 = 280
    G28_1 = 281
    G30 = 300
    G30_1 = 301
    G33 = 330
    G33_1 = 331
    G38_2 = 382
    G38_3 = 383
    G38_4 = 384
    G38_5 = 385
    G40 = 400
    G41 = 410
    G41_1 = 411
    G42 = 420
    G42_1 = 421
    G43 = 430
    G43_1 = 431
    G43_2 = 432
    G49 = 490
    G52 = 520
    G53 = 530
    G54 = 540
    G55 = 550
    G56 = 560
    G57 = 570
    G58 = 580
    G59 = 590
    G59_1 = 591
    G59_2 = 592
    G59_3 = 593
    G61 = 610
    G61_1 = 611
    G64 = 640
    G73 = 730
    G76 = 760
    G80 = 800
    G81 = 810
    G82 = 820
    G83 = 830
    G84 = 840
    G85 = 850
    G86 = 860
    G87 = 870
    G88 = 880
    G89 = 890
    G90 = 900
    G90_1 = 901
    G91 = 910
    G91_1 = 911
    G92 = 920
    G92_1 = 921
    G92_2 = 922
    G92_3 = 923
    G93 = 930
    G94 = 940
    G95 = 950
    G96 = 960
    G97 = 970
    G98 = 980
    G99 = 990

    def __str__(self) -> str:
        return f"G{self.value / 10:g}"


def g_text(code: int) -> str:
    """``G64``, ``G90.1``: the code as the user writes it."""
    return f"G{code / 10:g}"


#: axis letters of LinuxCNC that a 2-axis XY machine does not have (Z is ignored with a warning)
ROTARY_OR_EXTRA = frozenset("abcuvw")

#: motion group (group 1)
MOTION = frozenset(
    {
        G.G0,
        G.G1,
        G.G2,
        G.G3,
        G.G33,
        G.G33_1,
        G.G38_2,
        G.G38_3,
        G.G38_4,
        G.G38_5,
        G.G73,
        G.G76,
        G.G80,
        G.G81,
        G.G82,
        G.G83,
        G.G84,
        G.G85,
        G.G86,
        G.G87,
        G.G88,
        G.G89,
        G.G5,
        G.G5_1,
        G.G5_2,
        G.G5_3,
        G.G5_4,
    }
)
STRAIGHT = (G.G0, G.G1)
ARCS = (G.G2, G.G3)
CANNED = frozenset({G.G73, G.G76, *range(G.G81, G.G89 + 1, 10)})
#: the other modal groups; ``non-modal`` is group 0
GROUPS = {
    "plane": {G.G17, G.G18, G.G19, G.G17_1, G.G18_1, G.G19_1},
    "distance": {G.G90, G.G91},
    "ijk": {G.G90_1, G.G91_1},
    "feed mode": {G.G93, G.G94, G.G95},
    "units": {G.G20, G.G21},
    "cutter comp": {G.G40, G.G41, G.G41_1, G.G42, G.G42_1},
    "tool length": {G.G43, G.G43_1, G.G43_2, G.G49},
    "retract": {G.G98, G.G99},
    "coord system": {G.G54, G.G55, G.G56, G.G57, G.G58, G.G59, G.G59_1, G.G59_2, G.G59_3},
    "path control": {G.G61, G.G61_1, G.G64},
    "spindle mode": {G.G96, G.G97},
    "lathe": {G.G7, G.G8},
    "non-modal": {G.G4, G.G10, G.G28, G.G28_1, G.G30, G.G30_1, G.G52, G.G53, G.G92, G.G92_1, G.G92_2, G.G92_3},
}
GROUP_OF = {g: name for name, codes in GROUPS.items() for g in codes} | dict.fromkeys(MOTION, "motion")
#: non-modal codes that take the axis words of their block (no motion may share them)
USES_AXIS_WORDS = (G.G10, G.G28, G.G30, G.G52, G.G92)
#: G54..G59.3 -> coordinate system 1..9 (#5220)
COORD_INDEX = {g: i for i, g in enumerate(sorted(GROUPS["coord system"]), start=1)}
COORD_CODE = {i: g for g, i in COORD_INDEX.items()}


def _each(codes, text: str) -> dict:
    """One table entry for several codes that share a text."""
    return dict.fromkeys(codes, text)


#: codes LinuxCNC knows that a 2-axis laser cutter cannot run, with the reason
REFUSED_G = {
    G.G33: "G33 spindle-synchronised motion (threading) is not possible on a laser cutter",
    G.G33_1: "G33.1 rigid tapping is not possible on a laser cutter",
    **_each((G.G38_2, G.G38_3, G.G38_4, G.G38_5), "G38.x probing is not emulated"),
    G.G76: "G76 threading is spindle-synchronised motion, not possible on a laser cutter",
    G.G84: "G84 tapping is spindle-synchronised motion, not possible on a laser cutter",
    G.G93: "inverse-time feed (G93) is not supported; use G94 (units per minute)",
    G.G95: "feed per revolution (G95) is not supported; use G94 (units per minute)",
    **_each((G.G17_1, G.G18_1, G.G19_1), "G17.1/G18.1/G19.1 planes (UVW) are not supported"),
    G.G96: "constant surface speed (G96) has no meaning on a laser cutter",
}

# M codes by group; the ones only warned about are named
M_GROUP = {
    **_each((0, 1, 2, 30, 60), "stop"),
    **_each((6, 61), "tool"),
    **_each((3, 4, 5), "spindle"),
    **_each((7, 8, 9), "coolant"),
    **_each(range(48, 54), "override"),
    **_each(range(62, 69), "io"),
    **_each(range(70, 74), "state"),
    19: "spindle-orient",
}
M_USER = range(100, 200)  # M100-M199: user programs
M_PAUSE = (0, 1, 60)
M_END = (2, 30)
M_LASER = {3: "M3", 4: "M4", 5: "off"}  # the spindle codes, as laser modes
M_NOTE = {
    **_each(M_PAUSE, "program pause (M0/M1/M60): the emulator does not stop"),
    6: "tool change ignored (a laser has one beam; T selects the kerf width for G41/G42 from the tool table)",
    **_each((7, 8, 9), "coolant/air assist (M7/M8/M9) ignored"),
    19: "spindle orientation (M19) ignored",
    **_each(range(48, 54), "override switches (M48-M53) ignored"),
    **_each(range(62, 69), "digital/analog I/O (M62-M68) ignored"),
    **_each(range(70, 74), "modal state save/restore (M70-M73) ignored"),
}
