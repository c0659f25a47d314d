"""The contract every subsystem model meets, and the base class that implements the common part.

A subsystem declares, in one place each: its parameters (:class:`~ehsm_physics.params.ParameterSet`), its inputs,
outputs and states (:class:`Variable`: name, unit, description, start, physical range), a compiled right-hand side
and an output function. The base class then provides:

- construction from parameter overrides by name, validated (``ParameterError`` names the parameter and range);
- ``set_inputs`` / ``set_input`` with a range check (``InputError`` names the variable and the value);
- ``step(t, H)``: advance over one communication step with inputs held (``StepError`` on failure, state unchanged);
- ``outputs``: valid as soon as the object exists (computed from the initial state and start inputs);
- ``get_state`` / ``set_state``: the complete state (integrator's substep included), a plain list of floats, so a
  restored state continues bit for bit.

Subsystems without continuous dynamics or with a closed-form update override ``_advance``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, ClassVar, Mapping, Sequence

import numpy as np

from . import frame, integrator
from .params import ParameterError, ParameterSet


class PhysicsError(Exception):
    """Base of the errors a subsystem raises for bad input or a failed step."""


class InputError(PhysicsError, ValueError):
    """An input value is not finite or outside its physical range."""


class StepError(PhysicsError, RuntimeError):
    """The subsystem could not be advanced over a communication step; its state is unchanged."""


__all__ = ["Variable", "Slot", "Subsystem", "PhysicsError", "InputError", "StepError", "ParameterError"]


@dataclass(frozen=True)
class Variable:
    """An input, output or state. ``lo``/``hi`` are the physical range (inputs are checked against it);
    ``atol`` is the integrator's absolute tolerance for a state."""

    name: str
    unit: str
    description: str
    start: float = 0.0
    lo: float = -math.inf
    hi: float = math.inf
    atol: float = 1e-6

    def check(self, value: float) -> str | None:
        if not math.isfinite(value):
            return f"{self.name} = {value!r} is not finite"
        if value < self.lo or value > self.hi:
            return f"{self.name} = {value:g} {self.unit} is outside its physical range [{self.lo:g}, {self.hi:g}]"
        return None


class Slot:
    """An attribute of a subsystem kept in its frame's slots (:mod:`ehsm_physics.frame`): a float, or a float64
    view for a slot longer than one. Declared by the class (``_steps = Slot()``) and laid out by its
    :meth:`Subsystem.slot_layout`, so that a compiled step finds it."""

    def __set_name__(self, owner, name: str) -> None:
        self.name = name

    def __get__(self, obj, owner=None):
        if obj is None:
            return self
        offset, length = type(obj).slots()[0][self.name]
        return float(obj.extra[offset]) if length == 1 else obj.extra[offset:offset + length]

    def __set__(self, obj, value) -> None:
        offset, length = type(obj).slots()[0][self.name]
        obj.extra[offset:offset + length] = value


class Subsystem:
    """Base class of the subsystem models (see the module docstring for the contract)."""

    name: ClassVar[str]
    parameters: ClassVar[ParameterSet]
    inputs: ClassVar[tuple[Variable, ...]] = ()
    outputs: ClassVar[tuple[Variable, ...]] = ()
    states: ClassVar[tuple[Variable, ...]] = ()
    constraints: ClassVar[tuple] = ()
    """Relations between parameters (:class:`ehsm_physics.params.Constraint`) checked by ``check_parameters`` and
    published in the FMU's model description."""
    ports: ClassVar[tuple] = ()
    """Hydraulic TLM ports (:class:`ehsm_physics.tlm.Port`), each naming four of the inputs and outputs above."""
    rtol: ClassVar[float] = 1e-6
    restart_at_first_substep: ClassVar[bool] = False
    """Start a communication step at the first substep of the previous one (``hwork[1]``, see
    :mod:`ehsm_physics.integrator`) rather than at its last: for a subsystem whose inputs bring a stiff transient at
    every communication point (the motor's TLM waves). Elsewhere it can cost substeps (on the HPS it cost more than
    it saved, counted on bench/cosim.py's axis), so it is off by default. The entry is state either way."""
    dependencies: ClassVar[dict[str, tuple[str, ...]]] = {}
    """Direct feedthrough: output name -> the input names it depends on at the same instant. An output not
    listed depends on the state only. A subsystem with any feedthrough recomputes its outputs on every input set."""
    stepper: ClassVar[Callable] = staticmethod(integrator.advance_sdirk2)
    kernel: ClassVar[Callable | None] = None
    """Optional ``stepper`` specialised on ``rhs``: ``integrator.sdirk2_stepper(rhs)``, an ``@njit`` function
    ``kernel(x, t0, H, u, p, atol, rtol, hwork, stats, work, iwork) -> code`` compiled with ``rhs`` as a global
    and kept in the persistent kernel cache. Same result as ``stepper`` (bit for bit), but a call from Python does
    not go through the rhs lookup and allocates nothing (the work arrays are the subsystem's). Used while
    ``stepper`` is the default."""

    frame_step: ClassVar[Callable | None] = None
    """The kind's compiled step on its frame, ``frame_step(t, H, f, i) -> int32`` (:mod:`ehsm_physics.frame`): the
    same step as :meth:`step`, bit for bit, for the FMU's compiled call path; None: the kind has none."""
    frame_outputs: ClassVar[Callable | None] = None
    """The kind's compiled output update on its frame, ``frame_outputs(f, i) -> int32`` (for a kind with direct
    feedthrough: the outputs after inputs were set)."""

    def __init__(self, **overrides: float):
        self.values: Mapping[str, float] = self.parameters.resolve(overrides)
        self.check_parameters(self.values)
        packed = np.ascontiguousarray(self.pack(self.values), dtype=np.float64)
        slots, ne = type(self).slots()
        nx = len(self.states)
        work, iwork = integrator.workspace(nx)
        self.frame, self.frame_ints = frame.allocate(len(self.inputs), len(self.outputs), nx, packed.size, ne,
                                                     work.size, iwork.size, 2 if self.restart_at_first_substep else 1,
                                                     bool(self.dependencies))
        (self._hwork, self.u, self.y, self.x, self.p, self.atol, self.extra, _, self.work, self.stats,
         self.iwork) = frame.views(self.frame, self.frame_ints)
        self.hwork = self.frame[1:3]
        """The integrator's next and first substeps; it is given both (``_hwork``) or only the first (the plain
        controller)."""
        self.p[:] = packed
        self.u[:] = [v.start for v in self.inputs]
        self.x[:] = self.initial_state()
        self.atol[:] = [v.atol for v in self.states]
        self._saved_x = self.x.copy()
        self._saved_y = self.y.copy()
        self._in_index = {v.name: i for i, v in enumerate(self.inputs)}
        self._out_index = {v.name: i for i, v in enumerate(self.outputs)}
        self.update_outputs()

    @property
    def t(self) -> float:
        """The time the state is at (the frame's first entry)."""
        return float(self.frame[0])

    @t.setter
    def t(self, value: float) -> None:
        self.frame[0] = value

    @classmethod
    def slot_layout(cls) -> tuple[tuple[str, int], ...]:
        """The attributes a step changes besides t, hwork, x and y (:class:`Slot`), name and length, in the order
        of :meth:`extra_state`; a mixin adds its own to those of the classes after it."""
        return ()

    @classmethod
    def slots(cls) -> tuple[dict[str, tuple[int, int]], int]:
        """{slot name: (offset, length)} in the frame's slot section, and its length (once per class)."""
        known = cls.__dict__.get("_slot_table")
        if known is None:
            table, offset = {}, 0
            for name, length in cls.slot_layout():
                table[name] = (offset, length)
                offset += length
            known = (table, offset)
            cls._slot_table = known
        return known

    # --- to be provided by a subsystem -------------------------------------------------------------
    @staticmethod
    def rhs(t, x, u, p, dxdt):  # pragma: no cover - replaced by a compiled function
        raise NotImplementedError

    def pack(self, values: Mapping[str, float]) -> np.ndarray:
        """Primary and derived parameters as the float64 array the compiled kernels read."""
        raise NotImplementedError

    def initial_state(self) -> np.ndarray:
        return np.array([v.start for v in self.states], dtype=np.float64)

    def compute_outputs(self) -> None:
        """Fill ``self.y`` from ``self.t``, ``self.x``, ``self.u`` and ``self.p``."""
        raise NotImplementedError

    def check_parameters(self, values: Mapping[str, float]) -> None:
        """Checks that involve several parameters (the declared ``constraints``); raise ParameterError naming
        them."""
        problems = [p for c in self.constraints if (p := c.problem(values))]
        if problems:
            raise ParameterError(f"{self.name}: " + "; ".join(problems))

    # --- common behaviour ---------------------------------------------------------------------------
    def update_outputs(self) -> None:
        self.compute_outputs()
        k = frame.first_nonfinite(self.y)
        if k >= 0:
            raise StepError(f"{self.name}: output {self.outputs[k].name} is {float(self.y[k])!r} at t = "
                            f"{self.t:g} s")

    def input_index(self, name: str) -> int:
        try:
            return self._in_index[name]
        except KeyError:
            raise InputError(f"{self.name}: unknown input {name!r} (inputs: "
                             f"{', '.join(self._in_index)})") from None

    def output(self, name: str) -> float:
        return float(self.y[self._out_index[name]])

    def output_dict(self) -> dict[str, float]:
        return {v.name: float(y) for v, y in zip(self.outputs, self.y)}

    def set_input(self, name: str, value: float) -> None:
        i = self.input_index(name)
        value = float(value)
        problem = self.inputs[i].check(value)
        if problem:
            raise InputError(f"{self.name}: input {problem}")
        self.u[i] = value
        if self.dependencies:
            self.update_outputs()

    def set_inputs(self, values: Sequence[float] | Mapping[str, float]) -> None:
        """Set several inputs at once (a mapping by name, or a sequence in declaration order)."""
        if isinstance(values, Mapping):
            arr = self.u.copy()
            for name, value in values.items():
                arr[self.input_index(name)] = float(value)
            values = arr
        arr = np.asarray(values, dtype=np.float64)
        if arr.shape != self.u.shape:
            raise InputError(f"{self.name}: expected {self.u.size} inputs, got {arr.size}")
        problems = [p for v, a in zip(self.inputs, arr) if (p := v.check(float(a)))]
        if problems:
            raise InputError(f"{self.name}: input " + "; ".join(problems))
        self.u[:] = arr
        if self.dependencies:
            self.update_outputs()

    def set_parameter(self, name: str, value: float) -> None:
        """Change one parameter (for tunable parameters, between steps); re-validated and re-packed."""
        values = dict(self.values)
        values[name] = value
        new = self.parameters.resolve(values)
        self.check_parameters(new)
        self.values = new
        self.p[:] = self.pack(new)
        self.update_outputs()

    def step(self, t: float, H: float) -> None:
        """Advance from t to t + H with the inputs held. Raises StepError (state unchanged) on failure."""
        t, H = float(t), float(H)
        if not (math.isfinite(t) and math.isfinite(H)) or H < 0.0:
            raise StepError(f"{self.name}: illegal step from t = {t!r} with H = {H!r}")
        # what a step may change (t, hwork, x, y, extra state; never u), saved without allocating for x and y
        t_old, h_old, h_first, extra = self.t, self.hwork[0], self.hwork[1], self.extra_state()
        self._saved_x[:] = self.x
        self._saved_y[:] = self.y
        try:
            self._advance(t, H)
            self.t = t + H
            self.update_outputs()
        except StepError:
            self.t, self.hwork[0], self.hwork[1] = t_old, h_old, h_first
            self.x[:] = self._saved_x
            self.y[:] = self._saved_y
            self.set_extra_state(extra)
            raise

    def _advance(self, t: float, H: float) -> None:
        if self.x.size == 0 or H == 0.0:
            return
        self._integrate(t, H, self.step_inputs())

    def step_inputs(self) -> np.ndarray:
        """The inputs held over the step being taken: ``u`` (a subsystem with hydraulic ports starts at rest,
        :class:`ehsm_physics.tlm.StartsAtRest`)."""
        return self.u

    def _integrate(self, t: float, H: float, u: np.ndarray, rhs=None, kernel=None) -> None:
        """Advance the continuous state over [t, t + H] with the inputs ``u`` of the ODE held; StepError on failure
        (x unchanged). The specialised ``kernel`` when there is one and ``stepper`` is the default; ``rhs`` and
        ``kernel`` given: another right-hand side of the same state (and its specialised stepper)."""
        if rhs is None:
            rhs, kernel = self.rhs, self.kernel
        if kernel is not None and self.stepper is integrator.advance_sdirk2:
            code = kernel(self.x, t, H, u, self.p, self.atol, self.rtol, self._hwork, self.stats, self.work,
                          self.iwork)
        else:
            code = self.stepper(rhs, self.x, t, H, u, self.p, self.atol, self.rtol, self._hwork, self.stats)
        if code != integrator.OK:
            raise StepError(f"{self.name}: step from t = {t:.9g} s over H = {H:g} s failed: "
                            f"{integrator.FAILURE_TEXT.get(code, code)}")

    def derivatives(self) -> np.ndarray:
        dx = np.zeros_like(self.x)
        if self.x.size:
            self.rhs(self.t, self.x, self.u, self.p, dx)
        return dx

    def get_state(self) -> list[float]:
        """The complete state as a flat list of floats: t, hwork (the integrator's next and first substeps), x, u, y,
        extra state."""
        return [self.t, float(self.hwork[0]), float(self.hwork[1]), *self.x.tolist(), *self.u.tolist(),
                *self.y.tolist(), *self.extra_state()]

    def set_state(self, state: Sequence[float]) -> None:
        nx, nu, ny = self.x.size, self.u.size, self.y.size
        base = 3 + nx + nu + ny
        if len(state) < base:
            raise PhysicsError(f"{self.name}: state of length {len(state)} is too short (need >= {base})")
        self.t = float(state[0])
        self.hwork[0] = float(state[1])
        self.hwork[1] = float(state[2])
        self.x[:] = state[3:3 + nx]
        self.u[:] = state[3 + nx:3 + nx + nu]
        self.y[:] = state[3 + nx + nu:base]
        self.set_extra_state(list(state[base:]))

    def extra_state(self) -> list[float]:
        """State held outside x (for example a controller's sample-and-hold); empty by default."""
        return []

    def set_extra_state(self, extra: list[float]) -> None:
        if extra:
            raise PhysicsError(f"{self.name}: unexpected extra state of length {len(extra)}")
