"""The scenario: what reads a scenario file (TOML) or scenario data and turns it into a validated system.

- :mod:`.system`: :func:`~.system.load_system`, :func:`~.system.system_from_data` and the system structure.
- :mod:`.signals`: input signals, events and stop conditions.

What it may import: the master's lower layers (errors, slave, units, bonds, parameters, locate, varref, shipped)
and, inside functions, the algorithm registry (:mod:`ehsm.algorithms`, which does not import this package); nothing
that runs a system (runner, execution, api, cli). Its modules import each other, never this ``__init__``, which
imports nothing: ``ehsm.scenario.signals`` loads without the rest.
"""
