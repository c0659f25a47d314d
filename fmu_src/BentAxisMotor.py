"""BentAxisMotor FMU: Nine-piston bent-axis motor with its line volumes; C-type at ports A and B; input load torque.

Thin wrapper: the ports, parameters and equations are those of ``ehsm_physics.motor.BentAxisMotor``; the FMI plumbing is
``ehsm_fmi.SubsystemSlave``. Only the slave class may derive from Fmi2Slave in this module (pythonfmu looks it up);
the prologue must stay first (see ``ehsm_fmi.bundle``).
"""
import ehsm_fmi

ehsm_fmi.script_prologue(globals())

from ehsm_physics.motor import BentAxisMotor as _Model  # noqa: E402


class BentAxisMotor(ehsm_fmi.SubsystemSlave):
    subsystem = _Model
