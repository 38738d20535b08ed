"""The vocabulary every package shares, the lowest layer (pure Python, numpy).

- :mod:`cnc_base.axes`: the two axes ``x``, ``y`` and their order.
- :mod:`cnc_base.units`: SI inside, the CNC's shop units (mm, mm/min, um) outside.
- :mod:`cnc_base.checks`: the one validator of numbers from users and files.
- :mod:`cnc_base.timing`: the timing modes and the lockstep window.
- :mod:`cnc_base.exits`: the exit statuses of every command and node.
- :mod:`cnc_base.jsonfmt`: how results and messages are written as JSON.

It imports no other package of the project; every other one may import it.
"""
