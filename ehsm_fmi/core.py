"""``SubsystemCore``: everything an EHSM FMU does, independent of the FMI version and of pythonfmu's flavour.

The FMI bindings :class:`ehsm_fmi.fmi2.SubsystemSlave` (FMI 2.0, pythonfmu ``Fmi2Slave``) and
:class:`ehsm_fmi.fmi3.SubsystemSlave3` (FMI 3.0, pythonfmu3 ``Fmi3Slave``) put this class before their pythonfmu
base class and add only what differs between the versions: the variable type (Real / Float64), the status enum, the
names of the typed accessors and of the FMI functions quoted in messages, and the model-description completion.
The core

- registers every parameter (causality parameter, fixed or tunable), input (continuous, with start), output
  (initial calculated) and state (local) of the subsystem, with getters and setters that read and write the
  subsystem's own arrays;
- applies parameter values set before initialisation when initialisation ends, by re-creating the subsystem, so
  outputs are valid at t = 0; the initial state depends on the parameters only (docs/fmus.md, "Start-up"), so
  whatever a host exchanges in initialisation mode, or not, every FMU starts from the same state;
- marks the outputs stale when an input is set and recomputes the feedthrough outputs once, at the next get;
- never lets an exception reach pythonfmu (which turns it into Fatal): see "Status policy";
- saves and restores the full internal state through ``_get_fmu_state`` / ``_set_fmu_state`` (JSON-safe).

Status policy. Both pythonfmu 0.7.0 and pythonfmu3 0.3.4 turn any exception of a Python model into Fatal, and
their setters cannot return a status at all. The core therefore

- logs every rejected value (not finite, outside its range, a parameter the subsystem refuses) at once with status
  Error, naming the variable and the value, and keeps the previous valid value;
- returns Error from the initialisation calls (``exit_initialization_mode`` with every outstanding problem logged
  again: a parameter refused when set, or refused by the subsystem when initialisation ends; either call after
  initialisation). The method returns the status; ehsm's FMU binary (``ehsm_build.wrapper``) makes it the FMI call's
  status, pythonfmu's stock binaries ignore it (the call returns OK, and the first ``doStep`` Discard below);
- refuses every ``doStep`` with Discard, logging the reason again, while any rejected value is outstanding (a
  valid value set later for the same variable clears it);
- returns Discard, with the subsystem's message logged, when the subsystem cannot advance (its state is then
  unchanged, so a master may retry with other inputs or restore a saved FMU state).
"""
from __future__ import annotations

import json
import math
import os
from typing import Any, ClassVar

from ehsm_physics import frame
from ehsm_physics.component import PhysicsError, Subsystem
from ehsm_physics.params import ParameterError

from . import __version__

STATE_FORMAT = 1
CALL_PATH_VARIABLE = "EHSM_FMU_CALL_PATH"
"""The host's environment variable that chooses, at instantiation, how fmi2SetReal / fmi2GetReal / fmi2DoStep (and
FMI 3.0's) are answered: ``compiled`` (the default: in the FMU binary, :meth:`SubsystemCore._compiled_path`) or
``python`` (every call through this class, the reference)."""
CALL_PATHS = ("compiled", "python")


class SubsystemCore:
    """The FMI-version-independent part of an EHSM FMU slave (a mixin placed before the pythonfmu base class)."""

    subsystem: ClassVar[type[Subsystem]]
    step_size: ClassVar[float] = 1e-5
    """DefaultExperiment stepSize: the TLM line delay the hydraulic subsystems are sized for."""
    expose_states: ClassVar[bool] = True
    """Register the subsystem's states as local variables ``state.<name>`` (read only)."""

    author = "EHSM project"
    license = "MIT"
    version = __version__

    # set by the FMI binding
    fmi_version: ClassVar[str]
    """``2.0`` or ``3.0``."""
    Status: ClassVar[Any]
    """The pythonfmu status enum (members ``warning``, ``discard``, ``error``)."""
    real_type: ClassVar[str]
    """The floating-point variable type as the standard names it (``Real`` / ``Float64``), for messages."""
    calls: ClassVar[dict[str, str]]
    """FMI function names quoted in messages: ``get``, ``set``, ``enter``, ``exit``, ``reset``, ``get_state``,
    ``set_state``, ``terminate``, and ``sequence_rule`` (where the standard states the calling sequence)."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        cls = self.subsystem
        self.description = _first_paragraph(cls.__doc__) or cls.name
        self.model: Subsystem = cls()
        self._overrides: dict[str, float] = {}
        self._problems: dict[str, str] = {}
        self._refused_set = False       # the current set call refused a fixed parameter after initialisation
        self._initialized = False
        self._entered = False           # enterInitializationMode called (and initialisation not yet left)
        self._terminated = False
        self._dirty = False
        self._warned_step = False
        self._h_checked: float | None = None   # the step size the last step taken here had (checked by _check_step)
        self._compiled_calls = self._call_path() == "compiled" and self._load_compiled_entries()
        self._compiled_table: tuple[Subsystem, tuple] | None = None
        self._getters: dict[int, Any] = {}
        self._setters: dict[int, Any] = {}
        self._input_vr: dict[int, int] = {}
        self._output_vr: dict[int, int] = {}
        self._state_vr: dict[int, int] = {}
        self._get_plans: dict[tuple, tuple] = {}
        self._set_plans: dict[tuple, tuple] = {}
        self._register_all()

    @property
    def _dirty(self) -> bool:
        """Inputs or parameters were set since the outputs were last computed: the frame's flag, which the compiled
        call path sets and clears too."""
        return bool(self.model.frame_ints[frame.H_DIRTY])

    @_dirty.setter
    def _dirty(self, value: bool) -> None:
        self.model.frame_ints[frame.H_DIRTY] = int(value)

    # --- the compiled call path -----------------------------------------------------------------------------
    def _call_path(self) -> str:
        chosen = os.environ.get(CALL_PATH_VARIABLE, "compiled")
        if chosen not in CALL_PATHS:
            self.log(f"{self.subsystem.name}: {CALL_PATH_VARIABLE} = {chosen!r} is not one of {', '.join(CALL_PATHS)}; "
                     f"the compiled call path is used", self.Status.warning)
            return "compiled"
        return chosen

    def _load_compiled_entries(self) -> bool:
        """Load the kind's compiled step and output update as C functions now, at instantiation (from the kernel
        cache; the first steps would pay it otherwise); False, with a warning, when they cannot be had."""
        kind = self.subsystem
        if kind.frame_step is None:
            return False
        try:
            frame.c_entry(kind.frame_step)
            if kind.frame_outputs is not None:
                frame.c_entry(kind.frame_outputs, outputs=True)
        except Exception as exc:  # noqa: BLE001 - the Python path answers every call instead
            self.log(f"{kind.name}: the compiled call path is not available ({type(exc).__name__}: {exc}); every "
                     f"call takes the Python path", self.Status.warning)
            return False
        return True

    def _compiled_path(self):
        """What the FMU binary may answer without Python (ehsm_build/native/pythonfmu/CompiledPath.hpp), asked after
        every call that entered Python: False (never: the Python path chosen, or no compiled step), None (not now), or
        (the frame's and the int frame's addresses, the kind's compiled step and output update as C functions, the
        step size it may take (NaN: any), where the dirty flag is, the table (value reference, kind, frame offset,
        lo, hi) of the inputs (1), outputs (2) and states (3)).

        Granted only while the compiled step cannot differ from :meth:`do_step`: the instance initialised, not
        terminated, no value refused, a step taken here since (the first step, and the first after a parameter or a
        state was set, is Python's), and :meth:`_check_step` silent: any step size when it has nothing left to say (a
        host whose step varies in its last bits, as fmpy's ``simulate_fmu`` computes it, stays on the compiled path),
        else only the size last checked; the kind has a compiled step
        (:attr:`ehsm_physics.component.Subsystem.frame_step`) and the host did not choose the Python path."""
        model = self.model
        if not self._compiled_calls:
            return False
        if not self._initialized or self._terminated or self._problems or self._h_checked is None:
            return None
        kind = type(model)
        outputs = None if kind.frame_outputs is None else frame.c_entry(kind.frame_outputs, outputs=True).address
        step_size = math.nan if self._step_size_unchecked() else self._h_checked
        return (model.frame.ctypes.data, model.frame_ints.ctypes.data, frame.c_entry(kind.frame_step).address,
                outputs, step_size, frame.H_DIRTY, self._frame_table(model))

    def _frame_table(self, model: Subsystem) -> tuple:
        if self._compiled_table is None or self._compiled_table[0] is not model:
            base = model.frame.ctypes.data

            def offset(view, k: int) -> int:
                return (view.ctypes.data - base) // view.itemsize + k

            rows = [(vr, 1, offset(model.u, i), self.subsystem.inputs[i].lo, self.subsystem.inputs[i].hi)
                    for vr, i in self._input_vr.items()]
            rows += [(vr, 2, offset(model.y, i), 0.0, 0.0) for vr, i in self._output_vr.items()]
            rows += [(vr, 3, offset(model.x, i), 0.0, 0.0) for vr, i in self._state_vr.items()]
            self._compiled_table = (model, tuple(rows))
        return self._compiled_table[1]

    # --- registration ---------------------------------------------------------------------------------
    def _variable(self, name: str, causality: str, variability: str, initial: str | None, description: str,
                  unit: str):
        """A Real (FMI 2) / Float64 (FMI 3) variable of the binding's pythonfmu, enums named as in the standard."""
        raise NotImplementedError

    def _add(self, var, getter, setter=None) -> int:
        var.getter, var.setter = getter, setter
        self.register_variable(var)
        self._getters[var.value_reference] = getter
        if setter is not None:
            self._setters[var.value_reference] = setter
        return var.value_reference

    def _register_all(self) -> None:
        cls, new = self.subsystem, self._variable
        self.variable_meta: dict[str, dict[str, Any]] = {}
        for p in cls.parameters:
            desc = f"{p.description} [{p.provenance}]" + (f" ({p.note})" if p.note else "")
            self._add(new(p.name, "parameter", "tunable" if p.tunable else "fixed", None, desc, p.unit),
                      self._param_getter(p.name), self._param_setter(p))
            self.variable_meta[p.name] = dict(unit=p.unit, lo=p.lo, hi=p.hi, kind="parameter")
        for i, v in enumerate(cls.inputs):
            vr = self._add(new(v.name, "input", "continuous", None, v.description, v.unit),
                           self._input_getter(i), self._input_setter(i, v))
            self._input_vr[vr] = i
            self.variable_meta[v.name] = dict(unit=v.unit, lo=v.lo, hi=v.hi, kind="input")
        for i, v in enumerate(cls.outputs):
            vr = self._add(new(v.name, "output", "continuous", "calculated", v.description, v.unit),
                           self._output_getter(i))
            self._output_vr[vr] = i
            self.variable_meta[v.name] = dict(unit=v.unit, lo=-math.inf, hi=math.inf, kind="output")
        if self.expose_states:
            for i, v in enumerate(cls.states):
                name = f"state.{v.name}"
                vr = self._add(new(name, "local", "continuous", "calculated", f"state: {v.description}", v.unit),
                               self._state_getter(i))
                self._state_vr[vr] = i
                self.variable_meta[name] = dict(unit=v.unit, lo=-math.inf, hi=math.inf, kind="state")

    def _param_getter(self, name: str):
        return lambda: self._overrides.get(name, self.model.values[name]) if not self._initialized \
            else self.model.values[name]

    def _param_setter(self, p):
        def setter(value: float) -> None:
            value = float(value)
            if self._initialized:
                if not p.tunable:
                    if value != self.model.values[p.name]:
                        self._refused_set = True
                        self._reject(p.name, f"{self.subsystem.name}: parameter {p.name} is fixed; it can only be "
                                             f"set before initialisation ends ({self.calls['sequence_rule']}: "
                                             f"after it only tunable parameters may be set); value {value!r} "
                                             f"refused, {self.model.values[p.name]!r} kept", pending=False)
                    return
                try:
                    self.model.set_parameter(p.name, value)
                except (ParameterError, PhysicsError) as exc:
                    self._reject(p.name, str(exc))
                    return
                except Exception as exc:  # noqa: BLE001 - nothing may reach pythonfmu
                    self._reject(p.name, f"{self.subsystem.name}: setting {p.name} = {value!r} failed: "
                                         f"{type(exc).__name__}: {exc}")
                    return
                self._problems.pop(p.name, None)
                self._dirty = True
                return
            problem = p.check(value)
            if problem:
                self._reject(p.name, f"{self.subsystem.name}: parameter {problem}")
                return
            self._problems.pop(p.name, None)
            self._overrides[p.name] = value
            self._dirty = True          # outputs read in initialisation mode follow the parameters set so far
        return setter

    def _input_getter(self, i: int):
        return lambda: self.model.u[i]

    def _input_setter(self, i: int, var):
        def setter(value: float) -> None:
            value = float(value)
            problem = var.check(value)
            if problem:
                self._reject(var.name, f"{self.subsystem.name}: input {problem}")
                return
            self._problems.pop(var.name, None)
            self.model.u[i] = value
            self._dirty = True
        return setter

    def _output_getter(self, i: int):
        return lambda: self.model.y[i]

    def _state_getter(self, i: int):
        return lambda: self.model.x[i]

    def _reject(self, name: str, message: str, pending: bool = True) -> None:
        if pending:
            self._problems[name] = message
        self.log(message, self.Status.error)

    # --- outputs ----------------------------------------------------------------------------------------
    def _refresh(self) -> None:
        """Recompute the outputs after inputs changed (once, at the first get): the feedthrough outputs in step
        mode; in initialisation mode the state and every output from the parameters set so far (only feedthrough
        outputs follow the inputs there, as in step mode)."""
        self._dirty = False
        if self._initialized and not self.subsystem.dependencies:
            return
        try:
            if self._initialized:
                self.model.update_outputs()
            else:
                self._rebuild(dict(self._overrides))
        except Exception as exc:  # noqa: BLE001
            self._problems["outputs"] = f"{self.subsystem.name}: outputs cannot be computed: {exc}"
            self.log(self._problems["outputs"], self.Status.error)
        else:
            self._problems.pop("outputs", None)

    def _get_floats(self, vrs):
        """fmi2GetReal / fmi3GetFloat64: the values, never an exception (unknown references and non-finite values
        are logged with status Error and answered with 0.0)."""
        if self._dirty:
            self._refresh()
        getters = self._getters
        try:
            plan = self._get_plans.get(tuple(vrs))
            if plan is None:
                plan = _remember(self._get_plans, tuple(vrs), self._get_plan(vrs))
            if plan:
                y = self.model.y.tolist()
                values = [y[i] for i in plan]
            else:
                values = [float(getters[vr]()) for vr in vrs]
        except Exception:  # noqa: BLE001 - an unknown value reference from the host
            unknown = [vr for vr in vrs if vr not in getters]
            self.log(f"{self.subsystem.name}: {self.calls['get']}: no {self.real_type} variable with value "
                     f"reference {', '.join(map(str, unknown))}; 0.0 returned for it", self.Status.error)
            values = [float(getters[vr]()) if vr in getters else 0.0 for vr in vrs]
        if not all(map(math.isfinite, values)):
            bad = [f"{self.vars[vr].name} = {x!r}" for vr, x in zip(vrs, values) if not math.isfinite(x)]
            self._problems["outputs"] = f"{self.subsystem.name}: values not finite: {', '.join(bad)}"
            self.log(f"{self._problems['outputs']}; 0.0 returned instead", self.Status.error)
            values = [x if math.isfinite(x) else 0.0 for x in values]
        return values

    def _not_real(self, function: str, vrs) -> None:
        """Answer a typed accessor of another type (these FMUs have floating-point variables only) with an Error
        message instead of pythonfmu's exception (Fatal); the caller returns neutral values."""
        real = self.real_type
        what = [f"{vr} ({self.vars[vr].name} is {real})" if vr in self.vars else f"{vr} (unknown)" for vr in vrs]
        self.log(f"{self.subsystem.name}: {function}: this FMU has {real} variables only; value reference(s) "
                 f"{', '.join(what)} ignored", self.Status.error)

    def _get_plan(self, vrs) -> tuple[int, ...]:
        """Output indices when every value reference is an output (one list copy of y per call), else ()."""
        index = self._output_vr
        return tuple(index[vr] for vr in vrs) if vrs and all(vr in index for vr in vrs) else ()

    def _set_plan(self, vrs) -> tuple:
        """(input index, lo, hi, name) per value reference when every one is an input, else ()."""
        index, inputs = self._input_vr, self.subsystem.inputs
        if not vrs or not all(vr in index for vr in vrs):
            return ()
        return tuple((index[vr], inputs[index[vr]].lo, inputs[index[vr]].hi, inputs[index[vr]].name) for vr in vrs)

    def _set_floats(self, vrs, values):
        """fmi2SetReal / fmi3SetFloat64: every value checked by its variable's setter (rejections are logged).
        Returns Error when the call set a fixed parameter to another value after initialisation or came after
        terminate (the value is not taken; a call in the wrong state of the calling sequence), else None (OK; a
        bad value of an input or tunable parameter is pending and makes the next step Discard)."""
        if self._terminated:
            return self._out_of_sequence(self.calls["set"], "after terminate")
        plan = self._set_plans.get(tuple(vrs))
        if plan is None:
            plan = _remember(self._set_plans, tuple(vrs), self._set_plan(vrs))
        if plan:
            # the inputs of one exchange: the same checks as the per-variable setters, without their calls
            u, problems, isfinite = self.model.u, self._problems, math.isfinite
            for (i, lo, hi, name), vr, value in zip(plan, vrs, values):
                value = float(value)
                if isfinite(value) and lo <= value <= hi:
                    u[i] = value
                    if problems:
                        problems.pop(name, None)
                else:
                    self._setters[vr](value)
            self._dirty = True
            return None
        setters = self._setters
        self._refused_set = False
        self._h_checked = None          # a parameter may change what _check_step says
        for vr, value in zip(vrs, values):
            setter = setters.get(vr)
            if setter is None:
                var = self.vars.get(vr)
                what = f"{var.name} ({var.causality.name})" if var is not None else f"value reference {vr}"
                self.log(f"{self.subsystem.name}: {self.calls['set']}: {what} cannot be set", self.Status.error)
                continue
            try:
                setter(value)
            except Exception as exc:  # noqa: BLE001
                self._reject(self.vars[vr].name, f"{self.subsystem.name}: setting {self.vars[vr].name} = "
                                                 f"{value!r} failed: {type(exc).__name__}: {exc}")
        return self.Status.error if self._refused_set else None

    # --- FMI calls ------------------------------------------------------------------------------------------
    def _out_of_sequence(self, function: str, when: str):
        """Error for a call the calling sequence forbids in the instance's state: logged, ignored (nothing changes)."""
        self.log(f"{self.subsystem.name}: {function} {when} ignored ({self.calls['sequence_rule']}; "
                 f"{self.calls['reset']} starts the instance again)", self.Status.error)
        return self.Status.error

    def enter_initialization_mode(self):
        if self._initialized or self._terminated:
            return self._out_of_sequence(self.calls["enter"], "after initialisation")
        if self._entered:
            return self._out_of_sequence(self.calls["enter"], "a second time")
        self._entered = True
        return None

    def exit_initialization_mode(self):
        if self._initialized or self._terminated:
            return self._out_of_sequence(self.calls["exit"], "after initialisation")
        if not self._entered:
            return self._out_of_sequence(self.calls["exit"], f"before {self.calls['enter']}")
        try:
            self._rebuild(dict(self._overrides))
        except (ParameterError, PhysicsError) as exc:
            self._problems["parameters"] = str(exc)
            self.log(str(exc), self.Status.error)
        except Exception as exc:  # noqa: BLE001
            self._problems["parameters"] = f"{self.subsystem.name}: initialisation failed: " \
                                           f"{type(exc).__name__}: {exc}"
            self.log(self._problems["parameters"], self.Status.error)
        else:
            self._problems.pop("parameters", None)
            self._problems.pop("outputs", None)
        self._initialized, self._entered = True, False
        if self._problems:
            self.log(f"{self.subsystem.name}: {self.calls['exit']} failed: " + "; ".join(self._problems.values()),
                     self.Status.error)
            return self.Status.error
        return None

    def _rebuild(self, values: dict[str, float]) -> None:
        """Re-create the subsystem with the given parameter values and keep the inputs set during initialisation.
        The initial state follows from the parameters alone (a hydraulic port's outputs are those of a line at rest
        until the first step); only declared feedthrough outputs (a controller's) follow the inputs."""
        u = self.model.u.copy()
        model = self.subsystem(**values) if values else self.model
        model.u[:] = u
        model.x[:] = model.initial_state()
        model.update_outputs()
        self.model = model
        self._dirty = False

    def terminate(self):
        """fmi2Terminate / fmi3Terminate: only after initialisation, once; the outputs stay readable."""
        if self._terminated:
            return self._out_of_sequence(self.calls["terminate"], "a second time")
        if not self._initialized:
            return self._out_of_sequence(self.calls["terminate"], "before initialisation has ended")
        self._terminated = True
        return None

    def do_step(self, current_time: float, step_size: float):
        """True after a step taken; False (Discard) for a step refused or failed (a smaller step or other values
        may succeed); Error for a call out of the calling sequence (before initialisation, after terminate): the
        project's FMU binary returns that status (``ehsm_build.wrapper``)."""
        if self._terminated:
            return self._out_of_sequence(f"doStep at t = {current_time:.9g} s", "after terminate")
        if not self._initialized:
            self.log(f"{self.subsystem.name}: doStep at t = {current_time:.9g} s refused: the FMU is not "
                     f"initialised (call {self.calls['enter']} / {self.calls['exit']} first, "
                     f"{self.calls['sequence_rule']})", self.Status.error)
            return self.Status.error
        if self._problems:
            self.log(f"{self.subsystem.name}: doStep at t = {current_time:.9g} s refused: "
                     + "; ".join(self._problems.values()), self.Status.discard)
            return False
        try:
            self._check_step(step_size)
            self.model.step(current_time, step_size)
            self._dirty = False
            self._h_checked = step_size
            return True
        except (PhysicsError, ParameterError) as exc:
            self.log(f"{exc} (doStep at t = {current_time:.9g} s, H = {step_size:g} s)", self.Status.discard)
        except Exception as exc:  # noqa: BLE001
            self.log(f"{self.subsystem.name}: doStep at t = {current_time:.9g} s, H = {step_size:g} s failed: "
                     f"{type(exc).__name__}: {exc}", self.Status.discard)
        return False

    def _step_size_unchecked(self) -> bool:
        """Whether :meth:`_check_step` has nothing left to say about any step size: no fixed line delay, or its
        warning already given."""
        values = self.model.values
        return self._warned_step or "T_line" not in values or values.get("line_delay_steps", 0.0) > 0.0

    def _check_step(self, step_size: float) -> None:
        """Warn once when a fixed line delay fits neither schedule: T_line must be H (Jacobi) or H / 2
        (Gauss-Seidel) for the line to carry its volume (ehsm_physics.tlm); with line_delay_steps > 0 the delay
        follows the step and there is nothing to check."""
        if self._step_size_unchecked():
            return
        t_line = self.model.values["T_line"]
        if all(abs(k * step_size - t_line) > 1e-9 * t_line for k in (1.0, 0.5)):
            self._warned_step = True
            self.log(f"{self.subsystem.name}: communication step {step_size:g} s fits neither T_line = H (Jacobi) "
                     f"nor T_line = H / 2 (Gauss-Seidel) with the line delay T_line = {t_line:g} s, so the lines "
                     f"do not carry their volumes (V = B T_line / Zc); set T_line accordingly or "
                     f"line_delay_steps = 1 (Jacobi) or 1/2 (Gauss-Seidel)", self.Status.warning)

    # --- FMU state ----------------------------------------------------------------------------------------------
    def _get_fmu_state(self) -> dict[str, Any]:
        try:
            return {
                "format": STATE_FORMAT,
                "subsystem": self.subsystem.name,
                "state": self.model.get_state(),
                "values": dict(self.model.values),
                "overrides": dict(self._overrides),
                "problems": dict(self._problems),
                "initialized": self._initialized,
                "dirty": self._dirty,
            }
        except Exception as exc:  # noqa: BLE001
            self.log(f"{self.subsystem.name}: {self.calls['get_state']} failed: {type(exc).__name__}: {exc}",
                     self.Status.error)
            return {"format": STATE_FORMAT, "subsystem": self.subsystem.name, "invalid": str(exc)}

    def _set_fmu_state(self, state: dict[str, Any]) -> None:
        """Restore all or nothing: a state that is not this FMU's, or damaged (a deserialized state may hold
        anything), leaves the instance as it was, logs the reason and refuses ``doStep`` until a valid state is
        set (or reset)."""
        old, saved = self.model, self.model.get_state()
        self._h_checked = None
        try:
            if not isinstance(state, dict) or state.get("format") != STATE_FORMAT \
                    or state.get("subsystem") != self.subsystem.name or "invalid" in state:
                got = state if not isinstance(state, dict) else state.get("invalid", state.get("subsystem"))
                raise PhysicsError(f"not a state of this FMU version: {str(got)[:120]!r}")
            values = {str(k): float(v) for k, v in state["values"].items()}
            overrides = {str(k): float(v) for k, v in state["overrides"].items()}
            flat = [float(x) for x in state["state"]]
            bad = [k for k, x in enumerate(flat) if not math.isfinite(x)]
            if bad or not all(map(math.isfinite, [*values.values(), *overrides.values()])):
                raise PhysicsError(f"the state holds non-finite values (entries {bad[:5]})")
            problems = {str(k): str(v) for k, v in state["problems"].items()}
            initialized, dirty = state["initialized"], state["dirty"]
            if not isinstance(initialized, bool) or not isinstance(dirty, bool):
                raise PhysicsError("the flags 'initialized' and 'dirty' must be booleans")
            model = self.subsystem(**values) if values != dict(old.values) else old
            model.set_state(flat)
            self.model = model
            self._overrides, self._problems = overrides, problems
            self._initialized, self._dirty = initialized, dirty
        except Exception as exc:  # noqa: BLE001
            old.set_state(saved)
            self.model = old
            self._problems["state"] = f"{self.subsystem.name}: {self.calls['set_state']} failed: " \
                                      f"{type(exc).__name__}: {exc}"
            self.log(self._problems["state"], self.Status.error)

    @staticmethod
    def _fmu_state_from_bytes(state: bytes) -> dict[str, Any]:
        """A damaged serialized state becomes a marked invalid state (refused when set) instead of an
        exception, which pythonfmu would turn into Fatal."""
        try:
            obj = json.loads(state.decode("utf-8"))
        except Exception as exc:  # noqa: BLE001
            return {"invalid": f"cannot deserialize the state: {type(exc).__name__}: {exc}"}
        return obj if isinstance(obj, dict) else {"invalid": "cannot deserialize the state: not an object"}


def _remember(plans: dict, key: tuple, plan: tuple) -> tuple:
    """Keep the plan of a value-reference list (a master repeats the same few lists every step; bounded)."""
    if len(plans) < 64:
        plans[key] = plan
    return plan


def _first_paragraph(doc: str | None) -> str:
    if not doc:
        return ""
    return " ".join(doc.strip().split("\n\n")[0].split())
