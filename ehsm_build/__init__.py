"""The FMU build: ``ehsm build`` (both FMI versions), the FMU binary compiled from pythonfmu's vendored sources
(``native/``) and ``ehsm host-env`` for hosts of FMUs without that binary.

The FMU side of the project, beside the packages it builds from: ``ehsm_physics`` (the models), ``ehsm_fmi`` (their
FMI bindings, and the catalogue of FMUs) and ``ehsm_format`` (the vocabulary shared with the master). A package of its
own, not a part of ``ehsm_fmi``, because ``ehsm_fmi`` is bundled into every FMU's ``resources/`` and runs there,
while this runs only at build time (pythonfmu's builders, fmpy's validator, a C++ compiler) and must stay out of the
FMUs; and not a part of the master ``ehsm``, which reads FMUs without knowing how they are made
(``tests/master/test_layers.py``). The ``ehsm`` command reaches it by a module name in its table of subcommands
(``ehsm.commands.cli.COMMANDS``), imported only when ``ehsm build`` or ``ehsm host-env`` runs.

What it may import (checked by ``tests/master/test_layers.py``): ``ehsm_format``, ``ehsm_physics``, ``ehsm_fmi``, and
of the master only :data:`MASTER_MODULES`, inside the functions that need them.
"""

MASTER_MODULES = ("ehsm.warm", "ehsm.observers.progress")
"""The master's modules the build imports: ``ehsm.warm`` compiles the master's numba helpers after a build, so that
no run compiles them; ``ehsm.observers.progress`` counts numba's compilations, for the smoke run's report of the
kernel cache as for the progress line of a run."""
