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

- :mod:`.bonds`: hydraulic bonds between TLM ports and their rest pressures; :mod:`.parameters`: parameter values
  against their declared ranges and constraints; :mod:`.locate`: the line of a key in the file; :mod:`.shipped`:
  the scenarios shipped with the package, by name.

Its modules import each other, never this ``__init__``, which imports nothing: ``ehsm.scenario.signals`` loads
without the rest. May import: base, slaves, observers, execution (ehsm.layers); the execution only for the
algorithm registry (each algorithm's options and capabilities), inside functions.
"""
