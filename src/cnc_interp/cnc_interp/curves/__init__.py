"""Curve fitting shared by every reader that meets a free-form curve.

- :mod:`~cnc_interp.curves.edges`: the plane edge (line or arc, in the
  drawing's units) that fitted curves are made of.
- :mod:`~cnc_interp.curves.biarcs`: tangent-continuous biarcs within a
  tolerance, for DXF ELLIPSE/SPLINE and G-code splines alike.

Add a new curve kind (a spline form, a clothoid) here.
"""
