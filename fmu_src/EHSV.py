"""EHSV FMU: Two-stage flapper-nozzle servo valve; Q-type at ports P, T, A, B; input current i.

Thin wrapper: the ports, parameters and equations are those of ``ehsm_physics.servo_valve.ServoValve``; the FMI plumbing is
``ehsm_fmi.SubsystemSlave``. Only the slave class may derive from Fmi2Slave in this module (pythonfmu looks it up);
the prologue must stay first (see ``ehsm_fmi.bundle``).
"""
import ehsm_fmi

ehsm_fmi.script_prologue(globals())

from ehsm_physics.servo_valve import ServoValve as _Model  # noqa: E402


class EHSV(ehsm_fmi.SubsystemSlave):
    subsystem = _Model
