"""The scenario: everything that reads a scenario file (TOML) or scenario data and turns it into a validated system.

- :mod:`.reader`: the file parsed as a TOML document (:func:`~.reader.read_document`, the one parse of a scenario
  file), the typed reader validation records its problems with, the overrides and how problems name their source.
- :mod:`.system`: :func:`~.system.load_system`, :func:`~.system.system_from_data`, the system structure and the
  tables without a module of their own (recording, plots, quality).
- :mod:`.experiment`: ``[experiment]``, its time grid and the algorithm's options.
- :mod:`.components`: components from FMUs or in-process factories; which factories a scenario may name.
- :mod:`.connections`: connections, their type and unit checks and conversions.
- :mod:`.signals`: input signals, events and stop conditions, each beside the TOML it is read from.
- :mod:`.loops`: algebraic loops (cycles of direct feedthrough).
- :mod:`.compat`: what the system asks of the chosen algorithm.
- :mod:`.delays`: the TLM line delays the master sets from the schedule.

What it may import: the master's lower layers (errors, slave, units, bonds, parameters, locate, varref, shipped)
and, inside functions, the algorithm registry (:mod:`ehsm.algorithms`, which does not import this package); nothing
that runs a system (runner, execution, api, cli). Its modules import each other, never this ``__init__``, which
imports nothing: ``ehsm.scenario.signals`` loads without the rest.
"""
