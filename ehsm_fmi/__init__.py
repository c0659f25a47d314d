"""FMI plumbing shared by every EHSM FMU: the generic slave over a physics Subsystem (FMI-independent core, FMI 2.0
binding on pythonfmu, FMI 3.0 binding on pythonfmu3), unit definitions, the model-description completions and the
FMU documentation.

Bundled into each FMU's ``resources/`` next to ``ehsm_physics``. ``SubsystemSlave`` (FMI 2.0, imports pythonfmu) and
``SubsystemSlave3`` (FMI 3.0, imports pythonfmu3) are imported on first use, so that an FMU of either version needs
only the pythonfmu flavour it bundles.
"""
__version__ = "0.1.0"

from .bundle import adopt_resources, script_prologue  # noqa: E402

__all__ = ["SubsystemSlave", "SubsystemSlave3", "script_prologue", "adopt_resources", "__version__"]


def __getattr__(name: str):
    if name == "SubsystemSlave":
        from .fmi2 import SubsystemSlave
        return SubsystemSlave
    if name == "SubsystemSlave3":
        from .fmi3 import SubsystemSlave3
        return SubsystemSlave3
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
