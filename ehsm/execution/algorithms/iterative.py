"""Iteration over algebraic loops with rollback through fmi2Get/SetFMUstate.

Slaves outside loops step once in Gauss-Seidel order. The slaves of one loop (a strongly connected set of
direct-feedthrough paths) are stepped together, their loop outputs compared with the values their inputs were
given, rolled back and stepped again with the new values until the change is within tolerance:
``max |y_k - y_(k-1)| / (atol + rtol |y_k|) <= 1``. The converged step holds the loop inputs at the values
consistent with the outputs at the end of the step (an implicit, first-order coupling), which is what solves a
loop of algebraic slaves exactly. ``relaxation`` (0 < w <= 1) under-relaxes the update for hard loops.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from ehsm.errors import AlgorithmError
from ehsm.execution.algorithms.base import Algorithm, Options, step_stages


@dataclass(frozen=True)
class IterativeOptions(Options):
    max_iterations: int = 20
    """Iterations of one step's loop before it counts as not converged."""
    rtol: float = 1e-8
    atol: float = 1e-10
    """Convergence: max |y_k - y_(k-1)| / (atol + rtol |y_k|) <= 1 over the loop outputs."""
    relaxation: float = 1.0
    """Under-relaxation w of the loop update, 0 < w <= 1."""
    on_nonconvergence: Literal["error", "warn"] = "error"
    """'error' (stop the run) or 'warn' (count it in the stats and go on)."""
    order: list[str] | None = None
    """Component names in stepping order (default: dependency order)."""

    def validate(self, experiment, components):
        problems = []
        if self.max_iterations < 1:
            problems.append(("experiment.options.max_iterations", f"must be at least 1, got {self.max_iterations}"))
        if not 0.0 < self.relaxation <= 1.0:
            problems.append(("experiment.options.relaxation", f"expected 0 < relaxation <= 1, got {self.relaxation}"))
        return problems


class Iterative(Algorithm):
    name = "iterative"
    Options = IterativeOptions
    solves_loops = True

    @classmethod
    def round_trip_steps(cls, options: Options) -> int:
        """Slaves outside algebraic loops step once in Gauss-Seidel order (TLM ports have no feedthrough, so a
        bond never closes a loop)."""
        return 1

    def __init__(self, options=None):
        super().__init__(options)
        o = self.options
        self.max_iter = o.max_iterations
        self.rtol = o.rtol
        self.atol = o.atol
        self.omega = o.relaxation
        self.strict = o.on_nonconvergence == "error"
        self.stats.update(unconverged_steps=0, largest_residual=0.0)

    def setup(self, exchange, slaves, timebase, plan):
        super().setup(exchange, slaves, timebase, plan)
        self.h = [timebase.dt] * len(slaves)
        in_loop = {i: b for b, members in enumerate(plan.loop_blocks) for i in members}
        units, seen = [], set()
        for i in plan.order:
            if i in in_loop:
                b = in_loop[i]
                if b not in seen:
                    seen.add(b)
                    src = plan.loop_sources[b]
                    units.append((b, tuple(plan.loop_blocks[b]), src, np.zeros(len(src)), np.zeros(len(src)),
                                  np.zeros(len(src))))
            else:
                units.append((None, (i,), None, None, None, None))
        self.units = units

    def _residual(self, new, prev, work):
        np.subtract(new, prev, out=work)
        np.abs(work, out=work)
        return float(np.max(work / (self.atol + self.rtol * np.abs(new)))) if len(work) else 0.0

    def initialize(self, tick):
        super().initialize(tick)
        t = self.tb.time(tick)
        exchange, outputs = self.exchange, self.exchange.outputs["Real"]
        for b, members, src, prev, new, work in self.units:
            if b is None:
                continue
            np.take(outputs, src, out=prev)
            for _ in range(self.max_iter):
                for i in members:
                    exchange.push(i, t)
                for i in members:
                    exchange.pull(i)
                np.take(outputs, src, out=new)
                res = self._residual(new, prev, work)
                prev[:] = new
                if res <= 1.0:
                    break
            else:
                self.notes.append(f"t = {t:.9g} s: initial values of the loop through "
                                  f"{[exchange.names[i] for i in members]} did not converge (residual {res:.3g})")

    def do_step(self, tick, limit):
        t = self.tb.time(tick)
        exchange, sl, h, outputs = self.exchange, self.slaves, self.h, self.exchange.outputs["Real"]
        t_end = t + h[0]
        stats = self.stats
        for b, members, src, prev, new, work in self.units:
            stage = ((members, members),)
            if b is None:
                step_stages(exchange, sl, stage, t, h, t_end)
                continue
            states = [sl[i].get_state() for i in members]
            np.take(outputs, src, out=prev)
            it = 0
            try:
                while True:
                    it += 1
                    step_stages(exchange, sl, stage, t, h, t_end)
                    np.take(outputs, src, out=new)
                    res = self._residual(new, prev, work)
                    if res <= 1.0:
                        break
                    if it >= self.max_iter:
                        stats["unconverged_steps"] += 1
                        stats["largest_residual"] = max(stats["largest_residual"], res)
                        if self.strict:
                            names = [exchange.names[i] for i in members]
                            raise AlgorithmError(f"the algebraic loop through {names} did not converge in "
                                                 f"{self.max_iter} iterations (residual {res:.3g} > 1)", t)
                        break
                    if self.omega != 1.0:
                        new -= prev
                        new *= self.omega
                        new += prev
                        outputs[src] = new
                    prev[:] = new
                    for i, s in zip(members, states):
                        sl[i].set_state(s)
                    stats["rollbacks"] += 1
            finally:
                for i, s in zip(members, states):
                    sl[i].free_state(s)
            stats["iterations"] += it
            if it > stats["max_iterations_in_step"]:
                stats["max_iterations_in_step"] = it
        stats["steps"] += 1
        return 1
