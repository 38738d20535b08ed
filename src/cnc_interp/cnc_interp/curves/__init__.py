"""Smooth curves turned into lines and arcs, shared by the DXF reader
(ELLIPSE, SPLINE) and the G-code splines (G5, G5.1, G5.2/G5.3):
:mod:`.nurbs` evaluates rational B-splines as LinuxCNC defines G5.x,
:mod:`.fit` fits biarcs within a tolerance (:mod:`cnc_interp.biarcs`)."""
