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

from .component import PhysicsError, Slot
from .fluid import P_ATM
from .params import Constraint, Param, nonnegative

LINE_DELAY_STEPS = nonnegative(
    "line_delay_steps", 1.0, "1",
    "TLM line delay in communication steps: T_line = line_delay_steps H for every step (0: T_line fixed)", "chosen",
    hi=16.0, note="1 under Jacobi (the default, right in any fixed-step host at any step), 1/2 under Gauss-Seidel; "
                  "the ehsm master sets it from its schedule (T_line then applies until the first step)")
"""Line delay that follows the communication step, so that a master at any step, fixed or variable, keeps every
line equal to the volume it stands for (Zc = B k H / V, capacitance V / B whatever H); only the line's parasitic
inductance Zc T changes with the step."""

WAVE_INTERPOLATION = Param(
    "wave_interpolation", 0.0, "1",
    "incoming TLM wave inside a communication step: 0 held at the latest point, 1 linear between the last two",
    "chosen", lo=0.0, hi=1.0,
    note="1 makes the coupling second order in the step (docs/performance.md, 'Second-order hydraulic bonds'); "
         "the published wave is then the end-of-step value")
"""How a C-type subsystem sees the wave c2 = p1 + Zc q1 of the Q-type side over a step (issue 35).

0 (held): c2 of the latest point over the whole step, and the published wave c1 built from the step's mean flow.
1 (linear): c2 runs linearly from the wave of the previous communication point at the start of the step to that of
the latest point at its end. With a line delay of one step (Jacobi), the wave that reaches the internal end over
[t, t + H] left the external end over [t - H, t], and both ends of that interval are known at t; the linear wave is
that delayed wave to second order. The published wave is then the end-of-step value c1 = p2 + Zc q2 of the internal
node (the value that travels the line's delay to the other end), not the step mean (a mean belongs to the middle of
the step and would lengthen the delay by H / 2). Under Jacobi the motor's port outputs (node pressure and flow)
are then the end-of-step values that wave is made of, sampled at the points like the Q-type side's (the bond's
energy account); under Gauss-Seidel they stay the step means. The interpolation is in the step's own parameter
s = (t' - t) / H, so it needs only the inputs of the last two points: under Gauss-Seidel it is the same formula
with the line's delay H / 2 (:func:`wave_reference_time`). Before the first step the lines are at rest (the wave
the subsystem published at the start): over the first step the wave that left the other end over [-H, 0), that
rest wave, is held, and the first inputs' arrives at H (where the published wave is taken). A wave that jumps (a
line started by a pressure step) makes the exact line's waves a staircase that neither holding nor interpolating
follows (a time shift of H / 2 either way, measured): second order holds for a smooth excitation. A step of
another length than the last interpolates over its own length. The inputs of the last point are part of the
subsystem's saved state."""

REST_DOC = ("pressure of the line at port {port} before t = 0 (at rest: no flow), which sets the port's outputs and "
            "the subsystem's initial state; both ends of a bond must agree (the ehsm master writes one value to both)")


def rest_pressure(name: str, port: str, default: float = 0.0) -> Param:
    """The parameter that states a port's line at rest before t = 0 (:class:`Port` ``rest``)."""
    return Param(name, default, "Pa", REST_DOC.format(port=port), "chosen", lo=-P_ATM, hi=1e9,
                 note="0: the system starts from rest at tank pressure")


SLIVER = 1e-6
"""A step shorter than this fraction of the last full step is a sliver (a host's closing step that rounds its time
to the stop time): the lines keep the delay and impedance of the last full step (:func:`line_delay`), so that a
step of 6e-16 s changes nothing physical."""

WAVE_CONSTRAINTS = (Constraint("wave_interpolation * (1 - wave_interpolation) <= 0",
                               "wave_interpolation is 0 (held wave) or 1 (linear wave)"),)


@dataclass(frozen=True)
class Port:
    """A hydraulic TLM port of a subsystem, declared once beside its variables.

    ``role`` C: the subsystem owns the line (publishes ``X_c``, ``X_Zc``; reads ``X_q``, ``X_p``), and its line
    delay is the subsystem's ``T_line`` / ``line_delay_steps``. Role Q: the reverse. ``node_pressure`` and
    ``node_flow`` (C-type, optional) name the outputs holding the pressure at the line's internal end and the flow
    the subsystem draws from the line there (times ``node_flow_sign``), which lets a master account the energy
    crossing the bond at both ends; ``node_energy`` (optional) the output holding the energy the line's volume
    stores, so that the account separates what the line stores from what the coupling creates. ``rest`` names the
    parameter holding the line's pressure before t = 0 (:func:`rest_pressure`; a C-type side whose volume is at one
    pressure may name one parameter for several ports)."""

    name: str
    role: str
    description: str
    node_pressure: str = ""
    node_flow: str = ""
    node_flow_sign: float = 1.0
    node_energy: str = ""
    rest: str = ""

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
        if port.rest not in cls.parameters.names():
            problems.append(f"{cls.name}: port {port.name}: rest pressure {port.rest!r} is not a parameter")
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


def is_sliver(H: float, h_full: float) -> bool:
    """Whether a step of H is a sliver of the last full step ``h_full`` (:data:`SLIVER`)."""
    return 0.0 < H < SLIVER * h_full


class StartsAtRest:
    """Mixin of a Subsystem with hydraulic ports (put it before Subsystem in the bases): the start-up contract
    (docs/fmus.md, "Start-up"), which makes the start the same in every host whatever it exchanges, and when.

    Every line is at rest before t = 0, at its port's rest pressure (the parameter :class:`Port` ``rest`` names).
    The outputs at t = 0 follow from the parameters alone: a Q-type port publishes ``q = 0`` and ``p`` the rest
    pressure, a C-type port the wave of its node fed by the rest wave. Over the first step every port sees its
    line at rest, whatever a host set: the wave that reaches a port over [0, H] left the other end before t = 0
    (a C-type port: ``q = 0``, ``p`` the rest pressure; a Q-type port: ``c`` the rest pressure, ``Zc = 0``, the
    port held at it for that step). A C-type side without lines (``T_line = 0``: plain pressure ports) uses its
    inputs from the first step. The inputs a host sets at t = 0 are therefore never used (fmpy's
    ``simulate_ssp`` sets 0 on every connected input there, the ehsm master the outputs at t = 0); from the
    second step on the ports use their inputs. The count of steps taken (to 2) is part of the saved state."""

    _steps = Slot()
    """Steps taken, counted to 2."""

    @classmethod
    def slot_layout(cls):
        return (("_steps", 1), *super().slot_layout())

    def rest_inputs(self):
        """The inputs of lines at rest; other inputs (a load torque, a throttle area) as they are."""
        u = self.u.copy()
        for port in self.ports:
            rest = self.values[port.rest]
            if port.role == "C":
                u[self.input_index(port.member("q"))] = 0.0
                u[self.input_index(port.member("p"))] = rest
            else:
                u[self.input_index(port.member("c"))] = rest
                u[self.input_index(port.member("Zc"))] = 0.0
        return u

    def step_inputs(self):
        """The inputs held over the step being taken (or the last one taken): those of lines at rest over the
        first (and before it), the host's afterwards."""
        return self.rest_inputs() if self._steps == 0 or (self._steps == 1 and self._lines()) else self.u

    def _lines(self) -> bool:
        """Whether the ports are lines (a Q-type side's always are: the line is the other side's)."""
        return True

    def _rest_port_outputs(self) -> None:
        """A Q-type side's port outputs at t = 0: no flow, the rest pressure."""
        for port in self.ports:
            if port.role == "Q":
                self.y[self._out_index[port.member("q")]] = 0.0
                self.y[self._out_index[port.member("p")]] = self.values[port.rest]

    def step(self, t: float, H: float) -> None:
        steps, self._steps = self._steps, min(self._steps + 1, 2)
        try:
            super().step(t, H)
        except Exception:
            self._steps = steps
            raise

    def extra_state(self) -> list[float]:
        return [float(self._steps), *super().extra_state()]

    def set_extra_state(self, extra: list[float]) -> None:
        if not extra or extra[0] not in (0.0, 1.0, 2.0):
            raise PhysicsError(f"{self.name}: the saved state lacks the count of steps taken")
        self._steps = int(extra[0])
        super().set_extra_state(list(extra[1:]))


class LinesFollowingTheStep(StartsAtRest):
    """Mixin of a C-type Subsystem that owns TLM lines (put it before Subsystem in the bases).

    The subsystem sets its lines' impedances for every step through ``_set_line_delay(self._line_step(H))`` (from
    :func:`line_delay`) and records the step in ``_h_last`` and the last full step in ``_h_line`` (a sliver keeps
    the lines of the last full step, :data:`SLIVER`), both part of its saved state, so that a restored state and a
    parameter change between steps keep the impedances of the last full step rather than those of T_line.

    With ``wave_interpolation = 1`` (:data:`WAVE_INTERPOLATION`) the subsystem also keeps the inputs of the last
    communication point (``_u_last``) and the ODE inputs of the last step (``_ode``: the waves at its end, their
    slopes and the end time, laid out by the subsystem's ``ode_inputs``), both part of the saved state:
    ``_wave_inputs(t, H)`` gives the ODE inputs of the step about to be taken.
    """

    _h_last = Slot()
    _h_line = Slot()
    _u_last = Slot()
    _ode = Slot()
    n_ode: int = 0
    """Length of the ODE input vector of a step with the linear wave (the subsystem's layout)."""

    @classmethod
    def slot_layout(cls):
        return (*super().slot_layout(), ("_h_last", 1), ("_h_line", 1), ("_u_last", len(cls.inputs)),
                ("_ode", cls.n_ode))

    def _set_line_delay(self, H: float) -> None:
        raise NotImplementedError

    def _lines(self) -> bool:
        """``T_line = 0``: no lines, plain pressure ports, which act from the first step."""
        return self.values["T_line"] > 0.0

    def _line_step(self, H: float) -> float:
        """The step whose delay the lines carry over a step of H: H itself, or the last full step if H is a
        sliver of it (:func:`is_sliver`)."""
        if is_sliver(H, self._h_line):
            return self._h_line
        if H > 0.0:
            self._h_line = H
        return H

    def _ode_inputs(self, t: float, H: float, u_prev, out) -> None:
        """Fill ``out`` (length n_ode) with the ODE inputs of the step [t, t + H] whose wave runs from that of
        ``u_prev`` (the inputs of the previous point) to that of ``self.u`` (:func:`wave_reference_time`); for the
        first step (``u_prev`` None) the rest wave held, which the latest inputs' replace at t + H only."""
        raise NotImplementedError

    @property
    def interpolating(self) -> bool:
        return self.values["wave_interpolation"] == 1.0

    def _history(self):
        """The inputs of the last communication point and the ODE inputs of the last step (views of the frame, zero
        until the first step, which does not read them)."""
        return self._u_last, self._ode

    def _wave_inputs(self, t: float, H: float):
        """The ODE inputs of the step [t, t + H] with the linear wave, kept in ``_ode``; the inputs of this point
        become the previous point's for the next step (call it once per step, after ``_set_line_delay(H)``)."""
        u_last, ode = self._history()
        self._ode_inputs(t, H, u_last if self._h_last > 0.0 else None, ode)
        u_last[:] = self.step_inputs()
        return ode

    def set_parameter(self, name: str, value: float) -> None:
        super().set_parameter(name, value)
        if self._h_line > 0.0:
            self._set_line_delay(self._h_line)
            self.update_outputs()

    def extra_state(self) -> list[float]:
        u_last, ode = self._history()
        return [*super().extra_state(), self._h_last, self._h_line, *u_last.tolist(), *ode.tolist()]

    def set_extra_state(self, extra: list[float]) -> None:
        u_last, ode = self._history()
        super().set_extra_state(list(extra[:1]))
        extra = extra[1:]
        if len(extra) not in (2, 2 + u_last.size + ode.size):
            raise PhysicsError(f"{self.name}: unexpected line state of length {len(extra)}")
        self._h_last, self._h_line = float(extra[0]), float(extra[1])
        if len(extra) > 2:
            u_last[:] = extra[2:2 + u_last.size]
            ode[:] = extra[2 + u_last.size:]
        self._set_line_delay(self._h_line)


def wave_reference_time(values, t: float, H: float) -> tuple[float, bool] | None:
    """For the linear wave over the step [t, t + H]: (the time at which the incoming wave equals that of the
    latest inputs, whether the published wave is the end-of-step value), or None where the wave stays held. The
    incoming wave is the line through the last two points delayed by the line, c2(t') = w(t' - T), T = k H
    (``line_delay_steps``), the latest point taken at t:

    - k = 1 (Jacobi): the wave runs from the previous point's at t to the latest at t + H, and the published wave
      is the end-of-step value, which the other side uses one step later: a delay of H both ways;
    - k = 1/2 (Gauss-Seidel, the C-type side stepping first): the line reaches the latest wave at t + H / 2 (an
      extrapolation over the second half of the step), and the published wave stays the step mean's, which stands
      for the middle of the step, H / 2 before the Q-type side uses it at t + H: a delay of H / 2 both ways;
    - any other k (multirate partners), a fixed delay (``line_delay_steps`` = 0) and no line (T_line = 0): held.
    """
    k = values["line_delay_steps"]
    if values["T_line"] == 0.0 or k not in (0.5, 1.0):
        return None
    return t + k * H, k == 1.0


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


@njit(cache=True)
def q_rest_inputs(u, first, rest):
    """:meth:`StartsAtRest.rest_inputs` of a Q-type kind on its frame, for its compiled step: a copy of ``u`` with
    each port's wave ``c`` at its rest pressure ``rest[k]`` and its ``Zc`` 0, the ports' (c, Zc) being the input pairs
    ``u[first + 2 k]``, ``u[first + 2 k + 1]`` (the throttle's and the servo valve's layout)."""
    v = u.copy()
    for k in range(rest.shape[0]):
        v[first + 2 * k] = rest[k]
        v[first + 2 * k + 1] = 0.0
    return v


# --- the line logic of a LinesFollowingTheStep kind on its frame (the kind's compiled step) -----------------------
E_STEPS, E_H_LAST, E_H_LINE, E_U_LAST = 0, 1, 2, 3
"""Offsets in the frame's slot section of a LinesFollowingTheStep kind (:meth:`LinesFollowingTheStep.slot_layout`):
``_steps``, ``_h_last``, ``_h_line``, then ``_u_last`` (one entry per input) and ``_ode`` (``n_ode`` entries)."""


@njit(cache=True)
def compiled_line_delay(line_delay_steps, T_line, H):
    """:func:`line_delay` from the two parameters: ``line_delay_steps`` H, the fixed ``T_line``, or 0 without
    lines."""
    if T_line == 0.0:
        return 0.0
    return line_delay_steps * H if line_delay_steps > 0.0 and H > 0.0 else T_line


@njit(cache=True)
def compiled_line_step(H, h_line):
    """:meth:`LinesFollowingTheStep._line_step` on the slot ``_h_line``: (the step whose delay the lines carry, the
    new ``_h_line``): the last full step for a sliver of it (:func:`is_sliver`), else H, which a step H > 0 makes
    the last full step."""
    if 0.0 < H < SLIVER * h_line:
        return h_line, h_line
    if H > 0.0:
        return H, H
    return H, h_line


@njit(cache=True)
def compiled_wave_reference(line_delay_steps, T_line, t, H):
    """:func:`wave_reference_time` from the two parameters: (whether the wave is linear, the time it equals that of
    the latest inputs, whether the published wave is the end-of-step value); held: (False, t + H, False)."""
    k = line_delay_steps
    if T_line == 0.0 or not (k == 0.5 or k == 1.0):
        return False, t + H, False
    return True, t + k * H, k == 1.0


@njit(cache=True)
def compiled_uses_rest_inputs(steps, T_line):
    """:meth:`StartsAtRest.step_inputs`' choice for a LinesFollowingTheStep kind, ``steps`` the slot ``_steps``:
    the inputs of lines at rest before the first step and over it (without lines, ``T_line = 0``, only before)."""
    return steps == 0.0 or (steps == 1.0 and T_line > 0.0)


@njit(cache=True)
def compiled_rest_inputs(u, n_ports, rest, out):
    """:meth:`StartsAtRest.rest_inputs` into ``out`` for a C-type side whose inputs start with the pairs
    (``X_q``, ``X_p``) of its ``n_ports`` ports, every line at rest at the pressure ``rest``: no flow, the rest
    pressure; the other inputs as in ``u`` (the C-type counterpart of :func:`q_rest_inputs`)."""
    out[:] = u
    for k in range(n_ports):
        out[2 * k] = 0.0
        out[2 * k + 1] = rest
