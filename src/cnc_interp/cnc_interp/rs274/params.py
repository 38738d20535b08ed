"""Parameters: numbered (#1..#5601), named local (``#<name>``) and named
global (``#<_name>``), and LinuxCNC's read-only predefined ones.

Numbered parameters LinuxCNC keeps in machine units ("native units": the
machine's ``[TRAJ]LINEAR_UNITS``; mm here unless told otherwise):

====================  ==================================================
#5161-#5169           G28 home position (machine coordinates)
#5181-#5189           G30 position
#5210                 1 while G92 offsets are applied
#5211-#5219           G92 offsets
#5220                 the coordinate system in use (1 = G54 ... 9 = G59.3)
#5221-#5229, #5230    G54 offsets X Y Z A B C U V W, XY rotation R [deg]
#5241 ... #5390       G55 ... G59.3, every 20
#5400                 tool number in the spindle
#5410                 its diameter (the tool table's D, machine units)
#5420-#5428           current position in program coordinates and units
====================  ==================================================

#1-#30 are the subroutine arguments, saved and restored around a call.
"""

from __future__ import annotations

#: LinuxCNC's RS274NGC_MAX_PARAMETERS: #1 .. #5601
MAX_PARAMETERS = 5602
SUB_PARAMS = 30
MAX_CALL_LEVELS = 10


def coord_base(system: int) -> int:
    """First parameter of coordinate system ``system`` (1 = G54, ... 9 = G59.3)."""
    return 5201 + 20 * system


G28_BASE = 5161
G30_BASE = 5181
G92_BASE = 5211
G92_FLAG = 5210
COORD_SYSTEM = 5220
TOOL_NUMBER = 5400
TOOL_DIAMETER = 5410
POSITION_BASE = 5420
