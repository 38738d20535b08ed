"""The lowest layer of the analysis: what a machine is and what a run gives.

- :mod:`~cnc_analysis.model.machine`: :class:`Machine` (two drives, limits)
  and :func:`load_machine`, the one preset reader.
- :mod:`~cnc_analysis.model.machine_file`: the strict YAML reading of a preset.
- :mod:`~cnc_analysis.model.result`: :class:`SimResult`, a run's named signals.
- ``presets/``: the shipped machines (``paper``, ``mismatched``, ``linuxcnc``),
  installed to ``share/cnc_analysis/presets``.

Every other sub-package (metrics, simulation, advice, io, presentation, cli,
nodes) builds on this one; it imports none of them.
"""
