"""CAD drawings (DXF) to the G-code a laser cutter's software would write.

- :mod:`~cnc_interp.drawing.dxf`: the entities ezdxf reads, as edges.
- :mod:`~cnc_interp.drawing.contours`: edges chained into closed contours, nested, ordered,
  oriented, with leads and the kerf offset applied to whole contours.
- :mod:`~cnc_interp.drawing.offset`: the exact offset of a closed chain of edges.
- :mod:`~cnc_interp.drawing.to_gcode`: contours written as G-code.
- :mod:`~cnc_interp.drawing.options`: the DXF options (command line and node
  parameters) and the ``cnc-gcode`` command.
"""
