"""Smooth curves turned into lines and arcs, shared by every reader that meets
a free-form curve: the DXF reader (ELLIPSE, SPLINE) and the G-code splines
(G5, G5.1, G5.2/G5.3).

- :mod:`~cnc_interp.curves.edges`: the plane edge (line or arc, in the
  drawing's units) that fitted curves are made of.
- :mod:`~cnc_interp.curves.biarcs`: tangent-continuous biarcs within a tolerance.
- :mod:`~cnc_interp.curves.nurbs`: rational B-splines as LinuxCNC defines G5.x.
- :mod:`~cnc_interp.curves.fit`: a curve's edges within a tolerance (biarcs).

Add a new curve kind (a spline form, a clothoid) here.
"""
