"""Test FMU over the ToyVolume subsystem."""
import ehsm_fmi

ehsm_fmi.script_prologue(globals())

from ehsm_toy_volume import ToyVolume as _Model  # noqa: E402


class ToyVolume(ehsm_fmi.SubsystemSlave):
    subsystem = _Model
