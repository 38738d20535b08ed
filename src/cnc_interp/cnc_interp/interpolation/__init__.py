"""From a program to one setpoint per sample k (the paper's interpolators).

- :mod:`~cnc_interp.interpolation.interpolators`: reference-word circular
  interpolation schemes, linear interpolation, sampling-period rules, and the
  :class:`Interpolator` that yields samples to the node and whole arrays to
  the batch simulation from the same code.
- :mod:`~cnc_interp.interpolation.budget`: the memory admission of a run's samples.

Add an interpolation scheme or a sampling-period rule here.
"""
