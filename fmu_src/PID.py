"""PID FMU: PID position controller with saturation and anti-windup; signals only.

Thin wrapper: the ports, parameters and equations are those of ``ehsm_physics.controllers.PID``; the FMI plumbing is
``ehsm_fmi.SubsystemSlave``. Only the slave class may derive from Fmi2Slave in this module (pythonfmu looks it up);
the prologue must stay first (see ``ehsm_fmi.bundle``).
"""
import ehsm_fmi

ehsm_fmi.script_prologue(globals())

from ehsm_physics.controllers import PID as _Model  # noqa: E402


class PID(ehsm_fmi.SubsystemSlave):
    subsystem = _Model
