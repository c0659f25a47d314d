"""SSP 1.0 (System Structure and Parameterization) packages: export a scenario, read and run any package.

- :mod:`ehsm.ssp.export`: a scenario (TOML) -> ``NAME.ssp`` (``SystemStructure.ssd``, the FMUs, the parameter
  set ``resources/NAME.ssv``, the master's experiment in an ``org.ehsm.experiment`` annotation);
- :mod:`ehsm.ssp.read`: an ``.ssp`` (ours or another tool's) -> the :class:`~ehsm.scenario.system.SystemStructure` the
  master runs, through the same validation as a scenario file;
- :mod:`ehsm.ssp.schema`: validation against the normative SSP 1.0 XML schemas;
- :mod:`ehsm.commands.ssp`: ``ehsm export-ssp``.

The mapping and what other tools do with a package: docs/ssp.md.

May import: base, slaves, observers, execution, scenario (ehsm.layers).
"""
from __future__ import annotations

NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    "ssm": "http://ssp-standard.org/SSP1/SystemStructureParameterMapping",
    "ssb": "http://ssp-standard.org/SSP1/SystemStructureSignalDictionary",
}
EHSM_ANNOTATION = "org.ehsm.experiment"
"""Annotation type of the master's experiment (step, algorithm, signals, events, recording, ...)."""
EHSM_NS = "urn:org.ehsm:ssp:experiment:1"
OSP_ANNOTATION = "com.opensimulationplatform"
"""libcosim's annotation: the base step of its fixed-step (Jacobi) algorithm."""
OSP_NS = "http://opensimulationplatform.com/SSP/OSPAnnotations"
SSD_NAME = "SystemStructure.ssd"
PARAMETER_SET_TYPE = "application/x-ssp-parameter-set"
FMU_TYPE = "application/x-fmu-sharedlibrary"
