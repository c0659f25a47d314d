"""Gauss-Seidel: slaves step one after another in dependency order, each using the outputs its predecessors
published at the end of the step (derived from the connections and the ModelStructure; see
:func:`~ehsm.algorithms.base.dependency_order`)."""
from __future__ import annotations

from dataclasses import dataclass

from .base import Options
from .fixed import FixedStep


@dataclass(frozen=True)
class GaussSeidelOptions(Options):
    order: list[str] | None = None
    """Component names in stepping order (default: dependency order, :func:`~ehsm.algorithms.base.dependency_order`)."""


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
        # the same schedule as bound calls: (push or None, do_step or None, h, pull or None) per slave and phase
        ex, sl = exchange, slaves
        self.calls = [tuple((ex.pushers[i] if start else None, sl[i].do_step if start else None, self.h[i],
                             ex.pullers[i] if end else None) for i, start, end in phase) for phase in self.schedule]

    def do_step(self, tick, limit):
        ph = (tick // self.macro) % self.period if self.period > 1 else 0
        t = self.tb.time(tick)
        for push, step, h, pull in self.calls[ph]:
            if step is not None:
                push(t)
                step(t, h)
            if pull is not None:
                pull()
        self.stats["steps"] += 1
        return self.macro
