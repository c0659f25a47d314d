"""FMI plumbing shared by every EHSM FMU: the generic pythonfmu slave over a physics Subsystem, unit definitions,
the model-description completion and the FMU documentation.

Bundled into each FMU's ``resources/`` next to ``ehsm_physics``; imports pythonfmu and ehsm_physics only.
"""
__version__ = "0.1.0"

from .bundle import adopt_resources, script_prologue  # noqa: E402
from .slave import SubsystemSlave  # noqa: E402

__all__ = ["SubsystemSlave", "script_prologue", "adopt_resources", "__version__"]
