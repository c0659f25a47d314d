"""Gauss-Seidel: slaves step one after another in dependency order, each using the outputs its predecessors
published at the end of the step (derived from the connections and the ModelStructure; see
:func:`~ehsm.algorithms.base.dependency_order`)."""
from __future__ import annotations

from dataclasses import dataclass

from .extrapolation import install, validate_scheme
from .base import Options
from .fixed import FixedStep


@dataclass(frozen=True)
class GaussSeidelOptions(Options):
    order: list[str] | None = None
    """Component names in stepping order (default: dependency order, :func:`~ehsm.algorithms.base.dependency_order`)."""
    inputs: str = "hold"
    """What a connected Real input holds over a step: 'hold' (the latest output) or 'linear' (the line through the
    source's last two points, at the end or the middle of the step; :mod:`ehsm.algorithms.extrapolation`)."""

    def validate(self, experiment, components):
        return validate_scheme(self.inputs)


class GaussSeidel(FixedStep):
    """First order in the communication step like Jacobi, usually with a smaller error constant."""

    name = "gauss-seidel"
    Options = GaussSeidelOptions

    @classmethod
    def round_trip_steps(cls, options: Options) -> int:
        return 1

    def setup(self, exchange, slaves, timebase, plan):
        super().setup(exchange, slaves, timebase, plan)
        self.schedule = [tuple((i, i in self.starts[ph], i in self.ends[ph]) for i in plan.order
                               if i in self.starts[ph] or i in self.ends[ph]) for ph in range(self.period)]
        self.input_scheme = install(exchange, self.options.inputs)

    def values_changed(self):
        if self.input_scheme is not None:
            self.input_scheme.restart()

    def describe(self):
        scheme = self.input_scheme
        return {"inputs": self.options.inputs, **({"connections": scheme.describe()} if scheme else {})}

    def checkpoint_state(self):
        state = super().checkpoint_state()
        if self.input_scheme is not None:
            state["inputs"] = self.input_scheme.checkpoint_state()
        return state

    def restore_state(self, state):
        super().restore_state(state)
        if self.input_scheme is not None:
            self.input_scheme.restore_state(state["inputs"])

    def do_step(self, tick, limit):
        ph = (tick // self.macro) % self.period
        t = self.tb.time(tick)
        ex, sl, h = self.ex, self.slaves, self.h
        t_end = self.tb.time(tick + self.macro)
        for i, start, end in self.schedule[ph]:
            if start:
                ex.push(i, t, h[i])
                sl[i].do_step(t, h[i])
            if end:
                ex.pull(i, t_end)
        self.stats["steps"] += 1
        if self.input_scheme is not None and limit == self.macro:
            self.input_scheme.restart()
        return self.macro
