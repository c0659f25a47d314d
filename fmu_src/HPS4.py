"""HPS4 FMU: the hydraulic power supply feeding 4 servo valves; C-type at ports P1..P4.

Thin wrapper: the ports, parameters and equations are those of ``ehsm_physics.supply.SharedSupply4``; the FMI
plumbing is ``ehsm_fmi.SubsystemSlave``. Only the slave class may derive from Fmi2Slave in this module (pythonfmu
looks it up); the prologue must stay first (see ``ehsm_fmi.bundle``).
"""
import ehsm_fmi

ehsm_fmi.script_prologue(globals())

from ehsm_physics.supply import SharedSupply4 as _Model  # noqa: E402


class HPS4(ehsm_fmi.SubsystemSlave):
    subsystem = _Model
