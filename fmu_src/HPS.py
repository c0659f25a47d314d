"""HPS FMU: Hydraulic power supply: pump, relief valve and outlet volume; C-type at port P.

Thin wrapper: the ports, parameters and equations are those of ``ehsm_physics.supply.HydraulicPowerSupply``; the FMI plumbing is
``ehsm_fmi.SubsystemSlave``. Only the slave class may derive from Fmi2Slave in this module (pythonfmu looks it up);
the prologue must stay first (see ``ehsm_fmi.bundle``).
"""
import ehsm_fmi

ehsm_fmi.script_prologue(globals())

from ehsm_physics.supply import HydraulicPowerSupply as _Model  # noqa: E402


class HPS(ehsm_fmi.SubsystemSlave):
    subsystem = _Model
