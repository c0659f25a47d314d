"""Throttle FMU: Throttle orifice between two hydraulic nodes; Q-type at ports A and B.

Thin wrapper: the ports, parameters and equations are those of ``ehsm_physics.throttle.Throttle``; the FMI plumbing is
``ehsm_fmi.SubsystemSlave``. Only the slave class may derive from Fmi2Slave in this module (pythonfmu looks it up);
the prologue must stay first (see ``ehsm_fmi.bundle``).
"""
import ehsm_fmi

ehsm_fmi.script_prologue(globals())

from ehsm_physics.throttle import Throttle as _Model  # noqa: E402


class Throttle(ehsm_fmi.SubsystemSlave):
    subsystem = _Model
