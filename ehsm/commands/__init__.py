"""The command line: ``ehsm`` and its subcommands, each a module with ``add_arguments`` and ``run``.

- :mod:`.cli`: the dispatcher (the console script's entry point);
- :mod:`.run`: ``ehsm run``, and the ``--set`` overrides parser the other commands share;
- :mod:`.sweep`, :mod:`.validate`, :mod:`.ssp`: ``ehsm sweep``, ``ehsm validate``, ``ehsm export-ssp``.

The FMU build (``ehsm build``, ``ehsm host-env``) and the report (``ehsm report``) are reached by module name from
the dispatcher's table: they are not part of the master.

May import: base, slaves, observers, execution, scenario, results, ssp, validate, pipeline, sweep (ehsm.layers).
"""
