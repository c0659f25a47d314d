"""Transmission-line (TLM) coupling of hydraulic ports: the convention every hydraulic subsystem follows.

A hydraulic connection between two subsystems is a lossless line of delay T and characteristic impedance Zc
(Hopsan's formulation; physics notes, section 3). The line carries the capacitance of the volume it stands for,
V = B T / Zc, so a subsystem that owns a volume at its port (the motor's lines A and B, the HPS outlet volume)
represents that volume as the line: ``Zc = B T / V``, with T equal to the communication step.

Port variables (``X`` is the port name, for example ``A``):

======================  ==============================  =====================================================
role                    outputs                         inputs
======================  ==============================  =====================================================
C-type (capacitive)     ``X_c`` Pa, ``X_Zc`` Pa s/m3    ``X_q`` m3/s, ``X_p`` Pa  (from the Q-type side)
Q-type (resistive)      ``X_q`` m3/s, ``X_p`` Pa        ``X_c`` Pa, ``X_Zc`` Pa s/m3  (from the C-type side)
======================  ==============================  =====================================================

``X_q`` is always the flow from the Q-type side into the C-type side's node; the Q-type side solves its flow with
the port pressure ``p = c + Zc q`` and publishes both q and that p.

Timing rule: *neither side has direct feedthrough at a hydraulic port*. Both publish at the end of each
communication step, computed from their state then and the port inputs held over the step, so a system of hydraulic
FMUs contains no algebraic loop. The line's one-way delay T_line is half the exchange round trip, which depends on
the master's schedule: under Jacobi (every slave steps on the outputs of the previous communication point) the
round trip is 2 H and T_line = H represents the volume; under Gauss-Seidel (one side steps on the other's outputs
of the same step) it is H, and T_line = H / 2 does. tests/physics/test_supply.py checks both schedules against the
physics. With ``line_delay_steps`` = k > 0 a C-type subsystem sets T_line = k H at every step from the step size
it is given (k = 1 under Jacobi, 1/2 under Gauss-Seidel), which a variable communication step needs.

Inside the C-type subsystem the line runs from the external end (1, at the Q-type side) to the internal end (2, at
the subsystem's own node). With q_k the flow *into the line* at end k:

    c2 = p1 + Zc q1          held over the next communication step (p1 = X_p, q1 = X_q)
    p2 = c2 + Zc q2          the internal node, solved together with the subsystem's own flows
    c1 = p2 + Zc q2          published as X_c at the end of the step

At steady state q2 = -q1 and p1 = p2. With Zc = 0 the port degenerates to a plain pressure: p2 = X_p. The delay of
the exchange is the line's physical delay, which is why the scheme is stable for any orifice conductance
and any step, unlike a zero-order-hold exchange of pressure and flow.
"""
from __future__ import annotations

from dataclasses import dataclass

from numba import njit

from ehsm_format import MEMBERS, ROLES  # the port vocabulary, shared with the master

from .params import nonnegative

LINE_DELAY_STEPS = nonnegative(
    "line_delay_steps", 1.0, "1",
    "TLM line delay in communication steps: T_line = line_delay_steps H for every step (0: T_line fixed)", "chosen",
    hi=16.0, note="1 under Jacobi (the default, right in any fixed-step host at any step), 1/2 under Gauss-Seidel; "
                  "the ehsm master sets it from its schedule (T_line then applies until the first step)")
"""Line delay that follows the communication step, so that a master at any step, fixed or variable, keeps every
line equal to the volume it stands for (Zc = B k H / V, capacitance V / B whatever H); only the line's parasitic
inductance Zc T changes with the step."""



@dataclass(frozen=True)
class Port:
    """A hydraulic TLM port of a subsystem, declared once beside its variables.

    ``role`` C: the subsystem owns the line (publishes ``X_c``, ``X_Zc``; reads ``X_q``, ``X_p``), and its line
    delay is the subsystem's ``T_line`` / ``line_delay_steps``. Role Q: the reverse. ``node_pressure`` and
    ``node_flow`` (C-type, optional) name the outputs holding the pressure at the line's internal end and the flow
    the subsystem draws from the line there (times ``node_flow_sign``), which lets a master account the energy
    crossing the bond at both ends; ``node_energy`` (optional) the output holding the energy the line's volume
    stores, so that the account separates what the line stores from what the coupling creates."""

    name: str
    role: str
    description: str
    node_pressure: str = ""
    node_flow: str = ""
    node_flow_sign: float = 1.0
    node_energy: str = ""

    def member(self, kind: str) -> str:
        return f"{self.name}_{kind}"

    def published(self) -> tuple[str, str]:
        """Kinds this side publishes as outputs."""
        return ("c", "Zc") if self.role == "C" else ("q", "p")


def check_ports(cls) -> list[str]:
    """Problems of a subsystem's port declarations: unknown role, members missing or in the wrong direction or
    unit, node variables that are not outputs, a C-type port without the line-delay parameters."""
    problems = []
    ins = {v.name: v for v in cls.inputs}
    outs = {v.name: v for v in cls.outputs}
    names = [p.name for p in cls.ports]
    if len(set(names)) != len(names):
        problems.append(f"{cls.name}: port names repeat: {names}")
    for port in cls.ports:
        if port.role not in ROLES:
            problems.append(f"{cls.name}: port {port.name}: role {port.role!r} is not one of {ROLES}")
            continue
        for kind, unit, _ in MEMBERS:
            var = port.member(kind)
            table = outs if kind in port.published() else ins
            if var not in table:
                problems.append(f"{cls.name}: port {port.name}: {var} must be an "
                                f"{'output' if table is outs else 'input'}")
            elif table[var].unit != unit:
                problems.append(f"{cls.name}: port {port.name}: {var} has unit {table[var].unit}, expected {unit}")
        for node in (port.node_pressure, port.node_flow, port.node_energy):
            if node and node not in outs:
                problems.append(f"{cls.name}: port {port.name}: node variable {node} is not an output")
        if port.role == "C":
            missing = [n for n in ("T_line", "line_delay_steps") if n not in cls.parameters.names()]
            if missing:
                problems.append(f"{cls.name}: C-type port {port.name} needs the parameters {missing}")
    return problems


def line_delay(values, H: float) -> float:
    """The delay of a subsystem's lines over a step of H: ``line_delay_steps`` H, or the fixed ``T_line``;
    ``T_line = 0`` means no line at all (plain pressure ports) whatever ``line_delay_steps`` says."""
    k, fixed = values["line_delay_steps"], values["T_line"]
    if fixed == 0.0:
        return 0.0
    return k * H if k > 0.0 and H > 0.0 else fixed


class LinesFollowingTheStep:
    """Mixin of a C-type Subsystem that owns TLM lines (put it before Subsystem in the bases).

    The subsystem sets its lines' impedances for every step through ``_set_line_delay(H)`` (from
    :func:`line_delay`) and records the step in ``_h_last``, which is part of its saved state, so that a restored
    state and a parameter change between steps keep the impedances of the last step rather than those of T_line.
    """

    _h_last: float = 0.0

    def _set_line_delay(self, H: float) -> None:
        raise NotImplementedError

    def set_parameter(self, name: str, value: float) -> None:
        super().set_parameter(name, value)
        if self._h_last > 0.0:
            self._set_line_delay(self._h_last)
            self.update_outputs()

    def extra_state(self) -> list[float]:
        return [self._h_last]

    def set_extra_state(self, extra: list[float]) -> None:
        if len(extra) != 1:
            super().set_extra_state(extra)
        self._h_last = float(extra[0])
        self._set_line_delay(self._h_last)


def line_impedance(bulk_modulus: float, delay: float, volume: float) -> float:
    """Characteristic impedance Zc = B T / V (Pa s/m3) of a line that carries volume V with delay T."""
    return bulk_modulus * delay / volume


@njit(cache=True)
def incoming_wave(p_ext, q_ext, Zc):
    """Wave variable c2 reaching the internal end: c2 = p1 + Zc q1."""
    return p_ext + Zc * q_ext


@njit(cache=True)
def outgoing_wave(p_int, q_int, Zc):
    """Wave variable c1 published at the external end: c1 = p2 + Zc q2 (q2 into the line at the internal end)."""
    return p_int + Zc * q_int
