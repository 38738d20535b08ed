"""The program model: what every reader produces and every later stage takes.

- :mod:`~cnc_interp.program.geometry`: :class:`Line`, :class:`Arc`, :class:`Dwell`
  and :class:`Program` (SI units: m, m/s), the joint names ``AXES``.
- :mod:`~cnc_interp.program.table`: a program's segments as numpy columns.
- :mod:`~cnc_base.units`: the shop units (mm, mm/min) and their factors.
- :mod:`~cnc_interp.program.textfile`: reading a program's text.

Add a new kind of segment here; readers (``rs274``, ``drawing``) and the
planner and interpolators then learn to make and take it.
"""
