"""The controller side of the emulator: from a G-code program or a DXF drawing
to one setpoint per sample. Where to add what:

- ``program/``: the program model (segments, Program, its numpy table, units).
- ``rs274/``: LinuxCNC's RS274NGC dialect (read, check, execute; named codes).
- ``curves/``: curve fitting (biarcs) shared by DXF splines and G5.x.
- ``drawing/``: DXF drawings to contours, kerf offsets and G-code.
- ``planner/``: motion planning modes under machine limits (one module each).
- ``interpolation/``: the paper's interpolators and sampling-period rules.
- ``node/``: the interpolator node (the only rclpy code here).
- ``runspec.py``: the frozen description of one run that every node is handed.
- ``checks.py``: the one validator of numbers given by users and files.
"""
