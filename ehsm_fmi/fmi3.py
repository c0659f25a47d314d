"""``SubsystemSlave3``: the FMI 3.0 binding (pythonfmu3 0.3.4 ``Fmi3Slave``) of :class:`ehsm_fmi.core.SubsystemCore`.

The same subsystems, registration, checks, status policy and FMU state as the FMI 2.0 binding
(:class:`ehsm_fmi.fmi2.SubsystemSlave`); this module adds the FMI 3.0 names: Float64 variables with their unit,
``fmi3GetFloat64`` / ``fmi3SetFloat64``, the Int32 / Int64 / UInt64 / Boolean / String accessors answered with an
Error message, the independent variable ``time`` FMI 3.0 requires, and the model-description completion of
:mod:`ehsm_fmi.description3`.

An FMI 3.0 FMU is not written by hand: ``ehsm build --fmi 3`` generates its entry script from the FMI 2.0
declaration in ``fmu_src/`` (see :mod:`ehsm_build.build3`), a class deriving from this one with the same class
attributes.

pythonfmu3 0.3.4, as pythonfmu 0.7.0, turns an exception into Fatal, lets setters return no status and maps a
``do_step`` returning False to Discard. Its runtime imports the entry script once (``PyImport_ImportModule``) and
looks the class up by a regular expression on the script text (``class X(...Fmi3Slave...)``).
"""
from __future__ import annotations

import ctypes
import math
from pathlib import Path
from typing import Any

from pythonfmu3 import Fmi3Slave, Float64
from pythonfmu3.fmi3slave import Fmi3StepResult
from pythonfmu3.enums import Fmi3Causality, Fmi3Initial, Fmi3Status, Fmi3Variability

from .bundle import drop_repeated_path
from .core import STATE_FORMAT, SubsystemCore
from .per_instance import bind_instance, output_variability, set_start_time

__all__ = ["SubsystemSlave3", "Fmi3Slave", "STATE_FORMAT", "TIME"]

TIME = "time"
"""Name of the independent variable (FMI 3.0 requires exactly one)."""


class SubsystemSlave3(SubsystemCore, Fmi3Slave):
    """FMI 3.0 co-simulation slave wrapping one Subsystem class (set ``subsystem`` in the subclass)."""

    fmi_version = "3.0"
    Status = Fmi3Status
    real_type = "Float64"
    calls = {"get": "fmi3GetFloat64", "set": "fmi3SetFloat64", "enter": "fmi3EnterInitializationMode",
             "exit": "fmi3ExitInitializationMode", "reset": "fmi3Reset", "get_state": "fmi3GetFMUState",
             "set_state": "fmi3SetFMUState", "terminate": "fmi3Terminate",
             "sequence_rule": "FMI 3.0 co-simulation state machine"}

    def __init__(self, **kwargs):
        self._time_set, self._time_model = 0.0, None
        bind_instance(self, kwargs)
        super().__init__(**kwargs)
        if self.resources:
            # pythonfmu3 inserts the resources folder into sys.path at every instantiation, but imports the entry
            # script (which runs the prologue that tidies it) only once per process
            drop_repeated_path(Path(self.resources).resolve())

    @property
    def _time(self) -> float:
        """The independent variable: what this object last set (the start time, the start of a refused step, the end
        of a step taken here), or the model's time once it has moved since (steps taken on the compiled call path,
        ``SubsystemCore._compiled_path``, move the model's time and not this object; the model's end of a step is
        ``t + H``, the same float as here)."""
        t = self.model.t if self._time_model is not None else None
        return t if t is not None and t != self._time_model else self._time_set

    @_time.setter
    def _time(self, value: float) -> None:
        self._time_set, self._time_model = float(value), self.model.t

    def _variable(self, name, causality, variability, initial, description, unit):
        variability = output_variability(self, causality, variability)
        return Float64(name, causality=Fmi3Causality[causality], variability=Fmi3Variability[variability],
                       initial=Fmi3Initial[initial] if initial else None, description=description, unit=unit)

    def register_variable(self, var, nested: bool = True, var_type: Any = None, has_event_indicator: bool = False):
        # nested=False: a name with dots ("state.x") is not an attribute path of this object; the getters and
        # setters are always given, so pythonfmu3 must not invent any from attribute names
        setter = var.setter
        super().register_variable(var, nested=False, var_type=var_type, has_event_indicator=has_event_indicator)
        var.setter = setter

    def _register_all(self) -> None:
        super()._register_all()
        if TIME in self.variable_meta:
            raise ValueError(f"{self.subsystem.name}: a variable is named '{TIME}', the name of the independent "
                             f"variable of the FMI 3.0 FMU")
        self._add(Float64(TIME, causality=Fmi3Causality.independent, variability=Fmi3Variability.continuous,
                          description="simulation time: the end of the last completed step (the start of the "
                                      "first step before it)", unit="s"),
                  lambda: self._time)
        self.variable_meta[TIME] = dict(unit="s", lo=-math.inf, hi=math.inf, kind="independent")

    get_float64 = SubsystemCore._get_floats
    set_float64 = SubsystemCore._set_floats

    # pythonfmu3's typed accessors raise (fmi3Fatal) for a value reference of another type; these FMUs have Float64
    # variables only, so every such call is answered with an Error message and neutral values.
    def get_int32(self, vrs):
        if vrs:
            self._not_real("fmi3GetInt32", vrs)
        return [0] * len(vrs)

    def get_int64(self, vrs):
        if vrs:
            self._not_real("fmi3GetInt64", vrs)
        return [0] * len(vrs)

    def get_uint64(self, vrs):
        if vrs:
            self._not_real("fmi3GetUInt64", vrs)
        return [ctypes.c_uint64(0) for _ in vrs]  # pythonfmu3 reads the .value of each item

    def get_boolean(self, vrs):
        if vrs:
            self._not_real("fmi3GetBoolean", vrs)
        return [False] * len(vrs)

    def get_string(self, vrs):
        if vrs:
            self._not_real("fmi3GetString", vrs)
        return [""] * len(vrs)

    def set_int32(self, vrs, values):
        if vrs:
            self._not_real("fmi3SetInt32", vrs)

    def set_int64(self, vrs, values):
        if vrs:
            self._not_real("fmi3SetInt64", vrs)

    def set_uint64(self, vrs, values):
        if vrs:
            self._not_real("fmi3SetUInt64", vrs)

    def set_boolean(self, vrs, values):
        if vrs:
            self._not_real("fmi3SetBoolean", vrs)

    def set_string(self, vrs, values):
        if vrs:
            self._not_real("fmi3SetString", vrs)

    def setup_experiment(self, start_time: float):
        set_start_time(self, start_time)
        return super().setup_experiment(start_time)

    def do_step(self, current_time: float, step_size: float) -> bool | Fmi3StepResult:
        """The core's step; a status it returns (a call out of the calling sequence) as pythonfmu3's step result,
        the form both its binary and the project's read a status from."""
        self._time = current_time
        done = super().do_step(current_time, step_size)
        if done is True:
            self._time = current_time + step_size
        return done if isinstance(done, bool) else Fmi3StepResult(status=done)

    def _get_fmu_state(self) -> dict[str, Any]:
        state = super()._get_fmu_state()
        state[TIME] = self._time
        return state

    def _set_fmu_state(self, state: dict[str, Any]) -> None:
        super()._set_fmu_state(state)
        t = state.get(TIME) if isinstance(state, dict) else None
        if "state" not in self._problems and isinstance(t, float) and math.isfinite(t):
            self._time = t

    def to_xml(self, model_options: dict[str, str] = dict()):  # noqa: B006 - signature of Fmi3SlaveBase.to_xml
        from .description3 import complete_model_description3

        return complete_model_description3(self, super().to_xml(model_options))
