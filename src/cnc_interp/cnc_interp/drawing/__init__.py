"""CAD drawings (DXF) to the G-code a laser cutter's software would write.

- :mod:`~cnc_interp.drawing.dxf`: the entities ezdxf reads, as edges.
- :mod:`~cnc_interp.drawing.polygons`: the shared polygon checks of closed contours.
- :mod:`~cnc_interp.drawing.contours`: edges chained into closed contours, order, direction, leads.
- :mod:`~cnc_interp.drawing.offset`: the exact kerf offset of a contour.
- :mod:`~cnc_interp.drawing.to_gcode`: contours written as G-code.
- :mod:`~cnc_interp.drawing.options`: the DXF options (command line and node
  parameters) and the ``cnc-gcode`` command.
"""
